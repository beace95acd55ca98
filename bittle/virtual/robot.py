"""The robot behind the virtual board: the sweep's PyBullet Bittle (:class:`sweep.trial.world.World`), in sim time.

The board (:mod:`bittle.virtual.board`) tells it, in board time, what it does to the servos; the robot queues that
and applies it when the physics reaches that time, so the physics may lag the board's clock a little (a loaded
machine) without changing what it simulates. Every command goes the sweep's own way to the servos: the world's
:class:`~sweep.trial.actuator.Actuator` (whole degrees, the servo's dead time, its lag, torque and speed limits)
with the board's :class:`~sweep.trial.actuator.BoardPlant` (an ``L`` frame's or a posture's eased passes, from
:mod:`opencat.motion`). One physics step is ``sim.dt``; the robot is sensed every ``sim.control_every`` steps,
as a trial senses it: position, attitude, the fall check of :mod:`sweep.trial.falls`.

What the robot did is kept for the report: the whole run (forward distance along its heading when the board
started, sideways, heading change) and each walk (a stream of ``L`` frames, or a gait skill, from its first command
to the next other one), with the falls.
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cpg import LEGS
from opencat.gait import SkillPlayer
from sweep.config.schema import RobotConfig, SimConfig
from sweep.trial.actuator import OnboardPlay
from sweep.trial.delivery import skill_pace
from sweep.trial.falls import FallLimits, fall_cause
from sweep.trial.joint_map import FirmwareMap
from sweep.trial.video import PoseRecorder
from sweep.trial.world import World

from .rules import StoredSkill

WALK_KINDS = {"L": "stream"}
"""Board commands that walk the robot, by the name of the walk they make (a gait skill is a walk too)."""


def model_legs(deg: np.ndarray, robot: RobotConfig) -> np.ndarray:
    """The 16 firmware angles (deg) as the model's 8 leg angles (rad): hips LF, RF, LH, RH, then knees; the robot
    description's ``firmware`` section maps them (firmware deg = sign * deg(model angle) + offset)."""
    fw = robot.firmware
    hips = [fw.legs[leg].hip_index for leg in LEGS]
    knees = [fw.legs[leg].knee_index for leg in LEGS]
    deg = np.asarray(deg, dtype=float)
    return np.radians(
        np.concatenate(
            ((deg[hips] - fw.hip_offset_deg) / fw.hip_sign, (deg[knees] - fw.knee_offset_deg) / fw.knee_sign)
        )
    )


@dataclass
class Pose:
    t: float  # sim s
    pos: tuple[float, float, float]
    rpy: tuple[float, float, float]


@dataclass
class Walk:
    """One walk: a stream of ``L`` frames, or a gait skill, from its first command to the next other command."""

    kind: str  # "stream" | "skill"
    name: str  # the skill's name ("tmp" for an upload); "" for a stream
    start: Pose
    end: Pose | None = None
    frames: int = 0  # L frames started (a stream) or gait frames written (a skill)
    falls: int = 0
    yaw_path: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, object]:
        end = self.end or self.start
        forward, lateral = displacement(self.start, end)
        span = end.t - self.start.t
        rate = (self.frames - 1) / span if self.kind == "stream" and self.frames > 1 and span > 0 else None
        yaw = float(np.unwrap(np.array([self.start.rpy[2], *self.yaw_path]))[-1] - self.start.rpy[2])
        return {
            "kind": self.kind,
            "name": self.name,
            "start_s": round(self.start.t, 4),
            "end_s": round(end.t, 4),
            "duration_s": round(span, 4),
            "distance_m": forward,
            "lateral_m": lateral,
            "heading_rad": yaw,
            "frames": self.frames,
            "frame_rate_hz": rate,
            "falls": self.falls,
        }


def displacement(start: Pose, end: Pose) -> tuple[float, float]:
    """(forward, sideways) m from ``start`` to ``end`` in the frame of the heading at ``start``."""
    yaw = start.rpy[2]
    d = np.array(end.pos[:2]) - np.array(start.pos[:2])
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    return float(d @ heading), float(d @ np.array([-heading[1], heading[0]]))


