"""A CPG's gait as a skill table a board plays (``robot.delivery=skill``): its limit cycle, sampled at the board's pace.

The open-loop CPG runs past its transient; its period is measured from the first oscillator's upward zero
crossings; the table holds one cycle, or the whole number of cycles (up to :data:`MAX_CYCLES`, within the board's
command buffer) whose frames, played at the board's pace, come closest to their time. Each frame is the CPG's
targets at its time, converted to whole firmware degrees and clamped to ``robot.firmware``'s safe limits, as the
stream's frames are (:class:`sweep.trial.joint_map.FirmwareMap`).
"""

from __future__ import annotations

import math

import numpy as np

from opencat.boards import FIRST_JOINT, GAIT_JOINTS
from opencat.gait import SkillPace
from opencat.skills import HEADER, MAX_GAIT_FRAMES, check_fits, max_frames, skill_array
from sweep.config.errors import ConfigError
from sweep.config.schema import RobotConfig
from sweep.trial.controllers.base import Sensed
from sweep.trial.controllers.open_loop_cpg import CpgSpec, OpenLoopCpg
from sweep.trial.delivery import BoardSkill, skill_pace
from sweep.trial.joint_map import FirmwareMap

MAX_CYCLES = 8
"""At most this many CPG cycles in one table (a longer table repeats the same cycle with other rounding)."""
MIN_FRAMES_PER_CYCLE = 4
"""Fewest gait frames a CPG cycle may take at the board's pace: the walk's legs lift a quarter cycle apart
(``gait.coupling``), so with fewer frames two legs' lifts share a frame, and below 2 the table aliases the cycle
(Nyquist) into a slower gait or none."""
GUESS_SLACK = 1.5
"""A cycle guessed from the clock rates, pi/omega_stance + pi/omega_swing (each times cpg.omega_scale), more than
this times the board's longest table is refused before the limit cycle is sampled: the measured period is within
a few percent of the guess on the Bittle's grid (at most 10 % above it), and sampling 12 cycles of a slow clock takes
minutes."""
SAMPLED_CYCLES = 12
"""Cycles (of the period's first guess) sampled after the transient, whatever the table's length: the zero line and
the phase of the first frame come from the same window, so the table does not depend on MAX_CYCLES."""


