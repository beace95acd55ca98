"""A video of a run's best trial, rendered headless with PyBullet's TinyRenderer, as GIF and MP4.

``python -m analysis.video [RUN] [--duration S --width 480 --height 360 --fps 25]`` (``make video``) reruns the
best cell's first seed, renders frames from a camera that follows the robot, and writes ``best.gif`` and
``best.mp4`` into the run directory. No display is needed. Frames are written with imageio (its ffmpeg plugin
brings its own ffmpeg binary).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from sweep.trial.world import World

from .rerun import best_spec, record_trial
from .run import DEFAULT_RUN, RunError, write_and_report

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


def write_video(frames: list[np.ndarray], fps: float, gif: Path, mp4: Path) -> tuple[Path, Path]:
    """Write the frames as an MP4 (H.264, ``fps``) and a GIF (at most GIF_MAX_FPS)."""
    import imageio.v3 as iio

    if not frames:
        raise RunError("no frames were rendered (the trial ended at once?)")
    stack = np.stack(frames)
    _write_mp4(stack, fps, mp4)
    step = max(1, round(fps / GIF_MAX_FPS))
    iio.imwrite(gif, stack[::step], duration=1000.0 * step / fps, loop=0)
    return gif, mp4


def _write_mp4(stack: np.ndarray, fps: float, path: Path) -> None:
    import imageio.v2 as imageio  # the v2 writer streams frames to imageio-ffmpeg

    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        for frame in stack:
            writer.append_data(frame)


def render_best(
    run_dir: Path | str, duration_s: float | None = None, width: int = 480, height: int = 360, fps: float = 25.0
) -> tuple[Path, Path]:
    run_dir = Path(run_dir)
    _, spec, seed = best_spec(run_dir)
    control_hz = 1.0 / spec.control_dt
    every = max(1, round(control_hz / fps))
    grabber = FrameGrabber(width, height, every, CAMERA_DISTANCE_BL * _body_length(spec))
    record_trial(spec, seed, duration_s=duration_s, observer=grabber)
    return write_video(grabber.frames, control_hz / every, run_dir / "best.gif", run_dir / "best.mp4")


def _body_length(spec) -> float:
    from sweep.trial.world import get_world

    return get_world(spec.robot, spec.sim, visual=True).body_length_m  # the world the video's trial renders


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis.video", description=__doc__.splitlines()[0])
    ap.add_argument("run", nargs="?", default=str(DEFAULT_RUN), help="run directory (default outputs/latest)")
    ap.add_argument("--duration", type=float, default=None, help="seconds of CPG motion (default: the trial's)")
    ap.add_argument("--width", type=int, default=480)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--fps", type=float, default=25.0)
    args = ap.parse_args(argv)
    if args.width % 2 or args.height % 2:
        ap.error(f"--width and --height must be even (H.264), got {args.width}x{args.height}")
    return write_and_report(lambda: list(render_best(args.run, args.duration, args.width, args.height, args.fps)))


if __name__ == "__main__":
    raise SystemExit(main())
