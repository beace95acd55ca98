"""The marker followed through a video filmed from above: its path on the floor (x, y, heading over time, in metres)
and what it says about the walk (speed, heading drift, frames where the marker was lost).

Two steps, apart: :func:`detect_video` finds the marker's four corners in each frame (OpenCV's ArUco detector,
sub-pixel corners); :func:`track_of` turns corners into a path, pure numpy. Without camera intrinsics the marker's
own side gives the scale (pixels per metre: the median side length over the frames, the camera looking straight
down at a flat floor); with them (:class:`Camera`, a checkerboard calibration) each frame's corners are undistorted
and the marker's pose solved (``solvePnP``), and the path is the marker's centre in the plane it moves in.

The floor frame: origin at the marker's first seen position, x to the right of the picture, y to its top, heading
counter-clockwise from x, the direction of the marker's top edge (the robot's head). A frame where the marker is
not found stays in the path with ``visible`` false and NaN position: nothing is invented.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .marker import MARKER_ID, dictionary

TRACK_COLUMNS = ("t_s", "x_m", "y_m", "heading_rad", "visible")
SPEED_WINDOW_S = 0.5
"""s over which the speed that finds the start and end of motion is taken: longer than a stride's sway."""
MOTION_SPEED_BL_S = 0.1
"""BL/s, the speed above which the marker is moving: a tenth of a body length a second, well above a still
marker's jitter (a pixel or two) and below any gait's speed."""
PATH_STEP_S = 0.5
"""s between the points whose distances add up to the path's length: the stride's sway and the corners' jitter
do not lengthen it."""
EDGE_SAMPLES = 16
"""Points along each side of the marker where its edge is found, to fit the side's line (:func:`refine_edges`)."""
HEADING_WINDOW_S = 0.5
"""s of frames whose median heading is the heading at the start (and at the end) of motion."""


class TrackError(ValueError):
    """A video or calibration that cannot be tracked; the message is one line for the user."""


# ---------------------------------------------------------------------------------------------- the camera
@dataclass(frozen=True)
class Camera:
    """A camera's intrinsics, as OpenCV's ``calibrateCamera`` gives them, for images of ``size`` (width, height)."""

    matrix: np.ndarray  # (3, 3) px
    dist: np.ndarray  # (k,) OpenCV's distortion coefficients
    size: tuple[int, int]


CAMERA_KEYS = ("camera_matrix", "dist_coeffs", "image_width", "image_height")
"""Keys of a camera file: OpenCV's FileStorage YAML (``%YAML:1.0``), as :func:`write_camera` writes it."""


def read_camera(path: Path) -> Camera:
    """The intrinsics in ``path`` (keys :data:`CAMERA_KEYS`); TrackError naming what is missing."""
    import cv2

    if not Path(path).is_file():
        raise TrackError(f"camera file {path} not found")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error:
        raise TrackError(f"{path} is not an OpenCV YAML file (keys {', '.join(CAMERA_KEYS)})") from None
    try:
        nodes = {k: fs.getNode(k) for k in CAMERA_KEYS}
        missing = [k for k, n in nodes.items() if n.empty()]
        if missing:
            raise TrackError(f"camera file {path} lacks {', '.join(missing)} (expected {', '.join(CAMERA_KEYS)})")
        matrix = nodes["camera_matrix"].mat()
        dist = nodes["dist_coeffs"].mat()
        size = (int(nodes["image_width"].real()), int(nodes["image_height"].real()))
    finally:
        fs.release()
    if matrix is None or matrix.shape != (3, 3) or dist is None:
        raise TrackError(f"camera file {path}: camera_matrix must be 3x3 and dist_coeffs a vector")
    return Camera(matrix.astype(float), dist.astype(float).ravel(), size)


def write_camera(path: Path, camera: Camera) -> Path:
    import cv2

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", np.asarray(camera.matrix, dtype=float))
    fs.write("dist_coeffs", np.asarray(camera.dist, dtype=float).reshape(1, -1))
    fs.write("image_width", int(camera.size[0]))
    fs.write("image_height", int(camera.size[1]))
    fs.release()
    return Path(path)


