"""Firmware version strings, and which gyro-balance commands each firmware takes (its cut-over dates).

- ``?`` prints the model (``Bittle``, ``Bittle X``) and the version: a board letter (N NyBoard, B BiBoard), an
  optional revision (``10``), an optional ``_`` and a YYMMDD date: ``N_250224``, ``N230305``, ``B10_241013``.
- NyBoard from :data:`NYBOARD_G_SINCE` and BiBoard before :data:`BIBOARD_GB_SINCE`: ``G`` toggles balance and echoes
  ``G`` (on) or ``g`` (off), and ``g`` toggles gyro fineness (echo ``G`` fine, ``g`` coarse). An older NyBoard has no
  ``G``: its ``g`` toggles the gyro. A BiBoard from :data:`BIBOARD_GB_SINCE`: ``g`` alone toggles balance,
  ``g`` + letters sets it (``b``/``B`` balance off/on, ``f``/``F`` fineness) and ``?`` prints the
  :func:`gyro_state_line` (``case T_GYRO``, src/reaction.h).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from opencat.boards import BIBOARD, VERSION_LETTERS
from opencat.protocol import QUERY_TOKEN

VERSION = re.compile(r"(?P<letter>[NB])(?P<revision>[A-Z0-9]*?)_?(?P<date>\d{6})")
"""A firmware version string, matched whole (``fullmatch``)."""
NYBOARD_G_SINCE = 230305
"""YYMMDD: the NyBoard's ``G`` balance toggle came with firmware ``N230305``."""
BIBOARD_GB_SINCE = 241101
"""YYMMDD: from this BiBoard firmware ``g`` takes sub-commands (``gb`` balance off); before it ``G`` toggles balance
and ``g`` toggles gyro fineness (also echoing ``g``)."""
BIBOARD_GB_QUERY_SINCE = 241105
"""YYMMDD: from this BiBoard firmware the state line needs the ``?``; from BIBOARD_GB_SINCE to here every ``g``
sub-command prints it."""
GYRO_STATE_PREFIX = "Gyro state:"
_GYRO_STATE = re.compile(r"Balance-\s*(?P<on>[01])")

GYRO_TOGGLE_METHOD = "toggle G"
GYRO_SET_METHOD = "gb?"


@dataclass(frozen=True)
class FirmwareVersion:
    text: str  # as printed, e.g. "B10_241013"
    board: str  # opencat.boards.NYBOARD or BIBOARD
    date: int  # YYMMDD, e.g. 241013

    @property
    def gyro_toggle(self) -> bool:
        """``G`` toggles balance (NyBoard from NYBOARD_G_SINCE, BiBoard before BIBOARD_GB_SINCE)."""
        if self.board == BIBOARD:
            return self.date < BIBOARD_GB_SINCE
        return self.date >= NYBOARD_G_SINCE


def parse_version(version: str) -> FirmwareVersion | None:
    """The board and date of a firmware version line (``N_250224``, ``N230305``, ``B10_241013``); None if not one."""
    text = version.strip()
    m = VERSION.fullmatch(text)
    if m is None:
        return None
    return FirmwareVersion(text=text, board=VERSION_LETTERS[m["letter"]], date=int(m["date"]))


def board_of(version: str) -> str | None:
    """``nyboard`` or ``biboard`` from a firmware version line; None if it is not a version."""
    parsed = parse_version(version)
    return None if parsed is None else parsed.board


def gyro_method(version: FirmwareVersion) -> str | None:
    """How to turn gyro balance off on this firmware: GYRO_TOGGLE_METHOD, GYRO_SET_METHOD, or None (no safe way).

    A NyBoard before NYBOARD_G_SINCE has no balance toggle whose echo can be trusted.
    """
    if version.board == BIBOARD:
        return GYRO_TOGGLE_METHOD if version.gyro_toggle else GYRO_SET_METHOD
    return GYRO_TOGGLE_METHOD if version.gyro_toggle else None


def gyro_state_line(balance: bool, fine: bool, printing: bool = False) -> str:
    """The BiBoard's state line: ``Gyro state: Balance-<0|1> Print-<0|1> Frequency-<0|1>`` (src/reaction.h)."""
    return f"{GYRO_STATE_PREFIX} Balance-{int(balance)} Print-{int(printing)} Frequency-{int(fine)}"


def gyro_balance_state(line: str) -> bool | None:
    """True (on) or False (off) from a ``Gyro state: Balance-<0|1> ...`` line; None for any other line."""
    if not line.startswith(GYRO_STATE_PREFIX):
        return None
    m = _GYRO_STATE.search(line)
    return None if m is None else m["on"] == "1"


def parse_query_reply(lines: Sequence[str]) -> tuple[str, str] | None:
    """(model, version) from the lines printed after ``?`` (its echo ``?`` and stray lines ignored); None if absent.

    The version is the first line that reads as one; the model is the line just before it.
    """
    text = [line for line in lines if line != QUERY_TOKEN]
    for i, line in enumerate(text):
        if board_of(line) is not None and i > 0:
            return text[i - 1], line
    return None
