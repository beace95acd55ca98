"""What a search run found and how fast: best-so-far against trials, the points it sampled, what mattered.

``python -m analysis.optimize_report [RUN] [--grid GRID_RUN] [--reference BLS]`` (``make optimize-report
[RUN=...] [ARGS="--grid outputs/<grid run>"]``) reads the study's journal (``<run>/search.journal``) and writes
into the run directory:

- ``search_progress.png``: against Optuna's trial number (from 0, as the CSV), every stable trial's told value
  and the best so far (stable points only; none is drawn if no point was stable, said on the figure), failed
  trials at what they measured, with the best stable cell of a grid run as a line (``--grid``, selected as
  ``make best`` does, or ``--reference``);
- ``search_points.png``: the sampled points over the two ω axes (the first two searched keys if the ω are not
  both searched; left out, said in one line, if one key is), coloured by trial number, failures crossed, on top
  of the grid's heatmap over the same keys (mean speed_bls, the best over its other axes) when ``--grid`` is given;
- ``search_importance.png``: Optuna's parameter importances (PED-ANOVA) of the study;
- ``search_trials.csv``: one row per trial: number, parameters, value (a failed trial's marks the failure),
  result, best so far (empty until a point is stable).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from sweep.config.errors import ConfigError, first_line
from sweep.config.schema import StabilityConfig
from sweep.run.search import load_study
from sweep.run.selection import NoStableCell, cell_summary, select_best

from .figures import headless_pyplot
from .heatmap import X_AXIS, Y_AXIS, plane_axes
from .run import DEFAULT_RUN, Run, RunError, load_run, write_and_report

TABLE_COLUMNS = ("number", "value", "speed_bls", "cost_of_transport", "result", "best_so_far")
"""The trials table's columns besides the searched keys."""


def trials_table(study) -> pd.DataFrame:
    """One row per finished trial, in order: number, parameters, told value, result, best so far (stable only)."""
    from optuna.trial import TrialState

    rows = []
    for t in study.get_trials(deepcopy=False):
        if t.state not in (TrialState.COMPLETE, TrialState.FAIL):
            continue
        r = t.user_attrs.get("result") or {}
        rows.append(
            {
                "number": t.number,
                **t.params,
                "value": t.value if t.value is not None else math.nan,
                "speed_bls": r.get("speed_bls"),
                "cost_of_transport": r.get("cost_of_transport"),
                "result": r.get("result", "failed"),
            }
        )
    df = pd.DataFrame(rows)
    if df.empty:
        raise RunError("the study has no finished trial yet")
    maximize = study.direction.name == "MAXIMIZE"
    stable = df["value"].where(df["result"] == "stable")
    df["best_so_far"] = (stable.cummax() if maximize else stable.cummin()).ffill()
    for col in ("speed_bls", "cost_of_transport"):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    return df


def grid_best(grid_run: Path) -> tuple[float, str]:
    """(speed BL/s, description) of the best stable cell of a grid run, as ``make best`` picks it."""
    run = load_run(grid_run)
    limits = StabilityConfig(**{k: float(v) for k, v in run.config.stability.items()})
    try:
        choice = select_best(run.results, run.axis_keys, limits)
    except NoStableCell as exc:
        raise RunError(f"--grid {grid_run}: {exc}") from None
    where = ", ".join(f"{k.split('.')[-1]}={v:g}" for k, v in choice.values.items())
    return choice.speed_bls, f"grid's best stable cell ({where}): {choice.speed_bls:.3f} BL/s"


TRIAL_AXIS = "trial number (Optuna's, from 0, as in search_trials.csv)"


def _best_row(df: pd.DataFrame, maximize: bool) -> pd.Series | None:
    """The best stable trial's row (the first of equals), or None if no point was stable."""
    stable = df[df["result"] == "stable"]
    if stable.empty:
        return None
    return stable.loc[stable["value"].idxmax() if maximize else stable["value"].idxmin()]


def no_stable_text(df: pd.DataFrame) -> str:
    """What a report says when no point was stable: how many trials failed, and why."""
    counts = df["result"].value_counts()
    why = "; ".join(f"{n} trial{'s' if n > 1 else ''}: {r}" for r, n in counts.items())
    return f"no stable point: all {len(df)} trials failed ({why}), so no best so far"