# ---------------------------------------------------------------------------------------------- the detections
@dataclass(frozen=True)
class Detections:
    """The marker's corners in each frame of a video: (n, 4, 2) px (top-left, top-right, bottom-right, bottom-left
    of the printed marker), NaN where it was not found; each frame's time (s from the first) and the frame size."""

    t_s: np.ndarray
    corners: np.ndarray
    size: tuple[int, int]

    @property
    def visible(self) -> np.ndarray:
        return np.isfinite(self.corners[:, 0, 0])


def detector():
    """OpenCV's ArUco detector for :data:`~bittle.vision.marker.DICTIONARY`, with sub-pixel corners."""
    import cv2

    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2.aruco.ArucoDetector(dictionary(), params)


def find_marker(grey: np.ndarray, found, marker_id: int = MARKER_ID) -> np.ndarray | None:
    """The (4, 2) corners of marker ``marker_id`` in a grey frame, or None (absent, or seen more than once)."""
    corners, ids, _ = found.detectMarkers(grey)
    if ids is None:
        return None
    hits = [c for c, i in zip(corners, ids.ravel(), strict=True) if i == marker_id]
    return hits[0].reshape(4, 2).astype(float) if len(hits) == 1 else None


def refine_edges(grey: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The corners as the intersections of the four sides' lines, each fitted to the points of steepest grey-level
    change across the side: a blurred picture rounds a square's corners inwards (OpenCV's sub-pixel corners come out
    a percent or two too close together), but leaves a straight edge where it was."""
    import cv2

    g = grey.astype(np.float32)
    centre = corners.mean(axis=0)
    side = np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1).mean()
    step = 0.25  # px along the normal
    offsets = np.arange(-max(2.0, side / 12), max(2.0, side / 12) + 1e-9, step)  # half a cell either side
    lines = []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        d = (b - a) / np.linalg.norm(b - a)
        n = np.array([d[1], -d[0]])
        n = n if n @ (a - centre) > 0 else -n  # outwards
        p = a + np.linspace(0.15, 0.85, EDGE_SAMPLES)[:, None] * (b - a)
        pts = (p[:, None, :] + offsets[None, :, None] * n).astype(np.float32)
        grad = np.abs(np.diff(cv2.remap(g, pts[..., 0], pts[..., 1], cv2.INTER_LINEAR), axis=1))
        k = np.clip(np.argmax(grad, axis=1), 1, grad.shape[1] - 2)
        rows = np.arange(len(k))
        y0, y1, y2 = grad[rows, k - 1], grad[rows, k], grad[rows, k + 1]
        den = y0 - 2 * y1 + y2
        sub = np.divide(0.5 * (y0 - y2), den, out=np.zeros_like(den), where=np.abs(den) > 1e-9)  # parabola's peak
        edge = p + (offsets[0] + (k + 0.5 + sub) * step)[:, None] * n
        mid = edge.mean(axis=0)
        lines.append((mid, np.linalg.svd(edge - mid)[2][0]))
    out = []
    for i in range(4):
        (c0, u0), (c1, u1) = lines[i - 1], lines[i]
        s = np.linalg.solve(np.array([u0, -u1]).T, c1 - c0)
        out.append(c0 + s[0] * u0)
    return np.array(out)


def detect_video(path: Path, marker_id: int = MARKER_ID) -> Detections:
    """The marker's corners in every frame of the video at ``path``; the frames' times from the container (a phone's
    variable frame rate kept), else the frame rate. TrackError if the file cannot be read as a video."""
    import cv2

    if not Path(path).is_file():
        raise TrackError(f"video {path} not found")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise TrackError(f"{path} cannot be read as a video")
    fps = cap.get(cv2.CAP_PROP_FPS)
    found = detector()
    times, corners = [], []
    size = (0, 0)
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            times.append(cap.get(cv2.CAP_PROP_POS_MSEC) / 1000.0)
            size = (frame.shape[1], frame.shape[0])
            grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            c = find_marker(grey, found, marker_id)
            corners.append(np.full((4, 2), np.nan) if c is None else refine_edges(grey, c))
    finally:
        cap.release()
    if not corners:
        raise TrackError(f"{path} holds no frames that OpenCV can read")
    t = np.asarray(times, dtype=float)
    if len(t) > 1 and not np.all(np.diff(t) > 0):  # no usable timestamps: the nominal rate
        if not (fps > 0):
            raise TrackError(f"{path} states neither frame times nor a frame rate")
        t = np.arange(len(t)) / fps
    return Detections(t - t[0], np.stack(corners), size)


# ---------------------------------------------------------------------------------------------- the path
@dataclass(frozen=True)
class Track:
    """The marker's path on the floor: time (s), position (m), heading (rad, unwrapped), seen or not."""

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    visible: np.ndarray
    scale_px_per_m: float | None = None  # the marker's own scale (None with a camera file)

    def table(self):
        import pandas as pd

        return pd.DataFrame({c: getattr(self, c) for c in TRACK_COLUMNS})

    def shifted(self, offset_s: float) -> Track:
        """The same track with ``offset_s`` added to every time (another clock)."""
        return Track(self.t_s + offset_s, self.x_m, self.y_m, self.heading_rad, self.visible, self.scale_px_per_m)


