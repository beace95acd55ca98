"""Analysis: heatmap tables, best-cell selection, best.yaml round trip, plots and video files."""

import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest
from matplotlib.image import imread
from omegaconf import OmegaConf
from support import ANY_MOTORS, sweep

from analysis import best, heatmap, plots, video
from analysis.run import load_run
from sweep.config.compose import hydra_run_settings
from sweep.config.schema import StabilityConfig
from sweep.run.store import load_results

AXES = ["cpg.omega_stance", "cpg.omega_swing"]
LOOSE = StabilityConfig(lateral_max_frac=10, yaw_max_rad=3, roll_rms_max_rad=1, pitch_rms_max_rad=1)


def synthetic(rows):
    """Rows of (stance, swing, seed_index, status, distance, speed, lateral)."""
    out = []
    for ws, wsw, s, status, dist, speed, lateral in rows:
        out.append(
            {
                "trial_key": f"{ws}-{wsw}-{s}",
                "cell_key": f"{ws}-{wsw}",
                "gait": "trot",
                "cpg.omega_stance": ws,
                "cpg.omega_swing": wsw,
                "seed_index": s,
                "status": status,
                "fell": status == "fell",
                "distance_m": dist,
                "speed_bls": speed,
                "speed_mps": speed * 0.5,
                "lateral_m": lateral,
                "yaw_rad": 0.1,
                "roll_rms_rad": 0.05,
                "pitch_rms_rad": 0.05,
            }
        )
    return pd.DataFrame(out)


def test_heatmap_table_means_over_seeds_survival_and_all_fell_cells_kept():
    df = synthetic(
        [
            (2.0, 2.0, 0, "ok", 4.0, 1.0, 0.1),
            (2.0, 2.0, 1, "fell", 2.0, 0.5, 0.1),
            (2.0, 2.0, 2, "ok", 6.0, 1.5, 0.1),
            (3.0, 2.0, 0, "fell", 1.0, 0.2, 0.1),
            (3.0, 2.0, 1, "fell", 3.0, 0.4, 0.1),
            (3.0, 2.0, 2, "error", np.nan, np.nan, np.nan),
            (2.0, 3.0, 0, "fell", 0.5, 0.1, 0.1),
            (2.0, 3.0, 1, "fell", 1.5, 0.1, 0.1),
            (2.0, 3.0, 2, "fell", 1.0, 0.1, 0.1),
        ]
    )
    t = heatmap.heatmap_table(df, "distance_m", AXES).set_index(AXES)
    assert t.loc[(2.0, 2.0), "mean"] == pytest.approx(4.0)
    assert t.loc[(2.0, 2.0), "survival"] == "2/3"
    assert t.loc[(3.0, 2.0), "mean"] == pytest.approx(2.0)  # the errored seed has no value
    assert t.loc[(3.0, 2.0), "survival"] == "0/3" and t.loc[(3.0, 2.0), "errors"] == 1
    assert t.loc[(2.0, 3.0), "all_fell"] and t.loc[(2.0, 3.0), "mean"] == pytest.approx(1.0)
    assert len(t) == 3
    with pytest.raises(Exception, match="--metric must be a column"):
        heatmap.heatmap_table(df, "speed_furlongs", AXES)


def test_extra_axes_become_facets_on_a_shared_scale(tmp_path):
    df = synthetic([(2.0, 2.0, 0, "ok", 1.0, 1, 0), (2.0, 3.0, 0, "ok", 2.0, 1, 0)])
    df = pd.concat([df.assign(**{"mapping.hip_range": h}) for h in (0.2, 0.3)], ignore_index=True)
    df["distance_m"] = [1.0, 2.0, 3.0, 4.0]
    keys = [*AXES, "mapping.hip_range"]
    assert heatmap.plane_axes(keys) == ("cpg.omega_stance", "cpg.omega_swing", ["mapping.hip_range"])
    table = heatmap.heatmap_table(df, "distance_m", keys)
    fig = heatmap.draw_heatmap(table, "trot", keys, "t")
    images = [a.images[0] for a in fig.axes if a.images]
    assert len(images) == 2
    assert all(im.get_clim() == (1.0, 4.0) for im in images)


