"""The package imports without cycles: every module imports on its own, and the graph of the
package's own imports (module level and inside functions alike, read with ast) has no cycle."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

import flexarm

PACKAGE_DIR = Path(flexarm.__file__).parent


def package_modules() -> dict[str, tuple[Path | None, bool]]:
    """name → (source file or None for an extension, is a package) of every module of flexarm."""
    mods: dict[str, tuple[Path | None, bool]] = {}
    for path in PACKAGE_DIR.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        mods[".".join(parts)] = (path, is_pkg)
    for info in pkgutil.walk_packages(flexarm.__path__, "flexarm."):
        mods.setdefault(info.name, (None, info.ispkg))  # the C++ extension _core
    return mods


def import_edges(name: str, path: Path, is_pkg: bool, known) -> set[str]:
    """The modules of `known` that the source at `path` imports, anywhere in it."""
    package = name if is_pkg else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name in known)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:  # `from pkg import sub` imports the submodule, else pkg itself
                if f"{target}.{a.name}" in known:
                    out.add(f"{target}.{a.name}")
                elif target in known:
                    out.add(target)
    return out


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the directed graph (its modules in order, the first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(v: str) -> list[str] | None:
        state[v] = 1
        path.append(v)
        for w in sorted(edges.get(v, ())):
            if state.get(w) == 1:
                return path[path.index(w):] + [w]
            if w not in state and (found := visit(w)):
                return found
        path.pop()
        state[v] = 2
        return None

    for v in sorted(edges):
        if v not in state and (found := visit(v)):
            return found
    return None


def test_cycle_finder_sees_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"a"}}) == ["a", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_edges_read_relative_and_function_level_imports(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("from . import _core\nfrom .x import y\ndef f():\n    from ..z import w\n    import flexarm.q\n")
    known = {"flexarm", "flexarm.p", "flexarm.p._core", "flexarm.p.x", "flexarm.z", "flexarm.q"}
    assert import_edges("flexarm.p.m", src, False, known) == {"flexarm.p._core", "flexarm.p.x", "flexarm.z",
                                                             "flexarm.q"}


def test_no_import_cycle_in_the_package():
    mods = package_modules()
    assert {"flexarm.simulation", "flexarm.labelled", "flexarm.arm", "flexarm.model_file.loading"} <= set(mods)
    edges = {name: import_edges(name, path, is_pkg, mods) for name, (path, is_pkg) in mods.items() if path}
    assert "flexarm.simulation" in edges["flexarm.labelled"]  # the graph is read, not empty
    cycle = find_cycle(edges)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


@pytest.mark.parametrize("name", sorted(package_modules()))
def test_every_module_imports(name):
    try:
        importlib.import_module(name)
    except ImportError as err:  # an optional dependency (casadi, gymnasium, ...) that says how to install it
        if "pip install" not in str(err):
            raise
        pytest.skip(str(err))
