"""What a replay record shows, for the calibration: its IMU from the start of motion as :class:`Features`, its speed
from a track or ``measured.yaml``, and the checks that the records can be fitted together."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from opencat.boards import BYTE_S
from opencat.protocol import SKILL_DATA_ECHO
from sweep.config.errors import ConfigError

from .config_file import load_config
from .gait_signal import Features, features, resample
from .record import Record, RecordError, read_record

SKIP_S = 1.0
"""s after the start of motion left out of the comparison: the move into the gait and the amplitude ramp."""
GRID_HZ = 50.0
"""Hz of the common time grid the robot's IMU lines are resampled to (the simulation's control rate)."""
STILL_DEG = 0.3
"""deg RMS of pitch and roll below which a record's IMU shows a body that did not walk: nothing to fit."""


class CalibrationError(ValueError):
    """Input the calibration refuses; one line for the user."""


@dataclass(frozen=True)
class Observed:
    """A record ready to compare: its config, the window, and the robot's features."""

    record: Record
    config: dict
    gait_s: float  # s of gait: from the start of motion to the end of the replay
    features: Features
    trace: pd.DataFrame  # t_s from the start of motion, pitch_deg, roll_deg, yaw_deg (the robot's, on the grid)
    speed_from_s: float  # s after the start of motion from which the speed is measured: 0 (a tape), SKIP_S (a track)
    into_s: float | None = None  # s from the start of motion to the skill's echo (the move into the gait); None: none


def read_track(path: Path) -> pd.DataFrame:
    """The track CSV (``t_s, x_m, y_m, heading_rad, visible``); CalibrationError naming what is wrong."""
    try:
        track = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise CalibrationError(f"--track {path} cannot be read: {' '.join(str(exc).split())[:100]}") from None
    need = ["t_s", "x_m", "y_m", "heading_rad", "visible"]
    missing = [c for c in need if c not in track.columns]
    if missing:
        raise CalibrationError(f"--track {path} lacks the columns {', '.join(missing)}")
    return track


def track_speed(track: pd.DataFrame, start_s: float, end_s: float, path: Path) -> float:
    """m/s along the track's mean heading between ``start_s`` and ``end_s`` (the record's times), from the visible
    samples; CalibrationError if the track does not overlap the window."""
    seen = track[track["visible"].astype(bool)]
    inside = seen[(seen["t_s"] >= start_s) & (seen["t_s"] <= end_s)]
    if len(inside) < 2 or inside["t_s"].iloc[-1] - inside["t_s"].iloc[0] < 0.5 * (end_s - start_s):
        have = f"{seen['t_s'].min():.1f}..{seen['t_s'].max():.1f} s" if len(seen) else "no visible sample"
        raise CalibrationError(
            f"--track {path} does not overlap the record's gait ({start_s:.1f}..{end_s:.1f} s on the record's "
            f"clock; the track has {have}): line it up with `bittle track --sync RECORD`"
        )
    t = inside["t_s"].to_numpy()
    xy = inside[["x_m", "y_m"]].to_numpy()
    d = xy[-1] - xy[0]
    return float(np.hypot(*d) / (t[-1] - t[0]))


