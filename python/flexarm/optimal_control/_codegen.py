"""CasADi functions compiled to C and loaded back (``casadi.external``), cached on disk.

A large expression graph (the regularised tip inversion's Jacobian, ~45 000 operations for the
De Luca arm) runs ~15× faster compiled than in CasADi's virtual machine. The generated C source
is hashed (with the compiler and its flags), so a library built once is reused by later calls and
processes; the cache directory is ``$FLEXARM_CACHE_DIR`` or ``~/.cache/flexarm``.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile

FLAGS = ("-O1", "-shared", "-fPIC")


def cache_dir() -> str:
    root = os.environ.get("FLEXARM_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "flexarm")
    return os.path.join(root, "casadi")


def compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise RuntimeError("compiled=True needs a C compiler: none found (set CC, or install gcc), "
                           "or use compiled=False")
    return cc


def compiled(function):
    """`function` (a casadi.Function) compiled to a shared library and loaded as an external
    function of the same name and signature."""
    import casadi as ca

    name = function.name()
    cc = compiler()
    with tempfile.TemporaryDirectory(prefix="flexarm-cg-") as tmp:
        src = os.path.join(tmp, name + ".c")
        cg = ca.CodeGenerator(name + ".c", {"with_header": False})
        cg.add(function)
        cg.generate(tmp + os.sep)
        with open(src, "rb") as fh:
            code = fh.read()
        key = hashlib.sha256(code + repr((cc, FLAGS)).encode()).hexdigest()[:20]
        folder = cache_dir()
        lib = os.path.join(folder, f"{name}-{key}.so")
        if not os.path.exists(lib):
            os.makedirs(folder, exist_ok=True)
            part = os.path.join(tmp, "out.so")
            run = subprocess.run([cc, *FLAGS, src, "-o", part, "-lm"], capture_output=True, text=True)
            if run.returncode:
                raise RuntimeError(f"compiling {name} with {cc} failed: {run.stderr.strip()[:400]}")
            staged = f"{lib}.{os.getpid()}.tmp"
            shutil.copy(part, staged)
            os.replace(staged, lib)  # atomic: a concurrent process sees a whole library or none
    return ca.external(name, lib)
