"""Driving a world: commands through the actuator, the motor model of every physics step, and the steps.

The actuator (:class:`~sweep.trial.actuator.Actuator`) says before each physics step whether a new target takes
effect; the motor model then sets that step's drive: the engine's position servo (``law: position``, its force
optionally limited to the envelope's torque-speed line) or the explicit PD torque (``law: pd``,
:class:`~sweep.trial.pd.PdLaw`). While logging, each physics step's joint readings and each control step's
contacts go to the world's :class:`~sweep.trial.effort.EffortLog`.
"""

from __future__ import annotations

from itertools import chain
from operator import itemgetter

import numpy as np
import pybullet as pb

from sweep.trial.actuator import OnboardPlay

_ANGLE_SPEED = itemgetter(0, 1)  # of a getJointStates entry


def _angles_speeds(st, count: int) -> np.ndarray:
    """(angle rad, speed rad/s) of each joint of a getJointStates answer, interleaved, ``count`` numbers."""
    return np.fromiter(chain.from_iterable(map(_ANGLE_SPEED, st)), dtype=float, count=count)


class Drive:
    """The world's motor verbs (a mixin of :class:`sweep.trial.world.core.World`)."""

    def hold(self, legs: np.ndarray, tag: object = None) -> None:
        """Hold leg targets (8,) from now on, at once (no latency): the start of a trial."""
        self.powered = True
        self.actuator.reset(np.concatenate((legs, self.fixed_angles)), tag)
        self._strength = np.asarray(self.actuator.forces) / self.robot_cfg.motor.force_nm  # perturb.motor_strength
        if self.pd is not None:
            self.pd.scale = self._strength

    def command(self, legs: np.ndarray, tag: object = None) -> None:
        """Leg targets (8,) rad, hips LF, RF, LH, RH then knees, through the actuator (resolution, latency).

        ``tag`` travels with the command: :attr:`applied_tag` is the tag of the command the motors track.
        """
        self.powered = True
        self.actuator.command(np.concatenate((legs, self.fixed_angles)), self.steps, tag)

    @property
    def applied_tag(self) -> object:
        return self.actuator.applied_tag

    @property
    def applied_targets(self) -> np.ndarray:
        """The targets the motors track now (after resolution and latency), driven joints, rad."""
        return self.actuator.applied

    def play(self, skill: OnboardPlay) -> None:
        """The board plays ``skill`` from now on, by itself (:meth:`sweep.trial.actuator.BoardPlant.play`); its
        writes skip the host link's share of the dead time (``robot.board.link_latency_s``)."""
        board = self.robot_cfg.board
        self.powered = True
        self.actuator.play(skill, self.steps, board.link_latency_s if board is not None else 0.0)

    def servos_off(self) -> None:
        """The servos unpowered, as the firmware's ``shutServos()`` leaves them: every driven joint turns freely
        (the model's joint damping only; an unpowered servo's gear friction is not modelled) until the next
        :meth:`command`, :meth:`play` or :meth:`hold` powers them; targets still on their way are dropped."""
        self.powered = False
        n = len(self.driven)
        pb.setJointMotorControlArray(
            self.body,
            self.driven,
            pb.VELOCITY_CONTROL,
            targetVelocities=[0.0] * n,
            forces=[0.0] * n,
            physicsClientId=self.client,
        )

    def push(self, impulse_n_s: np.ndarray) -> None:
        """An impulse (N*s, world frame) on the base's centre of mass, delivered over the next physics step."""
        self._push = [float(v) / self.sim_cfg.dt for v in impulse_n_s]

    def step_only(self, n: int) -> None:
        """``n`` bare physics steps: no actuator, no readings (the benchmark's baseline of engine stepping)."""
        step, c = pb.stepSimulation, self.client
        for _ in range(n):
            step(physicsClientId=c)
        self.steps += n

    def advance(self, n: int) -> tuple[float, list[float]]:
        """``n`` physics steps; the joints' mechanical work over them (sum |tau * omega| * dt, J) and the driven
        joints' angles after the last step (rad).

        Before each step the actuator says whether a new motor target takes effect, and the pd law (or the
        envelope's limit on the engine's servo) sets this step's torques. Power is read after every step: a servo
        that moves early in a control period and then holds would be missed by one reading per control step.
        While logging (:meth:`count_saturation`), each step's joint readings go to :attr:`log`, and the last
        step's contacts and feet.
        """
        if self.pd is not None:
            return self._advance_pd(n)
        step, states, c, body, driven = pb.stepSimulation, pb.getJointStates, self.client, self.body, self.driven
        due, log, clip = self.actuator.due, self.log if self._logging else None, self.clip is not None
        power = 0.0
        st = self._st
        for _ in range(n):
            q = due(self.steps)
            if q is not None and self.powered:
                self._drive(q)
            if clip and self.powered:
                self._clip_force(st)
            if self._push is not None:
                self._apply_push()
            step(physicsClientId=c)
            self.steps += 1
            st = states(body, driven, physicsClientId=c)
            power += sum([abs(s[1] * s[3]) for s in st])
            if log is not None:
                log.add_joints(st)
        self._log_contacts(log, n)
        self._st = st
        return power * self.sim_cfg.dt, [s[0] for s in st]

    def _advance_pd(self, n: int) -> tuple[float, list[float]]:
        """:meth:`advance` on the ``pd`` law: the joints' states converted once a step, for the work and the next
        step's torque (two compiled calls), the torques applied in one call."""
        step, states, c, body, driven = pb.stepSimulation, pb.getJointStates, self.client, self.body, self.driven
        control, by_torque, law = pb.setJointMotorControlArray, pb.TORQUE_CONTROL, self.pd
        due, log, count = self.actuator.due, self.log if self._logging else None, 2 * len(driven)
        power, st, qv, positive_power = 0.0, self._st, self._qv, law.power
        for _ in range(n):
            q = due(self.steps)
            if q is not None and self.powered:
                self._target = q
            if self.powered:
                if qv is None:
                    qv = _angles_speeds(states(body, driven, physicsClientId=c), count)
                tau = law.torque_of_states(self._target, qv)
                control(body, driven, by_torque, forces=tau.tolist(), physicsClientId=c)
            else:
                tau = self._no_torque
            if self._push is not None:
                self._apply_push()
            step(physicsClientId=c)
            self.steps += 1
            st = states(body, driven, physicsClientId=c)
            qv = _angles_speeds(st, count)
            power += positive_power(tau, qv)
            if log is not None:
                log.add_pd(qv, tau)
        self._log_contacts(log, n)
        self._st, self._qv = st, qv
        return power * self.sim_cfg.dt, [s[0] for s in st]

    def _apply_push(self) -> None:
        c, body = self.client, self.body
        pos, _ = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        pb.applyExternalForce(body, -1, self._push, pos, pb.WORLD_FRAME, physicsClientId=c)
        self._push = None

    def _log_contacts(self, log, n: int) -> None:
        """The contacts with the floor and the feet's speed once per call (a control step), at its last physics
        step: a contact read costs a fraction of a physics step by itself, and the control loop's read reuses it."""
        if log is not None and n:
            self._points = pb.getContactPoints(bodyA=self.body, bodyB=self.plane, physicsClientId=self.client)
            self._contacts_step = self.steps
            log.add_contacts(self._points, self._feet_states())

    def _feet_states(self) -> tuple:
        """The feet's getLinkStates, with their world velocities."""
        return pb.getLinkStates(self.body, self.feet_first, computeLinkVelocity=1, physicsClientId=self.client)

    def _clip_force(self, st) -> None:
        """With ``robot.motor.envelope_clip``: the engine servo's force limit set to the torque-speed line at each
        joint's speed, towards its target."""
        if not st:
            st = pb.getJointStates(self.body, self.driven, physicsClientId=self.client)
        qv = _angles_speeds(st, 2 * len(st))
        q, qd = qv[0::2], qv[1::2]
        sign = np.where(self._target >= q, 1.0, -1.0)  # the servo pushes towards its target
        limit = np.minimum(self.actuator.forces, self.clip.available(qd, sign) * self._strength)
        self._drive(self._target, limit)

    def _drive(self, targets: np.ndarray, forces: np.ndarray | None = None) -> None:
        """Position targets (rad) for every driven joint: kept for the pd law, or handed to the engine's servo as
        the actuator sets it (with ``forces``, N*m, instead of the actuator's)."""
        self._target = targets
        if self.pd is not None:
            return
        c, body, a = self.client, self.body, self.actuator
        forces = a.forces if forces is None else forces
        if a.max_speed_rad_s is None:
            pb.setJointMotorControlArray(
                body,
                self.driven,
                pb.POSITION_CONTROL,
                targetPositions=targets,
                forces=forces,
                positionGains=a.position_gains,
                velocityGains=a.velocity_gains,
                physicsClientId=c,
            )
            return
        # setJointMotorControlArray has no speed limit; the per-joint call does (maxVelocity, rad/s).
        for j, q, f, kp, kd in zip(self.driven, targets, forces, a.position_gains, a.velocity_gains, strict=True):
            pb.setJointMotorControl2(
                body,
                j,
                pb.POSITION_CONTROL,
                targetPosition=q,
                force=f,
                positionGain=kp,
                velocityGain=kd,
                maxVelocity=a.max_speed_rad_s,
                physicsClientId=c,
            )
