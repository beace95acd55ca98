"""The documentation site as a reader meets it: the sidebar, the front page's lists, code blocks that fit."""

import re
import runpy
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
TOCTREE = re.compile(r"```\{toctree\}\n(.*?)```", re.DOTALL)


def _toctrees(page: Path) -> list[tuple[str | None, list[str]]]:
    """(caption, entries) of each toctree on a MyST page."""
    out = []
    for body in TOCTREE.findall(page.read_text()):
        lines = body.splitlines()
        caption = next((line.split(":", 2)[2].strip() for line in lines if line.startswith(":caption:")), None)
        entries = [line.strip() for line in body.splitlines() if line.strip() and not line.startswith(":")]
        out.append((caption, entries))
    return out


def _title(page: Path) -> str:
    return next(line[2:].strip() for line in page.read_text().splitlines() if line.startswith("# "))


def test_sidebar_captions_are_not_the_pages_they_hold():
    """Furo writes a toctree's caption above its entries: a caption "Guide" over a page titled "Guide" reads as
    GUIDE / Guide in the sidebar."""
    doubled = [
        (caption, entry)
        for caption, entries in _toctrees(DOCS / "index.md")
        for entry in entries
        if caption is not None and _title(DOCS / f"{entry}.md").casefold() == caption.casefold()
    ]
    assert not doubled, f"sidebar captions repeat the page below them: {doubled}"


def test_front_page_guide_list_names_every_guide_page():
    (_, guide), *_ = _toctrees(DOCS / "guide" / "index.md")
    front = DOCS / "index.md"
    bullet = next(p for p in front.read_text().split("\n- ") if p.startswith("**[Guide]"))
    linked = set(re.findall(r"\]\(([^)#]+)\.md", bullet))
    pages = {str(Path("guide", entry)).replace("guide/../", "") for entry in guide}
    missing = sorted(pages - linked)
    assert not missing, f"the front page's guide list leaves out {missing}"


def test_code_blocks_wrap_instead_of_scrolling():
    """Every code block's lines wrap to the column (a 1280 px window shows them whole): a style sheet the site loads
    sets ``white-space: pre-wrap`` on ``pre``."""
    conf = runpy.run_path(str(DOCS / "conf.py"))
    sheets = [DOCS / folder / css for folder in conf["html_static_path"] for css in conf.get("html_css_files", [])]
    rules = " ".join(p.read_text() for p in sheets if p.is_file())
    pre = re.findall(r"(?:^|[}\s,])pre[^{]*\{([^}]*)\}", rules)
    assert any(re.search(r"white-space:\s*pre-wrap", body) for body in pre), f"no wrapping rule for pre in {sheets}"
