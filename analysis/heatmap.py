"""The paper's Figure 6 for a run: a metric over omega_stance x omega_swing, falls crossed out, infeasible hatched.

``python -m analysis.heatmap [RUN] [--metric distance_m]`` (``make heatmap [RUN=...]``) writes, per gait,
``heatmap_<gait>_<metric>.png`` and the table behind it as ``.csv`` into the run directory and prints the paths.
Extra grid axes (e.g. mapping gains) become a grid of small heatmaps on one colour scale. A cell a seed of which
is not ``feasible`` on the robot's real envelope (:mod:`analysis.feasibility`) keeps its colour and number, hatched
and outlined; any numeric column is a ``--metric`` (``envelope_exceeded_share``, ``torque_peak_nm_knee``...).
:func:`heatmap_table` computes, :func:`draw_heatmap` draws.
"""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import patheffects
from matplotlib.collections import PatchCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from .feasibility import cell_feasibility
from .figures import headless_pyplot
from .run import DEFAULT_RUN, Run, RunError, load_run, write_and_report

X_AXIS = "cpg.omega_swing"
Y_AXIS = "cpg.omega_stance"
FIXED_IN_TITLE = (
    "cpg.alpha",
    "cpg.beta",
    "cpg.b",
    "cpg.gamma",
    "cpg.mu",
    "cpg.omega_scale",
    "mapping.hip_base",
    "mapping.hip_range",
    "mapping.knee_base",
    "mapping.knee_range",
)
UNITS = {
    "distance_m": "m",
    "speed_mps": "m/s",
    "speed_bls": "BL/s",
    "lateral_m": "m",
    "cost_of_transport": "",
    "envelope_exceeded_share": "",
    "torque_peak_nm_knee": "N·m",
    "torque_peak_nm_hip": "N·m",
    "torque_peak_nm_abduction": "N·m",
    "joint_speed_peak_rad_s": "rad/s",
    "power_mean_w": "W",
    "power_peak_w": "W",
    "friction_cone_share": "",
    "flight_share": "",
}
FALL_MARK_OFFSET = (0.36, -0.34)
"""Where a cell's fall mark sits, in cells from its centre (origin lower: -y is down): the corner its numbers leave."""
INFEASIBLE_STYLE = {"fill": False, "hatch": "///", "edgecolor": "darkorange", "linewidth": 1.6}
"""How a cell that is not feasible on the robot's envelope is drawn: over its colour, under its numbers."""


def plane_axes(axis_keys: list[str]) -> tuple[str | None, str | None, list[str]]:
    """(y, x, facets): the paper's omega axes when swept, else the first two axes; the rest become facets."""
    keys = list(axis_keys)
    if Y_AXIS in keys and X_AXIS in keys:
        y, x = Y_AXIS, X_AXIS
    else:
        y = keys[0] if keys else None
        x = keys[1] if len(keys) > 1 else None
    return y, x, [k for k in keys if k not in (x, y)]


def heatmap_table(df: pd.DataFrame, metric: str, axis_keys: list[str]) -> pd.DataFrame:
    """One row per gait and cell: mean of ``metric`` over seeds, seeds, falls, errors, survival, all_fell, and
    ``feasible`` (every seed), ``feasible_seeds``, ``infeasible_cause`` (:func:`analysis.feasibility.cell_feasibility`).

    The mean is over every seed that produced the metric (a fallen trial counts with what it did before it
    fell; an errored trial has no value). Cells where every seed fell, or that are not feasible, are kept.
    """
    if metric not in df.columns:
        raise RunError(f"--metric must be a column of the results, got {metric!r}")
    if not pd.api.types.is_numeric_dtype(df[metric]):
        numeric = ", ".join(c for c in UNITS)
        raise RunError(
            f"--metric must be a numeric column of the results (e.g. {numeric}), got {metric!r}, "
            f"a column of {df[metric].dtype} values"
        )
    keys = ["gait", *axis_keys]
    d = df.assign(_error=df["status"] == "error", _fell=df["status"] == "fell")
    g = d.groupby(keys, dropna=False, sort=True)
    out = g.agg(
        mean=(metric, "mean"),
        std=(metric, "std"),
        seeds=("trial_key", "count"),
        fell=("_fell", "sum"),
        errors=("_error", "sum"),
    ).reset_index()
    out["up"] = out["seeds"] - out["fell"] - out["errors"]
    out["survival"] = out["up"].astype(str) + "/" + out["seeds"].astype(str)
    out["all_fell"] = out["fell"] == out["seeds"]
    feasibility = cell_feasibility(df, keys).reset_index()
    out = out.merge(feasibility, on=keys, how="left", validate="one_to_one")
    out.insert(len(keys), "metric", metric)
    return out


