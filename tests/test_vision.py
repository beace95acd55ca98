"""``python -m bittle marker`` and ``track``: the printed marker is the size it says; the tracker measures a known
path (a synthetic video: the marker moved over a textured floor, blurred, noisy, compressed, sometimes hidden); the
virtual Bittle's video from above gives the distance it reports; bad input is one line, exit 2, nothing written."""

import math
import re
import time

import numpy as np
import pandas as pd
import pytest
import yaml
from support import wait_until
from virtual_support import command, open_client, virtual
from vision_support import arc_path, make_video

from bittle import cli
from bittle.vision.marker import PAGE_MM, PNG_DPI
from bittle.vision.track import TRACK_COLUMNS, detector, find_marker, refine_edges

MARKER_MM = 40.0
HIDDEN = {50, 51, 52, 53, 120, 200}
"""Frames where a hand covers the marker: a run of four and two alone."""
PATH_RMS_M = 0.01
SPEED_TOLERANCE = 0.02
VIRTUAL_DISTANCE_TOLERANCE = 0.05
"""The tracked forward distance within 5 % of the one the virtual Bittle reports: the marker sits on the body's
top, the report follows the base, and the two part when the body pitches (as it lies down at the rest)."""


@pytest.fixture(scope="module")
def known(tmp_path_factory):
    """A video of the marker along a known arc (still 1 s, 6 s at 0.15 m/s, still 1 s), and the truth."""
    truth = arc_path()
    path = tmp_path_factory.mktemp("known") / "arc.mp4"
    return make_video(path, truth, MARKER_MM / 1000.0, HIDDEN), truth


