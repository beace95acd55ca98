"""The replay record: what a replay sent, what the board printed and the IMU samples, in one directory.

A record is a directory (by default ``<run>/replays/<YYYY-MM-DD_HH-MM-SS>/``) of plain files pandas reads:

- ``record.yaml``: ``format``, ``robot``, ``board``, ``firmware``, ``delivery``, ``gait``, ``duration_s``,
  ``started_at`` (ISO time of t_s = 0), ``config``, ``imu_available``, ``imu_reason``, ``port``, and
  ``motion_start_s`` (t_s of the first gait command), ``imu_samples``, ``config_key``;
- ``commands.csv``: ``t_s``, ``token``, ``text``, ``bytes`` (every command the host wrote, in order; ``bytes``: its
  length on the wire);
- ``echoes.csv``: ``t_s``, ``text`` (every line the board printed that is not an IMU sample);
- ``imu.csv``: ``t_s``, ``ax``, ``ay``, ``az``, ``yaw_deg``, ``pitch_deg``, ``roll_deg`` (as the board printed them;
  NaN where it prints none: the NyBoard prints no yaw);
- ``measured.yaml`` (optional): ``walked_m``, ``surface``, written by ``--walked-m``/``--surface`` or by hand.

All times share one clock: t_s = 0 at the replay's start (the port open), host monotonic time.
:class:`Recorder` writes one as the replay runs; :func:`read_record` reads one back.
"""

from __future__ import annotations

import csv
import datetime as dt
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import yaml

from opencat.boards import BOARD_NAMES
from opencat.imu import ImuLine, parse_imu_line
from opencat.postures import POSTURES

FORMAT = 1
RECORD_FILE = "record.yaml"
COMMANDS_FILE = "commands.csv"
ECHOES_FILE = "echoes.csv"
IMU_FILE = "imu.csv"
MEASURED_FILE = "measured.yaml"
COMMAND_COLUMNS = ("t_s", "token", "text", "bytes")
REQUIRED_COMMAND_COLUMNS = COMMAND_COLUMNS[:3]
"""What a reader needs of commands.csv (``bytes`` is new since the first records)."""
ECHO_COLUMNS = ("t_s", "text")
IMU_COLUMNS = ("t_s", "ax", "ay", "az", "yaw_deg", "pitch_deg", "roll_deg")
DELIVERIES = ("stream", "skill")
GAIT_TOKENS = ("L", "K", "k")
"""Tokens whose first command in a record starts the motion: a stream's first ``L`` frame, a skill's ``K`` (or a
``k<gait>``, not a posture such as ``kbalance``)."""
TIME_FORMAT = "%Y-%m-%d_%H-%M-%S"


class RecordError(ValueError):
    """A record that cannot be read or used; the message is one line for the user."""


def printable(data: bytes) -> str:
    """A command's bytes as text: printable ASCII as is, other bytes as ``\\xNN`` (a binary ``L`` or ``K`` payload)."""
    return "".join(chr(b) if 32 <= b < 127 else f"\\x{b:02x}" for b in data)


def is_gait_command(token: str, text: str) -> bool:
    """The command starts a gait: an ``L`` frame, a ``K`` upload, or ``k`` with a name that is no posture."""
    if token in ("L", "K"):
        return True
    return token == "k" and text[1:].replace("\\x0a", "").replace("\\x0d", "").strip() not in POSTURES


def default_dir(run_dir: Path, when: dt.datetime | None = None) -> Path:
    """``<run>/replays/<YYYY-MM-DD_HH-MM-SS>``; a suffix ``-2``, ``-3``... if that one exists."""
    stamp = (when or dt.datetime.now()).strftime(TIME_FORMAT)
    base = Path(run_dir) / "replays" / stamp
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{stamp}-{n}")
    return path


