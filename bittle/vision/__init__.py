"""Measuring the Bittle's walk from a video filmed from above: a printable ArUco marker for its back
(:mod:`~bittle.vision.marker`), the marker followed through the video (:mod:`~bittle.vision.track`), and the track
lined up with a replay's record (:mod:`~bittle.vision.sync`)."""
