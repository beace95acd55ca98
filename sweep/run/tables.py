"""The table libraries of a run (pandas, pyarrow's compute and Parquet), imported when a table is first touched.

A run needs them only once trials come back: to write and read the store and to summarise. Imported with
``sweep.cli`` they would delay a one-cell command before its worker could start its trial. The
store, the session, the summary and the selection name them through :data:`pd`, :data:`pc` and :data:`pq`, which
import the module at the first attribute read; :func:`prefetch` imports them in a background thread, so that an
``n_jobs=1`` run does it while it waits for its worker. pyarrow itself (cheap) is imported as usual: planning
types its columns.
"""

from __future__ import annotations

import importlib
import threading
from types import ModuleType
from typing import Any

PREFETCHED = ("pyarrow.compute", "pyarrow.parquet", "pandas")
"""What :func:`prefetch` imports, in this order (pandas imports pyarrow.compute itself)."""


class LazyModule:
    """A module imported on first attribute access (``pd.DataFrame``), then forwarded to; thread-safe as ``import``
    is (a second thread waits for the first one's import to finish)."""

    def __init__(self, name: str) -> None:
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("__") or attr in ("_name", "_module"):  # not the module's: copy and pickle ask these
            raise AttributeError(attr)
        module = self._module
        if module is None:
            module = self._module = importlib.import_module(self._name)
        return getattr(module, attr)

    def __reduce__(self) -> tuple:
        return (LazyModule, (self._name,))

    def __repr__(self) -> str:
        state = "imported" if self._module is not None else "not imported yet"
        return f"<lazy module {self._name!r}, {state}>"


pd = LazyModule("pandas")
pc = LazyModule("pyarrow.compute")
pq = LazyModule("pyarrow.parquet")

_prefetch_lock = threading.Lock()
_prefetcher: threading.Thread | None = None


def _import_all() -> None:
    for name in PREFETCHED:
        importlib.import_module(name)


def prefetch() -> None:
    """Import the table libraries in a background thread, once per process; returns at once.

    Not a daemon thread: a process that ends normally meanwhile (a test, a notebook) waits for the import to end
    rather than tear it down half done; the command line's :func:`sweep.cli.exit_now` does not wait, and needs
    not (the run is stored by then). A reader that needs a module before the import ends waits on its lock.
    """
    global _prefetcher
    with _prefetch_lock:
        if _prefetcher is None:
            _prefetcher = threading.Thread(target=_import_all, name="import-table-libraries")
            _prefetcher.start()