def test_best_respects_the_stability_limits_and_breaks_ties_deterministically():
    df = synthetic(
        [
            (2.0, 2.0, 0, "ok", 5, 2.0, 0.1),  # fast but drifts sideways: excluded by lateral_max_frac
            (2.0, 2.0, 1, "ok", 5, 2.0, 3.0),
            (3.0, 2.0, 0, "ok", 4, 1.5, 0.1),  # tie with the next cell
            (3.0, 2.0, 1, "ok", 4, 1.5, 0.1),
            (2.0, 3.0, 0, "ok", 4, 1.5, 0.1),
            (2.0, 3.0, 1, "ok", 4, 1.5, 0.1),
            (4.0, 4.0, 0, "ok", 9, 3.0, 0.1),  # fastest, but one seed fell
            (4.0, 4.0, 1, "fell", 2, 1.0, 0.1),
        ]
    )
    limits = StabilityConfig(lateral_max_frac=0.25, yaw_max_rad=0.5, roll_rms_max_rad=0.15, pitch_rms_max_rad=0.15)
    choice = best.select_best(df, AXES, limits)
    assert choice.values == {"cpg.omega_stance": 2.0, "cpg.omega_swing": 3.0}  # tie: smaller omega_stance first
    assert choice.speed_bls == pytest.approx(1.5)
    shuffled = df.sample(frac=1, random_state=3)
    assert best.select_best(shuffled, AXES, limits) == choice
    loose = StabilityConfig(lateral_max_frac=1.0, yaw_max_rad=0.5, roll_rms_max_rad=0.15, pitch_rms_max_rad=0.15)
    assert best.select_best(df, AXES, loose).values == {"cpg.omega_stance": 2.0, "cpg.omega_swing": 2.0}
    with pytest.raises(Exception, match="no stable cell"):
        best.select_best(df[df["cpg.omega_stance"] == 4.0], AXES, limits)


# ------------------------------------------------------------------------------------------- on a real run
@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    run = tmp_path_factory.mktemp("analysis") / "run"
    args = [
        *ANY_MOTORS,
        "grid.axes.cpg.omega_stance=[3.5,4.5]",
        "grid.axes.cpg.omega_swing=[3.0]",
        "seeds=2",
        "trial.duration_s=2",
        "progress=false",
    ]
    sweep(run, *args)
    return run


@pytest.mark.slow
def test_heatmap_command_writes_png_and_csv(run_dir, capsys):
    assert heatmap.main([str(run_dir), "--metric", "speed_bls"]) == 0
    out = capsys.readouterr().out
    png, csv = run_dir / "heatmap_trot_speed_bls.png", run_dir / "heatmap_trot_speed_bls.csv"
    assert str(png) in out and str(csv) in out
    img = imread(png)
    assert img.shape[0] > 200 and np.var(img[..., :3]) > 0.001
    assert len(pd.read_csv(csv)) == 2
    assert "controller cpg:" in heatmap.title_for(load_run(run_dir), "trot", "speed_bls")  # which controller ran


@pytest.mark.slow
def test_best_yaml_round_trips_to_the_same_trials_and_metrics(run_dir, tmp_path, capsys):
    assert best.main([str(run_dir), "--lateral-max-frac", "10", "--yaw-max", "3"]) == 0
    out = capsys.readouterr().out
    assert "1.94 BL/s" in out and "0.68 BL/s" in out and "BL/s =" in out and "BL         " in out
    assert "\ncontroller cpg\n" in out  # which controller ran (the open-loop CPG: no keys of its own)
    best_yaml = run_dir / "best.yaml"
    cfg = OmegaConf.load(best_yaml)
    assert cfg.grid.name == "none"
    assert OmegaConf.to_container(cfg, resolve=False)["hydra"]["run"]["dir"] == hydra_run_settings()["run"]["dir"]
    rerun = tmp_path / "rerun"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "sweep",
            "--config-dir",
            str(run_dir),
            "--config-name",
            "best",
            "progress=false",
            f"hydra.run.dir={rerun}",
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    original, again = load_results(run_dir), load_results(rerun)
    chosen = original[original["cpg.omega_stance"] == cfg.cpg.omega_stance]
    assert sorted(again["trial_key"]) == sorted(chosen["trial_key"])
    assert again["status"].isin(["ok", "fell"]).all()
    cols = ["trial_key", "distance_m", "speed_bls", "lateral_m", "energy_j", "status"]
    pd.testing.assert_frame_equal(
        again[cols].sort_values("trial_key").reset_index(drop=True),
        chosen[cols].sort_values("trial_key").reset_index(drop=True),
    )