def _limit_cycle(net: CpgSpec, robot: RobotConfig) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(times s, model targets (n, 8) rad, period s, phase-0 time s) of an open-loop CPG after its transient."""
    controller = OpenLoopCpg(net, robot)
    controller.reset(0)
    h = net.hopf
    guess = math.pi / (h.omega_stance * h.omega_scale) + math.pi / (h.omega_swing * h.omega_scale)
    pace, longest = skill_pace(robot.board), max_frames(robot.board.name)
    if guess > GUESS_SLACK * longest * pace.frame_s:
        raise ConfigError(
            f"robot.delivery=skill: one CPG cycle of about {guess:.3g} s (pi / (cpg.omega_stance * cpg.omega_scale) "
            f"+ pi / (cpg.omega_swing * cpg.omega_scale)) is longer than the {pace.board}'s longest table, "
            f"{longest} frames of {pace.frame_s * 1000:.1f} ms = {longest * pace.frame_s:.2f} s: faster clock rates, "
            "or another board"
        )
    t_end = controller.transient_s + SAMPLED_CYCLES * guess
    times = np.arange(0.0, t_end, net.cpg_dt)
    targets, x0 = np.empty((len(times), 8)), np.empty(len(times))
    for i, t in enumerate(times):
        targets[i] = controller.targets(Sensed.blind(float(t)))
        x0[i] = controller.state()["cpg_x"][0]
    after = times >= controller.transient_s
    x = x0 - np.mean(x0[after])
    up = np.flatnonzero(after[1:] & (x[:-1] < 0) & (x[1:] >= 0))
    if len(up) < 3:
        raise ConfigError(
            "robot.delivery=skill: the CPG does not oscillate after its transient (fewer than 3 cycles in "
            f"{t_end - controller.transient_s:.1f} s), so it has no limit cycle to play as a skill"
        )
    crossings = times[up] + net.cpg_dt * (-x[up]) / (x[up + 1] - x[up])  # interpolated upward zero crossings
    return times, targets, float(np.mean(np.diff(crossings))), float(crossings[0])


def _too_long(n: int, pace: SkillPace) -> str:
    """Which limit a table of ``n`` frames is over on the board: the command buffer, or the int8 period."""
    need, limit = HEADER + GAIT_JOINTS * n + 1, max_frames(pace.board)
    if need > pace.buffer_bytes:
        return (
            f"{n} frames at {pace.frame_s * 1000:.1f} ms a frame, {need} bytes with its header and terminator: "
            f"over the board's command buffer of {pace.buffer_bytes} bytes on the {pace.board} "
            f"(at most {limit} gait frames)"
        )
    return (
        f"{n} frames at {pace.frame_s * 1000:.1f} ms a frame: over the firmware's {MAX_GAIT_FRAMES} frames a "
        "gait (its period is an int8)"
    )


def _frames_for(period_s: float, pace: SkillPace, max_cycles: int = MAX_CYCLES) -> tuple[int, int]:
    """(cycles, frames): the whole number of CPG cycles (at most ``max_cycles``, the ones sampled) whose table,
    played at ``pace``, is closest to their time; ConfigError if one cycle takes fewer than MIN_FRAMES_PER_CYCLE
    frames or more than the board's table holds."""
    per_cycle = period_s / pace.frame_s
    if per_cycle < MIN_FRAMES_PER_CYCLE:
        raise ConfigError(
            f"robot.delivery=skill: one CPG cycle of {period_s:.3g} s is {per_cycle:.1f} frames of the "
            f"{pace.board}'s {pace.frame_s * 1000:.1f} ms: fewer than {MIN_FRAMES_PER_CYCLE} frames a cycle, the "
            "table would alias the gait: slower clock rates (cpg.omega_stance, cpg.omega_swing, cpg.omega_scale), "
            "or a faster board pace"
        )
    limit = max_frames(pace.board)
    best = None
    for cycles in range(1, max(1, min(MAX_CYCLES, max_cycles)) + 1):
        n = max(2, round(cycles * period_s / pace.frame_s))
        if n > limit:
            break
        error = abs(n * pace.frame_s - cycles * period_s) / (cycles * period_s)
        if best is None or error < best[0] - 1e-12:
            best = (error, cycles, n)
    if best is None:
        raise ConfigError(
            f"robot.delivery=skill: one CPG cycle of {period_s:.3f} s is "
            + _too_long(round(per_cycle), pace)
            + ": a faster gait, or another board"
        )
    return best[1], best[2]


def cpg_skill(net: CpgSpec, robot: RobotConfig) -> BoardSkill:
    """The open-loop CPG's limit cycle as a skill table for ``robot.board``; ConfigError if it cannot be one."""
    pace = skill_pace(robot.board)
    fw = FirmwareMap.of(robot.firmware)
    times, targets, period, phase0 = _limit_cycle(net, robot)
    cycles, n = _frames_for(period, pace, max_cycles=int((times[-1] - phase0) // period))
    at = phase0 + np.arange(n) * (cycles * period / n)
    sampled = np.stack([np.interp(at, times, targets[:, j]) for j in range(8)], axis=1)
    deg, excess = fw.clamp(fw.degrees(sampled[:, :4], sampled[:, 4:]))
    frames = deg[:, FIRST_JOINT : FIRST_JOINT + GAIT_JOINTS]
    array = skill_array(frames)[0]
    try:
        check_fits(array, pace.board)
    except ValueError as exc:
        raise ConfigError(f"robot.delivery=skill: {exc}") from None
    legs = excess[:, FIRST_JOINT : FIRST_JOINT + GAIT_JOINTS]
    worst = int(np.max(np.abs(legs))) if legs.size else 0
    return BoardSkill("cpg", frames, pace, (0, 0), cycles, period, int(np.count_nonzero(legs)), worst)
