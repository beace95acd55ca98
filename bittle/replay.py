"""The sessions with a board: a replay (the safe sequence around :func:`bittle.stream.stream`), a skill the board
plays (one ``K`` upload, :class:`SkillSession`) and a single pose.

Safe sequence (OpenCat): open the port at the boards' baud, 8N1, wait for a board that resets on open, flush; ``?``
and refuse without a plain Bittle's reply; refuse firmware on which gyro balance cannot be turned off and confirmed;
``kbalance``; gyro balance off, confirmed from what the firmware prints; ``L`` frames, one in flight, each the frame
due when the board is ready; ``d`` (rest) at the end, on Ctrl-C and on any error, whenever the robot has been moved.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Sequence

import numpy as np
import serial

from opencat import protocol, versions
from opencat.boards import BAUD, DISPLAY_NAMES, LONG_GAP_S
from opencat.imu import ImuPrint, imu_print, parse_imu_line
from opencat.motion import StreamForecast
from opencat.skills import upload_s
from sweep.commands import python_command

from .link import DEFAULT_TIMING, BoardInfo, BoardLink, GyroError, LinkError, LinkTiming, gyro_unsupported, open_port
from .pace import describe_forecast, forecast
from .plan import ReplayPlan, frames
from .record import Recorder
from .skill_plan import SkillPlan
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
    out(f"board: {info.model}, firmware {info.firmware} ({DISPLAY_NAMES[info.board]}){late}")
    if versions.gyro_method(info.version) is None:
        raise GyroError(gyro_unsupported(info))
    return info


def _attach(link: BoardLink, recorder: Recorder | None) -> None:
    """Tell the record every command written and every line read, on its clock (t_s = 0 now, the port open)."""
    if recorder is not None:
        recorder.t0 = time.monotonic()
        link.on_write, link.on_line = recorder.command, recorder.line


def _identify(recorder: Recorder | None, info: BoardInfo, **meta: object) -> None:
    if recorder is not None:
        recorder.board = info.board
        recorder.meta.update(board=info.board, firmware=info.firmware, model=info.model, **meta)


@contextlib.contextmanager
def imu_printing(link: BoardLink, info: BoardInfo, out: Out, recorder: Recorder | None, wanted: bool) -> Iterator[None]:
    """The board's continuous IMU print on for the block (:func:`opencat.imu.imu_print`), off again at its end
    whatever ended it (Ctrl-C, a fault), before the link rests the robot. A firmware without the print still
    replays: the record says why there are no samples."""
    command: ImuPrint | str = imu_print(info.version) if wanted else "the IMU print was not asked for (--no-imu)"
    on = False
    if isinstance(command, str):
        out(f"IMU print: none ({command})")
    else:
        link.write(command.on)
        _, got = link.wait_for(
            lambda line: line == command.echo or parse_imu_line(line, info.board) is not None,
            link.timing.echo_timeout_s,
        )
        on = True
        out(f"IMU print on ({command.on.decode('ascii', 'replace').strip()}" + ("" if got else ", no echo yet") + ")")
    if recorder is not None and isinstance(command, str):
        recorder.meta.update(imu_reason=command)
    try:
        yield
    finally:
        if on and isinstance(command, ImuPrint):
            try:
                link.write(command.off)
                link.wait_for(lambda line: line == command.echo, link.timing.echo_timeout_s)
                out(f"IMU print off ({command.off.decode('ascii', 'replace').strip()})")
            except (LinkError, serial.SerialException, OSError) as exc:
                out(f"IMU print could not be turned off: {exc}")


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
        recorder: Recorder | None = None,
        imu: bool = True,
    ) -> None:
        self.plan, self.port_name, self.timing, self.out, self.on_tick = plan, port, timing, out, on_tick
        self.allow_models, self.forecasts = tuple(allow_models), forecasts
        self.recorder, self.imu = recorder, imu
        self.report = StreamReport(rate_hz=plan.rate_hz, frames_due=plan.n_frames)
        self.info: BoardInfo | None = None

    def run(self) -> StreamReport:
        out, timing, p = self.out, self.timing, self.plan
        self.link = BoardLink(open_port(self.port_name, timing), timing)
        _attach(self.link, self.recorder)
        with self.link as link:
            out(f"opened {self.port_name} at {BAUD} 8N1; waiting up to {timing.boot_timeout_s:g} s for a boot banner")
            out("board booted (Ready!)" if link.boot() else "no boot banner (a board that does not reset on open)")
            self.info = info = _greet(link, self.allow_models, out)
            _identify(self.recorder, info)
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
            with imu_printing(link, info, out, self.recorder, self.imu):
                out(f"streaming {p.n_frames} frames planned at {p.rate_hz:g} Hz for {p.duration_s:g} s, one in flight")
                stream(link, frames(p), self.report, self.on_tick)
            out(self.report.summary())
        return self.report


class SkillSession(Session):
    """A gait played by the board itself: the safe sequence, then one ``K`` upload and no traffic for ``duration``.

    ``plans`` holds the skill for each board (its pace decides the table), or the reason there is none; the one of
    the board that answers ``?`` is sent. Gyro balance is turned off when the skill's ``robot.board.balance`` is
    false, as for a stream, on when true; either way confirmed from what the firmware prints.
    """

    def __init__(
        self,
        plans: dict[str, SkillPlan | str],
        port: str,
        duration_s: float,
        timing: LinkTiming = DEFAULT_TIMING,
        out: Out = print,
        allow_models: Sequence[str] = (),
        recorder: Recorder | None = None,
        imu: bool = True,
    ) -> None:
        self.plans, self.port_name, self.duration_s, self.timing, self.out = plans, port, duration_s, timing, out
        self.allow_models = tuple(allow_models)
        self.recorder, self.imu = recorder, imu
        self.played_s = 0.0
        self.plan: SkillPlan | None = None

    def run(self) -> float:
        out, timing = self.out, self.timing
        self.link = BoardLink(open_port(self.port_name, timing), timing)
        _attach(self.link, self.recorder)
        with self.link as link:
            out(f"opened {self.port_name} at {BAUD} 8N1; waiting up to {timing.boot_timeout_s:g} s for a boot banner")
            out("board booted (Ready!)" if link.boot() else "no boot banner (a board that does not reset on open)")
            info = _greet(link, self.allow_models, out)
            _identify(self.recorder, info)
            board = info.board
            plan = self.plans.get(board)
            if not isinstance(plan, SkillPlan):
                raise SkillRefused(f"no skill for the {board}: {plan or 'not planned'}; robot untouched")
            self.plan = plan
            for line in plan.describe():
                out(line)
            link.stand()
            out("standing (kbalance)")
            if plan.skill.pace.balance:
                out(f"gyro balance on, as robot.board.balance says ({link.gyro_on(info)})")
            else:
                out(f"gyro balance off ({link.gyro_off(info)})")
            if link.reboots_before_stream:
                raise GyroError(
                    "the board rebooted after kbalance (its boot banner came before the upload): the gyro state is "
                    "not the one confirmed and the skill was not sent; a brown-out? check the battery"
                )
            with imu_printing(link, info, out, self.recorder, self.imu):
                self._play(link, plan, board)
            out(f"played {self.played_s:.1f} s: about {self.played_s / plan.skill.gait_cycle_s:.0f} gait cycles")
        return self.played_s

    def _play(self, link: BoardLink, plan: SkillPlan, board: str) -> None:
        """Upload the skill and let the board play it for ``duration_s``, listening: a reset, a line before the
        echo that is not the IMU's (the board's complaint) or an echo while it plays (a command the replay never
        sent: the payload's tail) ends the play, and the session rests the robot."""
        upload = upload_s(plan.array) + plan.skill.cycle_s + self.timing.skill_timeout_s
        echo = protocol.SKILL_DATA_ECHO[board]
        resets = link.reboots_before_stream  # a banner of a late boot came before the stand: not a reset
        seen = link.command(plan.message, upload, f"K (the skill, {len(plan.message)} bytes)", echo=echo)
        if link.board_reset or link.reboots_before_stream > resets:
            raise LinkError(f"the {board} reset while the skill was uploaded (its boot banner came before the echo)")
        if link.overflows:
            raise LinkError(f"the {board} printed OVF: its command buffer overflowed on the skill upload")
        imu = lambda line: parse_imu_line(line, board) is not None  # noqa: E731
        said = [line for line in seen if not imu(line) and len(line) > 1]  # an echo here is an earlier command's
        if said:
            self._cut_short(link, board, imu, f"it printed {said[0]!r} before its echo {echo!r}")
        self.out(f"skill uploaded and confirmed (echo {echo!r}); the board plays it for {self.duration_s:g} s")
        start = time.monotonic()
        while (elapsed := time.monotonic() - start) < self.duration_s:
            link.poll(self.duration_s - elapsed)  # woken by what the board prints, else at the end
            if link.board_reset or link.reboots_before_stream > resets:
                raise LinkError(f"the {board} reset while playing the skill (boot banner after {elapsed:.1f} s)")
            stray = [line for line in link.take_lines() if len(line) == 1]  # every command ends with its echo
            if stray:
                self._cut_short(link, board, imu, f"it ran a command the replay never sent (echo {stray[0]!r})")
        self.played_s = time.monotonic() - start

    def _cut_short(self, link: BoardLink, board: str, imu: Callable[[str], bool], what: str) -> None:
        """The K message did not arrive whole: let the board read the rest of it, and answer a ``?`` (a command
        sent sooner is read inside the payload's tail), then fail; the session rests the robot."""
        link.wait_quiet(2 * LONG_GAP_S, self.timing.skill_timeout_s, imu)
        answered = link.resync()
        raise SkillRejected(
            f"the {board} did not take the skill as sent: {what}; the K message was cut on the wire (a pause of "
            f"{LONG_GAP_S * 1e3:.0f} ms ends it: Bluetooth, a busy host) and the rest of it was read as commands, "
            "which can change the board's settings: power the board off and on, and replay over USB"
            + ("" if answered else f"; the board did not answer '?' after it ({link.name}: check the robot)")
        )


class SkillRefused(LinkError):
    """The board that answered has no skill of this config (e.g. its buffer is too small); nothing was sent."""


class SkillRejected(LinkError):
    """The board did not get the ``K`` message whole (it complained, or ran its tail as commands)."""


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
            out(f"board: {info.model}, firmware {info.firmware} ({DISPLAY_NAMES[info.board]})")
            if self.name == "rest":
                link.engaged = True
                link.command(protocol.REST, timing.echo_timeout_s, "d (rest)")
                link.rest_sent = link.hold = True
                out("resting (d): servos off")
                return
            link.stand()
            start = time.monotonic()
            before = link.frame_echoes()
            link.send_frame(protocol.joint_frame(self.fw_balance.tolist()))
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

__all__ = [
    "POSES",
    "POSTURE_SHIFT_DEG",
    "PoseSession",
    "ReplaySession",
    "Session",
    "SkillRefused",
    "SkillRejected",
    "SkillSession",
    "StreamReport",
    "stream",
]
