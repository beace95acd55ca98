"""How a commanded joint target reaches a joint: the one owner of the actuator model.

A command is rounded to the servo's resolution (a Bittle takes whole degrees), held back by the command latency
(whole physics steps), then tracked by the physics engine's position servo, which this module parameterises: a
first-order lag with time constant tau, a torque limit and an optional speed limit. The engine's per-step gain is
a fraction of the error corrected per step, so a fixed gain is a different servo at another dt; here
``kp = dt / tau`` and the servo stays the same when dt changes. Pure logic: the world
(:class:`sweep.trial.world.World`) asks :meth:`Actuator.due` before each physics step and hands the result to the
engine.

A robot with a board (``robot.board``, the OpenCat firmware) puts the board's motion path between the latency and
the servo (:class:`BoardPlant`): each command is an ``L`` frame, eased pass by pass by :mod:`opencat.motion`,
one frame in flight; a frame that arrives while a move runs waits, and a newer one replaces it (the host sends the
frame due when the board is ready, as the replay does). Or the board plays a skill itself
(:meth:`BoardPlant.play`, :mod:`opencat.gait`): its writes go straight to the servos, with no host traffic
and no link latency.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from typing import Any

import numpy as np

from opencat import motion as firmware
from opencat.gait import SkillPace, SkillPlayer
from sweep.config.schema import BoardConfig, MotorConfig


def quantize(angles: np.ndarray, resolution_rad: float) -> np.ndarray:
    """Angles rounded to multiples of ``resolution_rad`` (a servo that takes whole degrees); unchanged if 0."""
    if resolution_rad <= 0:
        return angles
    return np.round(angles / resolution_rad) * resolution_rad


def latency_steps(latency_s: float, dt: float) -> int:
    """The latency as whole physics steps (the spec checks that it is whole)."""
    return round(latency_s / dt) if latency_s > 0 else 0


class Actuator:
    """Commands in, motor targets out, one physics step at a time; each command may carry a tag (the
    controller's state when it was made), so that what the robot does is paired with the command it executes."""

    def __init__(self, motor: MotorConfig, dt: float, n_joints: int, board: BoardConfig | None = None) -> None:
        self.resolution_rad = motor.resolution_rad
        self.latency_steps = latency_steps(motor.latency_s, dt)
        self.forces = [motor.force_nm] * n_joints  # N*m
        self.position_gains = [dt / motor.time_constant_s] * n_joints  # the engine's kp for time constant tau
        self.velocity_gains = [motor.velocity_gain] * n_joints
        self.max_speed_rad_s = motor.max_speed_rad_s  # None: only the torque limits the speed
        self._pending: deque[tuple[int, np.ndarray, Any]] = deque()  # (due step, target, tag)
        self._new: np.ndarray | None = None
        self.applied: np.ndarray = np.zeros(n_joints)  # the target the motors track now, rad
        self.applied_tag: Any = None
        self.board = None if board is None else BoardPlant(board_of(board), dt, n_joints)

    def reset(self, targets: np.ndarray, tag: Any = None) -> None:
        """Start holding ``targets`` at once (no latency), with nothing in flight."""
        self._pending.clear()
        self._new = quantize(targets, self.resolution_rad)
        self.applied, self.applied_tag = self._new, tag
        if self.board is not None:
            self.board.reset(self._new, tag)

    def play(self, skill: OnboardPlay, step: int, link_latency_s: float = 0.0) -> None:
        """The board plays ``skill`` from physics step ``step`` on (commands are not sent meanwhile). Its writes
        reach the joints after the dead time less ``link_latency_s``, the host link's share, which they skip (none
        left if the dead time is shorter)."""
        if self.board is None:
            raise ValueError("a skill plays on a firmware board: this actuator has none (robot.board is null)")
        link = latency_steps(link_latency_s, self.board.dt)
        self.board.play(skill, step, max(0, self.latency_steps - link))

    def command(self, targets: np.ndarray, step: int, tag: Any = None) -> None:
        """A new command, given after ``step`` physics steps; it takes effect ``latency_steps`` later."""
        q = quantize(targets, self.resolution_rad)
        if self.board is not None:
            self.board.send(step + self.latency_steps, q, tag)
        elif self.latency_steps:
            self._pending.append((step + self.latency_steps, q, tag))
        else:
            self._new = q
            self.applied, self.applied_tag = q, tag

    def due(self, step: int) -> np.ndarray | None:
        """The new motor target to apply before physics step ``step`` (0-based count of steps taken), or None."""
        if self.board is not None:
            if self._new is not None:  # the held start
                q, self._new = self._new, None
                return q
            q = self.board.due(step)
            self.applied, self.applied_tag = self.board.frame, self.board.frame_tag
            return q
        if self._pending and self._pending[0][0] <= step:
            _, q, tag = self._pending.popleft()
            self.applied, self.applied_tag = q, tag
            return q
        q, self._new = self._new, None
        return q


def board_of(board: BoardConfig) -> firmware.BoardModel:
    """The firmware model of ``robot.board``: the named board, with its pass time replaced if one is given."""
    model = firmware.board_model(board.name)
    if board.pass_s is not None and not model.immediate:
        model = dataclasses.replace(model, pass_s=board.pass_s)
    return model


class BoardPlant:
    """An OpenCat board between the host and the servos, in physics steps of ``dt`` s.

    A frame sent at step ``k`` (after the latency) is read once its bytes are on the wire and the board is free;
    the move then writes the eased passes of :func:`opencat.motion.eased_targets`, the first ``read_s`` after the
    read, one every ``pass_s``; the board is free again when :func:`opencat.motion.frame_time_s` has passed since
    the send. While it moves, a newer frame replaces a waiting one (the older is skipped, counted in ``skipped``
    unless the newer repeats it). An immediate board writes the frame once it is on the wire.
    """

    def __init__(self, model: firmware.BoardModel, dt: float, n_joints: int) -> None:
        self.model, self.dt = model, dt
        self.attitude = None  # () -> the IMU's (roll, pitch) deg, set by the world, read when balance needs it
        self._wire_steps = math.ceil(firmware.FRAME_BYTES * 10 / model.baud / dt - 1e-9)
        self.reset(np.zeros(n_joints))

    def reset(self, targets: np.ndarray, tag: Any = None) -> None:
        """The board holds ``targets`` (rad), idle, with nothing waiting; counters cleared."""
        self.written = np.asarray(targets, dtype=float)  # rad, what the servos were last given
        self.frame, self.frame_tag = self.written, tag  # the frame the board moves to (or holds)
        self._link: deque[tuple[int, np.ndarray, Any]] = deque()  # (arrival step, rad, tag), on the way
        self._waiting: tuple[int, np.ndarray, Any] | None = None  # arrived, for when the board is free
        self._passes: list[tuple[int, np.ndarray]] = []  # (step, rad) still to write, in order
        self._free_at = 0  # step from which the board takes a new frame
        self.started: list[int] = []  # steps at which moves to a new frame started (the board's pace)
        self.skipped = 0
        self.skill: OnboardPlay | None = None  # a skill the board plays itself (no host frames)
        self._skill_step = 0

    def send(self, step: int, q: np.ndarray, tag: Any) -> None:
        """A frame that reaches the board's port at ``step``; there it replaces a frame still waiting (skipped)."""
        self._link.append((step, q, tag))

    def _start(self, step: int) -> None:
        sent, q, tag = self._waiting
        self._waiting = None
        m, dt = self.model, self.dt
        begin = max(sent, self._free_at)  # the host sends when the board is free (one frame in flight)
        prev_deg, next_deg = np.rint(np.degrees(self.frame)), np.rint(np.degrees(q))
        if m.immediate:
            self._passes = [(begin + self._wire_steps, q)]
        else:
            first = begin + self._wire_steps + round(m.read_s / dt)
            path = np.radians(firmware.eased_targets(prev_deg, next_deg, m.speed_ratio))
            self._passes = [(first + round(i * m.pass_s / dt), row) for i, row in enumerate(path)]
        self._free_at = begin + max(1, round(float(firmware.frame_time_s(prev_deg, next_deg, m)) / dt))
        if not np.array_equal(q, self.frame):
            self.started.append(begin)  # a new frame (a repeat of the last one takes the board's time, not counted)
        self.frame, self.frame_tag = q, tag

    def due(self, step: int) -> np.ndarray | None:
        """The servo target to write before physics step ``step``, or None if the board writes nothing new."""
        if self.skill is not None:
            return self._play_due(step)
        while self._link and self._link[0][0] <= step:
            new = self._link.popleft()
            if self._waiting is not None and not np.array_equal(self._waiting[1], new[1]):
                self.skipped += 1  # a frame never run (a repeat replaced by itself is not one)
            self._waiting = new
        if self._waiting is not None and step >= self._free_at:
            self._start(step)
        out = None
        while self._passes and self._passes[0][0] <= step:
            out = self._passes.pop(0)[1]
        if out is not None:
            self.written = out
        return out

    @property
    def busy(self) -> bool:
        return bool(self._passes) or self.skill is not None

    def play(self, skill: OnboardPlay, step: int, servo_delay_steps: int = 0) -> None:
        """From physics step ``step`` the board plays ``skill`` (eased into its first frame from what it holds);
        each write reaches the servo ``servo_delay_steps`` later (the servo's own dead time)."""
        self.skill, self._skill_step, self._servo_delay = skill, step, servo_delay_steps
        skill.start(self.written)
        self._link.clear()
        self._waiting, self._passes = None, []
        self._to_servo: deque[tuple[int, np.ndarray, Any]] = deque()

    def _play_due(self, step: int) -> np.ndarray | None:
        sk = self.skill
        before = sk.player.frames_written
        deg = sk.player.advance((step - self._skill_step) * self.dt, self.attitude)
        if deg is not None:
            if sk.player.frames_written != before:
                self.started.append(step)  # a gait frame written: the board's pace
            q = self.written.copy()
            q[:8] = sk.to_model(np.trunc(deg))  # calibratedPWM: the pulse is an int (the angle truncated)
            self.written = q
            tag = {"skill_frame": np.array([sk.player.last_frame], dtype=float)}
            self._to_servo.append((step + self._servo_delay, q, tag))
        out = None
        while self._to_servo and self._to_servo[0][0] <= step:
            _, out, self.frame_tag = self._to_servo.popleft()
            self.frame = out
        return out


class OnboardPlay:
    """A skill for :meth:`BoardPlant.play`: the table (firmware deg of joints 8-15), its pace, and the conversions
    between those degrees and the model's eight leg targets (rad)."""

    def __init__(self, frames_deg: np.ndarray, pace: SkillPace, expected_rp, to_model, to_firmware) -> None:
        self.frames_deg, self.pace, self.expected_rp = frames_deg, pace, expected_rp
        self.to_model, self.to_firmware = to_model, to_firmware
        self.player: SkillPlayer | None = None

    def start(self, written_rad: np.ndarray) -> None:
        """The board starts from the angles it last wrote (rad, driven joints; the first eight are the legs)."""
        start_deg = np.rint(self.to_firmware(written_rad[:8]))
        self.player = SkillPlayer(self.frames_deg, self.pace, start_deg, self.expected_rp)
