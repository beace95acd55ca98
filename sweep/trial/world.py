"""The physics adapter: one PyBullet client with a plane and one robot. The only module that imports PyBullet.

The client is explicit (``physicsClientId``) in every call; nothing uses PyBullet's default connection.
A :class:`World` is built once per process and robot/world config and reset between trials by restoring the
state saved right after loading. With ``deterministicOverlappingPairs=1`` set before loading, a restored world
steps bit-identically to a freshly built one whatever ran before (``tests/test_trial.py`` proves it).
The trial talks to it in four verbs: :meth:`World.command` (joint targets, through the world's
:class:`~sweep.trial.actuator.Actuator`), :meth:`World.advance` (physics steps), :meth:`World.sense` and
:meth:`World.push` (an impulse on the base, for :mod:`sweep.trial.perturb`). The perturbations change a world per trial
through :meth:`World.set_physics` (floor friction and restitution, masses, a slope as tilted gravity: values that
``restoreState`` does not undo, so every trial sets them all) and :meth:`World.set_model` (a shifted centre of mass
or a heightfield instead of the plane: the world is rebuilt in place when these change).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from itertools import chain
from operator import itemgetter
from pathlib import Path

import numpy as np
import pybullet as pb
import pybullet_data

from cpg import LEGS
from opencat.imu import imu_deg
from sweep.config.errors import ConfigError
from sweep.config.schema import RobotConfig, SimConfig
from sweep.trial.actuator import Actuator, OnboardPlay
from sweep.trial.effort import EffortLog, Judge, effort_metrics
from sweep.trial.metrics import actuator_metrics
from sweep.trial.model import Heightfield, Physics, resolve_urdf, world_key
from sweep.trial.motor import PdLaw, check_pd_step, envelope_of, group_of_driven
from sweep.trial.urdf_copy import model_file

_AXES = {"x": 0, "y": 1, "z": 2}
_ANGLE_SPEED = itemgetter(0, 1)  # of a getJointStates entry
_SPEED = itemgetter(1)
CAMERA_FOV_DEG = 60.0
"""deg, the vertical field of view of :meth:`World.render`'s camera."""
SATURATED = 0.98
"""A joint counts as at its speed (torque) limit at this share of robot.motor.max_speed_rad_s (force_nm) or more:
the engine's servo reaches the limit only to within its solver's tolerance."""


@dataclass(frozen=True)
class BodyPose:
    """Where the robot is, to draw it: base position (m), orientation (quaternion x, y, z, w), joint angles (rad,
    every joint of the model in its order)."""

    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    joints: tuple[float, ...]


def connect(gui: bool = False) -> int:
    """A new client (DIRECT, or GUI), its id; -1 if it could not connect."""
    return pb.connect(pb.GUI if gui else pb.DIRECT)


