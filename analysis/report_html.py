"""The report's HTML pieces: inline CSS, escaped tables, figures as data URIs, one section of the page."""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .figures import headless_pyplot

FIGURE_DPI = 100  # embedded figures: sharp on a laptop screen, a few hundred kB each
MIME = {".png": "image/png", ".gif": "image/gif"}
CSS = """
body{font:14px/1.45 system-ui,-apple-system,'Segoe UI',sans-serif;margin:0 auto;max-width:1200px;padding:1em 2em;
color:#222;background:#fff}
h1{font-size:1.45em;margin-bottom:.2em}h2{font-size:1.15em;border-bottom:1px solid #ccc;padding-bottom:.2em;
margin-top:1.8em}h3{font-size:1em;margin-bottom:.3em}
table{border-collapse:collapse;font-size:12px;margin:.4em 0}td,th{border:1px solid #ddd;padding:2px 7px;
text-align:right}th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}
table.facts td{text-align:left}table.facts th{text-align:left;white-space:nowrap;vertical-align:top}
code,pre{font:12px ui-monospace,Menlo,Consolas,monospace;background:#f5f5f5;padding:1px 4px}
pre{padding:.5em;white-space:pre-wrap;overflow-wrap:anywhere}
.figs{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}
figure{margin:0}img{max-width:100%;height:auto;border:1px solid #eee}
.why{color:#666;font-style:italic}.warn{background:#fff4e0;border-left:4px solid #e0a000;padding:.4em .8em}
nav a{margin-right:1em}footer{margin-top:3em;color:#888;font-size:12px}
"""


@dataclass(frozen=True)
class Section:
    """One part of the page: its HTML ``body``, or (body empty) ``why`` it is left out, in one line."""

    anchor: str
    title: str
    body: str = ""
    why: str = ""


def esc(value: object) -> str:
    return html.escape(str(value))


def data_uri(data: bytes, mime: str) -> str:
    """``data:<mime>;base64,...``: an image inside the page, so that it opens offline."""
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def figure_uri(fig) -> str:
    """A matplotlib figure as a PNG data URI (the figure is closed)."""
    plt = headless_pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=FIGURE_DPI, bbox_inches="tight")
    plt.close(fig)
    return data_uri(buf.getvalue(), "image/png")


def img(uri: str, caption: str) -> str:
    return f'<figure><img src="{uri}" alt="{esc(caption)}"><figcaption class="why">{esc(caption)}</figcaption></figure>'


def file_img(path: Path) -> str:
    return img(data_uri(path.read_bytes(), MIME[path.suffix]), path.name)


def frame_html(df: pd.DataFrame) -> str:
    """A plain HTML table of ``df`` (values escaped, floats to 3 decimals)."""
    return df.to_html(index=False, border=0, na_rep="", float_format=lambda v: f"{v:.3f}", escape=True)


def facts_html(facts: Iterable[tuple[str, str]], code: Iterable[str] = ()) -> str:
    """A two-column table of (name, value); the values named in ``code`` shown as code."""
    code = set(code)
    rows = "".join(
        f"<tr><th>{esc(k)}</th><td>{f'<code>{esc(v)}</code>' if k in code else esc(v)}</td></tr>" for k, v in facts
    )
    return f'<table class="facts">{rows}</table>'


def fmt(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def section_html(s: Section) -> str:
    inner = s.body or f'<p class="why">left out: {esc(s.why)}</p>'
    return f'<section id="{s.anchor}"><h2>{esc(s.title)}</h2>{inner}</section>'