@pytest.mark.slow
def test_no_stable_cell_is_a_clear_error_and_writes_nothing(run_dir, capsys):
    (run_dir / "best.yaml").unlink(missing_ok=True)
    assert best.main([str(run_dir), "--lateral-max-frac", "0.000001"]) == 1
    assert "no stable cell" in capsys.readouterr().err
    assert not (run_dir / "best.yaml").exists()


@pytest.mark.slow
def test_plots_and_video_are_files_of_the_right_size_and_not_blank(run_dir):
    best.write_best(load_run(run_dir), LOOSE)
    for path in plots.write_plots(run_dir, seconds=1.0):
        img = imread(path)
        assert img.shape[0] >= 300 and img.shape[1] >= 500, path
        assert np.var(img[..., :3]) > 0.001, path
    gif, mp4 = video.render_best(run_dir, duration_s=0.6, width=160, height=120, fps=20)
    for path in (gif, mp4):
        frames = iio.imread(path, index=None)
        assert frames.shape[1:3] == (120, 160), (path, frames.shape)
        assert len(frames) >= 5
        assert float(np.var(frames[..., :3])) > 1.0
        assert float(np.abs(frames[-1].astype(float) - frames[0].astype(float)).mean()) > 0.1  # the picture moves


def test_analysis_of_a_missing_run_says_so(tmp_path, capsys):
    assert heatmap.main([str(tmp_path / "nope")]) == 2
    assert "no run at" in capsys.readouterr().err


def test_a_dense_grid_is_drawn_without_numbers_at_a_bounded_size_with_its_falls():
    """Issue 23: a 100 x 100 grid drew 2 x 10^4 texts on a 77-inch figure (101 s, 4.4 GB); a panel of more than
    ANNOTATED_CELLS cells is drawn without them, its falls as one set of crosses, the CSV keeping the numbers."""
    side = 30
    values = [round(2.0 + 0.1 * i, 3) for i in range(side)]
    rows = [
        (a, b, 0, "fell" if (i + j) % 7 == 0 else "ok", 1.0 + a, 0.5, 0.1)
        for i, a in enumerate(values)
        for j, b in enumerate(values)
    ]
    table = heatmap.heatmap_table(synthetic(rows), "distance_m", AXES)
    fig = heatmap.draw_heatmap(table, "trot", AXES, "dense")
    ax = fig.axes[0]
    assert not ax.texts
    (crosses,) = ax.collections
    assert len(crosses.get_offsets()) == int(table["fell"].gt(0).sum()) > 0
    assert max(fig.get_size_inches()) < 15
    assert len(ax.get_xticks()) <= heatmap.MAX_TICKS
    small = heatmap.heatmap_table(synthetic(rows[:3]), "distance_m", AXES)  # a paper-sized grid keeps its numbers
    assert heatmap.draw_heatmap(small, "trot", AXES, "small").axes[0].texts


# ------------------------------------------------------------------------------------------- feasibility
def with_feasibility(df: pd.DataFrame, infeasible: dict) -> pd.DataFrame:
    """``df`` with the effort columns: ``infeasible`` maps a trial key to its cause, every other row feasible."""
    cause = df["trial_key"].map(infeasible).fillna("")
    return df.assign(
        feasible=cause == "",
        infeasible_cause=cause,
        envelope_exceeded_share=np.where(cause == "envelope", 0.17, 0.001),
        torque_peak_nm_knee=np.where(cause == "envelope", 100.0, 30.0),
    )


FOUR_CELLS = [
    (2.0, 2.0, 0, "ok", 4, 1.0, 0.1),
    (2.0, 2.0, 1, "fell", 2, 0.5, 0.1),
    (3.0, 2.0, 0, "ok", 5, 1.2, 0.1),
    (3.0, 2.0, 1, "ok", 5, 1.2, 0.1),
    (2.0, 3.0, 0, "ok", 6, 1.4, 0.1),
    (2.0, 3.0, 1, "ok", 6, 1.4, 0.1),
    (3.0, 3.0, 0, "fell", 1, 0.2, 0.1),
    (3.0, 3.0, 1, "fell", 1, 0.2, 0.1),
]