class World:
    """A DIRECT (or GUI) PyBullet client holding a plane and the robot, with name-checked joint indices."""

    def __init__(self, robot: RobotConfig, sim: SimConfig, gui: bool = False, visual: bool = False) -> None:
        self.urdf = resolve_urdf(robot)
        self.robot_cfg = robot
        self.sim_cfg = sim
        self.gui = gui
        self.visual = visual or gui  # the model's meshes for a camera: 0.2 s of its load, no effect on the physics
        self.com_offset_m = (0.0, 0.0, 0.0)
        self.heightfield: Heightfield | None = None
        self._decal: tuple[int, tuple[float, float, float]] | None = None  # (body, offset on the base) to film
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
        self._load(urdf)
        joints = self._index_model()
        length_link = self._name_parts(urdf.name, joints)
        self._set_up_actuator()
        self._set_up_contacts(joints)
        self._stand_and_measure(length_link)
        if self.pd is not None:  # ConfigError before the first trial if the step is too coarse for the gains
            check_pd_step(self.robot_cfg.motor.pd, self.sim_cfg.dt, self.effective_inertia())
        self.physics = self.nominal_physics()
        self._gravity = (0, 0, -self.sim_cfg.gravity)
        self._spawn_rpy = (0.0, 0.0, 0.0)
        self._saved = pb.saveState(physicsClientId=self.client)
        self.steps = 0
        self._push: list[float] | None = None
        self.powered = True  # the servos hold their targets (False after servos_off, until the next command)
        self._st: tuple = ()  # the driven joints' states after the last step (empty: not read since the reset)
        self.count_saturation()
        self._logging = False

    def _load(self, urdf: Path) -> None:
        """The engine's parameters and gravity, the floor (plane or heightfield) and the robot at its spawn height."""
        c, robot, sim = self.client, self.robot_cfg, self.sim_cfg
        pb.setPhysicsEngineParameter(
            deterministicOverlappingPairs=1,
            fixedTimeStep=sim.dt,
            numSolverIterations=sim.solver_iterations,
            physicsClientId=c,
        )
        pb.setGravity(0, 0, -sim.gravity, physicsClientId=c)
        if self.heightfield is None:
            self.plane = pb.loadURDF(str(Path(pybullet_data.getDataPath()) / "plane.urdf"), physicsClientId=c)
        else:
            self.plane = _load_heightfield(self.heightfield, c)
        pb.changeDynamics(self.plane, -1, lateralFriction=sim.ground_friction, physicsClientId=c)
        flags = pb.URDF_USE_SELF_COLLISION if robot.self_collision else 0
        if not self.visual:  # nothing draws it: its visual meshes are most of the load (Laikago 0.2 s of 0.25 s)
            flags |= pb.URDF_IGNORE_VISUAL_SHAPES
        with model_file(urdf, self.com_offset_m) as model:
            self.body = pb.loadURDF(
                str(model), [0.0, 0.0, robot.spawn_height_m], [0, 0, 0, 1], flags=flags, physicsClientId=c
            )

    def _index_model(self) -> dict[str, tuple[int, int]]:
        """The model's joints by name as (index, type); sets :attr:`joint_index` and :attr:`link_index`."""
        c = self.client
        joints, links = {}, {pb.getBodyInfo(self.body, physicsClientId=c)[0].decode(): -1}
        for j in range(pb.getNumJoints(self.body, physicsClientId=c)):
            info = pb.getJointInfo(self.body, j, physicsClientId=c)
            joints[info[1].decode()] = (j, info[2])
            links[info[12].decode()] = j
        self.joint_index = {name: j for name, (j, _) in joints.items()}
        self.link_index = links
        return joints

    def _name_parts(self, model: str, joints: dict[str, tuple[int, int]]) -> int:
        """The robot group's joints and links found in the model (ConfigError naming the key otherwise): hips,
        knees, fixed joints, feet, body links; the index of the link that gives the body length."""
        links, robot = self.link_index, self.robot_cfg

        def joint(key: str, name: str) -> int:
            if name not in joints:
                raise ConfigError(f"{key} must name a joint of {model}, got {name!r} (joints: {', '.join(joints)})")
            j, kind = joints[name]
            if kind != pb.JOINT_REVOLUTE:
                raise ConfigError(f"{key} must name a revolute joint, got {name!r} (type {kind})")
            return j

        def link(key: str, name: str) -> int:
            if name not in links:
                raise ConfigError(f"{key} must name a link of {model}, got {name!r} (links: {', '.join(links)})")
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
        self.feet_first = [links[legs[leg].foot_links[0]] for leg in LEGS]  # the foot itself: its speed is the slip
        return link("robot.body_length.link", robot.body_length.link)

    def _set_up_actuator(self) -> None:
        """The driven joints (hips, knees, fixed joints), their actuator and the thresholds of saturation."""
        motor = self.robot_cfg.motor
        self.driven = self.hip_joints + self.knee_joints + self.fixed_joints
        self.actuator = Actuator(motor, self.sim_cfg.dt, len(self.driven), self.robot_cfg.board)
        if self.actuator.board is not None:
            self.actuator.board.attitude = self.imu_deg  # what the board's IMU reads, when its balance needs it
        speed = motor.max_speed_rad_s
        self._slew_at = SATURATED * speed if speed is not None else math.inf  # rad/s: a joint at its speed limit
        self._torque_at = SATURATED * motor.force_nm  # N*m: a joint at its torque limit
        self.groups = group_of_driven(len(self.hip_joints), len(self.knee_joints), len(self.fixed_joints))
        self.envelope = envelope_of(self.robot_cfg.envelope, self.groups)
        self.clip = self.envelope if motor.envelope_clip else None  # the engine servo's force limited to the line
        self.pd = None if motor.law != "pd" else PdLaw(motor.pd, self.groups, self.envelope, self.sim_cfg.dt)
        self.log = EffortLog()
        self.log_effort = True  # log every physics step of the run phase (False: the benchmark's baseline only)
        self._target: np.ndarray | None = None  # the targets the motors track, rad
        self._strength = np.ones(len(self.driven))  # the motors' torque limits x perturb.motor_strength

    def _set_up_contacts(self, joints: dict[str, tuple[int, int]]) -> None:
        """The feet's contact dynamics as configured; the engine's own motors off on every joint not driven."""
        c, robot = self.client, self.robot_cfg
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
        if self.pd is not None:  # the pd law drives by torque alone: the engine's motors off on every joint
            n = len(self.driven)
            pb.setJointMotorControlArray(
                self.body, self.driven, pb.VELOCITY_CONTROL, forces=[0.0] * n, physicsClientId=c
            )

    def effective_inertia(self) -> dict[str, float]:
        """kg*m^2, per joint group the smallest inertia one of its joints sees with every other degree of freedom
        (the free base included) free: 1 / (M^-1)_jj of the mass matrix in the standing pose."""
        c, body = self.client, self.body
        info = [pb.getJointInfo(body, j, physicsClientId=c) for j in range(pb.getNumJoints(body, physicsClientId=c))]
        moving = [i for i in info if i[2] == pb.JOINT_REVOLUTE]
        pose = dict(zip(self.driven, np.concatenate((self.standing_targets(), self.fixed_angles)), strict=True))
        m = np.array(pb.calculateMassMatrix(body, [float(pose.get(i[0], 0.0)) for i in moving], physicsClientId=c))
        m_inv = np.linalg.inv(m)
        u = {i[0]: i[4] for i in moving}  # joint index -> its velocity index (the base's six come first)
        out: dict[str, float] = {}
        for j, g in zip(self.driven, self.groups, strict=True):
            out[g] = min(out.get(g, math.inf), 1.0 / m_inv[u[j], u[j]])
        return out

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
        self._st = ()
        if self.pd is not None:
            self.pd.reset()
        self.count_saturation()
        self._logging = False

    def count_saturation(self) -> None:
        """Log from now on, every physics step, the driven joints, the contacts and the feet (the run phase): the
        steps at the speed or torque limit, the effort columns and the feasibility (:meth:`actuator_metrics`)."""
        board = self.actuator.board
        skipped = board.skipped if board is not None else 0
        self.saturation = {"from_step": self.steps, "skipped": skipped}
        self.log.reset()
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
        slew = list((np.abs(w) >= self._slew_at).sum(axis=0)) if len(w) else []
        torque = list((np.abs(tau) >= self._torque_at).sum(axis=0)) if len(tau) else []
        frames = [k for k in board.started if k >= sat["from_step"]]
        steps = self.steps - sat["from_step"]
        out.update(actuator_metrics(slew, torque, steps, frames, board.skipped - sat["skipped"], dt))
        return out

    def _speeds_torques(self) -> tuple[np.ndarray, np.ndarray]:
        """(n, joints) rad/s and N*m of the logged steps."""
        log = self.log
        if not log.joints:
            return np.empty((0, len(self.driven))), np.empty((0, len(self.driven)))
        a = np.array([[(s[1], s[3]) for s in st] for st in log.joints], dtype=float)
        return a[:, :, 0], (np.array(log.torques, dtype=float) if log.torques else a[:, :, 1])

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

    def nominal_physics(self) -> Physics:
        """The world as configured (sim and robot groups): no perturbation."""
        return Physics(self.sim_cfg.ground_friction, 0.0, 1.0, 0.0, 0.0)

    def set_physics(self, p: Physics) -> None:
        """Make this trial's floor, masses and gravity ``p``. ``restoreState`` keeps changed dynamics, so every trial
        calls this (with :meth:`nominal_physics` when unperturbed); values already in place are not set again."""
        c, body, old = self.client, self.body, self.physics
        if p.ground_friction != old.ground_friction:
            pb.changeDynamics(self.plane, -1, lateralFriction=p.ground_friction, physicsClientId=c)
        if p.restitution != old.restitution:  # PyBullet's restitution of a contact: the product of both bodies'
            ground, links = (
                (p.restitution, [1.0] * len(self._restitution))
                if p.restitution > 0
                else (
                    self._ground_restitution,
                    self._restitution,
                )
            )
            pb.changeDynamics(self.plane, -1, restitution=ground, physicsClientId=c)
            for j, e in zip([-1, *self._link_ids], links, strict=True):
                pb.changeDynamics(body, j, restitution=e, physicsClientId=c)
        if (p.mass_scale, p.added_mass_kg) != (old.mass_scale, old.added_mass_kg):
            masses = self._nominal_masses * p.mass_scale
            masses[0] += p.added_mass_kg
            for j, m in zip([-1, *self._link_ids], masses, strict=True):
                if m > 0:  # massless links (a fixed toe frame) stay massless
                    pb.changeDynamics(body, j, mass=float(m), physicsClientId=c)
            self._link_masses = masses
            self.mass_kg = float(masses.sum())
        g, yaw, s = self.sim_cfg.gravity, self._spawn_rpy[2], math.sin(p.slope_rad)
        gravity = (-g * s * math.cos(yaw), -g * s * math.sin(yaw), -g * math.cos(p.slope_rad)) if s else (0, 0, -g)
        if gravity != self._gravity:
            pb.setGravity(*gravity, physicsClientId=c)
            self._gravity = gravity
        self.physics = p

    def set_model(self, com_offset_m: tuple[float, float, float], heightfield: Heightfield | None) -> bool:
        """Shift the base's centre of mass (m, body frame) and lay ``heightfield`` instead of the plane (None: the
        plane). The world is rebuilt (and reset to the last spawn orientation) when either changes; True if it was.

        PyBullet reports the base's position at its centre of mass, so a shifted one moves the measured height too.
        """
        com = tuple(float(v) for v in com_offset_m)
        key = (com, heightfield.key if heightfield is not None else None)
        if key == (self.com_offset_m, self.heightfield.key if self.heightfield is not None else None):
            return False
        rpy, length = self._spawn_rpy, self.body_length_m  # the length is the unperturbed model's
        self.close()
        self.com_offset_m, self.heightfield = com, heightfield
        self._connect_and_build()
        self.body_length_m = length
        self.reset(rpy)
        return True

    def standing_targets(self) -> np.ndarray:
        """The eight leg targets of the robot's standing pose (URDF angles, rad): hips, then knees."""
        pose = self.robot_cfg.standing_pose
        return np.concatenate((np.full(4, pose.hip), np.full(4, pose.knee)))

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

    def imu_deg(self) -> tuple[float, float]:
        """(roll, pitch) deg as the board's IMU reports them (:func:`opencat.imu.imu_deg`)."""
        _, quat = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        roll, pitch, _ = pb.getEulerFromQuaternion(quat)
        return imu_deg(roll, pitch)

    def push(self, impulse_n_s: np.ndarray) -> None:
        """An impulse (N*s, world frame) on the base's centre of mass, delivered over the next physics step."""
        self._push = [float(v) / self.sim_cfg.dt for v in impulse_n_s]

    def advance(self, n: int) -> tuple[float, list[float]]:
        """``n`` physics steps; the joints' mechanical work over them (sum |tau * omega| * dt, J) and the driven
        joints' angles after the last step (rad).

        Before each step the actuator says whether a new motor target takes effect, and the pd law (or the
        envelope's limit on the engine's servo) sets this step's torques. Power is read after every step: a servo
        that moves early in a control period and then holds would be missed by one reading per control step.
        While logging (:meth:`count_saturation`), each step's raw readings go to :attr:`log`.
        """
        step, states, c, body, driven = pb.stepSimulation, pb.getJointStates, self.client, self.body, self.driven
        contacts, links = pb.getContactPoints, pb.getLinkStates
        due, pd, log = self.actuator.due, self.pd, self.log if self._logging else None
        feet = self.feet_first if log is not None else None
        power = 0.0
        st = self._st
        for _ in range(n):
            q = due(self.steps)
            if q is not None and self.powered:
                self._drive(q)
            tau = None
            if self.powered and (pd is not None or self.clip is not None):
                tau = self._limit(st)
            if self._push is not None:
                pos, _ = pb.getBasePositionAndOrientation(body, physicsClientId=c)
                pb.applyExternalForce(body, -1, self._push, pos, pb.WORLD_FRAME, physicsClientId=c)
                self._push = None
            step(physicsClientId=c)
            self.steps += 1
            st = states(body, driven, physicsClientId=c)
            if pd is None:
                power += sum([abs(s[1] * s[3]) for s in st])
            else:
                tau = tau if tau is not None else np.zeros(len(driven))
                power += float(np.abs(tau * np.fromiter(map(_SPEED, st), dtype=float, count=len(st))).sum())
            if log is not None:
                log.joints.append(st)
                if pd is not None:
                    log.torques.append(tau)
                log.contacts.append(contacts(bodyA=body, bodyB=self.plane, physicsClientId=c))
        if log is not None and n:  # the feet's speed once per call (a control step): the engine's costliest read
            log.feet.append(links(body, feet, computeLinkVelocity=1, physicsClientId=c))
            log.feet_steps.append(len(log.joints) - 1)
        self._st = st
        return power * self.sim_cfg.dt, [s[0] for s in st]

    def _limit(self, st) -> np.ndarray | None:
        """This step's torques (N*m) from the pd law, applied; or, with ``robot.motor.envelope_clip``, the engine
        servo's force limit set to the torque-speed line at each joint's speed (None then)."""
        c, body = self.client, self.body
        if not st:
            st = pb.getJointStates(body, self.driven, physicsClientId=c)
        qv = np.fromiter(chain.from_iterable(map(_ANGLE_SPEED, st)), dtype=float, count=2 * len(st))
        q, qd = qv[0::2], qv[1::2]
        if self.pd is not None:
            tau = self.pd.torque(self._target, q, qd)
            pb.setJointMotorControlArray(body, self.driven, pb.TORQUE_CONTROL, forces=tau, physicsClientId=c)
            return tau
        a = self.actuator
        sign = np.where(self._target >= q, 1.0, -1.0)  # the servo pushes towards its target
        limit = np.minimum(a.forces, self.clip.available(qd, sign) * self._strength)
        self._drive(self._target, limit)
        return None

    def com_velocity(self) -> np.ndarray:
        """Velocity of the robot's centre of mass (m/s, world frame): its total momentum over its mass."""
        c = self.client
        base, _ = pb.getBaseVelocity(self.body, physicsClientId=c)
        links = pb.getLinkStates(self.body, self._link_ids, computeLinkVelocity=1, physicsClientId=c)
        v = np.array([base, *(ls[6] for ls in links)])
        return self._link_masses @ v / self.mass_kg

    def fix_base(self, height_m: float) -> None:
        """Hold the base still, level, ``height_m`` above the plane (a robot on a stand, its feet in the air) until
        the world is closed: for measuring the servos (``python -m sweep.step_response step``). Not for sweeps."""
        c = self.client
        pb.resetBasePositionAndOrientation(self.body, [0.0, 0.0, height_m], [0, 0, 0, 1], physicsClientId=c)
        pb.createConstraint(
            self.body, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0.0, 0.0, height_m], physicsClientId=c
        )

    def step_only(self, n: int) -> None:
        """``n`` bare physics steps: no actuator, no readings (the benchmark's baseline of engine stepping)."""
        step, c = pb.stepSimulation, self.client
        for _ in range(n):
            step(physicsClientId=c)
        self.steps += n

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

    def sense(self) -> tuple[tuple[float, float, float], tuple[float, float, float], list[bool], bool]:
        """Base position (m), roll/pitch/yaw (rad, world frame), which feet touch the ground (four bools, leg
        order) and whether a body link does: the control loop's one read per control step."""
        pos, quat = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        links = {cp[3] for cp in pb.getContactPoints(bodyA=self.body, bodyB=self.plane, physicsClientId=self.client)}
        feet = [not links.isdisjoint(group) for group in self.foot_links]
        return pos, pb.getEulerFromQuaternion(quat), feet, not links.isdisjoint(self.body_link_ids)

    def pose(self) -> BodyPose:
        """The robot as a camera sees it: base position and orientation and every joint's angle (a read of the
        engine, no step; :meth:`place` puts it back to draw it)."""
        c, body = self.client, self.body
        pos, quat = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        joints = pb.getJointStates(body, range(pb.getNumJoints(body, physicsClientId=c)), physicsClientId=c)
        return BodyPose(tuple(pos), tuple(quat), tuple(s[0] for s in joints))

    def place(self, pose: BodyPose) -> None:
        """Put the robot in ``pose`` (at rest) to draw it: this overwrites the physics' state, so only once the run
        is over (:func:`sweep.trial.video.render_poses`)."""
        c, body = self.client, self.body
        pb.resetBasePositionAndOrientation(body, list(pose.pos), list(pose.quat), physicsClientId=c)
        for j, q in enumerate(pose.joints):
            pb.resetJointState(body, j, q, physicsClientId=c)
        if self._decal is not None:  # the picture on the robot's back goes with it
            decal, offset = self._decal
            pos, quat = pb.multiplyTransforms(pose.pos, pose.quat, offset, (0, 0, 0, 1), physicsClientId=c)
            pb.resetBasePositionAndOrientation(decal, pos, quat, physicsClientId=c)

    def add_decal(self, texture: Path, size_m: float) -> None:
        """Lay a square picture (a PNG, ``size_m`` a side, its top edge towards the base's +x) on the top of the
        base, drawn only (no mass, no collision), for a camera: :meth:`place` moves it with the robot."""
        c = self.client
        h = size_m / 2
        shape = pb.createVisualShape(
            pb.GEOM_MESH,
            vertices=[[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]],
            indices=[0, 1, 2, 0, 2, 3],
            uvs=[[1, 0], [1, 1], [0, 1], [0, 0]],  # the picture's top (v 1 in the renderer) at +x, its left at +y
            normals=[[0, 0, 1]] * 4,
            physicsClientId=c,
        )
        lo, hi = pb.getAABB(self.body, -1, physicsClientId=c)  # the base as built: level
        base = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)[0]
        offset = ((lo[0] + hi[0]) / 2 - base[0], (lo[1] + hi[1]) / 2 - base[1], hi[2] - base[2] + 1e-3)
        decal = pb.createMultiBody(0, -1, shape, list(base), physicsClientId=c)
        pb.changeVisualShape(
            decal,
            -1,
            textureUniqueId=pb.loadTexture(str(texture), physicsClientId=c),
            rgbaColor=[1, 1, 1, 1],
            physicsClientId=c,
        )
        self._decal = (decal, offset)

    def texture_floor(self, texture: Path) -> None:
        """Draw the plane with a picture (a PNG, one copy every 2 m: the plane's own texture coordinates)."""
        c = self.client
        tex = pb.loadTexture(str(texture), physicsClientId=c)
        pb.changeVisualShape(self.plane, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1], physicsClientId=c)

    def base_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear (m/s) and angular (rad/s) velocity of the base, world frame."""
        lin, ang = pb.getBaseVelocity(self.body, physicsClientId=self.client)
        return np.array(lin), np.array(ang)

    def render(
        self,
        width: int,
        height: int,
        target: tuple[float, float, float],
        distance: float = 1.2,
        yaw_deg: float = 45.0,
        pitch_deg: float = -20.0,
    ) -> np.ndarray:
        """An RGB frame (height, width, 3) uint8 from the TinyRenderer (works headless), camera aimed at target.

        The world must have been built with ``visual=True`` (its meshes loaded).
        """
        if not self.visual:
            raise RuntimeError("this world was built without its visual shapes: build it with World(..., visual=True)")
        c = self.client
        view = pb.computeViewMatrixFromYawPitchRoll(list(target), distance, yaw_deg, pitch_deg, 0, 2, physicsClientId=c)
        proj = pb.computeProjectionMatrixFOV(CAMERA_FOV_DEG, width / height, 0.01, 50, physicsClientId=c)
        _, _, rgba, _, _ = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=c)
        return np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))[:, :, :3].copy()

    def close(self) -> None:
        if self.client is not None and self.client >= 0:
            with contextlib.suppress(pb.error):
                pb.disconnect(physicsClientId=self.client)
        self.client = -1


def _load_heightfield(field: Heightfield, client: int) -> int:
    """A static heightfield body whose vertex (i, j) lies at (x0 + i cell, y0 + j cell, heights[i, j])."""
    h = np.asarray(field.heights, dtype=float)
    nx, ny = h.shape
    shape = pb.createCollisionShape(
        pb.GEOM_HEIGHTFIELD,
        meshScale=[field.cell_m, field.cell_m, 1.0],
        heightfieldData=h.flatten(order="F").tolist(),  # x runs fastest
        numHeightfieldRows=nx,
        numHeightfieldColumns=ny,
        physicsClientId=client,
    )
    lo, hi = float(h.min()), float(h.max())
    centre = [field.x0 + (nx - 1) * field.cell_m / 2, field.y0 + (ny - 1) * field.cell_m / 2, (lo + hi) / 2]
    # PyBullet centres a heightfield on its origin, vertically at the middle of its range
    return pb.createMultiBody(0, shape, basePosition=centre, physicsClientId=client)


def measure_body(robot: RobotConfig, sim: SimConfig) -> float:
    """Build this robot's world once, checking its joints, links and URDF (ConfigError naming the key), and close
    it; its body length, m (what a floor's size is checked against)."""
    world = World(robot, sim)
    try:
        return world.body_length_m
    finally:
        world.close()


# ---------------------------------------------------------------------------------------------- per process
_WORLDS: dict[str, World] = {}


def get_world(robot: RobotConfig, sim: SimConfig, visual: bool = False) -> World:
    """This process's world for this robot and physics (with its visual shapes if ``visual``, for a camera), built
    on first use; a different one replaces it."""
    key = f"{world_key(robot, sim)}|visual={visual}"
    world = _WORLDS.get(key)
    if world is None:
        for old in _WORLDS.values():
            old.close()
        _WORLDS.clear()
        world = _WORLDS[key] = World(robot, sim, visual=visual)
    return world


def close_worlds() -> None:
    """Disconnect this process's cached worlds."""
    for world in _WORLDS.values():
        world.close()
    _WORLDS.clear()