def track_of(det: Detections, marker_m: float, camera: Camera | None = None) -> Track:
    """The path of the marker (side ``marker_m``) from its corners; TrackError if it was never seen."""
    if not (math.isfinite(marker_m) and marker_m > 0):
        raise TrackError(f"--marker-mm must be > 0 (the marker's black square, edge to edge), got {marker_m * 1e3:g}")
    vis = det.visible
    if not vis.any():
        raise TrackError(f"the marker was found in none of the {len(det.t_s)} frames")
    if camera is None:
        xy, up, scale = _plane_from_pixels(det.corners[vis], marker_m)
    else:
        if tuple(camera.size) != tuple(det.size):
            raise TrackError(
                f"the camera file is for {camera.size[0]}x{camera.size[1]} images, the video is "
                f"{det.size[0]}x{det.size[1]}"
            )
        xy, up = _plane_from_pose(det.corners[vis], marker_m, camera)
        scale = None
    n = len(det.t_s)
    pos = np.full((n, 2), np.nan)
    heading = np.full(n, np.nan)
    pos[vis] = xy - xy[0]
    heading[vis] = np.unwrap(np.arctan2(up[:, 1], up[:, 0]))
    return Track(det.t_s.copy(), pos[:, 0], pos[:, 1], heading, vis.copy(), scale)


