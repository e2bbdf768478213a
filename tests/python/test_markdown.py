"""Markdown tables stay tables: every row has as many columns as the header
even when a heading holds a magnitude bar such as |τ|."""

from __future__ import annotations

import re

import pandas as pd

from flexarm.analysis import format_table


def columns(line: str) -> int:
    return len(re.split(r"(?<!\\)\|", line.strip().strip("|")))


def test_format_table_escapes_bars():
    table = pd.DataFrame({"peak |tau_1| [N m]": [1.5, 2.0], "max |w(l)| [mm]": [0.1, 0.2], "case": ["a|b", "c"]})
    lines = format_table(table, "markdown").strip().splitlines()
    assert all(columns(line) == 3 for line in lines)


def test_study_markdown_rows_match_the_header(tmp_path):
    import flexarm

    result = flexarm.study(payloads=(1.0,), planes=("horizontal",), cases=("rigid-rigid", "flexible-rigid"),
                           out_dir=tmp_path, plots=False)
    text = (tmp_path / "study.md").read_text()
    table_lines = [line for line in text.splitlines() if line.startswith("|")]
    assert table_lines
    blocks, current = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            current.append(line)
        elif current:
            blocks.append(current)
            current = []
    if current:
        blocks.append(current)
    for block in blocks:
        assert len({columns(line) for line in block}) == 1, block[0]
    assert result.summary is not None
