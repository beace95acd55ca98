"""The PyBullet adapter: one client with a plane and one robot. Every PyBullet call of a trial goes through here.

The client is explicit (``physicsClientId``) in every call; nothing uses PyBullet's default connection.
A :class:`World` is built once per process and robot/world config and reset between trials by restoring the
state saved right after loading. With ``deterministicOverlappingPairs=1`` set before loading, a restored world
steps bit-identically to a freshly built one whatever ran before (``tests/test_trial.py`` proves it).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pybullet_data

from cpg import LEGS

from .config import ConfigError, RobotConfig, SimConfig, config_hash
from .engine import connect, pb
from .robot import JointConversion, resolve_urdf

_AXES = {"x": 0, "y": 1, "z": 2}


class World:
    """A DIRECT (or GUI) PyBullet client holding a plane and the robot, with name-checked joint indices."""

    def __init__(self, robot: RobotConfig, sim: SimConfig, gui: bool = False) -> None:
        urdf = resolve_urdf(robot)
        self.robot_cfg = robot
        self.sim_cfg = sim
        self.client = connect(gui)
        if self.client < 0:
            raise RuntimeError("PyBullet could not connect (a GUI needs a display)")
        try:
            self._build(urdf)
        except Exception:
            self.close()
            raise

    # ------------------------------------------------------------------------------------------ build
    def _build(self, urdf: Path) -> None:
        c, robot, sim = self.client, self.robot_cfg, self.sim_cfg
        pb.setPhysicsEngineParameter(
            deterministicOverlappingPairs=1,
            fixedTimeStep=sim.dt,
            numSolverIterations=sim.solver_iterations,
            physicsClientId=c,
        )
        pb.setGravity(0, 0, -sim.gravity, physicsClientId=c)
        self.plane = pb.loadURDF(str(Path(pybullet_data.getDataPath()) / "plane.urdf"), physicsClientId=c)
        pb.changeDynamics(self.plane, -1, lateralFriction=sim.ground_friction, physicsClientId=c)
        flags = pb.URDF_USE_SELF_COLLISION if robot.self_collision else 0
        self.body = pb.loadURDF(
            str(urdf), [0.0, 0.0, robot.spawn_height_m], [0, 0, 0, 1], flags=flags, physicsClientId=c
        )
        joints, links = {}, {pb.getBodyInfo(self.body, physicsClientId=c)[0].decode(): -1}
        for j in range(pb.getNumJoints(self.body, physicsClientId=c)):
            info = pb.getJointInfo(self.body, j, physicsClientId=c)
            joints[info[1].decode()] = (j, info[2])
            links[info[12].decode()] = j
        self.joint_index = {name: j for name, (j, _) in joints.items()}
        self.link_index = links

        def joint(key: str, name: str) -> int:
            if name not in joints:
                raise ConfigError(f"{key} must name a joint of {urdf.name}, got {name!r} (joints: {', '.join(joints)})")
            j, kind = joints[name]
            if kind != pb.JOINT_REVOLUTE:
                raise ConfigError(f"{key} must name a revolute joint, got {name!r} (type {kind})")
            return j

        def link(key: str, name: str) -> int:
            if name not in links:
                raise ConfigError(f"{key} must name a link of {urdf.name}, got {name!r} (links: {', '.join(links)})")
            return links[name]

        legs = robot.legs
        self.hip_joints = [joint(f"robot.legs.{leg}.hip", legs[leg].hip) for leg in LEGS]
        self.knee_joints = [joint(f"robot.legs.{leg}.knee", legs[leg].knee) for leg in LEGS]
        self.fixed_joints = [joint(f"robot.fixed_joints.{name}", name) for name in robot.fixed_joints]
        self.fixed_angles = np.array(list(robot.fixed_joints.values()), dtype=float)
        self.foot_links = [
            {link(f"robot.legs.{leg}.foot_links", name) for name in legs[leg].foot_links} for leg in LEGS
        ]
        self.body_link_ids = {link("robot.body_links", name) for name in robot.body_links}
        length_link = link("robot.body_length.link", robot.body_length.link)

        self.driven = self.hip_joints + self.knee_joints + self.fixed_joints
        n = len(self.driven)
        self._forces = [robot.motor.force_nm] * n
        self._kp = [sim.dt / robot.motor.time_constant_s] * n  # PyBullet's per-step gain for this time constant
        self._kd = [robot.motor.velocity_gain] * n
        self.conversion = JointConversion.of(robot)

        contact = {}
        if robot.foot_friction is not None:
            contact["lateralFriction"] = robot.foot_friction
        if robot.foot_spinning_friction is not None:
            contact["spinningFriction"] = robot.foot_spinning_friction
        if robot.foot_stiffness is not None:
            contact.update(contactStiffness=robot.foot_stiffness, contactDamping=robot.foot_damping)
        if contact:
            for group in self.foot_links:
                for lk in group:
                    pb.changeDynamics(self.body, lk, physicsClientId=c, **contact)
        # PyBullet's default velocity motors on every joint would fight the position control: we drive
        # all of self.driven explicitly each control step; switch off the motors of any other joint.
        for name, j in self.joint_index.items():
            if j not in self.driven and joints[name][1] == pb.JOINT_REVOLUTE:
                pb.setJointMotorControl2(self.body, j, pb.VELOCITY_CONTROL, force=0, physicsClientId=c)

        pose = self.urdf_targets_from_urdf_pose(robot.standing_pose.hip, robot.standing_pose.knee)
        for j, q in zip(self.driven, pose, strict=True):
            pb.resetJointState(self.body, j, q, physicsClientId=c)
        lo, hi = pb.getAABB(self.body, length_link, physicsClientId=c)
        axis = _AXES[robot.body_length.axis]
        self.body_length_m = float(hi[axis] - lo[axis])
        self.mass_kg = float(
            sum(pb.getDynamicsInfo(self.body, j, physicsClientId=c)[0] for j in [-1, *self.joint_index.values()])
        )
        self._saved = pb.saveState(physicsClientId=c)

    # ------------------------------------------------------------------------------------------ trial API
    def reset(self, spawn_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Back to the state saved after loading (standing pose, at rest, spawn height), then orient the base."""
        c = self.client
        pb.restoreState(stateId=self._saved, physicsClientId=c)
        quat = pb.getQuaternionFromEuler(list(spawn_rpy))
        pb.resetBasePositionAndOrientation(
            self.body, [0.0, 0.0, self.robot_cfg.spawn_height_m], quat, physicsClientId=c
        )

    def urdf_targets(self, hip: np.ndarray, knee: np.ndarray) -> np.ndarray:
        """Targets for ``self.driven`` from mapping-space angles (4,) each: urdf = sign*angle + offset, rad."""
        model_hip, model_knee = self.conversion.model_angles(hip, knee)
        return np.concatenate((model_hip, model_knee, self.fixed_angles))

    def urdf_targets_from_urdf_pose(self, hip: float, knee: float) -> np.ndarray:
        """Targets for ``self.driven`` with every hip at ``hip`` and every knee at ``knee`` (URDF space, rad)."""
        return np.concatenate((np.full(4, hip), np.full(4, knee), self.fixed_angles))

    def command(self, targets: np.ndarray) -> None:
        """Position targets (rad) for every driven joint, in one call (one per joint with a servo speed limit)."""
        c, body = self.client, self.body
        vmax = self.robot_cfg.motor.max_speed_rad_s
        if vmax is None:
            pb.setJointMotorControlArray(
                body,
                self.driven,
                pb.POSITION_CONTROL,
                targetPositions=targets,
                forces=self._forces,
                positionGains=self._kp,
                velocityGains=self._kd,
                physicsClientId=c,
            )
            return
        # setJointMotorControlArray has no speed limit; the per-joint call does (maxVelocity, rad/s).
        for j, q, f, kp, kd in zip(self.driven, targets, self._forces, self._kp, self._kd, strict=True):
            pb.setJointMotorControl2(
                body,
                j,
                pb.POSITION_CONTROL,
                targetPosition=q,
                force=f,
                positionGain=kp,
                velocityGain=kd,
                maxVelocity=vmax,
                physicsClientId=c,
            )

    def step(self) -> None:
        pb.stepSimulation(physicsClientId=self.client)

    def step_n(self, n: int) -> None:
        """``n`` physics steps."""
        step, c = pb.stepSimulation, self.client
        for _ in range(n):
            step(physicsClientId=c)

    def step_n_work(self, n: int) -> tuple[float, list[float]]:
        """``n`` physics steps: the joints' mechanical work over them (sum of |tau * omega| * dt, J) and the
        driven joints' angles after the last step (rad).

        Power is read after every step: a servo that moves early in a control period and then holds would be
        missed by one reading per control step (6x on the Bittle).
        """
        step, states, c, body, driven = pb.stepSimulation, pb.getJointStates, self.client, self.body, self.driven
        power = 0.0
        st: list = []
        for _ in range(n):
            step(physicsClientId=c)
            st = states(body, driven, physicsClientId=c)
            power += sum([abs(s[1] * s[3]) for s in st])
        return power * self.sim_cfg.dt, [s[0] for s in st]

    def pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Base position (m) and roll, pitch, yaw (rad, world frame), as plain tuples (the control loop's read)."""
        pos, quat = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        return pos, pb.getEulerFromQuaternion(quat)

    def contacts(self) -> tuple[list[bool], bool]:
        """Which feet touch the ground (four bools, leg order) and whether a body link does."""
        links = {cp[3] for cp in pb.getContactPoints(bodyA=self.body, bodyB=self.plane, physicsClientId=self.client)}
        return [not links.isdisjoint(group) for group in self.foot_links], not links.isdisjoint(self.body_link_ids)

    def render(
        self,
        width: int,
        height: int,
        target: tuple[float, float, float],
        distance: float = 1.2,
        yaw_deg: float = 45.0,
        pitch_deg: float = -20.0,
    ) -> np.ndarray:
        """An RGB frame (height, width, 3) uint8 from the TinyRenderer (works headless), camera aimed at target."""
        c = self.client
        view = pb.computeViewMatrixFromYawPitchRoll(list(target), distance, yaw_deg, pitch_deg, 0, 2, physicsClientId=c)
        proj = pb.computeProjectionMatrixFOV(60, width / height, 0.01, 50, physicsClientId=c)
        _, _, rgba, _, _ = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=c)
        return np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))[:, :, :3].copy()

    def close(self) -> None:
        if self.client is not None and self.client >= 0:
            with contextlib.suppress(pb.error):
                pb.disconnect(physicsClientId=self.client)
        self.client = -1


# ---------------------------------------------------------------------------------------------- per process
_WORLDS: dict[str, World] = {}


def world_key(robot: RobotConfig, sim: SimConfig) -> str:
    """Worlds are shared only between trials with the same robot and the same physics settings."""
    from dataclasses import asdict

    physics = {k: v for k, v in asdict(sim).items() if k not in ("control_every", "fall")}
    return config_hash({"robot": asdict(robot), "physics": physics})


def get_world(robot: RobotConfig, sim: SimConfig) -> World:
    """This process's world for this robot and physics, built on first use; a different one replaces it."""
    key = world_key(robot, sim)
    world = _WORLDS.get(key)
    if world is None:
        for old in _WORLDS.values():
            old.close()
        _WORLDS.clear()
        world = _WORLDS[key] = World(robot, sim)
    return world


def close_worlds() -> None:
    """Disconnect this process's cached worlds."""
    for world in _WORLDS.values():
        world.close()
    _WORLDS.clear()
