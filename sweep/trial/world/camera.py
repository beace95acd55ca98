"""Drawing a world: the robot's pose read and put back, and frames from the TinyRenderer (works headless)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb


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
    visual: bool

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
        proj = pb.computeProjectionMatrixFOV(60, width / height, 0.01, 50, physicsClientId=c)
        _, _, rgba, _, _ = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=c)
        return np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))[:, :, :3].copy()
