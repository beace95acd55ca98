"""What a search run found and how fast: best-so-far against trials, the points it sampled, what mattered.

``python -m analysis.optimize_report [RUN] [--grid GRID_RUN] [--reference BLS]`` (``make optimize-report
[RUN=...] [ARGS="--grid outputs/<grid run>"]``) reads the study's journal (``<run>/search.journal``) and writes
into the run directory:

- ``search_progress.png``: every trial's told value and the best so far (stable points only), with the best
  stable cell of a grid run as a line (``--grid``, selected as ``make best`` does, or ``--reference``);
- ``search_points.png``: the sampled points over the two ω axes, numbered by trial, failures crossed, on top of
  the grid's heatmap (mean speed_bls, the best over its other axes) when ``--grid`` is given;
- ``search_importance.png``: Optuna's parameter importances (PED-ANOVA) of the study;
- ``search_trials.csv``: one row per trial: number, parameters, value, result, best so far.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd

from sweep.config.schema import StabilityConfig
from sweep.run.search import load_study
from sweep.run.selection import NoStableCell, cell_summary, select_best

from .figures import headless_pyplot
from .heatmap import X_AXIS, Y_AXIS
from .run import DEFAULT_RUN, RunError, load_run, write_and_report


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


def draw_progress(df: pd.DataFrame, objective: str, reference: tuple[float, str] | None, title: str):
    plt = headless_pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ok = df["result"] == "stable"
    ax.plot(df.loc[ok, "number"] + 1, df.loc[ok, "value"], "o", ms=4, color="tab:blue", alpha=0.6, label="stable")
    failed = df[~ok]
    if len(failed):
        low = df.loc[ok, "value"].min() if ok.any() else 0.0
        y = failed["speed_bls"].fillna(low).clip(upper=df["value"].max()) if objective == "speed" else failed["value"]
        ax.plot(failed["number"] + 1, y, "x", ms=5, color="tab:red", alpha=0.6, label="failed (fell or unstable)")
    ax.step(df["number"] + 1, df["best_so_far"], where="post", color="black", lw=1.5, label="best so far")
    if reference is not None:
        ax.axhline(reference[0], color="tab:green", ls="--", lw=1.2, label=reference[1])
        if objective == "speed":
            ax.axhline(0.95 * reference[0], color="tab:green", ls=":", lw=1.0, label="95 % of it")
    ax.set_xlabel("trial")
    ax.set_ylabel("mean speed (BL/s)" if objective == "speed" else "mean cost of transport")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return fig


def grid_plane(grid_run: Path) -> pd.DataFrame:
    """Mean speed_bls per (omega_stance, omega_swing) of a grid run: the best cell over its other axes."""
    run = load_run(grid_run)
    if X_AXIS not in run.axis_keys or Y_AXIS not in run.axis_keys:
        raise RunError(f"--grid {grid_run}: its grid does not sweep {Y_AXIS} and {X_AXIS}")
    summary = cell_summary(run.results, run.axis_keys)
    return summary.groupby([Y_AXIS, X_AXIS], as_index=False)["speed_bls"].max()


def draw_points(df: pd.DataFrame, plane: pd.DataFrame | None, title: str):
    plt = headless_pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 5.2))
    if plane is not None:
        xs, ys = sorted(plane[X_AXIS].unique()), sorted(plane[Y_AXIS].unique())
        grid = np.full((len(ys), len(xs)), np.nan)
        for _, r in plane.iterrows():
            grid[ys.index(r[Y_AXIS]), xs.index(r[X_AXIS])] = r["speed_bls"]

        def edges(v: list[float]) -> np.ndarray:
            v = np.asarray(v, dtype=float)
            step = np.diff(v).min() if len(v) > 1 else 1.0
            return np.concatenate([v - step / 2, [v[-1] + step / 2]])

        mesh = ax.pcolormesh(edges(xs), edges(ys), grid, cmap="Blues", shading="flat", alpha=0.85)
        fig.colorbar(mesh, ax=ax, label="grid: mean speed_bls (best over its other axes)")
    if X_AXIS in df.columns and Y_AXIS in df.columns:
        ok = df["result"] == "stable"
        sc = ax.scatter(
            df.loc[ok, X_AXIS], df.loc[ok, Y_AXIS], c=df.loc[ok, "number"], cmap="autumn", s=18, edgecolors="black"
        )
        ax.scatter(df.loc[~ok, X_AXIS], df.loc[~ok, Y_AXIS], marker="x", color="tab:red", s=18, label="failed")
        best = df.loc[df["value"].where(ok).idxmax()] if ok.any() else None
        if best is not None:
            ax.scatter([best[X_AXIS]], [best[Y_AXIS]], marker="*", s=220, color="gold", edgecolors="black", zorder=5)
        fig.colorbar(sc, ax=ax, label="trial (stable points)")
        ax.legend(fontsize=7, loc="lower left")
    ax.set_xlabel(X_AXIS.split(".")[-1])
    ax.set_ylabel(Y_AXIS.split(".")[-1])
    ax.set_title(title, fontsize=9)
    return fig


def draw_importance(study, title: str):
    import optuna

    plt = headless_pyplot()
    try:
        importances = optuna.importance.get_param_importances(study)
    except (RuntimeError, ValueError) as exc:  # too few trials, or none that differ
        importances, why = {}, str(exc).splitlines()[0]
    else:
        why = ""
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


def write_report(run_dir: Path | str, grid_run: Path | str | None = None, reference: float | None = None) -> list[Path]:
    run = load_run(run_dir)
    try:
        study = load_study(run.path)
    except FileNotFoundError as exc:
        raise RunError(str(exc)) from None
    df = trials_table(study)
    identity = study.user_attrs.get("identity", {})
    objective = identity.get("objective", "speed")
    ref = None
    if grid_run is not None:
        ref = grid_best(Path(grid_run))
    elif reference is not None:
        ref = (float(reference), f"reference: {reference:.3f} BL/s")
    first = run.results.iloc[0]
    title = (
        f"search={identity.get('name')} on {first['robot']} ({first['gait']}): {len(df)} trials of "
        f"{identity.get('seeds')} seed(s), {first['trial.duration_s']:g} s each, objective {objective}"
    )
    plt = headless_pyplot()
    out = []
    for name, fig in (
        ("search_progress.png", draw_progress(df, objective, ref, title)),
        ("search_points.png", draw_points(df, grid_plane(Path(grid_run)) if grid_run else None, title)),
    ):
        fig.savefig(run.path / name, dpi=130, bbox_inches="tight")
        plt.close(fig)
        out.append(run.path / name)
    fig, _ = draw_importance(study, title)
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
