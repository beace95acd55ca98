"""The sessions with a board: a replay (the safe sequence around :func:`bittle.stream.stream`) and a single pose.

Safe sequence (OpenCat): open 115200 8N1, wait for a board that resets on open, flush; ``?`` and refuse without a
plain Bittle's reply; refuse firmware on which gyro balance cannot be turned off and confirmed; ``kbalance``; gyro
balance off, confirmed from what the firmware prints; ``L`` frames, one in flight, each the frame due when the board
is ready; ``d`` (rest) at the end, on Ctrl-C and on any error, whenever the robot has been moved.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from sweep.commands import python_command
from sweep.trial.firmware import StreamForecast

from . import protocol as P
from .link import DEFAULT_TIMING, BoardInfo, BoardLink, GyroError, LinkError, LinkTiming, gyro_unsupported, open_port
from .pace import describe_forecast, forecast
from .plan import ReplayPlan, frames
from .stream import StreamReport, TickHook, stream

Out = Callable[[str], None]
POSTURE_SHIFT_DEG = 5
"""deg: the firmware shifts every posture (``kbalance`` too) by a random -5..+4 (NyBoard) or -3..+2 (BiBoard) on
all joints (``protectiveShift``, src/skill.h of OpenCat and OpenCatEsp32): a small jump after ``kbalance`` is normal."""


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


def _greet(link: BoardLink, allow_models: Sequence[str], out: Out) -> BoardInfo:
    """Handshake, report the board, and refuse firmware whose gyro balance cannot be confirmed off."""
    info = link.handshake(allow_models)
    late = f"; it was still booting (boot banner after {link.timing.boot_timeout_s:g} s)" if link.late_boots else ""
    out(f"board: {info.model}, firmware {info.firmware} ({info.board}){late}")
    if P.gyro_method(info.version) is None:
        raise GyroError(gyro_unsupported(info))
    return info


class ReplaySession(Session):
    """One replay on a board: the safe sequence around :func:`stream`."""

    def __init__(
        self,
        plan: ReplayPlan,
        port: str,
        timing: LinkTiming = DEFAULT_TIMING,
        out: Out = print,
        on_tick: TickHook | None = None,
        allow_models: Sequence[str] = (),
        forecasts: dict[str, StreamForecast] | None = None,
    ) -> None:
        self.plan, self.port_name, self.timing, self.out, self.on_tick = plan, port, timing, out, on_tick
        self.allow_models, self.forecasts = tuple(allow_models), forecasts
        self.report = StreamReport(rate_hz=plan.rate_hz, frames_due=plan.n_frames)
        self.info: BoardInfo | None = None

    def run(self) -> StreamReport:
        out, timing, p = self.out, self.timing, self.plan
        self.link = BoardLink(open_port(self.port_name, timing), timing)
        with self.link as link:
            out(f"opened {self.port_name} at {P.BAUD} 8N1; waiting up to {timing.boot_timeout_s:g} s for a boot banner")
            out("board booted (Ready!)" if link.boot() else "no boot banner (a board that does not reset on open)")
            self.info = info = _greet(link, self.allow_models, out)
            fc = (self.forecasts or {}).get(info.board) or forecast(p, info.board)
            self.report.predicted_hz = fc.rate_hz
            out(f"predicted pace on this board: {describe_forecast(fc, info.board)}")
            link.stand()
            out("standing (kbalance)")
            confirmed = link.gyro_off(info)
            if link.reboots_before_stream:
                raise GyroError(
                    "the board rebooted after kbalance (its boot banner came before the first frame): gyro balance "
                    "is back on and the robot was not streamed to; a brown-out? check the battery"
                )
            out(f"gyro balance off ({confirmed})")
            out(f"streaming {p.n_frames} frames planned at {p.rate_hz:g} Hz for {p.duration_s:g} s, one in flight")
            stream(link, frames(p), self.report, self.on_tick)
            out(self.report.summary())
        return self.report


class PoseSession(Session):
    """Send one posture to check the link, after the handshake; the robot is left in it.

    ``balance``: ``kbalance``, then ``fw_balance`` (the description's balance, 16 deg) as one L frame. The firmware
    shifts its own ``kbalance`` by up to POSTURE_SHIFT_DEG on every joint, so the frame moves the robot by that
    much; a larger jump shows a wrong description. ``rest``: ``d``; the firmware's rest (75 deg shoulders, -55
    knees) lies outside the safe limits of a streamed frame, so it is the firmware's own command.
    """

    def __init__(
        self,
        name: str,
        port: str,
        fw_balance: np.ndarray,
        timing: LinkTiming = DEFAULT_TIMING,
        out: Out = print,
        allow_models: Sequence[str] = (),
    ) -> None:
        if name not in POSES:
            raise ValueError(f"pose must be one of {', '.join(POSES)}, got {name!r}")
        self.name, self.port_name, self.fw_balance, self.timing, self.out = name, port, fw_balance, timing, out
        self.allow_models = tuple(allow_models)

    def run(self) -> None:
        out, timing = self.out, self.timing
        self.link = BoardLink(open_port(self.port_name, timing), timing)
        with self.link as link:
            link.boot()
            info = link.handshake(self.allow_models)
            out(f"board: {info.model}, firmware {info.firmware} ({info.board})")
            if self.name == "rest":
                link.engaged = True
                link.command(P.REST, timing.echo_timeout_s, "d (rest)")
                link.rest_sent = link.hold = True
                out("resting (d): servos off")
                return
            link.stand()
            start = time.monotonic()
            before = link.frame_echoes()
            link.send_frame(P.joint_frame(self.fw_balance.tolist()))
            if not link.wait_new_frame_echo(before, timing.echo_timeout_s):
                raise LinkError(f"no echo 'L' to the balance frame from {link.name} within {timing.echo_timeout_s:g} s")
            link.hold = True
            out(
                f"standing (kbalance), then conf/robot/bittle.yaml's balance as one L frame, joints 8-15 "
                f"{self.fw_balance[8:].tolist()} (echo after {1e3 * (time.monotonic() - start):.0f} ms): the robot "
                f"should have moved by at most the firmware's random posture shift of {POSTURE_SHIFT_DEG} deg; a "
                "larger jump means the description's signs or offsets are wrong"
            )
            out(f"left standing; `{python_command()} -m bittle pose rest --port ...` rests it")


POSES = ("balance", "rest")
"""Postures ``python -m bittle pose`` sends."""

__all__ = ["POSES", "POSTURE_SHIFT_DEG", "PoseSession", "ReplaySession", "Session", "StreamReport", "stream"]
