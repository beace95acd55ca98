"""Loading a world: the engine's parameters, the floor and the robot, and the model's joints and links by name.

Functions of an explicit client id; :class:`sweep.trial.world.core.World` calls them when it builds (or rebuilds)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb
import pybullet_data

from cpg import LEGS
from sweep.config.errors import ConfigError
from sweep.config.schema import RobotConfig, SimConfig
from sweep.trial.model import Heightfield
from sweep.trial.urdf_copy import model_file


def connect(gui: bool = False) -> int:
    """A new client (DIRECT, or GUI), its id; -1 if it could not connect."""
    return pb.connect(pb.GUI if gui else pb.DIRECT)


def load(
    client: int,
    urdf: Path,
    robot: RobotConfig,
    sim: SimConfig,
    heightfield: Heightfield | None,
    com_offset_m: tuple[float, float, float],
    visual: bool,
) -> tuple[int, int]:
    """The engine's parameters and gravity, the floor (plane or heightfield) and the robot at its spawn height:
    (floor body, robot body)."""
    c = client
    pb.setPhysicsEngineParameter(
        deterministicOverlappingPairs=1,
        fixedTimeStep=sim.dt,
        numSolverIterations=sim.solver_iterations,
        physicsClientId=c,
    )
    pb.setGravity(0, 0, -sim.gravity, physicsClientId=c)
    if heightfield is None:
        plane = pb.loadURDF(str(Path(pybullet_data.getDataPath()) / "plane.urdf"), physicsClientId=c)
    else:
        plane = load_heightfield(heightfield, c)
    pb.changeDynamics(plane, -1, lateralFriction=sim.ground_friction, physicsClientId=c)
    flags = pb.URDF_USE_SELF_COLLISION if robot.self_collision else 0
    if not visual:  # nothing draws it: its visual meshes are most of the load (Laikago 0.2 s of 0.25 s)
        flags |= pb.URDF_IGNORE_VISUAL_SHAPES
    with model_file(urdf, com_offset_m) as model:
        body = pb.loadURDF(str(model), [0.0, 0.0, robot.spawn_height_m], [0, 0, 0, 1], flags=flags, physicsClientId=c)
    return plane, body


def load_heightfield(field: Heightfield, client: int) -> int:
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


def index_model(client: int, body: int) -> tuple[dict[str, tuple[int, int]], dict[str, int]]:
    """The model's joints by name as (index, type), and its links by name (the base -1)."""
    joints, links = {}, {pb.getBodyInfo(body, physicsClientId=client)[0].decode(): -1}
    for j in range(pb.getNumJoints(body, physicsClientId=client)):
        info = pb.getJointInfo(body, j, physicsClientId=client)
        joints[info[1].decode()] = (j, info[2])
        links[info[12].decode()] = j
    return joints, links


@dataclass(frozen=True)
class Parts:
    """The robot group's joints and links as model indices: hips and knees (leg order), held joints and their
    angles (rad), each leg's foot links, the body links, each leg's foot itself, the link giving the body length."""

    hip_joints: list[int]
    knee_joints: list[int]
    fixed_joints: list[int]
    fixed_angles: np.ndarray
    foot_links: list[set[int]]
    body_link_ids: set[int]
    feet_first: list[int]
    length_link: int


def name_parts(model: str, robot: RobotConfig, joints: dict[str, tuple[int, int]], links: dict[str, int]) -> Parts:
    """The robot group's joints and links found in the model (ConfigError naming the key otherwise)."""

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
    return Parts(
        hip_joints=[joint(f"robot.legs.{leg}.hip", legs[leg].hip) for leg in LEGS],
        knee_joints=[joint(f"robot.legs.{leg}.knee", legs[leg].knee) for leg in LEGS],
        fixed_joints=[joint(f"robot.fixed_joints.{name}", name) for name in robot.fixed_joints],
        fixed_angles=np.array(list(robot.fixed_joints.values()), dtype=float),
        foot_links=[{link(f"robot.legs.{leg}.foot_links", name) for name in legs[leg].foot_links} for leg in LEGS],
        body_link_ids={link("robot.body_links", name) for name in robot.body_links},
        feet_first=[links[legs[leg].foot_links[0]] for leg in LEGS],  # the foot itself: its speed is the slip
        length_link=link("robot.body_length.link", robot.body_length.link),
    )


def set_up_contacts(client: int, body: int, robot: RobotConfig, foot_links: list[set[int]]) -> None:
    """The feet's contact dynamics as configured."""
    contact = {}
    if robot.foot_friction is not None:
        contact["lateralFriction"] = robot.foot_friction
    if robot.foot_spinning_friction is not None:
        contact["spinningFriction"] = robot.foot_spinning_friction
    if robot.foot_stiffness is not None:
        contact.update(contactStiffness=robot.foot_stiffness, contactDamping=robot.foot_damping)
    if contact:
        for group in foot_links:
            for lk in group:
                pb.changeDynamics(body, lk, physicsClientId=client, **contact)


def free_undriven(client: int, body: int, joints: dict[str, tuple[int, int]], driven: list[int]) -> None:
    """PyBullet's default velocity motors switched off on every revolute joint not driven: they would fight the
    drive, which sets all of ``driven`` explicitly each control step."""
    for j, kind in joints.values():
        if j not in driven and kind == pb.JOINT_REVOLUTE:
            pb.setJointMotorControl2(body, j, pb.VELOCITY_CONTROL, force=0, physicsClientId=client)


def motors_off(client: int, body: int, joints: list[int]) -> None:
    """The engine's default velocity motors of ``joints`` switched off (a drive by torque alone)."""
    n = len(joints)
    pb.setJointMotorControlArray(body, joints, pb.VELOCITY_CONTROL, forces=[0.0] * n, physicsClientId=client)


def effective_inertia(client: int, body: int, pose: dict[int, float], groups: dict[int, str]) -> dict[str, float]:
    """kg*m^2, per joint group the smallest inertia one of its joints sees with every other degree of freedom
    (the free base included) free: 1 / (M^-1)_jj of the mass matrix at ``pose`` (joint -> rad; others at 0);
    ``groups``: the group of each driven joint, in the driven order."""
    c = client
    info = [pb.getJointInfo(body, j, physicsClientId=c) for j in range(pb.getNumJoints(body, physicsClientId=c))]
    moving = [i for i in info if i[2] == pb.JOINT_REVOLUTE]
    m = np.array(pb.calculateMassMatrix(body, [float(pose.get(i[0], 0.0)) for i in moving], physicsClientId=c))
    m_inv = np.linalg.inv(m)
    u = {i[0]: i[4] for i in moving}  # joint index -> its velocity index (the base's six come first)
    out: dict[str, float] = {}
    for j, g in groups.items():
        out[g] = min(out.get(g, math.inf), 1.0 / m_inv[u[j], u[j]])
    return out
