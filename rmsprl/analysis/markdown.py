"""Markdown for the reports: the one table renderer and the few pieces a report page is made of.

The figures' sections and report page, the sweep report's ``ranking.md`` and Tables 1–3 are all
written with these, so a table looks the same wherever it is.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pandas as pd


def _cell(value: Any, missing: str, float_format: str) -> str:
    if isinstance(value, list | tuple):
        return "(" + ", ".join(_cell(v, missing, float_format) for v in value) + ")"
    if value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value)):
        return missing
    if isinstance(value, float):
        return format(value, float_format)
    return str(value).replace("|", "\\|")


def markdown_table(table: pd.DataFrame, missing: str = "", float_format: str = ".4g") -> str:
    """``table`` as a Markdown table, its columns as the header.

    Floats are written with ``float_format`` (4 significant digits by default), NaN, None and
    ``pd.NA`` as ``missing``, a list or tuple as ``(a, b)``, and a ``|`` inside a cell escaped.
    """
    lines = ["| " + " | ".join(map(str, table.columns)) + " |"]
    lines.append("|" + "---|" * len(table.columns))
    lines += [
        "| " + " | ".join(_cell(v, missing, float_format) for v in row) + " |"
        for row in table.itertuples(index=False)
    ]
    return "\n".join(lines) + "\n"


def section(title: str, body: str, level: int) -> str:
    """A heading of ``level`` (1 = ``#``) over ``body``, a blank line between them."""
    return f"{'#' * level} {title}\n\n{body}"


def image(alt: str, path: Path) -> str:
    """An image line for ``path``, linked by its name (the page lies beside its images)."""
    return f"![{alt}]({path.name})\n"


def link(text: str, target: str) -> str:
    """``[text](target)``."""
    return f"[{text}]({target})"


def bullet_list(items: Iterable[str]) -> str:
    """One ``- item`` line each."""
    return "".join(f"- {item}\n" for item in items)
