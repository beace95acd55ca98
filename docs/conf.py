"""Sphinx configuration of the cpg-gait-harness site (``make docs``).

Pages are MyST Markdown. The reference is generated at build time: the config groups and the result columns by
``docs/_ext/harness_reference.py`` (from ``sweep/config/schema.py``, the controllers' schemas, ``conf/`` and
``sweep/trial/row.py``), the API by autosummary walking the packages (a new module appears without editing the docs).
Importing the project needs no display and no robot (PyBullet imports headless).
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # the checkout's packages, installed or not
sys.path.insert(0, str(DOCS / "_ext"))

project = "cpg-gait-harness"
author = "cpg-gait-harness contributors"
copyright = "2026, " + author

try:  # the version a trial row carries; the harness version is what results pages quote
    from sweep.config.identity import HARNESS_VERSION

    release = f"harness {HARNESS_VERSION}"
except ImportError:  # pragma: no cover - the docs still build while a refactoring moves the module
    release = ""

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.viewcode",
    "harness_reference",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}  # .rst: the autosummary stubs
root_doc = "index"
exclude_patterns = ["_build", "reference/_generated/*", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

myst_enable_extensions = ["colon_fence"]  # ::: fences for the results pages' provenance notes
myst_heading_anchors = 3  # [text](page.md#a-heading) links between pages

autosummary_generate = True


def _drop_stale_stubs(stubs: Path = DOCS / "reference" / "_autosummary") -> None:
    """Remove the autosummary pages of modules that no longer exist (moved or deleted by a refactoring): autosummary
    writes a page per module but never deletes one, and a page whose module is gone fails the build."""
    import importlib.util

    for stub in stubs.glob("*.rst") if stubs.is_dir() else ():
        try:
            found = importlib.util.find_spec(stub.stem) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            stub.unlink()


_drop_stale_stubs()
autosummary_imported_members = False
# each object documented once, in the module that defines it (a package's __all__ re-exports are not repeated)
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
# Sphinx roles in the docstrings name objects by where they are re-exported (``cpg.HopfParams``); they resolve
# when they can and stay plain text when not, without a warning (nitpicky off).
nitpicky = False

html_theme = "furo"
html_title = "cpg-gait-harness"
html_static_path = ["_static"]
html_css_files = ["wrap.css"]  # code blocks wrap to the column rather than scroll sideways


# ---------------------------------------------------------------- docstrings written as plain text
# Some docstrings are written for a terminal rather than for rST: ``|yaw|`` for an absolute value (rST reads a
# substitution) and a list straight after its paragraph (rST wants a blank line before and after). Rather than
# rewrite them, the docs read them as meant.
import re  # noqa: E402

_LIST_ITEM = re.compile(r"(?:[-*+] |\d+[.)] )")
_LITERAL = re.compile(r"(``.+?``|`[^`]+`)", re.DOTALL)  # an inline literal may run over a line break


def _escape_plain(text: str) -> str:
    """``|x|`` and a lone ``*`` (``a * b``) as plain characters, outside inline literals."""
    parts = _LITERAL.split(text)
    return "".join(p if i % 2 else p.replace("|", "\\|").replace(" * ", " \\* ") for i, p in enumerate(parts))


def _plain_text_docstring(app, what, name, obj, options, lines: list[str]) -> None:
    out: list[str] = []
    in_list = False
    for line in lines:
        stripped = line.lstrip()
        top = line == stripped and bool(stripped)
        if top and _LIST_ITEM.match(stripped):
            if out and out[-1].strip() and not in_list:
                out.append("")
            in_list = True
        elif top and in_list:
            if out and out[-1].strip():
                out.append("")
            in_list = False
        elif not stripped:
            in_list = False
        out.append(line)
    lines[:] = _escape_plain("\n".join(out)).split("\n") if out else []


# The schemas' fields default to omegaconf.MISSING ("???"): that default says nothing a reader needs (every value is
# in conf/), nor does the docstring that dataclasses write for a class without one.
_MISSING_DEFAULT = re.compile(r"\s*=\s*'\?\?\?'")


def _schema_signature(app, what, name, obj, options, signature, return_annotation):
    if signature and "???" in signature:
        return _MISSING_DEFAULT.sub("", signature), return_annotation
    return None


def _drop_dataclass_repr(app, what, name, obj, options, lines: list[str]) -> None:
    if what == "class" and lines and lines[0].startswith(f"{getattr(obj, '__name__', '')}(") and "???" in lines[0]:
        lines[:] = []


def setup(app) -> None:
    app.connect("autodoc-process-docstring", _drop_dataclass_repr)
    app.connect("autodoc-process-docstring", _plain_text_docstring)
    app.connect("autodoc-process-signature", _schema_signature)
