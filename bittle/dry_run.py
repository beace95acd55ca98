"""The dry run: what a replay would send, described and written to a file, with no robot and no port.

:func:`describe_plan` (printed before any port opens, for a dry run and a live one alike) says the config, the
timing, the joint ranges, the clamping and the jump from ``balance``; :mod:`bittle.pace` adds the rate each board
will sustain. :func:`write_dry_run` writes every frame with its time and bytes; :func:`read_dry_run` reads it back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from opencat import protocol
from opencat.boards import N_JOINTS
from opencat.versions import BIBOARD_GB_SINCE

from .plan import PlanCheck, ReplayPlan, frames


def describe_plan(plan: ReplayPlan, check: PlanCheck) -> list[str]:
    """Lines describing what a replay sends: config, timing, per-joint ranges, clamping, the start from balance."""
    s = plan.spec
    names = plan.firmware.joint_names()
    ramp = f"ramp {plan.ramp_s:g} s" + (
        f" (the simulation's: {plan.config_ramp_s:g} s)" if plan.ramp_s != plan.config_ramp_s else ""
    )
    lines = [
        f"gait {plan.gait}, robot {s.robot.name}, seed {plan.seed}, config {plan.config_key}",
        f"{check.n_frames} frames at {plan.rate_hz:g} Hz over {plan.duration_s:g} s, {ramp}",
        "joint ranges (deg, as sent): "
        + ", ".join(f"{j} {names[j]} {check.lowest_deg[j]}..{check.highest_deg[j]}" for j in sorted(names)),
        f"first frame is {check.first_frame_from_balance_deg} deg from balance "
        f"(+{int(plan.firmware.balance_deg[8])} on 8-15) at its farthest joint",
    ]
    if abs(1.0 / plan.rate_hz - s.control_dt) > 1e-9:
        lines.append(f"note: the simulation commanded at {1 / s.control_dt:g} Hz, this replay at {plan.rate_hz:g} Hz")
    lines.append(
        "clamped: " + "; ".join(c.describe() for c in check.clamps) if check.clamps else "no joint needs clamping"
    )
    return lines


DRY_RUN_COLUMNS = "t_s  joint0 .. joint15 (whole degrees)  frame bytes (hex)"


def write_dry_run(plan: ReplayPlan, path: Path | str) -> int:
    """Write every frame a replay would send, one line each: time (s), the 16 angles, the 18 bytes in hex.

    The file depends only on the plan (no clock, no paths), so a fixed config and seed give the same file.
    Returns the number of frames written.
    """
    s = plan.spec
    n = 0
    with Path(path).open("w") as fh:
        fh.write(
            f"# bittle replay dry run: gait {plan.gait}, robot {s.robot.name}, seed {plan.seed}, {plan.rate_hz:g} Hz, "
            f"{plan.duration_s:g} s, ramp {plan.ramp_s:g} s, config {plan.config_key}\n"
            f"# before the frames: ?, kbalance, gyro off (NyBoard and BiBoard before {BIBOARD_GB_SINCE}: G~ until the "
            f"echo is g; BiBoard from {BIBOARD_GB_SINCE}: gb?, state Balance-0);\n"
            "# one frame in flight, each the frame due when the board is ready (frames may be skipped); after: d\n"
            f"# {DRY_RUN_COLUMNS}\n"
        )
        for f in frames(plan):
            fh.write(
                f"{f.t_s:.6f} {' '.join(str(a) for a in f.angles.tolist())} "
                f"{protocol.joint_frame(f.angles.tolist()).hex()}\n"
            )
            n += 1
    return n


def read_dry_run(path: Path | str) -> tuple[np.ndarray, np.ndarray]:
    """(t (n,) s, angles (n, 16) int) from a dry-run file."""
    rows = [line.split() for line in Path(path).read_text().splitlines() if line and not line.startswith("#")]
    t = np.array([float(r[0]) for r in rows])
    angles = np.array([[int(v) for v in r[1 : 1 + N_JOINTS]] for r in rows], dtype=int)
    return t, angles
