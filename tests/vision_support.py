"""A synthetic video for the tracker's tests: the printed marker moved along a known path over a textured floor,
seen from straight above, with blur, noise, H.264 compression and frames where a hand hides it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import imageio.v2 as imageio
import numpy as np

from bittle.vision.marker import CELLS, QUIET_CELLS, marker_image

SIZE = (1280, 720)
"""px, a phone's 720p video."""
FPS = 30.0
PX_PER_M = 1000.0
"""px per m on the floor: about a phone 1.4 m above it."""
NOISE = 4.0
"""grey levels, the sensor noise's standard deviation."""
BLUR_PX = 1.2
"""px, the Gaussian blur's standard deviation: a lens slightly out of focus."""
SUPER = 4
"""The marker is drawn at SUPER times the resolution and averaged down: edges as a lens blurs them, no aliasing."""


@dataclass(frozen=True)
class Path2D:
    """The marker's true path: t (s), x, y (m, from the start), heading (rad)."""

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    speed_mps: float  # while it moves
    start_s: float
    end_s: float


def arc_path(still_s=1.0, move_s=6.0, speed=0.15, radius=3.0, heading0=0.2, fps=FPS) -> Path2D:
    """Still, then along an arc (left turn of ``radius`` m) at ``speed`` m/s, then still."""
    t = np.arange(0.0, still_s + move_s + still_s, 1.0 / fps)
    s = np.clip(t - still_s, 0.0, move_s) * speed  # arc length
    heading = heading0 + s / radius
    x = radius * (np.sin(heading) - np.sin(heading0))
    y = -radius * (np.cos(heading) - np.cos(heading0))
    return Path2D(t, x, y, heading, speed, still_s, still_s + move_s)


def floor(seed: int = 1, size: tuple[int, int] = SIZE) -> np.ndarray:
    """A wood-like floor: noise at several scales, stretched along the boards, tinted brown (BGR uint8)."""
    rng = np.random.default_rng(seed)
    w, h = size
    grain = np.zeros((h, w))
    for cells, weight in ((8, 1.0), (40, 0.6), (200, 0.4)):
        small = rng.normal(size=(max(2, cells * h // w), cells))
        grain += weight * cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    grain += 0.8 * cv2.resize(rng.normal(size=(h, 16)), (w, h), interpolation=cv2.INTER_LINEAR)  # the boards' streaks
    grain = (grain - grain.min()) / np.ptp(grain)
    tint = np.array([60, 110, 160])  # BGR of a mid-brown
    return np.clip(tint * (0.6 + 0.8 * grain[..., None]), 0, 255).astype(np.uint8)


def draw_marker(frame: np.ndarray, centre_px: np.ndarray, heading: float, side_px: float, art: np.ndarray) -> None:
    """Draw the marker (with its white margin) at ``centre_px``, its top edge towards ``heading`` (rad, floor)."""
    outer = side_px * (CELLS + 2 * QUIET_CELLS) / CELLS
    half = int(np.ceil(outer * 0.75)) + 3
    ox, oy = np.floor(centre_px).astype(int) - half
    n = 2 * half
    up = np.array([np.cos(heading), -np.sin(heading)])  # in the picture (y down)
    right = np.array([np.sin(heading), np.cos(heading)])
    k = outer / art.shape[0] * SUPER  # patch px (super-sampled) per art px
    c = (centre_px - [ox, oy]) * SUPER
    a0 = art.shape[0] / 2
    # art (u right, v down) -> patch: c + (u - a0) k right + (v - a0) k (-up)
    m = np.array([[k * right[0], -k * up[0], 0.0], [k * right[1], -k * up[1], 0.0]])
    m[:, 2] = c - m[:, :2] @ [a0, a0]
    big = cv2.warpAffine(art, m, (n * SUPER, n * SUPER), flags=cv2.INTER_LINEAR, borderValue=0)
    mask = cv2.warpAffine(np.ones_like(art, dtype=np.float32), m, (n * SUPER, n * SUPER), flags=cv2.INTER_LINEAR)
    patch = cv2.resize(big.astype(np.float32), (n, n), interpolation=cv2.INTER_AREA)
    alpha = cv2.resize(mask, (n, n), interpolation=cv2.INTER_AREA)[..., None]
    region = frame[oy : oy + n, ox : ox + n].astype(np.float32)
    frame[oy : oy + n, ox : ox + n] = (alpha * patch[..., None] + (1 - alpha) * region).astype(np.uint8)


def make_video(
    path: Path,
    truth: Path2D,
    marker_m: float,
    hidden: set[int],
    seed: int = 0,
    size: tuple[int, int] = SIZE,
    px_per_m: float = PX_PER_M,
    marker: bool = True,
) -> Path:
    """Write the video: frame i shows the marker at the truth's pose i, except the frames in ``hidden`` (a hand
    over it; no marker at all if not ``marker``); Gaussian blur, then noise, then H.264."""
    rng = np.random.default_rng(seed)
    base = floor(seed + 1, size)
    art = marker_image(32)
    w, h = size
    origin = np.array([0.15 * w, 0.7 * h])  # px of the path's start
    side = marker_m * px_per_m
    with imageio.get_writer(
        path, fps=FPS, codec="libx264", quality=8, macro_block_size=8, ffmpeg_params=["-preset", "ultrafast"]
    ) as out:
        for i in range(len(truth.t_s)):
            frame = base.copy()
            c = origin + px_per_m * np.array([truth.x_m[i], -truth.y_m[i]])
            if marker:
                draw_marker(frame, c, truth.heading_rad[i], side, art)
            if i in hidden:  # a hand over the marker
                cv2.ellipse(
                    frame, tuple(int(v) for v in c), (int(side), int(0.8 * side)), 30, 0, 360, (120, 160, 210), -1
                )
            frame = cv2.GaussianBlur(frame, (0, 0), BLUR_PX)
            noise = rng.normal(0.0, NOISE, frame.shape).astype(np.int16)
            frame = cv2.add(frame, noise, dtype=cv2.CV_8U)
            out.append_data(frame[..., ::-1])  # imageio takes RGB
    return Path(path)
