"""One page per run (analysis/report.py): every section of a grid, a search and a robustness run, images that
decode, no network or script, and bad input refused in one line with nothing written."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml
from support import BITTLE, TINY, sweep

from analysis import report, robust
from sweep.config.identity import HARNESS_VERSION
from sweep.run.store import load_results

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
GIF_SIGNATURE = b"GIF8"
URI = re.compile(r'src="data:(image/[a-z]+);base64,([A-Za-z0-9+/=]+)"')
CHROMIUM = Path("/usr/bin/chromium")
MINI_SUITE = {"robot": "laikago", "seeds": 1, "conditions": {"nominal": {}, "heavy": {"perturb.added_mass_frac": 0.5}}}
"""Two conditions of one seed: the table and figure of a suite in seconds."""


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory) -> Path:
    """2 cells x 2 seeds of 0.5 s trials, through the command line (so that Hydra records the overrides)."""
    run = tmp_path_factory.mktemp("report") / "grid"
    sweep(run, *TINY)
    return run


def copy_run(run: Path, to: Path) -> Path:
    shutil.copytree(run, to)
    (to / report.REPORT_NAME).unlink(missing_ok=True)
    return to


def page(run: Path, capsys, *args: str) -> str:
    """The report of ``run`` written by the command (exit 0), as text."""
    assert report.main([str(run), *args]) == 0, capsys.readouterr().err
    assert capsys.readouterr().out.strip() == f"wrote {run / report.REPORT_NAME}"
    return (run / report.REPORT_NAME).read_text()


def images(text: str) -> list[tuple[str, bytes]]:
    """Every embedded image: (mime type, decoded bytes)."""
    return [(mime, base64.b64decode(data, validate=True)) for mime, data in URI.findall(text)]


def section(text: str, anchor: str) -> str:
    found = re.search(rf'<section id="{anchor}">(.*?)</section>', text, re.S)
    assert found, f"no section {anchor}"
    return found.group(1)


def assert_self_contained(text: str) -> None:
    """No script, no fetch: every src is a data URI, no stylesheet or font is linked."""
    assert "<script" not in text.lower()
    assert re.findall(r'src="(?!data:)', text) == []
    assert "<link" not in text and "url(" not in text and "@import" not in text
    for mime, data in images(text):
        assert data.startswith(PNG_SIGNATURE if mime == "image/png" else GIF_SIGNATURE), mime


def test_grid_report_holds_every_section_with_images_that_decode(grid_run, capsys):
    text = page(grid_run, capsys)
    assert_self_contained(text)
    header = section(text, "header")
    assert "python -m sweep &#x27;grid.axes.cpg.omega_stance=[3.5,4.5]&#x27;" in header  # pastable, quoted
    assert f"<td>{HARNESS_VERSION} (project" in header and "4 in 2 cells" in header and "laikago" in header
    df = load_results(grid_run)
    assert df["git_commit"].iloc[0] in header
    grid = section(text, "grid")
    assert len(images(grid)) == 4  # speed, survival, cost of transport, |yaw| of the one gait
    for heading in ("speed (BL/s)", "survival", "cost of transport", "|yaw|"):
        assert heading in grid
    for seed, speed in zip(df["seed"], df["speed_bls"], strict=True):  # every trial in the seeds' table
        assert f"<td>{seed}</td>" in grid and f"<td>{speed:.3f}</td>" in grid
    best = section(text, "best")
    best = section(text, "best")
    stance = float(re.search(r"cpg\.omega_stance=([0-9.]+)", best).group(1))
    cell = df[df["cpg.omega_stance"] == stance]
    assert f"{cell['speed_bls'].mean():.3f} BL/s = {cell['speed_mps'].mean():.3f} m/s" in best
    assert "of 1.94 BL/s" in best and "make plots video" in best  # the paper's Laikago; no plots made yet
    left_out = {"search": "not a search run", "robust": "no robustness suite", "bittle": "a run of the laikago"}
    for anchor, why in left_out.items():
        assert f'<p class="why">left out: {why}' in section(text, anchor)


def test_search_report_draws_progress_points_and_importances(tmp_path, capsys):
    run = tmp_path / "search"
    sweep(run, "search=random", "search.budget=3", "seeds=1", "n_jobs=1", *TINY[3:])
    text = page(run, capsys)
    assert_self_contained(text)
    search = section(text, "search")
    assert len(images(search)) == 3 and "best so far" in search and "importances" in search
    assert search.count("</tr>") == 1 + 3  # the header and the three trials
    assert "left out: a search run" in section(text, "grid")
    assert "search=random: cpg.omega_stance 2..4.5" in section(text, "header")
    assert "edge of the grid" not in section(text, "best")  # a search's points lie on no grid


@pytest.mark.slow
def test_robustness_report_shows_the_suites_table_and_figure(grid_run, tmp_path, capsys):
    run = copy_run(grid_run, tmp_path / "robust-run")
    suite = tmp_path / "mini.yaml"
    suite.write_text(yaml.safe_dump(MINI_SUITE))
    out, table = robust.run_suite(run, robust.load_suite(suite), say=lambda m: None)
    capsys.readouterr()
    (run / "robust" / "old-00000000").mkdir()
    (run / "robust" / "old-00000000" / robust.CSV_NAME).write_text("condition\nnominal\n")  # no 'meets' column
    text = page(run, capsys)
    assert_self_contained(text)
    part = section(text, "robust")
    assert "robust.csv cannot be read" in part  # said in its place; the good suite is still shown
    assert out.name in part and len(images(part)) == 1
    for name, survival in zip(table["condition"], table["survival"], strict=True):
        assert f"<td>{name}</td>" in part and f"<td>{survival:.3f}</td>" in part
    assert str(tmp_path) not in part.split("<table")[0]  # the figure is named by what it is, not where it lay
    assert "python -m sweep --config-dir" in section(text, "best")  # run_suite wrote best.yaml


def refused(run: Path, capsys) -> str:
    """The command's one line for a run it refuses (exit 2), with no report written."""
    assert report.main([str(run)]) == report.EXIT_REFUSED
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    assert not (run / report.REPORT_NAME).exists() and not list(run.glob(f".{report.REPORT_NAME}*"))
    return err


