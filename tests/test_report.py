"""One page per run (analysis/report.py): every section of a grid, a search and a robustness run, images that
decode, no network or script, and bad input refused in one line with nothing written."""

from __future__ import annotations

import base64
import os
import re
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
import yaml
from omegaconf import OmegaConf
from support import ANY_MOTORS, BITTLE, TINY, sweep

from analysis import report, robust
from analysis.best import best_config
from analysis.best import main as best_main
from analysis.feasibility import num
from analysis.run import Run
from sweep import compose_config
from sweep.cli import run_sweep
from sweep.config.identity import HARNESS_VERSION
from sweep.run.store import load_results, run_lock
from sweep.run.summary import format_summary

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
GIF_SIGNATURE = b"GIF8"
URI = re.compile(r'src="data:(image/[a-z]+);base64,([A-Za-z0-9+/=]+)"')
CHROMIUM = Path("/usr/bin/chromium")
MINI_SUITE = {"robot": "laikago", "seeds": 1, "conditions": {"nominal": {}, "heavy": {"perturb.added_mass_frac": 0.5}}}
"""Two conditions of one seed: the table and figure of a suite in seconds."""
GRID_ARGS = tuple(a for a in TINY if a not in ANY_MOTORS)
"""The grid of ``grid_run``: TINY judged against the Laikago's envelope."""


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory) -> Path:
    """2 cells x 2 seeds of 0.5 s trials, through the command line (so that Hydra records the overrides), on the
    paper's Laikago model judged against Unitree's envelope: no cell is feasible."""
    run = tmp_path_factory.mktemp("report") / "grid"
    sweep(run, *GRID_ARGS)
    return run


@pytest.fixture(scope="module")
def judged_run(tmp_path_factory) -> Path:
    """The same grid judged with no envelope limit (support.ANY_MOTORS): it has a best cell to suite and render."""
    run = tmp_path_factory.mktemp("report") / "judged"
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
    assert len(images(grid)) == 5  # speed, survival, cost of transport, |yaw|, outside the envelope
    for heading in ("speed (BL/s)", "survival", "cost of transport", "|yaw|", "outside the robot&#x27;s envelope"):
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


@pytest.mark.slow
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
def test_robustness_report_shows_the_suites_table_and_figure(judged_run, tmp_path, capsys):
    run = copy_run(judged_run, tmp_path / "robust-run")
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


def test_a_robust_csv_cut_short_is_not_read_as_passing(grid_run, tmp_path, capsys):
    run = copy_run(grid_run, tmp_path / "cut-robust")
    suite = run / "robust" / "mini-00000000"
    suite.mkdir(parents=True)
    full = "condition,survival,up_feasible,speed_bls,speed_retained,seeds,meets\n"
    full += "nominal,1.0,1.0,0.5,1.0,1,True\nheavy,0.0,0.0,0.1,0.2,1,False\n"
    (suite / robust.CSV_NAME).write_text(full[: full.rindex(",False")])  # the last row lost its verdict
    part = section(page(run, capsys), "robust")
    assert "robust.csv cannot be read" in part and "meets" in part  # refused, naming the column
    assert "2 of 2 conditions keep" not in part and "1 of 2 conditions keep" not in part
    (suite / robust.CSV_NAME).write_text(full.replace("False", "maybe"))  # not a boolean: refused the same
    assert "robust.csv cannot be read" in section(page(run, capsys), "robust")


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


def set_feasible(run: Path, feasible) -> None:
    """Rewrite the run's ``feasible`` column to ``feasible(table)`` (a list of bools), the cause to match."""

    def change(t: pa.Table) -> pa.Table:
        ok = feasible(t)
        t = t.set_column(t.schema.get_field_index("feasible"), "feasible", pa.array(ok, pa.bool_()))
        causes = ["" if f else "envelope" for f in ok]
        return t.set_column(t.schema.get_field_index("infeasible_cause"), "infeasible_cause", pa.array(causes))

    rewrite_results(run, change)


def test_a_run_with_no_feasible_cell_keeps_the_papers_figures_and_says_what_a_real_laikago_would_need(grid_run, capsys):
    """The paper's model (urdf, 100 N*m) crosses Unitree's 40 N*m: the card names its best anyway, flagged."""
    df = load_results(grid_run)
    assert not df["feasible"].any() and set(df["infeasible_cause"]) == {"envelope"}
    text = page(grid_run, capsys)
    grid = section(text, "grid")
    assert "no cell of this run is feasible on the laikago&#x27;s real envelope" in grid and "urdf" in grid
    best = section(text, "best")
    assert "of 1.94 BL/s" in best  # the paper's figure is still there
    assert "<th>feasible</th><td>no, first limit crossed: envelope 2 (seeds)" in best
    stance = float(re.search(r"cpg\.omega_stance=([0-9.]+)", best).group(1))
    cell = df[df["cpg.omega_stance"] == stance]
    knee = cell["torque_peak_nm_knee"].max()
    assert "<th>needs: torque peak</th><td>" in best and f"knee {num(knee)} (envelope 40)" in best
    assert f"{num(cell['joint_speed_peak_rad_s'].max())} rad/s" in best and "hip 12.794" in best
    assert f"mean {num(cell['power_mean_w'].mean())} W" in best
    assert f"{cell['envelope_exceeded_share'].mean():.1%} of joint samples" in best and "allowed: 0.5%" in best
    assert "<th>excluded</th><td>2 of 2 cells (a cell may fail several limits) — " in best
    assert "infeasible on the robot&#x27;s envelope (envelope): 2 cells" in best
    assert "<th>stable and feasible cells</th><td>0 of 2</td>" in best


