"""Stream or skill: the Bittle's CPG gait delivered both ways on each board, next to Petoi's trF.

``make bench-delivery`` (``python -m bench.delivery``).

For each board (BiBoard, NyBoard) and each row (the best streamed CPG cell, that same cell as a skill, the best
skill-delivered cell, Petoi's trF played on the board, trF streamed), 5 seeds of 10 s on the measured model:
speed (BL/s, mean and range), falls, |yaw| (rad, mean and max), slew saturation, frames the board took per second
and frames skipped, and the share of the kinematic limit of that delivery (:func:`kinematic_limit_bls`). Prints a
Markdown table (the one on docs/results/bittle.md). A measurement, not a test: its figures go on the results page
with the date, commit and harness version it prints.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import time
from collections.abc import Sequence

import numpy as np

from opencat import motion as firmware
from sweep import compose_config, simulate, trial_spec
from sweep.config.identity import HARNESS_VERSION, trial_seed
from sweep.trial.spec import trial_config

BOARDS = ("biboard", "nyboard")
STREAM_BEST = ["robot=bittle"]
"""The best streamed cell (cpg=bittle, mapping=bittle: docs/results/bittle.md)."""
SKILL_BEST = ["cpg.omega_stance=5", "cpg.omega_swing=6", "mapping.hip_range=0.3", "mapping.knee_range=0.15"]
"""The best skill-delivered cell of the Bittle grid on both boards (grid=bittle robot.delivery=skill seeds=3)."""
ROWS = (
    ("CPG, best streamed cell, streamed", [*STREAM_BEST, "robot.delivery=stream"]),
    ("CPG, best streamed cell, as a skill", [*STREAM_BEST, "robot.delivery=skill"]),
    ("CPG, best skill cell, as a skill", [*STREAM_BEST, *SKILL_BEST, "robot.delivery=skill"]),
    ("CPG, best skill cell, streamed", [*STREAM_BEST, *SKILL_BEST, "robot.delivery=stream"]),
    ("Petoi trF, on the board", ["robot=bittle", "controller=skill", "controller.skill=trF"]),
    ("Petoi trF, streamed", ["robot=bittle", "controller=skill", "controller.skill=trF", "robot.delivery=stream"]),
)
STREAM_SLEW_DEG_S = 200.0
"""deg/s a stream moves a joint through the BiBoard's eased L moves at most (10 deg frames at 20 Hz:
docs/guide/bittle-model.md); another board's scales with its pass time."""
HIP_SWING_RAD = 0.5
SHOULDER_TO_FOOT_M = 0.081


def kinematic_limit_bls(slew_rad_s: float, body_length_m: float = 0.20) -> float:
    """BL/s of a trot whose hips sweep +-HIP_SWING_RAD at ``slew_rad_s``: stride S = 2 l sin(a), four sweeps of a
    per cycle at the slew (f = slew / 4a), one stride per half cycle (v = 2 S f)."""
    stride = 2 * SHOULDER_TO_FOOT_M * math.sin(HIP_SWING_RAD)
    return 2 * stride * slew_rad_s / (4 * HIP_SWING_RAD) / body_length_m


def measure(overrides: Sequence[str], seeds: int, duration_s: float) -> dict[str, float]:
    """The trials of seed indices 0..seeds-1, with the sweep's own seeds (those of ``python -m sweep ... seeds=N``)."""
    cfg = compose_config([*overrides, f"trial.duration_s={duration_s:g}"])
    spec = trial_spec(cfg)
    rows = [simulate(spec, trial_seed(trial_config(cfg), i))[0] for i in range(seeds)]
    speed = np.array([r["speed_bls"] for r in rows])
    yaw = np.abs([r["yaw_rad"] for r in rows])
    servo = spec.robot.motor.max_speed_rad_s
    board = firmware.board_model(spec.robot.board.name)
    stream_slew = math.radians(STREAM_SLEW_DEG_S * firmware.BIBOARD_PASS_S / board.pass_s)
    limit = kinematic_limit_bls(servo if spec.delivery == "skill" else min(servo, stream_slew))
    return {
        "speed": float(speed.mean()),
        "lo": float(speed.min()),
        "hi": float(speed.max()),
        "falls": sum(r["status"] != "ok" for r in rows),
        "yaw": float(yaw.mean()),
        "yaw_max": float(yaw.max()),
        "slew": float(np.mean([r["slew_saturation"] for r in rows])),
        "rate": float(np.mean([r["frame_rate_hz"] for r in rows])),
        "skipped": float(np.mean([r["frames_skipped"] for r in rows])),
        "limit": limit,
        "cycle": spec.onboard.gait_cycle_s if spec.onboard is not None else math.nan,
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.delivery", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--duration", type=float, default=10.0, metavar="S")
    args = parser.parse_args(argv)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    print(
        f"# {time.strftime('%Y-%m-%d')}, commit {commit or '?'}, harness {HARNESS_VERSION}, {args.seeds} seeds x "
        f"{args.duration:g} s, measured model (conf/robot/bittle.yaml)"
    )
    print(
        "| board | gait, delivery | speed BL/s (range) | falls | \\|yaw\\| rad (max) | slew sat. "
        "| frames/s (skipped) | of the kinematic limit | skill cycle s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for board in BOARDS:
        for label, overrides in ROWS:
            m = measure([*overrides, f"robot.board.name={board}"], args.seeds, args.duration)
            cycle = f"{m['cycle']:.3f}" if math.isfinite(m["cycle"]) else ""
            print(
                f"| {board} | {label} | {m['speed']:.3f} ({m['lo']:.2f}–{m['hi']:.2f}) | {m['falls']} | "
                f"{m['yaw']:.2f} ({m['yaw_max']:.2f}) | {100 * m['slew']:.1f} % | {m['rate']:.1f} ({m['skipped']:.0f}) "
                f"| {100 * m['speed'] / m['limit']:.0f} % of {m['limit']:.2f} | {cycle} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
