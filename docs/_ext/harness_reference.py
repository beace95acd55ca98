"""Sphinx extension: the configuration and result-column reference, generated at build time.

When the builder starts, this writes two MyST Markdown files under ``docs/reference/_generated/`` (git-ignored),
which ``reference/config.md`` and ``reference/columns.md`` include (pages built by ``reference_config`` and
``reference_columns``, the YAML comments read by ``reference_yaml``):

- ``config.md``: every group of ``conf/`` and every file of it, key by key: the type from the group's schema
  (:mod:`sweep.config.schema`, or the controller's own schema from :data:`sweep.trial.controllers.CONTROLLERS`),
  what the schema's comment says, and the value and comment written in the YAML file. Values are never copied
  into the docs: a changed YAML file changes the page at the next build.
- ``columns.md``: the columns of a result row (:mod:`sweep.trial.row`, metrics from
  :data:`sweep.trial.metrics.METRIC_COLUMNS`) with their types and comments, and the config columns a trial of
  each shipped robot adds (:func:`sweep.run.store.config_columns` on the composed default config).

Anything that cannot be read is a Sphinx warning, so ``make docs`` (warnings as errors) fails rather than
publishing a reference with a hole in it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from reference_columns import columns_page
from reference_config import config_page
from sphinx.util import logging

LOG = logging.getLogger(__name__)

OUT = Path(__file__).resolve().parents[1] / "reference" / "_generated"


def write_if_changed(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def generate(app: Any) -> None:
    for name, build in (("config.md", config_page), ("columns.md", columns_page)):
        try:
            text = build()
        except Exception as exc:  # noqa: BLE001 - said as a warning: the build fails under -W
            LOG.warning("docs: generating reference/_generated/%s failed: %s: %s", name, type(exc).__name__, exc)
            text = f"*(generation failed: {type(exc).__name__})*\n"
        write_if_changed(OUT / name, text)


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", generate)
    # the included files are read by the including pages: a change to conf/ must rebuild them
    app.connect("env-get-outdated", lambda app, env, added, changed, removed: ["reference/config", "reference/columns"])
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