def observe(path: Path, track: pd.DataFrame | None = None, track_path: Path | None = None) -> Observed:
    """A record read and reduced to what the calibration compares; CalibrationError (one line) if it cannot be."""
    try:
        rec = read_record(path)
    except RecordError as exc:
        raise CalibrationError(str(exc)) from None
    if not rec.imu_available:
        why = rec.meta.get("imu_reason") or "the board printed none"
        raise CalibrationError(f"record {path} has no IMU samples ({why}): nothing to calibrate against")
    start = gait_start_s(rec)
    if start is None:
        raise CalibrationError(f"record {path} has no gait command (no L frame, no K upload): nothing was walked")
    end_cmd = rec.commands[rec.commands["t_s"] > start]
    ends = end_cmd[end_cmd["token"] == "d"]["t_s"]
    # the gait runs until the rest command: a skill's duration counts from its echo, after the move into the gait
    gait_s = float(ends.iloc[0]) - start if len(ends) else min(rec.duration_s, float(rec.imu["t_s"].iloc[-1]) - start)
    if gait_s < SKIP_S + 2.0:
        raise CalibrationError(f"record {path} holds {gait_s:.1f} s of gait: at least {SKIP_S + 2:g} s are needed")
    config_path = rec.config_path
    if config_path is None or not config_path.is_file():
        raise CalibrationError(f"record {path}: the config it replayed ({config_path}) is not there to replay again")
    try:
        config = load_config(config_path)
    except ConfigError as exc:
        raise CalibrationError(f"record {path}: {exc}") from None
    imu = rec.imu
    grid = np.arange(SKIP_S, gait_s, 1 / GRID_HZ)
    t = imu["t_s"].to_numpy() - start
    pitch = resample(t, imu["pitch_deg"].to_numpy(float), grid)
    roll = resample(t, imu["roll_deg"].to_numpy(float), grid)
    yaw_col = imu["yaw_deg"].to_numpy(float)
    yaw = resample(t, yaw_col, grid) if np.isfinite(yaw_col).any() else None
    speed, speed_from = None, 0.0
    if track is not None:
        speed, speed_from = track_speed(track, start + SKIP_S, start + gait_s, track_path or Path("track")), SKIP_S
    elif rec.walked_m is not None:
        speed = rec.walked_m / gait_s
    if max(np.std(pitch), np.std(roll)) < STILL_DEG:
        raise CalibrationError(
            f"record {path}: the IMU's pitch and roll swing less than {STILL_DEG:g} deg RMS during the gait: the "
            "body did not walk while the board printed (a robot held up, or a virtual Bittle whose physics lagged)"
        )
    trace = pd.DataFrame({"t_s": grid, "pitch_deg": pitch, "roll_deg": roll})
    if yaw is not None:
        trace["yaw_deg"] = yaw
    feats = features(grid, pitch, roll, yaw, speed)
    return Observed(rec, config, gait_s, feats, trace, speed_from, into_echo_s(rec, start))


def gait_start_s(rec: Record) -> float | None:
    """t_s the simulation's t = 0 stands for: a stream's first ``L`` written (the board model carries it from
    there); a skill's ``K`` once on the board (its bytes on the wire), where the trial starts the move into it."""
    start = rec.motion_start_s
    if start is None or rec.delivery != "skill":
        return start
    c = rec.commands
    upload = c[(c["t_s"] >= start) & (c["token"] == "K")]
    if not len(upload) or "bytes" not in c.columns:
        return start
    return float(upload["t_s"].iloc[0] + upload["bytes"].iloc[0] * BYTE_S)


def into_echo_s(rec: Record, start_s: float) -> float | None:
    """s from ``start_s`` (the skill on the board) to the board's echo of the upload, which it prints once it has
    moved into the gait's first frame: how long that move took, which says where it started from (the posture's
    random shift). None for a stream, or where no echo came before the rest command."""
    echo = SKILL_DATA_ECHO.get(rec.board or "")
    if rec.delivery != "skill" or echo is None or not len(rec.echoes):
        return None
    e = rec.echoes
    after = e[(e["t_s"] >= start_s) & (e["text"] == echo)]
    ends = rec.commands[(rec.commands["t_s"] > start_s) & (rec.commands["token"] == "d")]["t_s"]
    if not len(after) or (len(ends) and float(after["t_s"].iloc[0]) > float(ends.iloc[0])):
        return None
    return float(after["t_s"].iloc[0]) - start_s


def check_same_board(observed: Sequence[Observed]) -> tuple[str, str | None]:
    """(board, firmware) the records share; CalibrationError naming the odd one out."""
    first = observed[0].record
    for o in observed[1:]:
        r = o.record
        if (r.board, r.firmware) != (first.board, first.firmware):
            raise CalibrationError(
                f"record {r.path} is from a {r.board} with firmware {r.firmware}, record {first.path} from a "
                f"{first.board} with {first.firmware}: a calibration is of one board and firmware"
            )
    return first.board, first.firmware


# ------------------------------------------------------------------------------------------ the model's side
