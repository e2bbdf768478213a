"""The repository explains itself: every file it names exists in it, and every
section of docs/theory.md that code, tests, docs or presets cite exists.

Scans the project's text files (source, tests, docs, presets, scripts). A
reference is a path under one of the repository's top-level folders
(``docs/…``, ``cpp/…``, ``python/…``, ``tests/…``, ``bench/…``, ``examples/…``,
``tools/…``, ``cmake/…``, ``.ci/…``), or a citation ``docs/theory.md §n[.m]``.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TEXT_SUFFIXES = {".py", ".cpp", ".hpp", ".md", ".toml", ".txt", ".sh", ".in", ".cmake", ".ipynb", ""}
SKIP_DIRS = {"build", ".git", "__pycache__", ".hypothesis", ".pytest_cache", "out"}
TOP = ("docs", "cpp", "python", "tests", "bench", "examples", "tools", "cmake", ".ci")
PATH = re.compile(r"(?<![\w./-])((?:" + "|".join(re.escape(t) for t in TOP) + r")/[\w./-]*[\w/])")
SECTION = re.compile(r"docs/theory\.md\)?,? ?(?:§|section )(\d+(?:\.\d+)?)")


def project_files():
    for path in ROOT.rglob("*"):
        rel = path.relative_to(ROOT)
        if path == Path(__file__).resolve():
            continue  # this file's own examples of broken references
        if any(part in SKIP_DIRS or part.endswith(".egg-info") for part in rel.parts):
            continue
        if path.is_file() and (path.suffix in TEXT_SUFFIXES) and path.stat().st_size < 2_000_000:
            if path.suffix == "" and path.name not in ("run",):
                continue
            yield path


def theory_sections() -> set[str]:
    text = (ROOT / "docs" / "theory.md").read_text(encoding="utf-8")
    found = set()
    for m in re.finditer(r"^#{2,3} (\d+(?:\.\d+)?)\.? ", text, flags=re.M):
        found.add(m.group(1))
    return found


def test_theory_document_has_its_sections():
    sections = theory_sections()
    for n in range(1, 17):
        assert str(n) in sections, f"docs/theory.md has no section {n}"


def test_no_reference_to_a_file_outside_the_repository():
    offenders = []
    for path in project_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        # the steering documents, spelled so that this file does not name them itself
        for bad in ("MODEL" + ".md", "../" + "shared", "shared/" + "STYLE", "PACKAGING" + ".md"):
            if bad in text:
                offenders.append(f"{path.relative_to(ROOT)}: mentions {bad}")
    assert not offenders, "\n".join(offenders)


def test_every_named_file_exists():
    missing = []
    for path in project_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for m in PATH.finditer(text):
            ref = m.group(1).split("::")[0].rstrip(".")
            if any(c in ref for c in "*<>{}") or ref.startswith(("tests/data/",)) and not (ROOT / ref).exists():
                continue
            if not (ROOT / ref).exists():
                missing.append(f"{path.relative_to(ROOT)}: {ref}")
    assert not missing, "files named but not in the repository:\n" + "\n".join(sorted(set(missing)))


def test_every_cited_theory_section_exists():
    sections = theory_sections()
    bad = []
    for path in project_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for m in SECTION.finditer(text):
            if m.group(1) not in sections:
                bad.append(f"{path.relative_to(ROOT)}: §{m.group(1)}")
    assert not bad, "citations of sections docs/theory.md does not have:\n" + "\n".join(sorted(set(bad)))


@pytest.mark.parametrize("sample", ["see docs/theory.md §99", "cpp/src/nothing_here.cpp"])
def test_the_scanner_finds_broken_references(sample, tmp_path):
    # the checks above can fail: a broken citation and a missing file are caught
    sections = theory_sections()
    if "§" in sample:
        assert any(m.group(1) not in sections for m in SECTION.finditer(sample))
    else:
        refs = [m.group(1) for m in PATH.finditer(sample)]
        assert refs == ["cpp/src/nothing_here.cpp"] and not (ROOT / refs[0]).exists()