ANNOTATED_CELLS = 400
"""A panel of more cells than this (20 x 20) is drawn without its numbers and at a fixed size: thousands of cells
of text are slow to draw and cannot be read; the CSV beside the figure holds every number."""
DENSE_PANEL_IN = 9.0  # inches, the longer side of a dense panel
MAX_TICKS = 20


def draw_heatmap(table: pd.DataFrame, gait: str, axis_keys: list[str], title: str):
    """Figure 6 for one gait: colour = mean metric, value in each cell, a red cross in its corner where a seed fell,
    hatched and outlined where a seed is not feasible on the robot's envelope; a legend for the two marks it uses."""
    plt = headless_pyplot()
    t = table[table["gait"] == gait]
    y, x, facets = plane_axes(axis_keys)
    combos = list(itertools.product(*(sorted(t[f].unique()) for f in facets))) if facets else [()]
    ncols = math.ceil(math.sqrt(len(combos)))
    nrows = math.ceil(len(combos) / ncols)
    xs = sorted(t[x].unique()) if x else [None]
    ys = sorted(t[y].unique()) if y else [None]
    dense = len(xs) * len(ys) > ANNOTATED_CELLS
    cell_w, cell_h = (DENSE_PANEL_IN / max(len(xs), len(ys)),) * 2 if dense else (0.75, 0.6)
    size = (1.0 + cell_w * len(xs) * ncols + 1.2, 1.2 + cell_h * len(ys) * nrows + 1.0)
    fig, axes = plt.subplots(nrows, ncols, figsize=size, squeeze=False, layout="constrained")
    scale = _colour_scale(t["mean"], plt.get_cmap("Blues").with_extremes(bad="lightgrey"))
    image = None
    metric = t["metric"].iloc[0] if len(t) else ""
    for ax, combo in zip(axes.flat, combos, strict=False):
        sel = t
        for f, v in zip(facets, combo, strict=True):
            sel = sel[sel[f] == v]
        image = _draw_panel(ax, sel, (y, ys), (x, xs), scale, annotate=not dense)
        if facets:
            ax.set_title(_facet_title(facets, combo), fontsize=8)
    for ax in list(axes.flat)[len(combos) :]:
        ax.axis("off")
    if len(combos) > 1:  # small multiples: one label per axis for the figure, none to run into the next title
        for ax in axes.flat:
            ax.set_xlabel("")
            ax.set_ylabel("")
        fig.supxlabel(x.split(".")[-1] if x else "", fontsize=9)
        fig.supylabel(y.split(".")[-1] if y else "", fontsize=9)
    if image is not None:
        unit = UNITS.get(metric, "")
        fig.colorbar(image, ax=axes, shrink=0.8, label=f"mean {metric}" + (f" ({unit})" if unit else ""))
    fig.suptitle(title, fontsize=8)
    marks = _legend_marks(t)
    if marks:
        fig.legend(handles=marks, loc="outside lower center", ncols=len(marks), fontsize=7, frameon=False)
    return fig


def _legend_marks(t: pd.DataFrame) -> list:
    """The legend's entries for the marks the table's cells carry: a fall, not feasible."""
    marks = []
    if (t["fell"] > 0).any():
        marks.append(Line2D([], [], marker="x", color="red", ls="", markersize=7, label="a seed fell"))
    if "feasible" in t and (~t["feasible"].astype(bool)).any():
        style = {k: v for k, v in INFEASIBLE_STYLE.items() if k != "fill"}
        marks.append(Patch(facecolor="none", **style, label="infeasible on the robot's envelope (a seed is)"))
    return marks


