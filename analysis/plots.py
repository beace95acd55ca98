"""Gait plots of a run's best trial: footfalls, base path from above, joint angles, the CPG's limit cycle.

``python -m analysis.plots [RUN] [--seconds 3]`` (``make plots``) reruns the best cell's first seed with its
time series recorded and writes its PNG files into the run directory (the limit cycle for a CPG controller).
Draw functions take plain arrays.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from cpg import LEGS
from sweep.trial.controllers import network_spec
from sweep.trial.episode import Recording
from sweep.trial.spec import TrialSpec

from .cpg_plots import plot_limit_cycle
from .figures import headless_pyplot
from .rerun import best_spec, record_trial
from .run import DEFAULT_RUN, write_and_report

LEG_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def _window(t: np.ndarray, seconds: float) -> np.ndarray:
    return t >= max(0.0, t[-1] - seconds) if len(t) else np.zeros(0, dtype=bool)


def plot_footfalls(t: np.ndarray, feet: np.ndarray, title: str):
    """Which foot is on the ground over time: one bar row per leg (the classic gait diagram)."""
    plt = headless_pyplot()
    fig, ax = plt.subplots(figsize=(9, 2.6))
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    for i in range(len(LEGS)):
        on = feet[:, i]
        starts = np.flatnonzero(on & ~np.r_[False, on[:-1]])
        ends = np.flatnonzero(on & ~np.r_[on[1:], False])
        spans = [(t[s] - dt, t[e] - t[s] + dt) for s, e in zip(starts, ends, strict=True)]
        ax.broken_barh(spans, (len(LEGS) - 1 - i - 0.4, 0.8), color=LEG_COLORS[i])
    ax.set_yticks(range(len(LEGS)), list(reversed(LEGS)))
    ax.set_xlabel("time since the controller started (s)")
    ax.set_title(title + "\nfoot contacts (bars: on the ground)", fontsize=9)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return fig


def plot_trajectory(pos: np.ndarray, title: str):
    """The base's path seen from above (x forward at the start, y to the left), m."""
    plt = headless_pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(pos[:, 0], pos[:, 1], color="tab:blue", lw=1.5)
    ax.plot(pos[0, 0], pos[0, 1], "go", label="start")
    ax.plot(pos[-1, 0], pos[-1, 1], "rs", label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title(title + "\nbase trajectory from above", fontsize=9)
    fig.tight_layout()
    return fig


def plot_joints(t: np.ndarray, targets: np.ndarray, angles: np.ndarray, title: str):
    """Hip and knee angles over time, commanded (dashed) and measured (solid), degrees."""
    plt = headless_pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for row, (ax, name) in enumerate(zip(axes, ("hip", "knee"), strict=True)):
        for i, leg in enumerate(LEGS):
            j = 4 * row + i
            ax.plot(t, np.degrees(angles[:, j]), color=LEG_COLORS[i], lw=1.2, label=f"{leg}")
            ax.plot(t, np.degrees(targets[:, j]), color=LEG_COLORS[i], lw=0.8, ls="--")
        ax.set_ylabel(f"{name} (deg)")
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=4, fontsize=8, loc="upper right")
    axes[1].set_xlabel("time since the controller started (s)")
    axes[0].set_title(title + "\njoint angles: measured (solid), commanded (dashed)", fontsize=9)
    fig.tight_layout()
    return fig


def describe(spec: TrialSpec) -> str:
    """A title line: the controller (and the CPG's cell), on which robot."""
    c = network_spec(spec.controller)
    if c is not None:
        return (
            f"{c.gait} ({spec.controller.name}) on {spec.robot.name}, omega_stance={c.hopf.omega_stance:g}, "
            f"omega_swing={c.hopf.omega_swing:g}"
        )
    return f"controller {spec.controller.name} on {spec.robot.name}"


def write_plots(run_dir: Path | str, seconds: float = 3.0) -> list[Path]:
    """Rerun the best trial, draw its figures into the run directory, return their paths."""
    run_dir = Path(run_dir)
    _, spec, seed = best_spec(run_dir)
    row, rec = record_trial(spec, seed)
    title = f"{describe(spec)}\nseed index 0 (seed {seed}): {row['speed_bls']:.2f} BL/s, {row['status']}"
    return _draw_all(run_dir, rec, title, seconds)


def draw_figures(rec: Recording, title: str, seconds: float = 3.0) -> dict:
    """The trial's figures by file name: footfalls and joint angles over its last ``seconds``, the whole path, and a
    CPG's limit cycle."""
    w = _window(rec.t, seconds)
    figures = {
        "best_footfall.png": plot_footfalls(rec.t[w], rec.feet[w], title),
        "best_trajectory.png": plot_trajectory(rec.pos, title),
        "best_joints.png": plot_joints(rec.t[w], rec.targets[w], rec.angles[w], title),
    }
    if "cpg_x" in rec.state and "cpg_y" in rec.state:
        figures["best_limit_cycle.png"] = plot_limit_cycle(rec.state["cpg_x"], rec.state["cpg_y"], title)
    return figures


def _draw_all(run_dir: Path, rec: Recording, title: str, seconds: float) -> list[Path]:
    plt = headless_pyplot()
    paths = []
    for name, fig in draw_figures(rec, title, seconds).items():
        fig.savefig(run_dir / name, dpi=120)
        plt.close(fig)
        paths.append(run_dir / name)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis.plots", description=__doc__.splitlines()[0])
    ap.add_argument("run", nargs="?", default=str(DEFAULT_RUN), help="run directory (default outputs/latest)")
    ap.add_argument("--seconds", type=float, default=3.0, help="last seconds shown in time plots (default 3)")
    args = ap.parse_args(argv)
    return write_and_report(lambda: write_plots(args.run, args.seconds))


if __name__ == "__main__":
    raise SystemExit(main())
