"""The calibration's files: the YAML a sweep takes (``robot.calibration=<file>``: each fitted parameter by its
dotted config key, with its value, range and uncertainty), the robot's and the model's IMU traces beside it, and
the lines ``python -m bittle calibrate`` prints of them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd
import yaml

from .calibrate import PARAMETERS, Fit, Parameter, simulated
from .observation import Observed, check_same_board

CALIBRATION_FORMAT = 1


def calibration_data(result: Fit, observed: Sequence[Observed], parameters: Sequence[Parameter] = PARAMETERS) -> dict:
    """The calibration file's content: what a sweep takes (``robot.calibration=<file>``)."""
    board, firmware = check_same_board(observed)
    return {
        "format": CALIBRATION_FORMAT,
        "robot": "bittle",
        "board": board,
        "firmware": firmware,
        "records": [str(o.record.path) for o in observed],
        "residual": round(result.residual, 4),
        "start_residual": round(result.start_residual, 4),
        "terms": len(result.terms),
        "search_residual": round(result.search_residual, 4),
        "trials": result.trials,
        "evaluations": result.evaluations,
        "wall_s": round(result.wall_s, 1),
        "parameters": {
            p.key: {
                "value": _round(result.values[p.key]),
                "low": p.low,
                "high": p.high,
                "uncertainty": None if result.uncertainty[p.key] is None else _round(result.uncertainty[p.key]),
                "pinned": bool(result.pinned[p.key]),
                "search_ended_at": _round(result.searched[p.key]),
                "what": p.what,
            }
            for p in parameters
        },
        "not_pinned_down": [p.key for p in parameters if not result.pinned[p.key]],
    }


def _round(v: float) -> float:
    return float(f"{v:.5g}")


def write_calibration(data: dict, path: Path) -> None:
    path.write_text(yaml.safe_dump(data, sort_keys=False))


TRACES_SUFFIX = ".traces.csv"
TRACE_COLUMNS = ("record", "t_s", "robot_pitch_deg", "robot_roll_deg", "model_pitch_deg", "model_roll_deg")


def write_traces(observed: Sequence[Observed], values: dict[str, float], calibration: Path) -> Path:
    """``<calibration>.traces.csv``: each record's IMU pitch and roll beside the calibrated model's, on the grid (s
    from the start of motion), and a row per record of speeds in ``<calibration>.speeds.csv``; the traces' path."""
    rows, speeds = [], []
    for o in observed:
        model, trace = simulated(o, values)  # one record at a time: the traces are wanted, not just the features
        rows.append(
            pd.DataFrame(
                {
                    "record": str(o.record.path),
                    "t_s": o.trace["t_s"],
                    "robot_pitch_deg": o.trace["pitch_deg"],
                    "robot_roll_deg": o.trace["roll_deg"],
                    "model_pitch_deg": trace["pitch_deg"],
                    "model_roll_deg": trace["roll_deg"],
                }
            )
        )
        speeds.append(
            {
                "record": str(o.record.path),
                "gait": o.record.gait,
                "delivery": o.record.delivery,
                "robot_speed_m_s": o.features.speed_m_s,
                "model_speed_m_s": model.speed_m_s,
                "robot_cadence_hz": o.features.cadence_hz,
                "model_cadence_hz": model.cadence_hz,
            }
        )
    path = calibration.with_name(calibration.name + TRACES_SUFFIX)
    pd.concat(rows).to_csv(path, index=False, float_format="%.4f")
    pd.DataFrame(speeds).to_csv(calibration.with_name(calibration.name + ".speeds.csv"), index=False)
    return path


def describe(data: dict) -> list[str]:
    """The lines ``calibrate`` prints about a calibration."""
    r, r0, n = data["residual"], data["start_residual"], data["terms"]
    lines = [f"residual {r:.2f} over {n} terms (the model's own values: {r0:.2f})"]
    for key, p in data["parameters"].items():
        u = p["uncertainty"]
        pm = f" +- {u:.3g}" if u is not None else ""
        kept = "the model's own value" if p["value"] != p.get("search_ended_at") else "where the search ended"
        note = "" if p["pinned"] else f"  (not pinned down by these records: kept at {kept})"
        lines.append(f"  {key} = {p['value']:.4g}{pm}  [{p['low']:g}, {p['high']:g}]{note}")
    return lines