def _colour_scale(means: pd.Series, cmap) -> dict:
    """One colour scale for every panel: the finite means' range (widened if it is a single value)."""
    finite = means[np.isfinite(means)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    if vmin == vmax:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    return {"cmap": cmap, "vmin": vmin, "vmax": vmax}


def _tick(value) -> str:
    """An axis value as a tick label: numbers in short form, names (a skill, a gait) as they are."""
    if value is None:
        return ""
    return f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def _draw_panel(ax, sel: pd.DataFrame, y_axis: tuple, x_axis: tuple, scale: dict, annotate: bool = True):
    """One panel: the cells of ``sel`` on the (key, values) axes, annotated (or, not ``annotate``, with a small red
    cross where a seed fell and no numbers); the image (for the colour bar)."""
    (y, ys), (x, xs) = y_axis, x_axis
    grid = np.full((len(ys), len(xs)), np.nan)
    mid = (scale["vmin"] + scale["vmax"]) / 2
    row_of = {v: i for i, v in enumerate(ys)}
    col_of = {v: j for j, v in enumerate(xs)}
    ii = sel[y].map(row_of).to_numpy() if y else np.zeros(len(sel), dtype=int)
    jj = sel[x].map(col_of).to_numpy() if x else np.zeros(len(sel), dtype=int)
    grid[ii, jj] = sel["mean"].to_numpy()
    if "feasible" in sel:
        bad = ~sel["feasible"].to_numpy(dtype=bool)
        if bad.any():  # one collection, not a patch per cell: a dense panel has thousands
            cells = [Rectangle((j - 0.5, i - 0.5), 1, 1) for i, j in zip(ii[bad], jj[bad], strict=True)]
            style = _infeasible_style(annotate)
            style = {"facecolor": "none", **{k: v for k, v in style.items() if k != "fill"}}
            ax.add_collection(PatchCollection(cells, zorder=2, gid="infeasible", **style))
    if annotate:
        for i, j, (_, row) in zip(ii, jj, sel.iterrows(), strict=True):
            _annotate_cell(ax, i, j, row, mid)
    else:
        fell = (sel["fell"] > 0).to_numpy()
        ax.scatter(jj[fell], ii[fell], marker="x", color="red", s=6, linewidths=0.6, alpha=0.7, zorder=2)
    image = ax.imshow(grid, origin="lower", aspect="auto", zorder=1, **scale)
    every_x, every_y = (max(1, math.ceil(len(v) / MAX_TICKS)) for v in (xs, ys))
    ax.set_xticks(range(0, len(xs), every_x), [_tick(v) for v in xs[::every_x]])
    ax.set_yticks(range(0, len(ys), every_y), [_tick(v) for v in ys[::every_y]])
    ax.set_xlabel(x.split(".")[-1] if x else "")
    ax.set_ylabel(y.split(".")[-1] if y else "")
    return image


def _infeasible_style(annotate: bool) -> dict:
    """The hatch and outline of an infeasible cell; thinner on a dense panel, whose cells are small."""
    return INFEASIBLE_STYLE if annotate else {**INFEASIBLE_STYLE, "linewidth": 0.6, "hatch": "//"}


def _format(metric: str, value: float) -> str:
    """A cell's number: shares in per cent, large values (N*m, W) without decimals, the rest to two decimals."""
    if metric.endswith("_share"):
        return f"{value:.1%}"
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.2f}"