def test_heatmap_marks_infeasible_cells_with_their_numbers_kept_and_a_legend():
    df = with_feasibility(synthetic(FOUR_CELLS), {"3.0-2.0-0": "envelope", "3.0-3.0-1": "no_run"})
    t = heatmap.heatmap_table(df, "speed_bls", AXES).set_index(AXES)
    assert not t.loc[(3.0, 2.0), "feasible"] and t.loc[(3.0, 2.0), "feasible_seeds"] == 1  # one seed is enough
    assert t.loc[(3.0, 2.0), "infeasible_cause"] == "envelope 1" and t.loc[(3.0, 2.0), "mean"] == pytest.approx(1.2)
    assert t.loc[(2.0, 3.0), "feasible"] and t.loc[(2.0, 3.0), "infeasible_cause"] == ""
    fig = heatmap.draw_heatmap(t.reset_index(), "trot", AXES, "t")
    ax = fig.axes[0]
    (marks,) = [c for c in ax.collections if c.get_gid() == "infeasible"]
    corners = sorted(tuple(p.vertices.min(axis=0)) for p in marks.get_paths())
    assert corners == [(-0.5, 0.5), (0.5, 0.5)]  # row omega_stance=3 (index 1), both columns
    assert marks.get_hatch() and marks.get_zorder() < min(x.get_zorder() for x in ax.texts)
    texts = [x.get_text() for x in ax.texts]
    assert {"1.20", "0.20", "1.40", "0.75"} <= set(texts)  # hidden by nothing
    crosses = [line for line in ax.lines if line.get_marker() == "x"]
    assert len(crosses) == 2 and max(c.get_zorder() for c in crosses) < min(x.get_zorder() for x in ax.texts)
    labels = [x.get_text() for x in fig.legends[0].get_texts()]
    assert labels == ["a seed fell", "infeasible on the robot's envelope (a seed is)"]
    plain = heatmap.draw_heatmap(heatmap.heatmap_table(synthetic(FOUR_CELLS[2:6]), "speed_bls", AXES), "trot", AXES, "")
    assert not plain.legends and not plain.axes[0].collections  # no falls, rows that do not say: all feasible


def test_heatmap_colours_by_the_effort_columns(tmp_path):
    df = with_feasibility(synthetic(FOUR_CELLS), {"3.0-2.0-0": "envelope", "3.0-2.0-1": "envelope"})
    for metric in ("envelope_exceeded_share", "torque_peak_nm_knee", "feasible"):
        t = heatmap.heatmap_table(df, metric, AXES).set_index(AXES)
        assert np.isfinite(t["mean"]).all(), metric
    t = heatmap.heatmap_table(df, "envelope_exceeded_share", AXES)
    texts = [x.get_text() for x in heatmap.draw_heatmap(t, "trot", AXES, "").axes[0].texts]
    assert "17.0%" in texts and "0.1%" in texts  # a share in per cent, not 0.17 / 0.00
    t = heatmap.heatmap_table(df, "torque_peak_nm_knee", AXES)
    fig = heatmap.draw_heatmap(t, "trot", AXES, "")
    assert "100" in [x.get_text() for x in fig.axes[0].texts] and "N·m" in fig.axes[-1].get_ylabel()


def test_the_reports_best_is_the_fastest_feasible_stable_cell_and_counts_what_it_excluded():
    from analysis.feasibility import REASON, choose

    df = with_feasibility(synthetic(FOUR_CELLS), {"2.0-3.0-1": "envelope"})  # the fastest stable cell is not
    best = choose(df, AXES, LOOSE)
    assert best.feasible and best.choice.values == {"cpg.omega_stance": 3.0, "cpg.omega_swing": 2.0}
    assert best.choice.excluded == {"a seed fell or failed": 2, REASON.format(cause="envelope"): 1}
    assert best.choice.cells == 4 and best.choice.stable_cells == 1 and best.feasible_cells == 3
    assert best.choice.on_edge == AXES  # against the whole grid, not the feasible cells alone
    none = with_feasibility(synthetic(FOUR_CELLS), {k: "envelope" for k in synthetic(FOUR_CELLS)["trial_key"]})
    fallback = choose(none, AXES, LOOSE)  # the paper's model: the fastest stable cell, flagged
    assert not fallback.feasible and fallback.choice.values == {"cpg.omega_stance": 2.0, "cpg.omega_swing": 3.0}
    assert fallback.choice.stable_cells == 0 and fallback.feasible_cells == 0
    assert set(fallback.rows["trial_key"]) == {"2.0-3.0-0", "2.0-3.0-1"}
    assert choose(synthetic(FOUR_CELLS), AXES, LOOSE).feasible  # rows that do not say count as feasible


