"""What the world reports: the control loop's one read per control step, the base's and the centre of mass's
velocity, the board's IMU, and the run phase's effort, feasibility and saturation (from the per-step log)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb

from opencat.imu import imu_deg
from sweep.trial.effort import Judge, effort_metrics
from sweep.trial.metrics import actuator_metrics

SATURATED = 0.98
"""A joint counts as at its speed (torque) limit at this share of its speed limit (robot.motor.force_nm) or more:
the engine's servo reaches the limit only to within its solver's tolerance."""


class Readings:
    """The world's reads (a mixin of :class:`sweep.trial.world.core.World`)."""

    def sense(self) -> tuple[tuple[float, float, float], tuple[float, float, float], list[bool], bool]:
        """Base position (m), roll/pitch/yaw (rad, world frame), which feet touch the ground (four bools, leg
        order) and whether a body link does: the control loop's one read per control step."""
        pos, quat = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        if self._contacts_step == self.steps:  # the log read this step's contacts: the same points, read once
            points = self._points
        else:
            points = pb.getContactPoints(bodyA=self.body, bodyB=self.plane, physicsClientId=self.client)
        links = {cp[3] for cp in points}
        feet = [not links.isdisjoint(group) for group in self.foot_links]
        return pos, pb.getEulerFromQuaternion(quat), feet, not links.isdisjoint(self.body_link_ids)

    def base_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear (m/s) and angular (rad/s) velocity of the base, world frame."""
        lin, ang = pb.getBaseVelocity(self.body, physicsClientId=self.client)
        return np.array(lin), np.array(ang)

    def com_velocity(self) -> np.ndarray:
        """Velocity of the robot's centre of mass (m/s, world frame): its total momentum over its mass."""
        c = self.client
        base, _ = pb.getBaseVelocity(self.body, physicsClientId=c)
        links = pb.getLinkStates(self.body, self._link_ids, computeLinkVelocity=1, physicsClientId=c)
        v = np.array([base, *(ls[6] for ls in links)])
        return self._link_masses @ v / self.mass_kg

    def imu_deg(self) -> tuple[float, float]:
        """(roll, pitch) deg as the board's IMU reports them (:func:`opencat.imu.imu_deg`)."""
        _, quat = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        roll, pitch, _ = pb.getEulerFromQuaternion(quat)
        return imu_deg(roll, pitch)

    def count_saturation(self) -> None:
        """Log from now on the driven joints every physics step, the contacts and the feet every control step (the
        run phase): the steps at the speed or torque limit, the effort columns and the feasibility
        (:meth:`actuator_metrics`)."""
        board = self.actuator.board
        skipped = board.skipped if board is not None else 0
        self.saturation = {"from_step": self.steps, "skipped": skipped}
        self.log.reset()
        self._contacts_step = -1
        self._logging = self.log_effort

    def actuator_metrics(self) -> dict[str, object]:
        """Since :meth:`count_saturation`: the effort columns and feasibility (:func:`effort_metrics`), and for a
        robot with a firmware board the saturation shares and the board's pace (:func:`actuator_metrics`; NaN for
        the others, whose engine limits are not a measured servo's: the Laikago's 100 N*m is its URDF's effort)."""
        out = effort_metrics(self.log, self._judge())
        sat, board, dt = self.saturation, self.actuator.board, self.sim_cfg.dt
        if board is None:
            out.update(actuator_metrics([], [], 0, None, None, dt))
            return out
        w, tau = self._speeds_torques()
        speed = self.actuator.max_speed_rad_s  # the trial's (perturb.max_speed_rad_s) or robot.motor's
        slew_at = SATURATED * speed if speed is not None else math.inf  # rad/s: a joint at its speed limit
        slew = list((np.abs(w) >= slew_at).sum(axis=0)) if len(w) else []
        torque = list((np.abs(tau) >= self._torque_at).sum(axis=0)) if len(tau) else []
        frames = [k for k in board.started if k >= sat["from_step"]]
        steps = self.steps - sat["from_step"]
        out.update(actuator_metrics(slew, torque, steps, frames, board.skipped - sat["skipped"], dt))
        return out

    def _speeds_torques(self) -> tuple[np.ndarray, np.ndarray]:
        """(n, joints) rad/s and N*m of the logged steps."""
        log = self.log
        if not log.steps:
            return np.empty((0, len(self.driven))), np.empty((0, len(self.driven)))
        _, w, tau = log.samples()
        return w, tau

    def _judge(self) -> Judge:
        """What the run is judged by, with the floor's friction and the robot's weight of this trial."""
        c, n = self.client, max(self.link_index.values()) + 2
        leg, mu = np.full(n, -1, dtype=np.int64), np.zeros(n)
        for i, group in enumerate(self.foot_links):
            for lk in group:
                leg[lk + 1] = i
                mu[lk + 1] = pb.getDynamicsInfo(self.body, lk, physicsClientId=c)[1] * self.physics.ground_friction
        weight = self.mass_kg * self.sim_cfg.gravity
        return Judge(self.groups, self.envelope, leg, mu, weight, self.robot_cfg.feasibility, self.sim_cfg.dt)