def _annotate_cell(ax, i: int, j: int, row: pd.Series, mid: float) -> None:
    """The cell's mean (``err`` if every seed errored), ``up k/n`` with several seeds, a red cross if one fell."""
    color = "white" if np.isfinite(row["mean"]) and row["mean"] > mid else "black"
    text = "err" if row["errors"] == row["seeds"] else _format(str(row["metric"]), row["mean"])
    if row["fell"] > 0:  # in the cell's lower right corner, clear of the numbers
        dx, dy = FALL_MARK_OFFSET
        ax.plot(j + dx, i + dy, marker="x", color="red", markersize=7, markeredgewidth=1.5, zorder=2, gid="fell")
    outline = [patheffects.withStroke(linewidth=2, foreground="white" if color == "black" else "black")]
    style = {"ha": "center", "va": "center", "color": color, "zorder": 3, "path_effects": outline}
    ax.text(j, i - (0.15 if row["seeds"] > 1 else 0), text, fontsize=8, **style)
    if row["seeds"] > 1:
        ax.text(j, i + 0.27, f"up {row['survival']}", fontsize=7, **style)


def _facet_title(facets: list[str], combo: tuple) -> str:
    return ", ".join(
        f"{f.split('.')[-1]}={v:g}" if isinstance(v, float) else f"{f.split('.')[-1]}={v}"
        for f, v in zip(facets, combo, strict=True)
    )


def gait_label(run: Run, gait: str) -> str:
    """What the run's cells play: the CPG's gait, or Petoi's skill (controller=skill reads no gait group)."""
    df = run.results
    if str(df.iloc[0]["controller"]) != "skill" or "controller.skill" not in df.columns:
        return gait
    if "controller.skill" in run.axis_keys:
        return "Petoi's skills"
    return f"Petoi's {df.iloc[0]['controller.skill']}"


def fixed_keys(run: Run) -> list[str]:
    """The fixed parameters the title names: the CPG's and the mapping's, for the controllers that read them."""
    df = run.results
    if str(df.iloc[0]["controller"]) == "skill":  # a table of frames: no oscillator, no mapping
        return []
    return [k for k in FIXED_IN_TITLE if k in df.columns and k not in run.axis_keys]


def title_for(run: Run, gait: str, metric: str) -> str:
    df = run.results
    first = df.iloc[0]
    fixed = ", ".join(f"{k.split('.')[-1]}={first[k]:.3g}" for k in fixed_keys(run))
    seeds = int(df.groupby("cell_key")["trial_key"].count().max())
    return (
        f"{gait_label(run, gait)} on {first['robot']}, controller {first['controller']}: mean {metric} over {seeds} "
        f"seed(s), {first['trial.duration_s']:g} s trials; red x = a seed fell, 'up k/n' = seeds that stayed up, "
        f"hatched = infeasible on the robot's envelope ({first.get('robot.motor.name', 'its')} motor model)\n"
        f"BL = {first['robot.body_length.definition']} = {first['body_length_m']:.3f} m"
        + (f"\n{fixed}" if fixed else "")
    )


def write_heatmaps(run: Run, metric: str = "distance_m") -> list[Path]:
    """Compute and draw the heatmap of every gait in the run; write PNG and CSV; return their paths."""
    if run.config.grid.get("name") == "search":  # its points are not on a grid: one panel per value of each key
        raise RunError(f"{run.path} is a search run, whose points lie on no grid: make optimize-report draws them")
    table = heatmap_table(run.results, metric, run.axis_keys)
    plt = headless_pyplot()
    paths = []
    for gait in sorted(table["gait"].unique()):
        stem = run.path / f"heatmap_{gait}_{metric}"
        table[table["gait"] == gait].to_csv(stem.with_suffix(".csv"), index=False)
        fig = draw_heatmap(table, gait, run.axis_keys, title_for(run, gait, metric))
        fig.savefig(stem.with_suffix(".png"), dpi=130, bbox_inches="tight")
        plt.close(fig)
        paths += [stem.with_suffix(".png"), stem.with_suffix(".csv")]
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis.heatmap", description=__doc__.splitlines()[0])
    ap.add_argument("run", nargs="?", default=str(DEFAULT_RUN), help="run directory (default outputs/latest)")
    ap.add_argument("--metric", default="distance_m", help="results column to colour by (default distance_m)")
    args = ap.parse_args(argv)
    return write_and_report(lambda: write_heatmaps(load_run(args.run), args.metric), error_status=2)


if __name__ == "__main__":
    raise SystemExit(main())
