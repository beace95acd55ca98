"""The replay: a plan's frames streamed to the board in real time, or written to a file (dry run).

Safe sequence (OpenCat): open 115200 8N1, wait for a board that resets on open, flush; ``?`` and refuse without a
Bittle's reply; ``kbalance``; gyro balance off, confirmed from the echo; ``L`` frames at a fixed rate on a monotonic
clock; ``d`` (rest) at the end, on Ctrl-C and on any error, whenever the robot has been moved.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sweep.shell import python_command

from . import protocol as P
from .link import DEFAULT_TIMING, BoardInfo, BoardLink, LinkError, LinkTiming, open_port
from .plan import BALANCE_RAD, Frame, PlanCheck, ReplayPlan, balance_degrees, frames

LATE_FRACTION = 0.5
"""A frame sent more than half a period after it was due is late (it went out nearer the next tick)."""

Out = Callable[[str], None]
TickHook = Callable[[int], None]
"""Called with each frame's index just before it is sent (tests use it to interrupt a stream)."""


@dataclass
class StreamReport:
    """How a stream went; filled in as it runs, so it is complete up to the point where a fault stopped it."""

    rate_hz: float
    ack: bool
    frames_due: int
    frames_sent: int = 0
    skipped: int = 0  # ticks dropped because the loop was a whole period behind
    late: int = 0
    max_late_s: float = 0.0
    first_send_s: float = 0.0  # monotonic clock
    last_send_s: float = 0.0
    last_t_s: float = 0.0  # CPG time of the last frame sent
    echoes: int = 0
    overflows: int = 0  # "OVF" lines: the board's input buffer overflowed

    @property
    def achieved_hz(self) -> float:
        """Frames per second between the first and the last frame sent; NaN with fewer than two."""
        span = self.last_send_s - self.first_send_s
        return (self.frames_sent - 1) / span if self.frames_sent > 1 and span > 0 else float("nan")

    @property
    def missing_echoes(self) -> int:
        return max(0, self.frames_sent - self.echoes)

    def summary(self) -> str:
        return (
            f"sent {self.frames_sent} of {self.frames_due} frames at {self.achieved_hz:.1f} Hz "
            f"(asked {self.rate_hz:g} Hz, {'ack' if self.ack else 'no-ack'}); late ticks {self.late} "
            f"(worst {1e3 * self.max_late_s:.1f} ms), skipped {self.skipped}; echoes {self.echoes}, "
            f"missing {self.missing_echoes}" + (f"; input buffer overflows {self.overflows}" if self.overflows else "")
        )


def stream(
    link: BoardLink,
    frame_iter: Iterable[Frame],
    report: StreamReport,
    on_tick: TickHook | None = None,
) -> StreamReport:
    """Send each frame when it is due (``start + t``, monotonic clock); drop a frame a whole period late.

    With ``report.ack`` each frame waits for its echo (up to the echo timeout); without it echoes are counted as
    they come. LinkError if the board goes silent for ``silence_limit_s`` or prints its boot banner (a reset).
    """
    timing = link.timing
    period = 1.0 / report.rate_hz
    pending = iter(frame_iter)
    first = next(pending, None)  # set-up costs (the CPG's integrator) before the clock starts
    if first is None:
        return report
    start = time.monotonic()
    link.last_echo_s = start
    for f in itertools.chain([first], pending):
        due = start + f.t_s
        now = time.monotonic()
        if now < due:
            time.sleep(due - now)
            now = time.monotonic()
        lateness = now - due
        if lateness > period:
            report.skipped += 1
            continue
        if lateness > LATE_FRACTION * period:
            report.late += 1
        report.max_late_s = max(report.max_late_s, lateness)
        if on_tick is not None:
            on_tick(f.index)
        link.send_frame(P.joint_frame(f.angles.tolist()))
        sent = time.monotonic()
        if report.frames_sent == 0:
            report.first_send_s = sent
        report.frames_sent += 1
        report.last_send_s, report.last_t_s = sent, f.t_s
        if report.ack:
            link.wait_frame_echoes(report.frames_sent, timing.echo_timeout_s)
        else:
            link.poll()
        report.echoes, report.overflows = link.frame_echoes(), link.overflows
        link.forget_lines()
        if link.board_reset:
            raise LinkError("the board reset during the stream (its boot banner came): a brown-out? check the battery")
        silent = time.monotonic() - link.last_echo_s
        if silent > timing.silence_limit_s:
            raise LinkError(f"no echo from {link.name} for {silent:.1f} s: the board is not listening")
    if not report.ack:
        link.wait_frame_echoes(report.frames_sent, timing.echo_timeout_s)
    report.echoes = link.frame_echoes()
    return report


class Session:
    """A session with the board; ``link`` stays readable after a fault, for the final message."""

    link: BoardLink | None = None

    @property
    def rest_note(self) -> str:
        """What happened to the robot at the end."""
        link = self.link
        if link is None or not link.engaged:
            return "robot untouched"
        if link.rest_error is not None:
            return f"rest (d) could not be sent: {link.rest_error}"
        return "robot sent to rest (d)" if link.rest_sent else "robot left in its last posture"


