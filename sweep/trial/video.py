"""Video of a world: frames from a camera that follows the robot (PyBullet's TinyRenderer, headless), written as GIF
and MP4 with imageio (its ffmpeg plugin brings its own ffmpeg binary).

Two ways to get the frames: :class:`FrameGrabber`, an observer of :func:`sweep.simulate` that draws while the trial
runs (``python -m analysis.video``: a run's best trial), and :class:`PoseRecorder`, which keeps only the robot's pose
(a read of the engine, a few microseconds) and draws afterwards with :func:`render_poses` (the virtual Bittle's
``--gif``: a frame takes milliseconds to draw, which a real-time board cannot spare while it runs). imageio is
imported only when a file is written.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np

from sweep.config.schema import RobotConfig, SimConfig

from .world import CAMERA_FOV_DEG, BodyPose, World

CAMERA_YAW_DEG = 50.0  # from the front left, looking at the robot's side and front
CAMERA_PITCH_DEG = -20.0
CAMERA_DISTANCE_BL = 2.2  # camera distance in body lengths
GIF_MAX_FPS = 15  # GIFs get every n-th frame: smaller files, still smooth enough


class FrameGrabber:
    """An observer for :func:`sweep.simulate`: renders a frame every ``every`` control steps, camera on the base."""

    renders = True  # its trial's world is built with its visual shapes

    def __init__(self, width: int, height: int, every: int, distance_m: float) -> None:
        self.width, self.height, self.every, self.distance_m = width, height, every, distance_m
        self.frames: list[np.ndarray] = []
        self._calls = 0
        self._target: np.ndarray | None = None

    def __call__(self, world: World, t: float) -> None:
        self._calls += 1
        if (self._calls - 1) % self.every:
            return
        pos = np.array(world.sense()[0])
        # follow smoothly in the plane, at a fixed height: the picture does not bob with every step
        target = np.array([pos[0], pos[1], world.robot_cfg.nominal_height_m])
        self._target = target if self._target is None else 0.7 * self._target + 0.3 * target
        self.frames.append(
            world.render(
                self.width,
                self.height,
                tuple(self._target),
                distance=self.distance_m,
                yaw_deg=CAMERA_YAW_DEG,
                pitch_deg=CAMERA_PITCH_DEG,
            )
        )


class PoseRecorder:
    """The robot's pose every ``every`` calls (one per control step, as :class:`FrameGrabber` is called), the last
    ``keep`` of them, to draw after the run (:func:`render_poses`)."""

    def __init__(self, every: int, keep: int) -> None:
        self.every = every
        self.poses: deque[tuple[float, BodyPose]] = deque(maxlen=keep)
        self._calls = 0

    def __call__(self, world: World, t: float) -> None:
        self._calls += 1
        if (self._calls - 1) % self.every == 0:
            self.poses.append((t, world.pose()))


def render_poses(
    robot: RobotConfig, sim: SimConfig, poses: list[tuple[float, BodyPose]], width: int, height: int
) -> list[np.ndarray]:
    """Draw each (t, pose) with :class:`FrameGrabber`'s camera, in a world of its own with the robot's visual
    shapes (the run's world, built without them, is not touched)."""
    world = World(robot, sim, visual=True)
    try:
        grabber = FrameGrabber(width, height, 1, CAMERA_DISTANCE_BL * world.body_length_m)
        for t, pose in poses:
            world.place(pose)
            grabber(world, t)
        return grabber.frames
    finally:
        world.close()


def write_gif(frames: list[np.ndarray], fps: float, gif: Path) -> Path:
    """Write the frames as a looping GIF at ``fps`` (at most GIF_MAX_FPS: every n-th frame); ValueError without
    frames."""
    import imageio.v3 as iio

    if not frames:
        raise ValueError("no frames to write")
    step = max(1, round(fps / GIF_MAX_FPS))
    iio.imwrite(gif, np.stack(frames[::step]), duration=1000.0 * step / fps, loop=0)
    return gif


def write_video(frames: list[np.ndarray], fps: float, gif: Path, mp4: Path) -> tuple[Path, Path]:
    """Write the frames as an MP4 (H.264, ``fps``) and a GIF (at most GIF_MAX_FPS); ValueError without frames."""
    if not frames:
        raise ValueError("no frames to write")
    _write_mp4(np.stack(frames), fps, mp4)
    write_gif(frames, fps, gif)
    return gif, mp4


def write_mp4(frames: list[np.ndarray], fps: float, mp4: Path) -> Path:
    """Write the frames as an MP4 (H.264, ``fps``); ValueError without frames."""
    if not frames:
        raise ValueError("no frames to write")
    _write_mp4(np.stack(frames), fps, mp4)
    return mp4


def _write_mp4(stack: np.ndarray, fps: float, path: Path) -> None:
    import imageio.v2 as imageio  # the v2 writer streams frames to imageio-ffmpeg

    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        for frame in stack:
            writer.append_data(frame)


TOP_MARGIN_M = 0.2
"""m of floor the top-down view shows beyond the robot's path on every side."""
TOP_MIN_FIELD_M = 0.6
"""m, the shortest side of floor the top-down view shows (a robot that barely moves is not filmed from a hand away)."""
FLOOR_TILE_PX = 1024
"""px of the floor's picture: one copy covers 2 m of the plane, 2 mm a pixel."""


def floor_texture(seed: int = 0, px: int = FLOOR_TILE_PX) -> np.ndarray:
    """A wood-like floor picture (px, px, 3) uint8: grain at several scales, stretched along the boards, with board
    seams; it tiles the plane, so a tracker sees a textured floor as on a real one (no flat colour, no checkers)."""
    rng = np.random.default_rng(seed)
    grain = np.zeros((px, px))
    for cells, weight in ((8, 1.0), (32, 0.5), (128, 0.3)):
        small = rng.normal(size=(cells, max(2, cells // 4)))  # finer across the boards than along them
        grain += weight * _upsample(small, px)
    grain = (grain - grain.min()) / np.ptp(grain)
    board = (np.arange(px) // (px // 8)) % 2  # boards 25 cm wide, alternately lighter
    grain = 0.15 * board[:, None] + 0.85 * grain
    grain[np.arange(px) % (px // 8) < 2, :] *= 0.5  # the seams
    tint = np.array([170, 120, 70])  # RGB of a mid-brown
    return np.clip(tint * (0.55 + 0.7 * grain[..., None]), 0, 255).astype(np.uint8)


def _upsample(small: np.ndarray, px: int) -> np.ndarray:
    """``small`` stretched to (px, px) by linear interpolation along each axis, wrapping (the picture tiles)."""
    out = small
    for axis in (0, 1):
        n = out.shape[axis]
        x = np.arange(px) * n / px
        i = np.floor(x).astype(int)
        f = (x - i).reshape([-1 if a == axis else 1 for a in range(2)])
        out = np.take(out, i % n, axis=axis) * (1 - f) + np.take(out, (i + 1) % n, axis=axis) * f
    return out


def render_top_down(
    robot: RobotConfig,
    sim: SimConfig,
    poses: list[tuple[float, BodyPose]],
    width: int,
    height: int,
    decal: Path,
    decal_m: float,
    floor: Path,
) -> list[np.ndarray]:
    """Draw each (t, pose) from a fixed camera straight above the whole path, the floor drawn with the picture
    ``floor`` and the picture ``decal`` (``decal_m`` a side) on the robot's back, in a world of its own. The
    picture's x is the world's x, its top the world's +y."""
    world = World(robot, sim, visual=True)
    try:
        world.texture_floor(floor)
        world.add_decal(decal, decal_m)
        xy = np.array([pose.pos[:2] for _, pose in poses])
        lo, hi = xy.min(axis=0) - TOP_MARGIN_M, xy.max(axis=0) + TOP_MARGIN_M
        half = np.maximum((hi - lo) / 2, TOP_MIN_FIELD_M / 2)
        tan = np.tan(np.radians(CAMERA_FOV_DEG / 2))
        distance = max(half[1] / tan, half[0] / (tan * width / height)) + robot.nominal_height_m
        target = (*((lo + hi) / 2), 0.0)
        frames = []
        for _, pose in poses:
            world.place(pose)
            frames.append(world.render(width, height, target, distance=distance, yaw_deg=0.0, pitch_deg=-90.0))
        return frames
    finally:
        world.close()
