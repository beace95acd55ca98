"""Drawing a world: the robot's pose read and put back, and frames from the TinyRenderer (works headless)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb

CAMERA_FOV_DEG = 60.0
"""deg, the vertical field of view of :meth:`Camera.render`'s camera."""


@dataclass(frozen=True)
class BodyPose:
    """Where the robot is, to draw it: base position (m), orientation (quaternion x, y, z, w), joint angles (rad,
    every joint of the model in its order)."""

    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    joints: tuple[float, ...]


class Camera:
    """The world's camera verbs (a mixin of :class:`sweep.trial.world.core.World`: ``client``, ``body``,
    ``visual``)."""

    client: int
    body: int
    plane: int
    visual: bool
    _decal: tuple[int, tuple[float, float, float]] | None = None  # (body, offset on the base) to film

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
