"""The code's shape as the style guide asks: small modules and functions, comments without a lab notebook."""

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cpg", "opencat", "sweep", "analysis", "bittle", "bench", "docs/_ext")
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 60
# lab-notebook text: an ISO date, an issue number, a commit hash, the machine the figure came from
NOTEBOOK = re.compile(
    r"\b20\d\d-\d\d-\d\d\b|\bissues? #?\d+|\b(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b"
    r"|on this machine|\b\d+-core\b",
    re.IGNORECASE,
)


def _sources() -> list[Path]:
    files = [p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))]
    assert files, "no sources found"
    return files


def _comment_and_doc_text(path: Path) -> list[tuple[int, str]]:
    text = path.read_text()
    found = [
        (tok.start[0], tok.string)
        for tok in tokenize.generate_tokens(io.StringIO(text).readline)
        if tok.type == tokenize.COMMENT
    ]
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                found.append((getattr(node, "lineno", 1), doc))
    return found


def test_no_module_is_longer_than_the_limit():
    long = {
        str(p.relative_to(ROOT)): n for p in _sources() if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def test_no_function_is_longer_than_the_limit():
    long = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                start = min([node.lineno] + [d.lineno for d in node.decorator_list])
                if node.end_lineno - start + 1 > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({node.end_lineno - start + 1})")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


def test_comments_and_docstrings_carry_no_lab_notebook():
    hits = [
        f"{path.relative_to(ROOT)}:{line}: {m.group(0)!r}"
        for path in _sources()
        for line, text in _comment_and_doc_text(path)
        for m in NOTEBOOK.finditer(text)
    ]
    assert not hits, (
        "measurements' dates, issue numbers or commits in code text (docs/results/ and git keep them): "
        + ("; ".join(hits[:20]))
    )


@pytest.mark.parametrize(
    "text, found",
    [
        ("# measured on 2026-12-20", True),
        ("# see issue 23", True),
        ("# fixed at 13027b1", True),
        ("# 2-core machine", True),
        ("# the frame ends with a newline", False),
        ("# kp = dt / tau, the engine's gain", False),
        ("# 0.5 percent of samples", False),
    ],
)
def test_the_notebook_pattern_finds_what_it_should(text, found):
    assert bool(NOTEBOOK.search(text)) is found
