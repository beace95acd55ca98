"""The PyBullet module for the harness: one import, one place that opens clients, the version for provenance."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

import pybullet as pb

try:
    VERSION = version("pybullet")
except PackageNotFoundError:  # pragma: no cover - pybullet built from source
    VERSION = ""


def connect(gui: bool = False) -> int:
    """A new PyBullet client (DIRECT, or GUI), its id; -1 if it could not connect."""
    return pb.connect(pb.GUI if gui else pb.DIRECT)


__all__ = ["VERSION", "connect", "pb"]