def test_a_named_axis_such_as_the_board_has_no_edge():
    """A board (or skill) axis has no order: its first and last names are not an edge the optimum may lie beyond."""
    from analysis.feasibility import choose

    df = synthetic(FOUR_CELLS)
    df["robot.board.name"] = df["cpg.omega_swing"].map({2.0: "biboard", 3.0: "nyboard"})
    axes = ["cpg.omega_stance", "robot.board.name"]
    best = choose(df, axes, LOOSE)
    assert best.choice.values == {"cpg.omega_stance": 2.0, "robot.board.name": "nyboard"}
    assert best.choice.on_edge == ["cpg.omega_stance"]


def _skill_run(axis_keys):
    """A controller=skill run's rows as the heatmap's title reads them: every group's columns, the CPG's too."""
    from analysis.run import Run
    from sweep.run.grid import Axis

    row = {
        "trial_key": "t0", "cell_key": "c0", "gait": "trot", "robot": "bittle", "controller": "skill",
        "controller.skill": "trF", "robot.board.name": "biboard", "trial.duration_s": 10.0, "body_length_m": 0.2,
        "robot.body_length.definition": "Bittle body box length", "robot.motor.name": "servo",
        **{k: 1.0 for k in heatmap.FIXED_IN_TITLE},
    }  # fmt: skip
    return Run(Path("."), OmegaConf.create({}), pd.DataFrame([row]), [Axis(k, ()) for k in axis_keys])


def test_a_skill_runs_heatmap_title_names_the_skill_not_the_cpg_it_does_not_read():
    title = heatmap.title_for(_skill_run(["robot.board.name"]), "trot", "distance_m")
    assert title.startswith("Petoi's trF on bittle, controller skill")
    for key in ("alpha", "mu", "hip_range", "knee_base", "trot"):
        assert key not in title, key
    assert heatmap.title_for(_skill_run(["controller.skill"]), "trot", "distance_m").startswith("Petoi's skills on")


def test_fall_marks_leave_the_heatmaps_numbers_readable():
    """A cell where a seed fell carries its red cross beside its numbers, never over them."""
    df = synthetic(FOUR_CELLS)
    table = heatmap.heatmap_table(df, "distance_m", AXES)
    fig = heatmap.draw_heatmap(table, "trot", AXES, "t")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    marks = [line.get_window_extent(renderer) for line in ax.lines if line.get_marker() == "x"]
    numbers = [t.get_window_extent(renderer) for t in ax.texts]
    assert len(marks) == 2 and len(numbers) == 8  # two cells with a fall; a mean and 'up k/n' in each of four
    assert not [(m, n) for m in marks for n in numbers if m.overlaps(n)]


def test_the_excluded_cells_are_counted_once_with_each_limits_share_beside():
    """The card's and make best's excluded line: the total of cells left out, then each limit's count, which may
    overlap (said so), in words that agree with the number (1 cell, 3 cells)."""
    from analysis.feasibility import excluded_text
    from sweep.run.selection import Choice

    def choice(excluded, cells=12, stable=8):
        return Choice("k", {}, 1.0, 1.0, 1.0, 3, stable_cells=stable, cells=cells, excluded=excluded, on_edge=[])

    one = excluded_text(choice({"lateral drift": 3, "servo saturation": 1}))
    assert one == "4 of 12 cells — lateral drift: 3 cells; servo saturation: 1 cell"
    overlap = excluded_text(choice({"lateral drift": 3, "servo saturation": 2}))
    assert overlap.startswith("4 of 12 cells (a cell may fail several limits) — ")
    assert excluded_text(choice({"a seed fell": 1}, cells=2, stable=1)) == "1 of 2 cells — a seed fell: 1 cell"