def draw_progress(df: pd.DataFrame, objective: str, reference: tuple[float, str] | None, title: str):
    """Stable trials' told values and the best so far against the trial number; a failed trial at what it measured
    (its told value only marks the failure), at the bottom edge if it measured nothing (an error)."""
    plt = headless_pyplot()
    from matplotlib.transforms import blended_transform_factory

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ok = df["result"] == "stable"
    if ok.any():
        ax.plot(df.loc[ok, "number"], df.loc[ok, "value"], "o", ms=4, color="tab:blue", alpha=0.6, label="stable")
    failed = df[~ok]
    measure = failed["speed_bls" if objective == "speed" else "cost_of_transport"]
    if ok.any() and objective == "speed":
        measure = measure.clip(upper=df.loc[ok, "value"].max())  # a point that fell fast is not drawn above the best
    seen = measure.notna()
    if seen.any():
        ax.plot(failed.loc[seen, "number"], measure[seen], "x", ms=5, color="tab:red", alpha=0.6, label="failed")
    if (~seen).any():
        edge = blended_transform_factory(ax.transData, ax.transAxes)
        ax.plot(
            failed.loc[~seen, "number"],
            np.full(int((~seen).sum()), 0.03),
            "v",
            ms=5,
            color="tab:red",
            alpha=0.6,
            transform=edge,
            label="failed, nothing measured (an error)",
        )
    if ok.any():
        ax.step(df["number"], df["best_so_far"], where="post", color="black", lw=1.5, label="best so far")
    else:
        ax.text(0.5, 0.5, no_stable_text(df), transform=ax.transAxes, ha="center", va="center", fontsize=8, wrap=True)
    if reference is not None:
        ax.axhline(reference[0], color="tab:green", ls="--", lw=1.2, label=reference[1])
        if objective == "speed":
            ax.axhline(0.95 * reference[0], color="tab:green", ls=":", lw=1.0, label="95 % of it")
    ax.set_xlabel(TRIAL_AXIS)
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.set_ylabel("mean speed (BL/s)" if objective == "speed" else "mean cost of transport")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return fig


def point_axes(space: list[str]) -> tuple[str, str] | None:
    """(x, y) of the points' figure: the two ω when both are searched, else the first two searched keys (as
    :func:`analysis.heatmap.plane_axes` picks a grid's plane); None if fewer than two keys are searched."""
    y, x, _ = plane_axes(space)
    return None if x is None or y is None else (x, y)


def grid_plane(grid_run: Path, x: str = X_AXIS, y: str = Y_AXIS) -> pd.DataFrame:
    """Mean speed_bls per (y, x) cell of a grid run: the best cell over its other axes."""
    run = load_run(grid_run)
    if x not in run.axis_keys or y not in run.axis_keys:
        raise RunError(f"--grid {grid_run}: its grid does not sweep {y} and {x}, the keys the points are drawn on")
    summary = cell_summary(run.results, run.axis_keys)
    return summary.groupby([y, x], as_index=False)["speed_bls"].max()


def draw_points(
    df: pd.DataFrame,
    plane: pd.DataFrame | None,
    title: str,
    axes: tuple[str, str] = (X_AXIS, Y_AXIS),
    maximize: bool = True,
):
    """The sampled points over the searched keys ``axes`` (x, y), numbered by trial, failures crossed, the best
    stable one starred; on the grid's heatmap over the same keys if ``plane`` is given."""
    plt = headless_pyplot()
    x_key, y_key = axes
    fig, ax = plt.subplots(figsize=(6.5, 5.2))
    if plane is not None:
        xs, ys = sorted(plane[x_key].unique()), sorted(plane[y_key].unique())
        grid = np.full((len(ys), len(xs)), np.nan)
        for _, r in plane.iterrows():
            grid[ys.index(r[y_key]), xs.index(r[x_key])] = r["speed_bls"]

        def edges(v: list[float]) -> np.ndarray:
            v = np.asarray(v, dtype=float)
            step = np.diff(v).min() if len(v) > 1 else 1.0
            return np.concatenate([v - step / 2, [v[-1] + step / 2]])

        mesh = ax.pcolormesh(edges(xs), edges(ys), grid, cmap="Blues", shading="flat", alpha=0.85)
        fig.colorbar(mesh, ax=ax, label="grid: mean speed_bls (best over its other axes)")
    ok = df["result"] == "stable"
    if ok.any():
        sc = ax.scatter(
            df.loc[ok, x_key], df.loc[ok, y_key], c=df.loc[ok, "number"], cmap="autumn", s=18, edgecolors="black"
        )
        fig.colorbar(sc, ax=ax, label=f"{TRIAL_AXIS.split(' (')[0]} (stable points)")
        best = _best_row(df, maximize)
        ax.scatter([best[x_key]], [best[y_key]], marker="*", s=220, color="gold", edgecolors="black", zorder=5)
    else:
        ax.text(0.5, 0.97, no_stable_text(df), transform=ax.transAxes, ha="center", va="top", fontsize=7, wrap=True)
    ax.scatter(df.loc[~ok, x_key], df.loc[~ok, y_key], marker="x", color="tab:red", s=18, label="failed")
    ax.legend(fontsize=7, loc="lower left")
    ax.set_xlabel(x_key.split(".")[-1])
    ax.set_ylabel(y_key.split(".")[-1])
    ax.set_title(title, fontsize=9)
    return fig


