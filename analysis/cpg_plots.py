"""The oscillator network on its own: Figure 4 (x_i, y_i over time), Figure 5 (limit cycle) and the phase table.

``python -m analysis.cpg_plots --gait trot [--omega-stance 4 --omega-swing 2 --seed 0 --out outputs/cpg] [key=value]``
writes two PNG files and prints the measured rhythm of every gait as a Markdown table (docs/results/cpg-rhythm.md). The
network, its clock (``cpg.omega_scale``) and its step (``cpg.dt``) come from the config, as in a sweep: Table I by
default, the Bittle's with ``robot=bittle``, any key with ``key=value``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd

import cpg
from cpg.signals import circular_distance, rhythm
from sweep import ConfigError, compose_config, trial_spec
from sweep.config.compose import gait_coupling, options
from sweep.config.errors import first_line

from .figures import headless_pyplot
from .tables import markdown_table

SETTLE_S = 10.0  # s, transient skipped before measuring the rhythm
MEASURE_S = 10.0  # s, window over which period and lags are measured


def gait_table(
    params: cpg.HopfParams, dt: float, gaits: list[str] | None = None, seeds: range = range(10)
) -> pd.DataFrame:
    """One row per gait: measured period, its ratio to the uncoupled formula, mean radius and lags against LF.

    Lags are the most common pattern over ``seeds`` (rounded to 0.01 cycle); ``starts_agreeing`` counts the seeds
    whose lags agree with it within 0.02 cycles (a gait with several attractors shows fewer). Period and radius
    are means over those seeds.
    """
    rows = []
    for gait in gaits or options("gait"):
        net = cpg.HopfNetwork(params, gait_coupling(gait))
        measured = []
        for seed in seeds:
            xs, ys = net.rollout(*cpg.initial_state(seed), dt, int((SETTLE_S + MEASURE_S) / dt))
            measured.append(rhythm(xs, ys, dt, skip_s=SETTLE_S))
        lags = np.array([m["lags"] for m in measured])
        # the most common lag pattern (rounded to 0.01 cycle) is the reported one
        keys, counts = np.unique(np.round(lags, 2) % 1.0, axis=0, return_counts=True)
        mode = keys[np.argmax(counts)]
        agree = [np.max(circular_distance(lag, mode)) < 0.02 for lag in lags]
        typical = [m for m, ok in zip(measured, agree, strict=True) if ok]
        period = float(np.mean([m["period_s"] for m in typical]))
        rows.append(
            {
                "gait": gait,
                **{f"lag_{leg}": float(v) for leg, v in zip(cpg.LEGS, mode, strict=True)},
                "starts_agreeing": f"{sum(agree)}/{len(agree)}",
                "period_s": period,
                "period_vs_uncoupled": period / params.uncoupled_period_s(),
                "radius_vs_sqrt_mu": float(np.mean([m["radius_mean"] for m in typical])) / math.sqrt(params.mu),
                "period_spread": float(max(m["period_spread"] for m in typical)),
            }
        )
    return pd.DataFrame(rows)


def plot_time_series(t: np.ndarray, xs: np.ndarray, ys: np.ndarray, title: str):
    """Figure 4: x_i and y_i of each leg over time."""
    plt = headless_pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for i, leg in enumerate(cpg.LEGS):
        axes[0].plot(t, xs[:, i], label=leg, lw=1.2)
        axes[1].plot(t, ys[:, i], label=leg, lw=1.2)
    axes[0].set_ylabel("x_i")
    axes[1].set_ylabel("y_i")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(ncol=4, loc="upper right", fontsize=8)
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_limit_cycle(xs: np.ndarray, ys: np.ndarray, title: str, mu: float | None = None):
    """Figure 5: the oscillators' states in the (x, y) plane (y > 0: the knee lifts), with the uncoupled limit
    cycle r = sqrt(mu) when ``mu`` is given. Used for the network alone and for a trial's recording."""
    plt = headless_pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    for i, leg in enumerate(cpg.LEGS):
        ax.plot(xs[:, i], ys[:, i], lw=0.8, label=leg)
    if mu is not None:
        phi = np.linspace(0, 2 * np.pi, 200)
        ax.plot(np.sqrt(mu) * np.cos(phi), np.sqrt(mu) * np.sin(phi), "k--", lw=1, label="r = sqrt(mu)")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis.cpg_plots", description=__doc__.splitlines()[0])
    ap.add_argument("--gait", default="trot", help="gait file in conf/gait (default trot)")
    ap.add_argument("--omega-stance", type=float, default=4.0, help="grid value, x cpg.omega_scale rad/s (default 4)")
    ap.add_argument("--omega-swing", type=float, default=2.0, help="grid value, x cpg.omega_scale rad/s (default 2)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the initial state (default 0)")
    ap.add_argument("--duration", type=float, default=3.0, help="seconds plotted (default 3)")
    ap.add_argument("--out", type=Path, default=Path("outputs/cpg"), help="folder for the PNG files")
    ap.add_argument("overrides", nargs="*", help="config overrides, e.g. robot=bittle or cpg.gamma=2")
    args = ap.parse_args(argv)
    if args.gait not in options("gait"):
        ap.exit(2, f"error: gait {args.gait!r} not found (known gaits: {', '.join(options('gait'))})\n")
    try:
        cfg = compose_config(
            [
                "grid=none",
                f"gait={args.gait}",
                f"cpg.omega_stance={args.omega_stance}",
                f"cpg.omega_swing={args.omega_swing}",
                *args.overrides,
            ]
        )
        net_spec = trial_spec(cfg).controller.spec
    except (ConfigError, ValueError) as exc:
        ap.exit(2, f"error: {exc}\n")
    except Exception as exc:  # Hydra's composition errors (unknown key or option)
        ap.exit(2, f"error: {first_line(exc)}\n")
    params, dt = net_spec.hopf, net_spec.cpg_dt
    net = cpg.HopfNetwork(params, net_spec.coupling, net_spec.integrator)
    steps = int(round(args.duration / dt))
    xs, ys = net.rollout(*cpg.initial_state(args.seed, net_spec.init_scale), dt, steps)
    t = np.arange(steps + 1) * dt
    label = (
        f"{args.gait}: omega_stance={params.omega_stance:g}, omega_swing={params.omega_swing:g} "
        f"(x{params.omega_scale:g} rad/s), seed {args.seed}"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    paths = [args.out / f"{args.gait}_time_series.png", args.out / f"{args.gait}_limit_cycle.png"]
    for fig, path in zip(
        (plot_time_series(t, xs, ys, label), plot_limit_cycle(xs, ys, label, mu=params.mu)), paths, strict=True
    ):
        fig.savefig(path, dpi=120)
        headless_pyplot().close(fig)
        print(f"wrote {path}")
    table = gait_table(params, dt)
    print(
        f"\nMeasured rhythm, omega_stance={params.omega_stance:g}, omega_swing={params.omega_swing:g}, "
        f"omega_scale={params.omega_scale:g}, dt={dt:.6g} s:\n"
    )
    print(markdown_table(table))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
