"""Table formatting for papers and reports (text, Markdown, LaTeX, CSV, HTML)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

def _fmt(v: Any, digits: int) -> str:
    if isinstance(v, (float, np.floating)):
        if not np.isfinite(v):
            return "—" if np.isnan(v) else str(v)
        return f"{float(v) + 0.0:.{digits}g}"
    return str(v)


def format_table(table: pd.DataFrame, fmt: str = "text", digits: int = 6) -> str:
    """A table as "text" (aligned columns), "markdown", "latex", "csv" or "html"."""
    cols = [str(c) for c in table.columns]
    rows = [[_fmt(v, digits) for v in r] for r in table.itertuples(index=False)]
    if fmt == "csv":
        return table.to_csv(index=False)
    if fmt == "html":
        return table.to_html(index=False, float_format=lambda v: _fmt(v, digits), na_rep="—", border=0)
    if fmt == "markdown":
        esc = lambda s: s.replace("|", r"\|")  # noqa: E731  (a literal | would split the column)
        lines = ["| " + " | ".join(esc(c) for c in cols) + " |", "|" + "|".join("---:" for _ in cols) + "|"]
        lines += ["| " + " | ".join(esc(v) for v in r) + " |" for r in rows]
        return "\n".join(lines) + "\n"
    if fmt == "latex":
        esc = lambda s: (s.replace("\\", r"\textbackslash{}").replace("&", r"\&").replace("%", r"\%")  # noqa: E731
                         .replace("_", r"\_").replace("#", r"\#").replace("—", "--"))
        lines = [r"\begin{tabular}{" + "r" * len(cols) + "}", r"\hline",
                 " & ".join(esc(c) for c in cols) + r" \\", r"\hline"]
        lines += [" & ".join(esc(v) for v in r) + r" \\" for r in rows]
        lines += [r"\hline", r"\end{tabular}"]
        return "\n".join(lines) + "\n"
    if fmt == "text":
        widths = [max(len(c), *(len(r[k]) for r in rows)) if rows else len(c) for k, c in enumerate(cols)]
        lines = ["  ".join(c.rjust(w) for c, w in zip(cols, widths))]
        lines += ["  ".join(v.rjust(w) for v, w in zip(r, widths)) for r in rows]
        return "\n".join(lines) + "\n"
    raise ValueError(f"fmt = {fmt!r} is invalid: expected 'text', 'markdown', 'latex', 'csv' or 'html'")