@dataclass
class Recorder:
    """Collects a replay's commands, echoes and IMU samples on one clock and writes the record.

    ``t0`` is the monotonic time of t_s = 0 (the port open); ``board`` names how IMU lines are parsed (None until
    the handshake said which board it is: lines before then are echoes).
    """

    directory: Path
    meta: dict = field(default_factory=dict)
    t0: float = field(default_factory=time.monotonic)
    started_at: str = field(default_factory=lambda: dt.datetime.now().astimezone().isoformat(timespec="milliseconds"))
    board: str | None = None
    commands: list[tuple[float, str, str, int]] = field(default_factory=list)
    echoes: list[tuple[float, str]] = field(default_factory=list)
    imu: list[tuple[float, ...]] = field(default_factory=list)

    def t(self, now: float | None = None) -> float:
        return (time.monotonic() if now is None else now) - self.t0

    def command(self, data: bytes, now: float | None = None) -> None:
        """A command written to the board (``now``: its monotonic time, default now)."""
        if data:
            self.commands.append((self.t(now), chr(data[0]), printable(data), len(data)))

    def line(self, text: str, now: float | None = None) -> None:
        """A line the board printed: an IMU sample if it parses as this board's, else an echo."""
        sample = parse_imu_line(text, self.board) if self.board is not None else None
        t = self.t(now)
        if sample is None:
            self.echoes.append((t, text))
        else:
            self.imu.append((t, *_imu_values(sample)))

    @property
    def motion_start_s(self) -> float | None:
        return next((t for t, token, text, _ in self.commands if is_gait_command(token, text)), None)

    def write(self) -> Path:
        """Write the record's files (atomically each); the directory."""
        d = Path(self.directory)
        d.mkdir(parents=True, exist_ok=True)
        _write_csv(d / COMMANDS_FILE, COMMAND_COLUMNS, self.commands)
        _write_csv(d / ECHOES_FILE, ECHO_COLUMNS, self.echoes)
        _write_csv(d / IMU_FILE, IMU_COLUMNS, self.imu)
        meta = {
            "format": FORMAT,
            "robot": "bittle",
            "board": self.board,
            "firmware": None,
            "delivery": None,
            "gait": None,
            "duration_s": None,
            "started_at": self.started_at,
            "config": None,
            "imu_available": bool(self.imu),
            "imu_reason": "" if self.imu else "the board printed no IMU line",
            "port": None,
            **self.meta,
            "motion_start_s": self.motion_start_s,
            "imu_samples": len(self.imu),
        }
        if not self.imu:
            meta["imu_available"] = False
        _write_text(d / RECORD_FILE, yaml.safe_dump(meta, sort_keys=False))
        return d


