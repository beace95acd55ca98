"""The track lined up with a replay's record by the start of motion: the record's is the time of its first gait
command (:attr:`bittle.record.Record.motion_start_s`), the track's the time its speed first rises above the
threshold (:func:`bittle.vision.track.motion_span`). The track is then in the record's clock.

A track whose walk does not cover the record's (another walk's video, or the wrong record) is refused: lined up,
the two walks must overlap for at least half of each. The record's walk runs from its first gait command to its
last command (the rest that ends the replay).
"""

from __future__ import annotations

from dataclasses import dataclass

from .track import Track

MIN_OVERLAP = 0.5
"""The share of each walk (the track's and the record's) that must overlap the other's, lined up."""


class SyncError(ValueError):
    """A track that cannot be lined up with the record; the message is one line for the user."""


@dataclass(frozen=True)
class Sync:
    offset_s: float  # record t_s = track t_s + offset_s
    record_walk_s: tuple[float, float]
    track_walk_s: tuple[float, float]  # in the record's clock
    overlap_s: float

    def line(self, record: str) -> str:
        a, b = self.track_walk_s
        c, d = self.record_walk_s
        return (
            f"synced to {record}: record t = video t {self.offset_s:+.3f} s; the video's walk {a:.2f}-{b:.2f} s, "
            f"the record's {c:.2f}-{d:.2f} s (overlap {self.overlap_s:.2f} s)"
        )


def line_up(track_walk: tuple[float, float] | None, record_walk: tuple[float, float | None] | None) -> Sync:
    """The offset that puts the track's start of motion on the record's; SyncError if either has none or the two
    walks do not overlap (:data:`MIN_OVERLAP`)."""
    if record_walk is None:
        raise SyncError("the record has no gait command (L, K or a gait skill): no start of motion to line up with")
    if track_walk is None:
        raise SyncError("the marker never moved in the video: no start of motion to line up with the record")
    r0, r1 = record_walk
    t0, t1 = track_walk
    offset = r0 - t0
    a, b = t0 + offset, t1 + offset
    overlap = max(0.0, min(b, r1) - max(a, r0))
    if overlap < MIN_OVERLAP * (b - a) or overlap < MIN_OVERLAP * (r1 - r0):
        raise SyncError(
            f"the video's walk ({b - a:.2f} s) and the record's ({r1 - r0:.2f} s) overlap for {overlap:.2f} s once "
            f"lined up by their start of motion, less than {MIN_OVERLAP:.0%} of each: not the same walk"
        )
    return Sync(offset, (r0, r1), (a, b), overlap)


def record_walk(record) -> tuple[float, float] | None:
    """(first gait command, last command) t_s of a :class:`bittle.record.Record`; None without a gait command."""
    start = record.motion_start_s
    if start is None:
        return None
    return float(start), float(record.commands["t_s"].max())


def synced(track: Track, sync: Sync) -> Track:
    return track.shifted(sync.offset_s)