def _track(args, capsys):
    code = cli.main(["track", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# ---------------------------------------------------------------------------------------------- the marker
def test_the_marker_page_is_printed_at_the_size_it_states(tmp_path, capsys):
    png, pdf = tmp_path / "m.png", tmp_path / "m.pdf"
    assert cli.main(["marker", "-o", str(png), "--mm", "50"]) == 0
    assert cli.main(["marker", "-o", str(pdf), "--mm", "50"]) == 0
    assert "DICT_4X4_50 id 0, 50 mm" in capsys.readouterr().out
    from PIL import Image

    image = Image.open(png)
    dpi = image.info["dpi"]
    assert abs(dpi[0] - PNG_DPI) < 0.01 and abs(image.size[0] / dpi[0] * 25.4 - PAGE_MM[0]) < 1.0  # A4 at 300 dpi
    grey = np.asarray(image.convert("L"))
    corners = refine_edges(grey, find_marker(grey, detector()))
    side_mm = np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1).mean() / PNG_DPI * 25.4
    assert abs(side_mm - 50.0) < 0.25, side_mm  # a quarter of a millimetre: a printer is less exact
    box = re.search(rb"/MediaBox \[\s*0 0 ([\d.]+) ([\d.]+)\s*\]", pdf.read_bytes())
    assert (
        box and abs(float(box[1]) / 72 * 25.4 - PAGE_MM[0]) < 0.5 and abs(float(box[2]) / 72 * 25.4 - PAGE_MM[1]) < 0.5
    )


# ---------------------------------------------------------------------------------------------- a known path
@pytest.mark.slow
def test_the_tracker_measures_a_known_path(known, tmp_path, capsys):
    video, truth = known
    csv, plot = tmp_path / "track.csv", tmp_path / "track.png"
    code, out, err = _track([video, "--marker-mm", MARKER_MM, "-o", csv, "--plot", plot], capsys)
    assert code == 0, err
    table = pd.read_csv(csv)
    assert tuple(table.columns) == TRACK_COLUMNS and len(table) == len(truth.t_s)
    assert np.allclose(table["t_s"], truth.t_s, atol=1e-3)
    lost = set(np.flatnonzero(~table["visible"].to_numpy()))
    assert lost == HIDDEN and table.loc[list(HIDDEN), ["x_m", "y_m", "heading_rad"]].isna().all().all()
    assert f"marker lost in {len(HIDDEN)}" in out  # counted and said
    seen = table["visible"].to_numpy()
    err_m = np.hypot(table["x_m"][seen] - truth.x_m[seen], table["y_m"][seen] - truth.y_m[seen])
    rms = float(np.sqrt(np.mean(err_m**2)))
    speed = float(re.search(r"speed ([\d.]+) m/s", out)[1])
    heading = table["heading_rad"][seen] - truth.heading_rad[seen]
    print(
        f"\npath RMS {rms * 1e3:.2f} mm; speed {speed:.4f} m/s, true {truth.speed_mps} "
        f"({speed / truth.speed_mps - 1:+.2%})"
    )
    assert rms < PATH_RMS_M, rms
    assert abs(speed / truth.speed_mps - 1) < SPEED_TOLERANCE, out
    assert np.abs(heading).max() < math.radians(2.0)
    start, end = map(float, re.search(r"motion: ([\d.]+) s to ([\d.]+) s", out).groups())
    assert truth.start_s <= start < truth.start_s + 0.2 and truth.end_s - 0.2 < end <= truth.end_s, out
    assert plot.stat().st_size > 0


# ---------------------------------------------------------------------------------------------- the virtual Bittle
@pytest.mark.slow
def test_the_virtual_bittles_video_tracked_gives_the_distance_it_reports(tmp_path, capsys):
    video = tmp_path / "walk.mp4"
    with virtual(tmp_path, "--board", "biboard", "--speed", "4", "--start", "balance", "--video", str(video)) as v:
        client = open_client(v.port)
        opened = time.monotonic()
        wait_until(lambda: time.monotonic() > opened + 0.3, 5, "a second of standing (the robot's)")
        command(client, b"kwkF\n", "k")
        walking = time.monotonic()
        wait_until(lambda: time.monotonic() > walking + 0.75, 5, "3 s of walking (the robot's)")
        command(client, b"d\n", "d")
        client.close()
        report = v.stop()
    assert f"--marker-mm {MARKER_MM:g}" in v.proc_out
    csv = tmp_path / "walk.csv"
    code, out, err = _track([video, "--marker-mm", MARKER_MM, "-o", csv], capsys)
    assert code == 0, err
    table = pd.read_csv(csv)
    seen = table[table["visible"]]
    assert len(seen) == len(table), out  # the renderer hides nothing
    h0 = seen["heading_rad"].iloc[:5].median()  # the heading at the start, as the report's forward is
    d = seen[["x_m", "y_m"]].iloc[-1].to_numpy() - seen[["x_m", "y_m"]].iloc[0].to_numpy()
    forward = float(d @ [math.cos(h0), math.sin(h0)])
    expected = report["robot"]["distance_m"]
    print(
        f"\ntracked {forward:.3f} m forward, the virtual Bittle reports {expected:.3f} m "
        f"({forward / expected - 1:+.1%})"
    )
    assert expected > 0.1 and abs(forward / expected - 1) < VIRTUAL_DISTANCE_TOLERANCE, (forward, expected, out)


# ---------------------------------------------------------------------------------------------- bad input
SMALL = dict(size=(640, 360), px_per_m=800.0)


def test_a_video_without_the_marker_is_refused_and_nothing_written(tmp_path, capsys):
    video = make_video(
        tmp_path / "floor.mp4", arc_path(0.2, 0.2, fps=30), MARKER_MM / 1000, set(), marker=False, **SMALL
    )
    csv, plot = tmp_path / "t.csv", tmp_path / "t.png"
    code, out, err = _track([video, "--marker-mm", MARKER_MM, "-o", csv, "--plot", plot], capsys)
    assert code == 2 and "marker was found in none of the" in err and len(err.strip().splitlines()) == 1
    assert not csv.exists() and not plot.exists()


@pytest.mark.parametrize("mm", ["0", "-5", "nan"])
def test_a_marker_size_of_zero_is_refused_and_nothing_written(tmp_path, capsys, mm):
    csv = tmp_path / "t.csv"
    code, out, err = _track([tmp_path / "none.mp4", "--marker-mm", mm, "-o", csv], capsys)
    assert code == 2 and "--marker-mm must be > 0" in err and not csv.exists()
    assert cli.main(["marker", "-o", str(tmp_path / "m.pdf"), "--mm", mm]) == 2
    assert "--mm must be a marker side > 0" in capsys.readouterr().err and not (tmp_path / "m.pdf").exists()


def _record(directory, first_gait_s: float, last_s: float):
    """A replay record (docs: RECORD_FORMAT) whose walk runs from ``first_gait_s`` to ``last_s``."""
    directory.mkdir()
    meta = {
        "format": 1,
        "robot": "bittle",
        "board": "biboard",
        "firmware": "B10_250712",
        "delivery": "stream",
        "gait": "trot",
        "duration_s": last_s - first_gait_s,
        "started_at": "2026-01-01T00:00:00.000+00:00",
        "config": "best.yaml",
        "imu_available": False,
        "imu_reason": "test",
        "port": "/dev/null",
    }
    (directory / "record.yaml").write_text(yaml.safe_dump(meta))
    rows = [(0.1, "?", "?"), (0.5, "k", "kbalance")]
    rows += [(t, "L", "L...") for t in np.arange(first_gait_s, last_s, 0.02)] + [(last_s, "d", "d")]
    pd.DataFrame(rows, columns=["t_s", "token", "text"]).to_csv(directory / "commands.csv", index=False)
    pd.DataFrame(columns=["t_s", "text"]).to_csv(directory / "echoes.csv", index=False)
    cols = ["t_s", "ax", "ay", "az", "yaw_deg", "pitch_deg", "roll_deg"]
    pd.DataFrame(columns=cols).to_csv(directory / "imu.csv", index=False)
    return directory


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory):
    """A small video: still 0.5 s, 2 s at 0.15 m/s, still 0.5 s."""
    truth = arc_path(0.5, 2.0)
    return make_video(tmp_path_factory.mktemp("short") / "walk.mp4", truth, MARKER_MM / 1000, set(), **SMALL), truth


def test_sync_puts_the_track_in_the_records_clock_by_the_start_of_motion(short_walk, tmp_path, capsys):
    video, truth = short_walk
    record = _record(tmp_path / "rec", 3.0, 5.0)  # its walk: 3 s to 5 s
    csv = tmp_path / "t.csv"
    code, out, err = _track([video, "--marker-mm", MARKER_MM, "-o", csv, "--sync", record], capsys)
    assert code == 0, err
    start = float(re.search(r"motion: ([\d.]+) s", out)[1])
    table = pd.read_csv(csv)
    assert np.allclose(table["t_s"], truth.t_s + 3.0 - start, atol=1e-3)  # the start of motion at 3 s
    assert "synced to" in out


def test_a_track_that_does_not_overlap_the_record_is_refused_and_nothing_written(short_walk, tmp_path, capsys):
    video, _ = short_walk
    record = _record(tmp_path / "rec", 3.0, 3.4)  # a 0.4 s walk: not the 2 s of the video
    csv = tmp_path / "t.csv"
    code, out, err = _track([video, "--marker-mm", MARKER_MM, "-o", csv, "--sync", record], capsys)
    assert code == 2 and "not the same walk" in err and len(err.strip().splitlines()) == 1 and not csv.exists()