def test_a_feasible_best_card_says_so_and_counts_the_infeasible_cells_it_excluded(grid_run, tmp_path, capsys):
    run = copy_run(grid_run, tmp_path / "feasible")
    df = load_results(run)
    chosen = report.best_choice(report.load_checked(run)[0]).choice.cell_key
    set_feasible(run, lambda t: [k == chosen for k in t.column("cell_key").to_pylist()])
    text = page(run, capsys)
    best = section(text, "best")
    speed = df.loc[df["cell_key"] == chosen, "speed_bls"].mean()
    assert f"{speed:.3f} BL/s" in best
    assert "<th>feasible</th><td>yes: every seed inside the laikago&#x27;s real envelope" in best
    assert "<th>torque peak</th>" in best and "needs:" not in best
    assert "<th>excluded</th><td>1 of 2 cells" in best
    assert "infeasible on the robot&#x27;s envelope (envelope): 1 cell<" in best
    assert "no cell of this run is feasible" not in section(text, "grid")


def test_a_best_yaml_of_another_cell_is_named_stale_never_offered_to_rerun(grid_run, tmp_path, capsys):
    """After a resume the card showed the new best and its rerun line the old best.yaml."""
    run = copy_run(grid_run, tmp_path / "stale")
    loaded = report.load_checked(run)[0]
    chosen = report.best_choice(loaded).choice.cell_key
    other = loaded.results.loc[loaded.results["cell_key"] != chosen].iloc[0]
    stale = best_config(loaded.config, {k: other[k].item() for k in loaded.axis_keys})
    (run / "best.yaml").write_text(OmegaConf.to_yaml(stale))  # best.yaml of the other cell, as before a resume
    best = section(page(run, capsys), "best")
    assert "--config-name best" not in best and "rewrites best.yaml" in best
    summary = run_sweep(compose_config([*GRID_ARGS, f"resume={run}"]), run, say=lambda m: None)
    assert summary["trials_run"] == 0  # the run is complete: its summary names the stale file
    assert f"best.yaml  {run / 'best.yaml'} holds another cell than this run's best" in format_summary(summary)


def test_a_partial_run_says_how_many_planned_trials_are_in_and_whether_it_is_being_written(grid_run, tmp_path, capsys):
    """An interrupted 2-cell x 2-seed run read as complete: "mean of 1 seed(s) (2 of 2 cells stable)"."""
    run = copy_run(grid_run, tmp_path / "partial")
    rewrite_results(run, lambda t: t.filter(pc.equal(t.column("seed_index"), 0)))  # one seed of each cell in
    set_feasible(run, lambda t: [True] * t.num_rows)
    assert best_main([str(run)]) == 0
    out = capsys.readouterr().out
    assert "partial    2 of 4 planned trials are in (2 cells x 2 seeds in config.yaml)" in out
    assert "mean of 1 of 2 planned seed(s)" in out
    text = page(run, capsys)
    assert "partial: 2 of 4 planned trials are in" in section(text, "best")
    assert "mean of 1 of 2 planned" in section(text, "best")
    with run_lock(run):  # a sweep writing the run
        assert best_main([str(run)]) == 0
        assert f"a sweep (pid {os.getpid()}) is still writing this run" in capsys.readouterr().out
    whole = copy_run(grid_run, tmp_path / "whole")
    set_feasible(whole, lambda t: [True] * t.num_rows)
    assert best_main([str(whole)]) == 0
    assert "planned" not in capsys.readouterr().out  # a complete run says nothing of it


def test_two_trials_of_one_cell_and_seed_index_are_refused_not_averaged(grid_run, tmp_path, capsys):
    """A skill file edited before a resume (by a harness that did not refuse it) left 4 seeds in a 2-seed cell."""
    run = copy_run(grid_run, tmp_path / "mixed")

    def twice(t: pa.Table) -> pa.Table:
        extra = t.slice(0, 1)
        i = t.schema.get_field_index("trial_key")
        return pa.concat_tables([t, extra.set_column(i, t.field(i), pa.array(["0123456789abcdef"]))])

    rewrite_results(run, twice)
    assert re.search(r"holds 3 trials of 2 seed indices \(seed index \d twice", refused(run, capsys))
    assert best_main([str(run)]) == 1 and "run it again into a new directory" in capsys.readouterr().err