def _plane_from_pixels(corners: np.ndarray, marker_m: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Positions (m, y up) and heading vectors from pixel corners, scaled by the marker's median side."""
    sides = np.linalg.norm(corners - np.roll(corners, -1, axis=1), axis=2).mean(axis=1)  # px, each frame
    scale = float(np.median(sides)) / marker_m  # px per m
    flip = np.array([1.0, -1.0])  # the picture's y runs down, the floor's up
    centre = corners.mean(axis=1) * flip / scale
    up = ((corners[:, 0] + corners[:, 1]) - (corners[:, 2] + corners[:, 3])) * flip
    return centre, up, scale


def _plane_from_pose(corners: np.ndarray, marker_m: float, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m) and heading vectors in the plane the marker moves in, from each frame's solved pose."""
    import cv2

    h = marker_m / 2
    obj = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], dtype=float)  # OpenCV's marker frame, y up
    centres, normals, ups = [], [], []
    for c in corners:
        ok, rvec, tvec = cv2.solvePnP(obj, c, camera.matrix, camera.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            raise TrackError("the marker's pose could not be solved with this camera file")
        r, _ = cv2.Rodrigues(rvec)
        centres.append(tvec.ravel())
        normals.append(r[:, 2])
        ups.append(r[:, 1])
    n = np.mean(normals, axis=0)
    n /= np.linalg.norm(n)  # the plane's normal, towards the camera
    e1 = np.array([1.0, 0.0, 0.0]) - n[0] * n  # the picture's x, in the plane
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    basis = np.stack([e1, e2], axis=1)
    return np.asarray(centres) @ basis, np.asarray(ups) @ basis


# ---------------------------------------------------------------------------------------------- what it says
@dataclass(frozen=True)
class Summary:
    """The walk the track shows: from the start of motion to its end (s, the track's clock)."""

    frames: int
    lost: int
    lost_spans: list[tuple[float, float]]  # (first, last) t_s of each run of frames without the marker
    start_s: float | None  # None: the marker never moved faster than the threshold
    end_s: float | None
    forward_m: float  # along the heading at the start of motion
    lateral_m: float  # to its left
    path_m: float
    speed_mps: float  # path length over the time in motion
    heading_drift_rad: float  # heading at the end of motion minus at its start
    threshold_mps: float
    body_length_m: float

    def shifted(self, offset_s: float) -> Summary:
        """The same summary with ``offset_s`` added to its times (another clock)."""

        def move(t: float | None) -> float | None:
            return None if t is None else t + offset_s

        spans = [(a + offset_s, b + offset_s) for a, b in self.lost_spans]
        return dataclasses.replace(self, lost_spans=spans, start_s=move(self.start_s), end_s=move(self.end_s))

    @property
    def duration_s(self) -> float:
        return 0.0 if self.start_s is None else self.end_s - self.start_s

    @property
    def speed_bl_s(self) -> float:
        return self.speed_mps / self.body_length_m

    def lines(self) -> list[str]:
        spans = ", ".join(f"{a:.2f}-{b:.2f} s" if b > a else f"{a:.2f} s" for a, b in self.lost_spans[:8])
        spans += ", ..." if len(self.lost_spans) > 8 else ""
        out = [f"frames: {self.frames}, marker lost in {self.lost}" + (f" ({spans})" if self.lost else "")]
        if self.start_s is None:
            out.append(f"no motion: the marker never moved faster than {self.threshold_mps:.3f} m/s")
            return out
        out += [
            f"motion: {self.start_s:.2f} s to {self.end_s:.2f} s ({self.duration_s:.2f} s; speed over "
            f"{SPEED_WINDOW_S:g} s above {self.threshold_mps:.3f} m/s = {MOTION_SPEED_BL_S:g} BL/s)",
            f"walked {self.forward_m:.3f} m forward, {self.lateral_m:+.3f} m sideways (left +); "
            f"path {self.path_m:.3f} m",
            f"speed {self.speed_mps:.3f} m/s = {self.speed_bl_s:.2f} BL/s (BL {self.body_length_m:.3f} m)",
            f"heading drift {self.heading_drift_rad:+.3f} rad ({math.degrees(self.heading_drift_rad):+.1f} deg, "
            f"{math.degrees(self.heading_drift_rad) / max(self.duration_s, 1e-9):+.2f} deg/s)",
        ]
        return out


def _seen(track: Track) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    v = track.visible
    return track.t_s[v], np.stack([track.x_m[v], track.y_m[v]], axis=1), track.heading_rad[v]


def _at(t: np.ndarray, ts: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Positions at times ``t``, interpolated between the frames where the marker was seen (for speeds only)."""
    return np.stack([np.interp(t, ts, xy[:, 0]), np.interp(t, ts, xy[:, 1])], axis=-1)


def motion_span(track: Track, threshold_mps: float) -> tuple[float, float] | None:
    """(start, end) of motion: the first time the speed over the past :data:`SPEED_WINDOW_S` exceeds
    ``threshold_mps``, and the last time the speed over the next one does; None if it never does."""
    ts, xy, _ = _seen(track)
    if len(ts) < 2:
        return None
    w = SPEED_WINDOW_S
    inside = (ts >= ts[0] + w) & (ts <= ts[-1])
    back = np.linalg.norm(xy - _at(ts - w, ts, xy), axis=1) / w
    moving = np.flatnonzero(inside & (back > threshold_mps))
    if not len(moving):
        return None
    ahead = np.linalg.norm(_at(ts + w, ts, xy) - xy, axis=1) / w
    stopping = np.flatnonzero((ts <= ts[-1] - w) & (ahead > threshold_mps))
    start = float(ts[moving[0]])
    end = float(ts[stopping[-1]]) if len(stopping) else float(ts[-1])
    return (start, end) if end > start else None


def _lost_spans(track: Track) -> list[tuple[float, float]]:
    lost = ~track.visible
    edges = np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(int), [0]])))
    return [(float(track.t_s[a]), float(track.t_s[b - 1])) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _heading_near(t: float, ts: np.ndarray, heading: np.ndarray, after: bool) -> float:
    """The median heading over :data:`HEADING_WINDOW_S` from ``t`` on (``after``) or up to it."""
    w = HEADING_WINDOW_S
    near = (ts >= t) & (ts <= t + w) if after else (ts <= t) & (ts >= t - w)
    return float(np.median(heading[near])) if near.any() else float(np.interp(t, ts, heading))


def summarize(track: Track, body_length_m: float) -> Summary:
    """What the track says about the walk; the threshold of motion is :data:`MOTION_SPEED_BL_S` body lengths."""
    threshold = MOTION_SPEED_BL_S * body_length_m
    spans = _lost_spans(track)
    lost = int((~track.visible).sum())
    span = motion_span(track, threshold)
    if span is None:
        nan = math.nan
        return Summary(len(track.t_s), lost, spans, None, None, nan, nan, nan, nan, nan, threshold, body_length_m)
    start, end = span
    ts, xy, heading = _seen(track)
    h0 = _heading_near(start, ts, heading, after=True)
    h1 = _heading_near(end, ts, heading, after=False)
    a, b = _at(np.array([start, end]), ts, xy)
    d = b - a
    fwd = np.array([math.cos(h0), math.sin(h0)])
    forward, lateral = float(d @ fwd), float(d @ np.array([-fwd[1], fwd[0]]))
    steps = max(1, math.ceil((end - start) / PATH_STEP_S))
    pts = _at(np.linspace(start, end, steps + 1), ts, xy)
    path = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return Summary(
        len(track.t_s),
        lost,
        spans,
        start,
        end,
        forward,
        lateral,
        path,
        path / (end - start),
        h1 - h0,
        threshold,
        body_length_m,
    )


# ---------------------------------------------------------------------------------------------- files
def write_track_csv(track: Track, path: Path) -> Path:
    """The track as CSV with :data:`TRACK_COLUMNS` (NaN positions where the marker was lost)."""
    table = track.table()
    table["visible"] = table["visible"].map({True: "true", False: "false"})
    table.to_csv(path, index=False, float_format="%.6f", na_rep="NaN")
    return Path(path)


def plot_track(track: Track, summary: Summary, path: Path) -> Path:
    """The path seen from above and the heading over time, with the motion's start and end and the lost frames."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.5), layout="constrained")
    top, head = fig.subplots(1, 2, width_ratios=(1.2, 1))
    v = track.visible
    top.plot(track.x_m, track.y_m, lw=1, color="C0", label="marker")
    top.plot(track.x_m[v][:1], track.y_m[v][:1], "o", color="C2", label="first seen")
    top.set(xlabel="x (m)", ylabel="y (m)", title="path, seen from above", aspect="equal")
    head.plot(track.t_s, np.degrees(track.heading_rad), lw=1, color="C0")
    for t0, t1 in summary.lost_spans:
        head.axvspan(t0, t1 + 1e-3, color="C3", alpha=0.25, lw=0)
    if summary.start_s is not None:
        for t in (summary.start_s, summary.end_s):
            head.axvline(t, color="0.5", ls="--", lw=0.8)
        title = f"{summary.speed_mps:.3f} m/s = {summary.speed_bl_s:.2f} BL/s"
    else:
        title = "no motion"
    head.set(xlabel="t (s)", ylabel="heading (deg)", title="heading (red: marker lost)")
    fig.suptitle(f"{title}; marker lost in {summary.lost} of {summary.frames} frames", fontsize=10)
    top.legend(loc="best", fontsize=8)
    fig.savefig(path, dpi=120)
    return Path(path)
