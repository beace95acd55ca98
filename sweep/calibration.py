"""``robot.calibration=<file>`` on a sweep's command line: the fitted model of ``python -m bittle calibrate``.

The file's parameters are dotted config keys with a value each; the override is replaced by one ``key=value`` per
parameter (and the board it was fitted on, ``robot.board.name``) before the command line is checked and composed, so
the run's resolved config holds the calibrated values themselves. Refused, with one line, before anything is
written: a file that is not a calibration, one fitted on another robot than the run's, or on another board than the
one the command line names, a value outside its stated range.
"""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from sweep.config.compose import CONF_DIR, default_option
from sweep.config.errors import ConfigError

KEY = "robot.calibration"
FORMAT = 1


def _value_of(argv: list[str], key: str) -> str | None:
    found = None
    for a in argv:
        k, sep, v = a.lstrip("+~").partition("=")
        if sep and k == key:
            found = v
    return found


def calibration_overrides(path: Path, robot: str, board: str | None) -> list[str]:
    """The ``key=value`` overrides of the calibration file ``path`` for a run of ``robot`` (whose command line names
    ``board``, or None); ConfigError (one line) if it cannot be used."""
    if not path.is_file():
        raise ConfigError(f"{KEY}={path}: no such file (write one with `python -m bittle calibrate RECORD -o FILE`)")
    try:
        data = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError):
        raise ConfigError(f"{KEY}={path} is not a YAML calibration file") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("parameters"), dict):
        raise ConfigError(f"{KEY}={path} is not a calibration (format {FORMAT} with its parameters)")
    if data.get("robot") != robot:
        raise ConfigError(
            f"{KEY}={path} was fitted on robot {data.get('robot')!r}, this run's robot is {robot!r}: a calibration "
            "describes the robot it was measured on"
        )
    fitted_on = data.get("board")
    if board is not None and fitted_on is not None and board != fitted_on:
        raise ConfigError(f"{KEY}={path} was fitted on a {fitted_on}, the command line sets robot.board.name={board}")
    out = [] if fitted_on is None or board is not None else [f"robot.board.name={fitted_on}"]
    for key, p in data["parameters"].items():
        if not (isinstance(key, str) and key.startswith("robot.") and isinstance(p, dict)):
            raise ConfigError(f"{KEY}={path}: parameter {key!r} is not a robot.* key with a value, low and high")
        v, lo, hi = p.get("value"), p.get("low"), p.get("high")
        if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in (v, lo, hi)) or not lo <= v <= hi:
            raise ConfigError(f"{KEY}={path}: {key} = {v!r} is not a number within its range [{lo}, {hi}]")
        out.append(f"{key}={v!r}")
    return out


def expand_calibration(argv: list[str], conf_dir: Path = CONF_DIR) -> list[str]:
    """``argv`` with ``robot.calibration=<file>`` replaced by the file's overrides (unchanged without one)."""
    value = _value_of(argv, KEY)
    if value is None:
        return list(argv)
    rest = [a for a in argv if a.lstrip("+~").partition("=")[0] != KEY]
    if value in ("", "null"):
        return rest
    robot = _value_of(argv, "robot") or default_option("robot", conf_dir)
    board = _value_of(argv, "robot.board.name")
    return [*rest, *calibration_overrides(Path(value), robot, board)]


__all__ = ["KEY", "calibration_overrides", "expand_calibration"]