def _imu_values(s: ImuLine) -> tuple[float, ...]:
    nan = math.nan
    ax, ay, az = s.accel if s.accel is not None else (nan, nan, nan)
    return (ax, ay, az, nan if s.yaw_deg is None else s.yaw_deg, s.pitch_deg, s.roll_deg)


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _write_csv(path: Path, columns: tuple[str, ...], rows: list[tuple]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in rows:
            w.writerow([f"{v:.6f}" if isinstance(v, float) else v for v in row])
    os.replace(tmp, path)


def write_measured(directory: Path, walked_m: float | None = None, surface: str | None = None) -> Path:
    """Write (or update) ``measured.yaml`` with what the user measured; the file."""
    path = Path(directory) / MEASURED_FILE
    data = yaml.safe_load(path.read_text()) if path.is_file() else {}
    data = data if isinstance(data, dict) else {}
    if walked_m is not None:
        data["walked_m"] = float(walked_m)
    if surface is not None:
        data["surface"] = str(surface)
    _write_text(path, yaml.safe_dump(data, sort_keys=False))
    return path


@dataclass(frozen=True)
class Record:
    """A record read back: its metadata and tables (see the module docstring for the columns)."""

    path: Path
    meta: dict
    commands: pd.DataFrame
    echoes: pd.DataFrame
    imu: pd.DataFrame
    measured: dict

    @property
    def board(self) -> str:
        return self.meta["board"]

    @property
    def firmware(self) -> str | None:
        return self.meta.get("firmware")

    @property
    def delivery(self) -> str:
        return self.meta["delivery"]

    @property
    def gait(self) -> str | None:
        return self.meta.get("gait")

    @property
    def duration_s(self) -> float:
        return float(self.meta["duration_s"])

    @property
    def imu_available(self) -> bool:
        return bool(self.meta.get("imu_available")) and len(self.imu) > 0

    @property
    def motion_start_s(self) -> float | None:
        """t_s of the first gait command (a stream's first ``L``, a skill's ``K``); None if there was none."""
        c = self.commands
        gait = [
            t for t, token, text in zip(c["t_s"], c["token"], c["text"], strict=True) if is_gait_command(token, text)
        ]
        return float(gait[0]) if gait else None

    @property
    def walked_m(self) -> float | None:
        v = self.measured.get("walked_m")
        return None if v is None else float(v)

    @property
    def config_path(self) -> Path | None:
        c = self.meta.get("config")
        return None if c is None else Path(c)


def read_record(directory: Path | str) -> Record:
    """The record in ``directory``; RecordError (one line) naming what is missing or wrong."""
    d = Path(directory)
    if not d.is_dir():
        raise RecordError(f"record {d} not found: expected a directory written by `python -m bittle replay`")
    meta_path = d / RECORD_FILE
    if not meta_path.is_file():
        raise RecordError(f"{d} is not a replay record: it has no {RECORD_FILE}")
    try:
        meta = yaml.safe_load(meta_path.read_text())
    except yaml.YAMLError as exc:
        raise RecordError(f"{meta_path} is not valid YAML: {' '.join(str(exc).split())[:120]}") from None
    if not isinstance(meta, dict):
        raise RecordError(f"{meta_path} must hold a mapping, got {type(meta).__name__}")
    if meta.get("format") != FORMAT:
        raise RecordError(f"{meta_path}: format {meta.get('format')!r}, this harness reads format {FORMAT}")
    if meta.get("board") not in BOARD_NAMES:
        raise RecordError(f"{meta_path}: board must be one of {', '.join(BOARD_NAMES)}, got {meta.get('board')!r}")
    if meta.get("delivery") not in DELIVERIES:
        raise RecordError(f"{meta_path}: delivery must be stream or skill, got {meta.get('delivery')!r}")
    tables = {}
    files = ((COMMANDS_FILE, REQUIRED_COMMAND_COLUMNS), (ECHOES_FILE, ECHO_COLUMNS), (IMU_FILE, IMU_COLUMNS))
    for name, columns in files:
        path = d / name
        if not path.is_file():
            raise RecordError(f"{d} lacks {name}")
        try:
            table = pd.read_csv(path, keep_default_na=name == IMU_FILE)
        except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
            raise RecordError(f"{path} is not a readable CSV: {' '.join(str(exc).split())[:120]}") from None
        missing = [c for c in columns if c not in table.columns]
        if missing:
            raise RecordError(f"{path} lacks the columns {', '.join(missing)}")
        tables[name] = table
    measured_path = d / MEASURED_FILE
    measured = {}
    if measured_path.is_file():
        try:
            measured = yaml.safe_load(measured_path.read_text()) or {}
        except yaml.YAMLError as exc:
            raise RecordError(f"{measured_path} is not valid YAML: {' '.join(str(exc).split())[:120]}") from None
        if not isinstance(measured, dict):
            raise RecordError(f"{measured_path} must hold a mapping (walked_m, surface)")
        w = measured.get("walked_m")
        if w is not None and not (isinstance(w, (int, float)) and math.isfinite(w)):
            raise RecordError(f"{measured_path}: walked_m must be a number of metres, got {w!r}")
    return Record(d, meta, tables[COMMANDS_FILE], tables[ECHOES_FILE], tables[IMU_FILE], measured)


__all__ = [
    "IMU_COLUMNS",
    "Record",
    "RecordError",
    "Recorder",
    "default_dir",
    "printable",
    "read_record",
    "write_measured",
]