def draw_importance(study, title: str, any_stable: bool = True):
    """Optuna's parameter importances of the study (none if no point was stable: the failure markers' values
    would rank the keys by nothing measured); (figure, importances)."""
    import optuna

    plt = headless_pyplot()
    importances, why = {}, "no point was stable, so the values told are only failure markers"
    if any_stable:
        try:
            importances, why = optuna.importance.get_param_importances(study), ""
        except (RuntimeError, ValueError) as exc:  # too few trials, or none that differ
            why = first_line(exc)
    fig, ax = plt.subplots(figsize=(6.5, 0.6 + 0.45 * max(len(importances), 2)))
    if importances:
        names = list(importances)[::-1]
        ax.barh(names, [importances[n] for n in names], color="tab:blue")
        ax.set_xlabel("importance (PED-ANOVA, normalised)")
    else:
        ax.text(0.5, 0.5, f"no importances: {why}", ha="center", va="center", fontsize=8, wrap=True)
        ax.axis("off")
    ax.set_title(title, fontsize=9)
    return fig, importances


def study_title(run: Run, df: pd.DataFrame, identity: dict) -> str:
    """The figures' title: which search, on which robot and gait, how many trials of how many seeds."""
    first = run.results.iloc[0]
    return (
        f"search={identity.get('name')} on {first['robot']} ({first['gait']}): {len(df)} trials of "
        f"{identity.get('seeds')} seed(s), {first['trial.duration_s']:g} s each, "
        f"objective {identity.get('objective', 'speed')}"
    )


def write_report(
    run_dir: Path | str,
    grid_run: Path | str | None = None,
    reference: float | None = None,
    say: Callable[[str], None] = print,
) -> list[Path]:
    """Write the report's figures and table into the run directory; return their paths. ``say`` tells the user
    why a figure is left out (a study that searches one key has no plane of points)."""
    run = load_run(run_dir)
    try:
        study = load_study(run.path)
    except (FileNotFoundError, ConfigError) as exc:  # no journal, or one damaged inside
        raise RunError(str(exc)) from None
    df = trials_table(study)
    identity = study.user_attrs.get("identity", {})
    objective = identity.get("objective", "speed")
    space = list(identity.get("space") or [c for c in df.columns if c not in TABLE_COLUMNS])
    axes = point_axes(space)
    ref = None
    if grid_run is not None:
        ref = grid_best(Path(grid_run))
    elif reference is not None:
        ref = (float(reference), f"reference: {reference:.3f} BL/s")
    plane = grid_plane(Path(grid_run), *axes) if grid_run is not None and axes is not None else None
    title = study_title(run, df, identity)
    plt = headless_pyplot()
    figures = [("search_progress.png", draw_progress(df, objective, ref, title))]
    if axes is not None:
        maximize = study.direction.name == "MAXIMIZE"
        figures.append(("search_points.png", draw_points(df, plane, title, axes, maximize)))
    else:
        stale = run.path / "search_points.png"
        stale.unlink(missing_ok=True)  # a figure of another report would be taken for this one's
        say(
            f"search_points.png left out: the study searches one key ({', '.join(space) or 'none'}), not a plane; "
            "search_progress.png and search_trials.csv show its points"
        )
    out = []
    for name, fig in figures:
        fig.savefig(run.path / name, dpi=130, bbox_inches="tight")
        plt.close(fig)
        out.append(run.path / name)
    fig, _ = draw_importance(study, title, bool((df["result"] == "stable").any()))
    fig.savefig(run.path / "search_importance.png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    out.append(run.path / "search_importance.png")
    df.to_csv(run.path / "search_trials.csv", index=False)
    out.append(run.path / "search_trials.csv")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis.optimize_report", description=__doc__.splitlines()[0])
    ap.add_argument("run", nargs="?", default=str(DEFAULT_RUN), help="search run directory (default outputs/latest)")
    ap.add_argument("--grid", default=None, help="a grid run: its best stable cell as a line, its heatmap under points")
    ap.add_argument("--reference", type=float, default=None, help="a speed (BL/s) to draw as the line instead")
    args = ap.parse_args(argv)
    return write_and_report(lambda: write_report(args.run, args.grid, args.reference))


if __name__ == "__main__":
    raise SystemExit(main())
