"""What the sweep predicted for a replay, beside what the replay saw, so a user can tell a miss.

The prediction is the config's own rows in its run (``<run>/results``, the rows whose ``cell_key`` is the
config's) for the delivery being replayed: forward distance and heading change per seed, scaled from the trial's
``trial.duration_s`` to the replay's duration. A run swept with the other delivery has no prediction for this one:
the line says so and gives the sweep that makes it. What the replay saw: the heading change the board's IMU printed
over the gait (yaw, where the board prints it) and the distance the user measured (``--walked-m``); the virtual
Bittle's report has both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from sweep.commands import python_command
from sweep.config.identity import cell_key

SKILL, STREAM = "skill", "stream"
DISTANCE_TOLERANCE = 0.15
"""Share of the predicted distance (beyond the seeds' own spread) a replay may walk more or less and still match:
about the spread of replays of one gait on the virtual Bittle."""
HEADING_TOLERANCE_RAD = 0.2
"""rad of heading change beyond the seeds' own spread a replay may turn and still match (about 11 deg)."""


@dataclass(frozen=True)
class Prediction:
    """The sweep's trials of one config and delivery."""

    delivery: str  # stream | skill
    trial_s: float  # s of gait in each trial (trial.duration_s)
    distance_m: np.ndarray  # forward, per seed
    heading_rad: np.ndarray  # yaw change, per seed
    fell: int  # seeds that fell

    def scaled(self, duration_s: float) -> np.ndarray:
        """The seeds' distances over ``duration_s`` of gait, m (each trial's mean speed)."""
        return self.distance_m * (duration_s / self.trial_s)


def row_delivery(delivery: object, controller: object) -> str:
    """A row's delivery as the trial resolved it: ``robot.delivery``, or null (the controller's own way)."""
    if delivery in (SKILL, STREAM):
        return str(delivery)
    return SKILL if controller == "skill" else STREAM


def predict(config: dict, config_path: Path | str, delivery: str) -> Prediction | str:
    """The sweep's prediction for replaying ``config`` (read from ``config_path``) by ``delivery``, or why there is
    none (one line)."""
    run = Path(config_path).resolve().parent
    results = run / "results"
    if not results.is_dir():
        return f"no prediction: {run} holds no sweep results (results/) for this config"
    try:
        rows = pd.read_parquet(results)
    except (OSError, ValueError) as exc:
        return f"no prediction: cannot read {results}: {exc}"
    key = cell_key(config)
    rows = rows[(rows["cell_key"] == key) & (rows["status"] == "ok")] if "cell_key" in rows else rows.iloc[:0]
    if rows.empty:
        return f"no prediction: no finished trial of this config (cell {key}) in {results}"
    swept = {row_delivery(d, c) for d, c in zip(rows["robot.delivery"], rows["controller.name"], strict=True)}
    if delivery not in swept:
        words = {SKILL: "as a skill", STREAM: "streamed"}
        return (
            f"no prediction {words[delivery]}: the sweep's trials of this gait were "
            f"{' and '.join(words[d] for d in sorted(swept))}, and a gait delivered otherwise walks otherwise; "
            f"`{python_command()} -m sweep --config-dir {run} --config-name {Path(config_path).stem} "
            f"robot.delivery={delivery}` predicts it"
        )
    return Prediction(
        delivery,
        float(rows["trial.duration_s"].iloc[0]),
        rows["distance_m"].to_numpy(dtype=float),
        rows["yaw_rad"].to_numpy(dtype=float),
        int(rows["fell"].astype(bool).sum()),
    )


def _span(values: np.ndarray, fmt: str) -> str:
    return f"{values.mean():{fmt}}" + (f" ({values.min():{fmt}} .. {values.max():{fmt}})" if len(values) > 1 else "")


def predicted_line(prediction: Prediction | str, duration_s: float) -> str:
    """One line: what the sweep predicts for ``duration_s`` s of this replay's gait."""
    if isinstance(prediction, str):
        return f"predicted: {prediction}"
    p = prediction
    how = "as a skill" if p.delivery == SKILL else "streamed"
    fell = "none fell" if p.fell == 0 else f"{p.fell} fell"
    return (
        f"predicted (the sweep, {len(p.distance_m)} seed(s) {how}, {fell}): {_span(p.scaled(duration_s), '.2f')} m "
        f"forward in {duration_s:g} s, heading {_span(p.heading_rad * min(1.0, duration_s / p.trial_s), '+.2f')} rad"
    )


def imu_heading_rad(imu: list[tuple[float, ...]], start_s: float | None) -> float | None:
    """Heading change over the gait from the IMU's yaw (deg, the record's 5th column), from ``start_s`` on; None
    where the board printed no yaw (the NyBoard) or too few samples."""
    yaw = np.array([s[4] for s in imu if start_s is None or s[0] >= start_s], dtype=float)
    yaw = yaw[np.isfinite(yaw)]
    if len(yaw) < 2:
        return None
    unwrapped = np.unwrap(np.radians(yaw))
    return float(unwrapped[-1] - unwrapped[0])


def outcome_lines(
    prediction: Prediction | str, duration_s: float, heading_rad: float | None, walked_m: float | None
) -> list[str]:
    """What the replay did beside what was predicted, and whether that is a miss."""
    seen = [
        f"heading {heading_rad:+.2f} rad (the IMU's yaw)" if heading_rad is not None else "heading not printed",
        f"{walked_m:.2f} m walked (--walked-m)" if walked_m is not None else "distance not measured (--walked-m M)",
    ]
    lines = [f"did: {', '.join(seen)}; the virtual Bittle's report (--report) has both"]
    if isinstance(prediction, str):
        return lines
    misses = []
    distances = prediction.scaled(duration_s)
    if walked_m is not None:
        low, high = distances.min() * (1 - DISTANCE_TOLERANCE), distances.max() * (1 + DISTANCE_TOLERANCE)
        if not low <= walked_m <= high:
            misses.append(f"walked {walked_m:.2f} m, predicted {low:.2f} .. {high:.2f} m")
    if heading_rad is not None and math.isfinite(heading_rad):
        turns = prediction.heading_rad * min(1.0, duration_s / prediction.trial_s)
        low, high = turns.min() - HEADING_TOLERANCE_RAD, turns.max() + HEADING_TOLERANCE_RAD
        if not low <= heading_rad <= high:
            misses.append(f"turned {heading_rad:+.2f} rad, predicted {low:+.2f} .. {high:+.2f} rad")
    if misses:
        lines.append(f"MISS: not the gait the sweep predicted ({'; '.join(misses)})")
    elif walked_m is not None or heading_rad is not None:
        lines.append("as predicted, within the seeds' spread and its tolerance")
    return lines


__all__ = ["Prediction", "imu_heading_rad", "outcome_lines", "predict", "predicted_line", "row_delivery"]