def test_a_damaged_results_file_is_named_skipped_and_said_in_the_report(grid_run, tmp_path, capsys):
    run = copy_run(grid_run, tmp_path / "damaged")
    (run / "results" / "part-damaged.parquet").write_bytes(b"not parquet")
    assert report.main([str(run)]) == 0
    assert "warning: skipped" in capsys.readouterr().err
    header = section((run / report.REPORT_NAME).read_text(), "header")
    assert "skipped results file <code>part-damaged.parquet</code>" in header and "4 in 2 cells" in header


@pytest.mark.slow
def test_render_makes_and_embeds_the_best_cells_plots_and_gif(judged_run, tmp_path, capsys):
    run = copy_run(judged_run, tmp_path / "render")
    text = page(run, capsys, "--render")
    assert_self_contained(text)
    best = section(text, "best")
    best = section(text, "best")
    kinds = [mime for mime, _ in images(best)]
    assert kinds.count("image/png") == 4 and kinds.count("image/gif") == 1  # footfall, path, joints, limit cycle
    assert (run / "best_footfall.png").is_file() and (run / "best.gif").is_file()


@pytest.mark.slow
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
    trial = section(text, "grid")
    assert "a single cell (grid=none): its trial of seed index 0" in trial and "(as stored)" in trial
    assert len(images(trial)) == 4  # path, footfalls, joint angles, the streamed CPG's limit cycle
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


def _bittle_run(path: Path, *overrides: str) -> Run:
    """A Bittle run's identity as the report reads it (its config and one row), with no trial behind it."""
    from omegaconf import OmegaConf

    from sweep import compose_config

    cfg = OmegaConf.create(OmegaConf.to_container(compose_config([*BITTLE, *overrides]), resolve=False))
    return Run(path, cfg, pd.DataFrame([{"robot": "bittle", "controller": "cpg"}]), [])


@pytest.mark.parametrize("overrides", [("robot.delivery=skill",), ("controller=skill", "controller.skill=trF")])
def test_a_skill_runs_bittle_section_gives_the_skill_commands(tmp_path, overrides):
    """A run played on the board: its replay uploads a skill, so the section offers the skill's dry run (a C array),
    export, the virtual Bittle and --as-skill, never the stream's frames.txt or its pace."""
    body = report.bittle_section(_bittle_run(tmp_path, *overrides)).body
    assert "as a skill the board plays" in body
    for command in (
        "--as-skill --dry-run skill.h",
        "python -m bittle export",
        "python -m bittle.virtual",
        "--as-skill --port",
    ):
        assert command in body, command
    assert "frames.txt" not in body and "frame pace" not in body
    assert "the predicted gait cycle per board needs best.yaml" in body


def test_a_stream_runs_bittle_section_streams_and_names_the_virtual_bittle(tmp_path):
    body = report.bittle_section(_bittle_run(tmp_path)).body
    assert "streamed as L frames" in body and "--dry-run frames.txt" in body and "python -m bittle.virtual" in body
    assert "--as-skill" not in body


@pytest.mark.slow
def test_a_skill_runs_report_shows_what_the_board_plays(tmp_path, capsys):
    run = tmp_path / "skill"
    sweep(run, *BITTLE, "robot.delivery=skill", "seeds=1", *TINY[3:])
    from analysis.best import main as best_main

    assert best_main([str(run)]) == 0
    capsys.readouterr()
    bittle = section(page(run, capsys), "bittle")
    assert "predicted cycle on the biboard" in bittle and "K message" in bittle, bittle
    assert "left out" not in bittle


@pytest.mark.slow
def test_a_single_cell_report_draws_that_trials_own_figures(tmp_path):
    """No grid to draw: the report shows the cell's own trial instead (path, footfalls, joint angles, limit cycle),
    rerun from the run's config and seed and equal to the stored row."""
    from omegaconf import OmegaConf

    from sweep import compose_config, run_trial
    from sweep.config.identity import trial_seed
    from sweep.trial.spec import trial_config

    cfg = compose_config(["grid=none", "trial.settle_s=0.1", "trial.duration_s=0.3"])
    seed = trial_seed(trial_config(cfg), 0)
    row = run_trial(cfg, seed)
    stored = pd.DataFrame([{**row, "seed": seed, "seed_index": 0, "robot": "laikago", "controller": "cpg"}])
    run = Run(tmp_path, OmegaConf.create(OmegaConf.to_container(cfg)), stored, [])
    body = report.grid_section(run).body
    walked = f"its trial of seed index 0 (seed {seed}), rerun with its time series, walked {row['distance_m']:.3f} m"
    assert walked in body
    assert "(as stored)" in body
    shown = images(body)
    assert len(shown) == 4 and all(mime == "image/png" for mime, _ in shown)  # a CPG: its limit cycle too
    assert list(tmp_path.iterdir()) == []  # nothing written into the run


def test_preformatted_lines_wrap_between_words():
    """A command in the report wraps at a space, and breaks a word (a long path) only where it has no space."""
    pre = re.search(r"(?:^|[}\s])pre\{([^}]*)\}", report.CSS).group(1)
    assert "white-space:pre-wrap" in pre and "overflow-wrap:anywhere" in pre and "break-all" not in report.CSS