def rewrite_results(run: Path, change) -> None:
    path = run / "results" / "results.parquet"
    pq.write_table(change(pq.read_table(path)), path)


def test_bad_runs_are_refused_in_one_line_with_nothing_written(grid_run, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert "is not a run directory" in refused(tmp_path / "empty", capsys)
    assert "no run at" in refused(tmp_path / "nowhere", capsys)

    no_rows = copy_run(grid_run, tmp_path / "no-rows")
    rewrite_results(no_rows, lambda t: t.slice(0, 0))
    assert "hold no rows" in refused(no_rows, capsys)

    old = copy_run(grid_run, tmp_path / "old")
    i = pq.read_schema(old / "results" / "results.parquet").get_field_index("harness_version")

    def version_3(t: pa.Table) -> pa.Table:
        return t.set_column(i, t.field(i), pa.array([3] * t.num_rows, t.field(i).type))

    rewrite_results(old, version_3)
    err = refused(old, capsys)
    assert f"made by harness version 3, this is version {HARNESS_VERSION}" in err


def test_a_damaged_results_file_is_named_skipped_and_said_in_the_report(grid_run, tmp_path, capsys):
    run = copy_run(grid_run, tmp_path / "damaged")
    (run / "results" / "part-damaged.parquet").write_bytes(b"not parquet")
    assert report.main([str(run)]) == 0
    assert "warning: skipped" in capsys.readouterr().err
    header = section((run / report.REPORT_NAME).read_text(), "header")
    assert "skipped results file <code>part-damaged.parquet</code>" in header and "4 in 2 cells" in header


@pytest.mark.slow
def test_render_makes_and_embeds_the_best_cells_plots_and_gif(grid_run, tmp_path, capsys):
    run = copy_run(grid_run, tmp_path / "render")
    text = page(run, capsys, "--render")
    assert_self_contained(text)
    best = section(text, "best")
    best = section(text, "best")
    kinds = [mime for mime, _ in images(best)]
    assert kinds.count("image/png") == 4 and kinds.count("image/gif") == 1  # footfall, path, joints, limit cycle
    assert (run / "best_footfall.png").is_file() and (run / "best.gif").is_file()


@pytest.mark.skipif(not CHROMIUM.exists(), reason=f"no {CHROMIUM}: the browser test needs Debian's chromium package")
def test_report_renders_in_headless_chromium(grid_run, tmp_path, capsys):
    """The page loads in a real browser and its screenshot is not blank (not all one colour)."""
    import numpy as np
    from matplotlib.image import imread

    run = copy_run(grid_run, tmp_path / "browser")
    page(run, capsys)
    shot = tmp_path / "shot.png"
    proc = subprocess.run(
        [
            str(CHROMIUM),
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            f"--user-data-dir={tmp_path / 'profile'}",
            f"--screenshot={shot}",
            "--window-size=1200,2400",
            "--enable-logging=stderr",
            (run / report.REPORT_NAME).as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert ":CONSOLE(" not in proc.stderr, proc.stderr  # the page logs nothing: no script, no failed load
    pixels = imread(shot)
    assert len(np.unique(pixels.reshape(-1, pixels.shape[-1]), axis=0)) > 1


@pytest.mark.slow
def test_bittle_single_cell_report_compares_with_the_real_bittle_and_says_how_to_replay(tmp_path, capsys):
    run = tmp_path / "bittle"
    sweep(run, *BITTLE, "seeds=1", *TINY[3:])
    text = page(run, capsys)
    assert_self_contained(text)
    assert "left out: a single cell (grid=none)" in section(text, "grid")
    bittle = section(text, "bittle")
    assert f"python -m bittle replay {run.resolve() / 'best.yaml'} --port" in bittle
    assert "the predicted frame pace per board needs best.yaml" in bittle
    assert "of 0.68 BL/s, the paper&#x27;s trot on the real Bittle" in section(text, "best")
    from analysis.best import main as best_main

    assert best_main([str(run)]) == 0
    capsys.readouterr()
    paced = section(page(run, capsys), "bittle")  # the replay's own dry run, its numbers as it prints them
    assert re.search(r"NyBoard: sustains about [\d.]+ Hz of the planned 50 Hz", paced), paced
    assert re.search(r"BiBoard: sustains about [\d.]+ Hz of the planned 50 Hz", paced), paced


@pytest.mark.parametrize(
    "bad",
    [
        '<img src="https://example.org/a.png">',
        "<script>alert(1)</script>",
        '<link rel="stylesheet" href="s.css">',
        f'<img src="data:image/png;base64,{base64.b64encode(b"GIF89a").decode()}">',
    ],
)
def test_the_self_contained_check_can_fail(bad):
    """The check the report tests rely on catches a fetch, a script, a linked stylesheet, an image that lies."""
    with pytest.raises(AssertionError):
        assert_self_contained(f"<html><body>{bad}</body></html>")
