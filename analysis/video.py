"""A video of a run's best trial, rendered headless with PyBullet's TinyRenderer, as GIF and MP4.

``python -m analysis.video [RUN] [--duration S --width 480 --height 360 --fps 25]`` (``make video``) reruns the
best cell's first seed, renders frames from a camera that follows the robot, and writes ``best.gif`` and
``best.mp4`` into the run directory. No display is needed. The camera and the writing are
:mod:`sweep.trial.video`'s, which the virtual Bittle's ``--gif`` uses too.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from sweep.trial import video
from sweep.trial.video import CAMERA_DISTANCE_BL, FrameGrabber

from .rerun import best_spec, record_trial
from .run import DEFAULT_RUN, RunError, write_and_report


def write_video(frames: list[np.ndarray], fps: float, gif: Path, mp4: Path) -> tuple[Path, Path]:
    """Write the frames as an MP4 (H.264, ``fps``) and a GIF (:func:`sweep.trial.video.write_video`)."""
    if not frames:
        raise RunError("no frames were rendered (the trial ended at once?)")
    return video.write_video(frames, fps, gif, mp4)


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
