"""The ArUco marker that goes on the Bittle's back: its image, and a printable page at a stated size.

The size of a marker is the side of its black square, edge to edge (what ArUco calls the marker length); a white
margin of one cell around it (the quiet zone) is part of the print, for the detector. The page says the dictionary,
the id and the size beside the marker, and which edge goes towards the robot's head: the tracker takes that edge's
direction as the heading.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

DICTIONARY = "DICT_4X4_50"
"""OpenCV's predefined dictionary: 4x4 bits, the largest cells for a given marker size (the most robust to blur)."""
MARKER_ID = 0
DEFAULT_MM = 40.0
"""mm, the default marker side: about the width of a Bittle's back."""
CELLS = 6
"""Cells along a side of a 4x4 marker, its one-cell black border included."""
QUIET_CELLS = 1
"""White cells around the marker in the print and on the virtual Bittle: the detector needs a light margin."""
MM_PER_INCH = 25.4
PAGE_MM = (210.0, 297.0)
"""mm, A4 portrait: the page of the PDF and PNG."""
PNG_DPI = 300
MAX_MM = 180.0
"""mm, the largest side that fits the page with its margins and label."""


class MarkerError(ValueError):
    """A marker that cannot be made; the message is one line for the user."""


def dictionary():
    """The ArUco dictionary of :data:`DICTIONARY`."""
    import cv2

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))


def marker_image(cell_px: int, marker_id: int = MARKER_ID, quiet_cells: int = QUIET_CELLS) -> np.ndarray:
    """The marker as a uint8 grey image, ``cell_px`` pixels a cell, with ``quiet_cells`` white cells around it; its
    top edge is the one towards the robot's head."""
    import cv2

    side = CELLS * cell_px
    img = cv2.aruco.generateImageMarker(dictionary(), marker_id, side, borderBits=1)
    pad = quiet_cells * cell_px
    return np.pad(img, pad, constant_values=255)


def check_size(mm: float) -> float:
    """The marker side in mm, checked: > 0 and fitting the page."""
    if not (np.isfinite(mm) and 0 < mm <= MAX_MM):
        raise MarkerError(f"--mm must be a marker side > 0 and at most {MAX_MM:g} mm (an A4 page), got {mm:g}")
    return float(mm)


def label(mm: float, marker_id: int = MARKER_ID) -> str:
    return (
        f"ArUco {DICTIONARY} id {marker_id}: {mm:g} mm black square, edge to edge. Print at 100 % (actual size) and "
        f"measure it; track with --marker-mm <what you measured>. Top edge towards the robot's head."
    )


def write_marker(path: Path, mm: float = DEFAULT_MM, marker_id: int = MARKER_ID) -> Path:
    """Write an A4 page with the marker at ``mm`` (its black square's side) and its label: a PDF at true size, or a
    PNG at :data:`PNG_DPI` (stated in the file's metadata). MarkerError for another suffix or a bad size."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    mm = check_size(mm)
    suffix = Path(path).suffix.lower()
    if suffix not in (".pdf", ".png"):
        raise MarkerError(f"the marker file must end in .pdf or .png, got {Path(path).name!r}")
    page_w, page_h = PAGE_MM
    fig = Figure(figsize=(page_w / MM_PER_INCH, page_h / MM_PER_INCH))
    outer = mm * (CELLS + 2 * QUIET_CELLS) / CELLS  # the marker with its white margin
    left, bottom = (page_w - outer) / 2, (page_h - outer) / 2
    ax = fig.add_axes((left / page_w, bottom / page_h, outer / page_w, outer / page_h))
    ax.imshow(marker_image(64, marker_id), cmap="gray", vmin=0, vmax=255, interpolation="nearest", aspect="auto")
    ax.set_axis_off()
    # a light outline of the margin, to cut along
    ax.add_patch(matplotlib.patches.Rectangle((0, 0), 1, 1, transform=ax.transAxes, fill=False, ec="0.75", lw=0.5))
    top = (bottom + outer) / page_h
    fig.text(0.5, top + 4 / page_h, "^ head ^", ha="center", va="bottom", fontsize=10)
    fig.text(0.5, bottom / page_h - 6 / page_h, label(mm, marker_id), ha="center", va="top", fontsize=7, wrap=True)
    fig.savefig(path, dpi=PNG_DPI if suffix == ".png" else 72)
    return Path(path)
