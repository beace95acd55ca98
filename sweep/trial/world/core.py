"""The world: one PyBullet client with a floor and one robot, built once and reset between trials.

The client is explicit (``physicsClientId``) in every call; nothing uses PyBullet's default connection.
A :class:`World` is built once per process and robot/world config and reset between trials by restoring the
state saved right after loading. With ``deterministicOverlappingPairs=1`` set before loading, a restored world
steps bit-identically to a freshly built one whatever ran before (``tests/test_trial.py`` proves it).
Its verbs by concern: driving (:mod:`~sweep.trial.world.drive`), reading (:mod:`~sweep.trial.world.readings`),
per-trial physics (:mod:`~sweep.trial.world.dynamics`), drawing (:mod:`~sweep.trial.world.camera`).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pybullet as pb

from sweep.config.schema import RobotConfig, SimConfig
from sweep.trial.actuator import Actuator
from sweep.trial.effort import EffortLog
from sweep.trial.model import Heightfield, resolve_urdf
from sweep.trial.motor import check_pd_step, envelope_of, group_of_driven
from sweep.trial.world.camera import Camera
from sweep.trial.world.drive import Drive
from sweep.trial.world.dynamics import Dynamics
from sweep.trial.world.loading import (
    connect,
    effective_inertia,
    free_undriven,
    index_model,
    load,
    motors_off,
    name_parts,
    set_up_contacts,
)
from sweep.trial.world.readings import SATURATED, Readings

_AXES = {"x": 0, "y": 1, "z": 2}


class World(Drive, Readings, Dynamics, Camera):
    """A DIRECT (or GUI) PyBullet client holding a plane and the robot, with name-checked joint indices."""

    def __init__(self, robot: RobotConfig, sim: SimConfig, gui: bool = False, visual: bool = False) -> None:
        self.urdf = resolve_urdf(robot)
        self.robot_cfg = robot
        self.sim_cfg = sim
        self.gui = gui
        self.visual = visual or gui  # the model's meshes for a camera: 0.2 s of its load, no effect on the physics
        self.com_offset_m = (0.0, 0.0, 0.0)
        self.heightfield: Heightfield | None = None
        self._connect_and_build()

    def _connect_and_build(self) -> None:
        self.client = connect(self.gui)
        if self.client < 0:
            raise RuntimeError("PyBullet could not connect (a GUI needs a display)")
        try:
            self._build(self.urdf)
        except Exception:
            self.close()
            raise

    # ------------------------------------------------------------------------------------------ build
    def _build(self, urdf: Path) -> None:
        """Load the plane and the robot, check and index the configured joints and links, set up the actuator and
        the contacts, pose the robot standing and save that state (what :meth:`reset` restores)."""
        c = self.client
        self.plane, self.body = load(
            c, urdf, self.robot_cfg, self.sim_cfg, self.heightfield, self.com_offset_m, self.visual
        )
        joints, self.link_index = index_model(c, self.body)
        self.joint_index = {name: j for name, (j, _) in joints.items()}
        parts = name_parts(urdf.name, self.robot_cfg, joints, self.link_index)
        self.hip_joints, self.knee_joints, self.fixed_joints = parts.hip_joints, parts.knee_joints, parts.fixed_joints
        self.fixed_angles, self.foot_links, self.feet_first = parts.fixed_angles, parts.foot_links, parts.feet_first
        self.body_link_ids = parts.body_link_ids
        self._set_up_actuator()
        set_up_contacts(c, self.body, self.robot_cfg, self.foot_links)
        free_undriven(c, self.body, joints, self.driven)
        if self.pd is not None:  # the pd law drives by torque alone: the engine's motors off on every joint
            motors_off(c, self.body, self.driven)
        self._stand_and_measure(parts.length_link)
        if self.pd is not None:  # ConfigError before the first trial if the step is too coarse for the gains
            check_pd_step(self.robot_cfg.motor.pd, self.sim_cfg.dt, self.effective_inertia())
        self.physics = self.nominal_physics()
        self._gravity = (0, 0, -self.sim_cfg.gravity)
        self._spawn_rpy = (0.0, 0.0, 0.0)
        self._saved = pb.saveState(physicsClientId=c)
        self.steps = 0
        self._push: list[float] | None = None
        self.powered = True  # the servos hold their targets (False after servos_off, until the next command)
        self._st: tuple = ()  # the driven joints' states after the last step (empty: not read since the reset)
        self._qv: np.ndarray | None = None  # the same as (angle, speed) pairs, for the pd law (None: not read)
        self._contacts_step = -1  # the physics step whose contacts the log read last (self._points)
        self._points: tuple = ()
        self.count_saturation()
        self._logging = False

    def _set_up_actuator(self) -> None:
        """The driven joints (hips, knees, fixed joints), their actuator and the thresholds of saturation."""
        motor = self.robot_cfg.motor
        self.driven = self.hip_joints + self.knee_joints + self.fixed_joints
        self.actuator = Actuator(motor, self.sim_cfg.dt, len(self.driven), self.robot_cfg.board)
        if self.actuator.board is not None:
            self.actuator.board.attitude = self.imu_deg  # what the board's IMU reads, when its balance needs it
        self._torque_at = SATURATED * motor.force_nm  # N*m: a joint at its torque limit
        self.groups = group_of_driven(len(self.hip_joints), len(self.knee_joints), len(self.fixed_joints))
        self.envelope = envelope_of(self.robot_cfg.envelope, self.groups)
        self.clip = self.envelope if motor.envelope_clip else None  # the engine servo's force limited to the line
        self.pd = None
        if motor.law == "pd":
            from sweep.trial.pd import PdLaw  # compiled (numba): loaded only by a world that steps a pd law

            self.pd = PdLaw(motor.pd, self.groups, self.envelope, self.sim_cfg.dt)
        self.log = EffortLog()
        self.log_effort = True  # log every physics step of the run phase (False: the benchmark's baseline only)
        self._target: np.ndarray | None = None  # the targets the motors track, rad
        self._strength = np.ones(len(self.driven))  # the motors' torque limits x perturb.motor_strength
        self._no_torque = np.zeros(len(self.driven))  # N*m, the pd law's torque while the servos are off

    def effective_inertia(self) -> dict[str, float]:
        """kg*m^2, per joint group the smallest inertia one of its joints sees with every other degree of freedom
        (the free base included) free, in the standing pose (:func:`~sweep.trial.world.loading.effective_inertia`)."""
        pose = dict(zip(self.driven, np.concatenate((self.standing_targets(), self.fixed_angles)), strict=True))
        return effective_inertia(self.client, self.body, pose, dict(zip(self.driven, self.groups, strict=True)))

    def _stand_and_measure(self, length_link: int) -> None:
        """Pose the robot standing; read its body length (m), link masses (kg) and restitutions as loaded."""
        c = self.client
        pose = np.concatenate((self.standing_targets(), self.fixed_angles))
        for j, q in zip(self.driven, pose, strict=True):
            pb.resetJointState(self.body, j, q, physicsClientId=c)
        lo, hi = pb.getAABB(self.body, length_link, physicsClientId=c)
        axis = _AXES[self.robot_cfg.body_length.axis]
        self.body_length_m = float(hi[axis] - lo[axis])
        self._link_ids = sorted(self.joint_index.values())
        self._link_masses = np.array(
            [pb.getDynamicsInfo(self.body, j, physicsClientId=c)[0] for j in [-1, *self._link_ids]]
        )
        self.mass_kg = float(self._link_masses.sum())
        self._nominal_masses = self._link_masses.copy()
        self.nominal_mass_kg = self.mass_kg  # kg, as loaded (no perturbation)
        self._restitution = [pb.getDynamicsInfo(self.body, j, physicsClientId=c)[5] for j in [-1, *self._link_ids]]
        self._ground_restitution = pb.getDynamicsInfo(self.plane, -1, physicsClientId=c)[5]

    # ------------------------------------------------------------------------------------------ trial API
    def reset(self, spawn_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Back to the state saved after loading (standing pose, at rest, spawn height), then orient the base."""
        c = self.client
        pb.restoreState(stateId=self._saved, physicsClientId=c)
        self._spawn_rpy = tuple(spawn_rpy)
        quat = pb.getQuaternionFromEuler(list(spawn_rpy))
        pb.resetBasePositionAndOrientation(
            self.body, [0.0, 0.0, self.robot_cfg.spawn_height_m], quat, physicsClientId=c
        )
        self.steps = 0  # physics steps since the reset
        self._push = None
        self.powered = True
        self._st, self._qv, self._contacts_step = (), None, -1
        if self.pd is not None:
            self.pd.reset()
        self.count_saturation()
        self._logging = False

    def standing_targets(self) -> np.ndarray:
        """The eight leg targets of the robot's standing pose (URDF angles, rad): hips, then knees."""
        pose = self.robot_cfg.standing_pose
        return np.concatenate((np.full(4, pose.hip), np.full(4, pose.knee)))

    def fix_base(self, height_m: float) -> None:
        """Hold the base still, level, ``height_m`` above the plane (a robot on a stand, its feet in the air) until
        the world is closed: for measuring the servos (``python -m sweep.step_response step``). Not for sweeps."""
        c = self.client
        pb.resetBasePositionAndOrientation(self.body, [0.0, 0.0, height_m], [0, 0, 0, 1], physicsClientId=c)
        pb.createConstraint(
            self.body, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0.0, 0.0, height_m], physicsClientId=c
        )

    def close(self) -> None:
        if self.client is not None and self.client >= 0:
            with contextlib.suppress(pb.error):
                pb.disconnect(physicsClientId=self.client)
        self.client = -1