class ReplaySession(Session):
    """One replay on a board: the safe sequence around :func:`stream`."""

    def __init__(
        self,
        plan: ReplayPlan,
        port: str,
        ack: bool = True,
        timing: LinkTiming = DEFAULT_TIMING,
        out: Out = print,
        on_tick: TickHook | None = None,
    ) -> None:
        self.plan, self.port_name, self.timing, self.out, self.on_tick = plan, port, timing, out, on_tick
        self.report = StreamReport(rate_hz=plan.rate_hz, ack=ack, frames_due=plan.n_frames)
        self.info: BoardInfo | None = None

    def run(self) -> StreamReport:
        out, timing, p = self.out, self.timing, self.plan
        self.link = BoardLink(open_port(self.port_name, timing), timing)
        with self.link as link:
            out(f"opened {self.port_name} at {P.BAUD} 8N1; waiting up to {timing.boot_timeout_s:g} s for a boot banner")
            out("board booted (Ready!)" if link.boot() else "no boot banner (a board that does not reset on open)")
            self.info = info = link.handshake()
            out(f"board: {info.model}, firmware {info.firmware} ({info.board})")
            link.stand()
            out("standing (kbalance)")
            out(f"gyro balance off (echo {link.gyro_off(info.board)})")
            out(f"streaming {p.n_frames} frames at {p.rate_hz:g} Hz for {p.duration_s:g} s")
            stream(link, frames(p), self.report, self.on_tick)
            out(self.report.summary())
        return self.report


class PoseSession(Session):
    """Send one posture to check the link, after the handshake; the robot is left in it.

    ``balance``: ``kbalance``, then ``fw_balance`` (the description's balance, 16 deg) as one L frame, so that a
    robot that jumps shows a wrong description. ``rest``: ``d``; the firmware's rest (75 deg shoulders, -55 knees)
    lies outside the safe limits of a streamed frame, so it is the firmware's own command.
    """

    def __init__(
        self, name: str, port: str, fw_balance: np.ndarray, timing: LinkTiming = DEFAULT_TIMING, out: Out = print
    ) -> None:
        if name not in POSES:
            raise ValueError(f"pose must be one of {', '.join(POSES)}, got {name!r}")
        self.name, self.port_name, self.fw_balance, self.timing, self.out = name, port, fw_balance, timing, out

    def run(self) -> None:
        out, timing = self.out, self.timing
        self.link = BoardLink(open_port(self.port_name, timing), timing)
        with self.link as link:
            link.boot()
            info = link.handshake()
            out(f"board: {info.model}, firmware {info.firmware} ({info.board})")
            if self.name == "rest":
                link.engaged = True
                link.command(P.REST, timing.echo_timeout_s, "d (rest)")
                link.rest_sent = link.hold = True
                out("resting (d): servos off")
                return
            link.stand()
            start = time.monotonic()
            link.send_frame(P.joint_frame(self.fw_balance.tolist()))
            if not link.wait_frame_echoes(1, timing.echo_timeout_s):
                raise LinkError(f"no echo 'L' to the balance frame from {link.name} within {timing.echo_timeout_s:g} s")
            link.hold = True
            out(
                f"standing (kbalance), then conf/robot/bittle.yaml's balance as one L frame, joints 8-15 "
                f"{self.fw_balance[8:].tolist()} (echo after {1e3 * (time.monotonic() - start):.0f} ms): the robot "
                "should not have moved; a jump means the description's signs or offsets are wrong"
            )
            out(f"left standing; `{python_command()} -m bittle pose rest --port ...` rests it")


POSES = ("balance", "rest")
"""Postures ``python -m bittle pose`` sends."""


def describe_plan(plan: ReplayPlan, check: PlanCheck) -> list[str]:
    """Lines describing what a replay sends: config, timing, per-joint ranges, clamping, the start from balance."""
    s = plan.spec
    names = plan.firmware.joint_names()
    ramp = f"ramp {s.hopf.ramp_s:g} s" + (
        f" (the simulation's: {plan.config_ramp_s:g} s)" if s.hopf.ramp_s != plan.config_ramp_s else ""
    )
    lines = [
        f"gait {s.gait}, robot {s.robot.name}, seed {plan.seed}, config {plan.config_key}",
        f"{check.n_frames} frames at {plan.rate_hz:g} Hz over {plan.duration_s:g} s, {ramp}",
        "joint ranges (deg, as sent): "
        + ", ".join(f"{j} {names[j]} {check.lowest_deg[j]}..{check.highest_deg[j]}" for j in sorted(names)),
        f"first frame is {check.first_frame_from_balance_deg} deg from balance "
        f"(+{round(np.degrees(BALANCE_RAD))} on 8-15) at its farthest joint",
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
            f"# bittle replay dry run: gait {s.gait}, robot {s.robot.name}, seed {plan.seed}, {plan.rate_hz:g} Hz, "
            f"{plan.duration_s:g} s, ramp {s.hopf.ramp_s:g} s, config {plan.config_key}\n"
            "# before the frames: ?, kbalance, gyro off (NyBoard G~ until the echo is g; BiBoard gb); after: d\n"
            f"# {DRY_RUN_COLUMNS}\n"
        )
        for f in frames(plan):
            fh.write(
                f"{f.t_s:.6f} {' '.join(str(a) for a in f.angles.tolist())} {P.joint_frame(f.angles.tolist()).hex()}\n"
            )
            n += 1
    return n


def read_dry_run(path: Path | str) -> tuple[np.ndarray, np.ndarray]:
    """(t (n,) s, angles (n, 16) int) from a dry-run file."""
    rows = [line.split() for line in Path(path).read_text().splitlines() if line and not line.startswith("#")]
    t = np.array([float(r[0]) for r in rows])
    angles = np.array([[int(v) for v in r[1 : 1 + P.N_JOINTS]] for r in rows], dtype=int)
    return t, angles


__all__ = [
    "POSES",
    "ReplaySession",
    "StreamReport",
    "balance_degrees",
    "describe_plan",
    "read_dry_run",
    "PoseSession",
    "Session",
    "stream",
    "write_dry_run",
]