class Robot:
    """The Bittle in PyBullet, driven by board commands in time (see the module docstring). Implements the board's
    :class:`~bittle.virtual.board.Motion`."""

    def __init__(self, robot: RobotConfig, sim: SimConfig, recorder: PoseRecorder | None = None) -> None:
        """``recorder`` is called with the world at every sensing (the video's poses), if given."""
        if robot.firmware is None or robot.board is None:
            raise ValueError(f"the virtual Bittle needs a robot with a firmware section, got robot {robot.name!r}")
        self.robot_cfg, self.sim_cfg = robot, sim
        self.world = World(robot, sim)
        self.world.reset()
        self.world.hold(self.world.standing_targets())
        self.dt, self.every = sim.dt, sim.control_every
        fall = sim.fall
        self.limits = FallLimits(
            h_min_m=fall.h_min_frac * robot.nominal_height_m,
            roll_max_rad=fall.roll_max_rad,
            pitch_max_rad=fall.pitch_max_rad,
            body_contact=fall.body_contact,
        )
        self._queue: list[tuple[float, int, str, object]] = []  # (board t, order, what, payload)
        self._order = itertools.count()
        pos, rpy, _, _ = self.world.sense()
        self.first = self.pose = Pose(0.0, pos, rpy)
        self.yaw_path: list[float] = []
        self.walks: list[Walk] = []
        self.walk: Walk | None = None
        self.fallen: str | None = None  # the cause while the robot is down (and not resting)
        self._down = False  # down at the last sensing, resting or not
        self.falls: list[dict[str, object]] = []
        self.commands = 0
        self.late_s = 0.0  # worst delay of a command applied after its time (the physics lagged the board)
        self.resting = False
        self.fw = FirmwareMap.of(robot.firmware)
        self.pace = skill_pace(robot.board)  # the board's skill loop (robot.board keys), as the sweep plays skills
        self._gait: OnboardPlay | None = None  # the gait the board plays
        self._legs_deg = np.full(8, float(robot.firmware.balance_deg))  # the last commanded joints 8-15, deg
        self.recorder = recorder
        self.on_imu: Callable[[float, tuple, tuple], None] | None = None  # the board's IMU read, at each sensing
        self._velocity: np.ndarray | None = None  # m/s, world frame, at the last sensing

    # ------------------------------------------------------------------------------------------ the board's Motion
    @property
    def t(self) -> float:
        """Sim time, s."""
        return self.world.steps * self.dt

    def _push(self, t: float, what: str, payload: object) -> None:
        bisect.insort(self._queue, (t, next(self._order), what, payload))

    def move(self, t: float, target: np.ndarray, speed: float, kind: str) -> None:
        target = np.asarray(target, dtype=float).copy()
        self._legs_deg = target[8:16].copy()
        self._push(t, "move", (target, kind))

    def play(self, t: float, skill: StoredSkill, balance: bool) -> float:
        """The board plays ``skill`` from ``t`` through the sweep's own model of it (:class:`OnboardPlay` in the
        board plant: :mod:`opencat.gait`), with the board's balance as it is then; the s the move into the
        gait takes, from that model (:class:`opencat.gait.SkillPlayer`)."""
        pace = dataclasses.replace(self.pace, balance=bool(balance))
        expected = (skill.roll, skill.pitch)
        frames = np.asarray(skill.frames, dtype=float)
        into = SkillPlayer(frames, pace, np.rint(self._legs_deg), expected).transform_s
        gait = OnboardPlay(frames, pace, expected, self.fw.gait_model_rad, self.fw.gait_degrees)
        self._legs_deg = frames[-1].copy()
        self._push(t, "play", (gait, skill))
        return float(into)

    def rest(self, t: float) -> None:
        self._push(t, "rest", None)

    def angles(self, t: float) -> np.ndarray | None:
        return None

    def attitude(self) -> tuple[float, float] | None:
        """(pitch, roll) in deg, as the firmware's ``v`` prints them (the model's pitch and roll)."""
        return math.degrees(self.pose.rpy[1]), math.degrees(self.pose.rpy[0])

    # ------------------------------------------------------------------------------------------ the physics
    def _apply(self, what: str, payload: object) -> None:
        self.commands += 1
        if what == "move":
            target, kind = payload
            self.resting = kind == "boot"  # lying down at power-on (the firmware's T_REST) is not a fall
            self._stop_gait()
            self.world.command(model_legs(target, self.robot_cfg))
            walk = WALK_KINDS.get(kind)
            if walk is None:
                self._end_walk()
            else:
                if self.walk is None or self.walk.kind != walk:
                    self._end_walk()
                    self.walk = Walk(walk, "", self.pose)
                self.walk.frames += 1
        elif what == "play":
            gait, skill = payload
            self._stop_gait()
            self._end_walk()
            self.resting = False
            self.world.play(gait)
            self._gait = gait
            self.walk = Walk("skill", skill.name, self.pose)
        elif what == "rest":
            self._stop_gait()
            self.resting = True
            self.world.servos_off()  # shutServos(): the joints go limp until the next command
            self._end_walk()

    def _stop_gait(self) -> None:
        """The board stops playing its gait (a new command came): the plant takes host frames again."""
        if self._gait is not None:
            if self.walk is not None and self._gait.player is not None:
                self.walk.frames = int(self._gait.player.frames_written)
            self.world.actuator.board.skill = None
            self._gait = None

    def _end_walk(self) -> None:
        if self.walk is not None:
            if self._gait is not None and self._gait.player is not None:
                self.walk.frames = int(self._gait.player.frames_written)
            self.walk.end = self.pose
            self.walks.append(self.walk)
            self.walk = None

    def advance_to(self, t: float, max_steps: int) -> int:
        """Step the physics towards board time ``t`` (never past it), at most ``max_steps`` steps; steps taken."""
        taken = 0
        dt = self.dt
        while taken < max_steps and (self.world.steps + 1) * dt <= t + 1e-9:
            now = self.world.steps * dt
            while self._queue and self._queue[0][0] <= now + 1e-9:
                at, _, what, payload = self._queue.pop(0)
                self.late_s = max(self.late_s, now - at)
                self._apply(what, payload)
            n = self.every - self.world.steps % self.every  # to the next sensing
            if self._queue:
                n = min(n, max(1, math.ceil((self._queue[0][0] - now) / dt - 1e-9)))
            n = min(n, max_steps - taken, max(1, math.floor((t - now) / dt + 1e-9)))
            self.world.advance(n)
            taken += n
            if self.world.steps % self.every == 0:
                self._sense()
        return taken

    def _sense(self) -> None:
        pos, rpy, _, body_touching = self.world.sense()
        if self.on_imu is not None:
            self.on_imu(self.t, rpy, self._acceleration(pos, rpy))
        self.pose = Pose(self.t, pos, rpy)
        self.yaw_path.append(rpy[2])
        if self.walk is not None:
            self.walk.yaw_path.append(rpy[2])
        cause = fall_cause(pos[2], rpy[0], rpy[1], body_touching, self.limits)
        if cause is not None and not self._down and not self.resting:  # down from up: lying after a rest is none
            self.falls.append({"t_s": round(self.t, 3), "cause": cause})
            if self.walk is not None:
                self.walk.falls += 1
        self._down = cause is not None
        self.fallen = cause if not self.resting else None
        if self.recorder is not None:
            self.recorder(self.world, self.t)

    def _acceleration(self, pos: tuple, rpy: tuple) -> tuple[float, float, float]:
        """m/s^2, gravity-free, in the body's heading frame (x forward, y left, z up): the base's velocity change
        since the last sensing (what the firmware's "real" acceleration is)."""
        span = self.every * self.dt
        v = (np.array(pos) - np.array(self.pose.pos)) / span
        a = np.zeros(3) if self._velocity is None else (v - self._velocity) / span
        self._velocity = v
        c, s = math.cos(rpy[2]), math.sin(rpy[2])
        return (float(c * a[0] + s * a[1]), float(-s * a[0] + c * a[1]), float(a[2]))

    @property
    def pending_until(self) -> float:
        """Board time of the last command still waiting for the physics (0 if none)."""
        return self._queue[-1][0] if self._queue else 0.0

    def finish(self) -> None:
        """End the walk under way (the run is over)."""
        self._end_walk()

    # ------------------------------------------------------------------------------------------ the report
    def summary(self) -> dict[str, object]:
        forward, lateral = displacement(self.first, self.pose)
        yaw = np.unwrap(np.array([self.first.rpy[2], *self.yaw_path]))
        walks = [*self.walks, *([self.walk] if self.walk is not None else [])]
        return {
            "sim_time_s": round(self.t, 4),
            "distance_m": forward,
            "lateral_m": lateral,
            "heading_rad": float(yaw[-1] - yaw[0]),
            "position_m": [float(v) for v in self.pose.pos],
            "attitude_rad": {"roll": float(self.pose.rpy[0]), "pitch": float(self.pose.rpy[1])},
            "fallen": self.fallen is not None,
            "falls": len(self.falls),
            "fall_events": list(self.falls),
            "walks": [w.summary() for w in walks],
            "resting": self.resting,
            "servos_on": self.world.powered,
            "commands_applied": self.commands,
            "commands_pending": len(self._queue),
            "plant_frames_skipped": int(self.world.actuator.board.skipped) if self.world.actuator.board else 0,
            "late_s": round(self.late_s, 4),
        }

    def close(self) -> None:
        self.world.close()
