"""Markdown for the generated reference pages: escaped table cells, values as inline code, pipe tables."""

from __future__ import annotations

import re
from typing import Any

import yaml


def md(text: str) -> str:
    """Plain text for a Markdown table cell: code spans kept, everything else escaped; a docstring's Sphinx role
    (``:data:`X```) becomes MyST's (``{py:data}`X```), a link where the name resolves."""
    text = re.sub(r":(?:py:)?(\w+):`([^`]+)`", r"{py:\1}`\2`", text)
    parts = re.split(r"(`[^`]*`)", text)
    out = []
    for part in parts:
        if part.startswith("`") and part.endswith("`") and len(part) > 1:
            out.append(part.replace("|", "\\|"))
        else:
            out.append(re.sub(r"([\\*_\[\]<>|$~#])", r"\\\1", part))
    return "".join(out)


def code(value: Any) -> str:
    """A value as inline code in a table cell."""
    if isinstance(value, str):
        text = value
    else:
        text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
        if text.endswith("\n..."):
            text = text[:-4].strip()
        text = text.removesuffix("...").strip()
    if len(text) > 200:  # a long value (a leg's joint names) is in its file; the table stays readable
        text = text[:197] + "..."
    text = text.replace("|", "\\|").replace("`", "'")
    return f"`{text}`" if text else "`''`"


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell.replace("\n", " ") for cell in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"
