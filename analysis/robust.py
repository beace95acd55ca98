"""The robustness suite: how a config survives pushes, floors, loads, terrain and delays.

``python -m analysis.robust <run dir | best.yaml> [--suite FILE] [--seeds N] [--out DIR] [--only a,b]``
(``make robust [RUN=...]``) runs every condition of the robot's suite (``conf/robust/<robot>.yaml``: named sets of
overrides on the tested config, whose ``perturb`` group starts from ``conf/perturb/none.yaml``) for N seeds, each
condition as a sweep of its own (:func:`sweep.cli.run_sweep`: the same runner, store, keys and resume) under the
suite's run directory, ``<run>/robust/<suite>-<cell key>/`` by default. Run again, it completes what is missing.
It writes ``robust.csv`` (one row per condition) and ``robust.png`` there, and prints the table.

Per condition: ``survival`` (share of seeds that stayed up), ``feasible_share`` (share of seeds inside the robot's
real envelope, :mod:`analysis.feasibility`), ``up_feasible`` (share of seeds both), ``speed_retained`` (median
speed of the seeds that stayed up over the nominal condition's), ``heading_change_rad`` (median |final yaw|), the
push's impulse and the fall and infeasible causes. A condition meets the suite's bar only if its seeds stay up
and feasible. A condition with nothing to act on in the tested gait's delivery (a latency of the host's commands
for a gait the board plays) is not run: its row says "not applicable: ..." in ``note``, never meets the bar, and the
bar's count leaves it out. A seed's trial starts from the same initial state in every condition (its seed ignores
the perturb group), so differences come from the condition.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml
from omegaconf import DictConfig, OmegaConf

from sweep.config.compose import CONF_DIR
from sweep.config.errors import ConfigError, StoreError
from sweep.config.identity import cell_key
from sweep.run.runner import stop_workers
from sweep.run.store import load_results
from sweep.trial.spec import not_applicable as spec_not_applicable
from sweep.trial.spec import trial_config, trial_spec

from .feasibility import feasible_rows
from .figures import headless_pyplot
from .run import BEST_NAME, RunError, cannot_write
from .tables import markdown_table

SURVIVAL_TARGET = 0.9
"""The suite's bar: each condition keeps at least this share of seeds up and feasible..."""
SPEED_TARGET = 0.7
"""... at at least this share of the nominal speed."""
NOMINAL = "nominal"
CSV_NAME = "robust.csv"
PNG_NAME = "robust.png"
SUITE_NAME = "suite.yaml"


@dataclass(frozen=True)
class Suite:
    """A robot's standard conditions (``conf/robust/<robot>.yaml``)."""

    name: str
    robot: str
    seeds: int
    conditions: dict[str, dict]  # name -> {dotted key: value}
    path: Path


def suite_path(robot: str, conf_dir: Path = CONF_DIR) -> Path:
    return Path(conf_dir) / "robust" / f"{robot}.yaml"


def load_suite(path: Path | str) -> Suite:
    """Read and check a suite file; RunError naming the file and the key otherwise."""
    path = Path(path)
    if not path.is_file():
        known = ", ".join(str(p) for p in sorted((Path(CONF_DIR) / "robust").glob("*.yaml"))) or "none"
        raise RunError(f"no robustness suite at {path} (the shipped suites: {known}); pass --suite FILE")
    data = yaml.safe_load(path.read_text()) or {}
    where = str(path)
    for key, kind in (("robot", str), ("seeds", int), ("conditions", dict)):
        if not isinstance(data.get(key), kind) or isinstance(data.get(key), bool):
            raise RunError(f"{where}: {key} must be a {kind.__name__}, got {data.get(key)!r}")
    if data["seeds"] < 1:
        raise RunError(f"{where}: seeds must be >= 1, got {data['seeds']}")
    conditions = data["conditions"]
    if NOMINAL not in conditions:
        raise RunError(f"{where}: conditions must include {NOMINAL!r} (the reference of speed_retained)")
    for name, overrides in conditions.items():
        if not isinstance(overrides, dict) or conditions[NOMINAL] and name == NOMINAL:
            raise RunError(f"{where}: conditions.{name} must be a mapping of dotted keys to values (nominal: {{}})")
        for key in overrides:
            if "." not in str(key):
                raise RunError(f"{where}: conditions.{name}.{key} must be a dotted config key, e.g. perturb.slope_deg")
        if not str(name).replace("_", "").replace("-", "").replace(".", "").isalnum():
            raise RunError(f"{where}: condition names are folder names (letters, digits, _ - .), got {name!r}")
    return Suite(path.stem, data["robot"], int(data["seeds"]), dict(conditions), path)


def tested_config(target: Path | str) -> tuple[DictConfig, Path]:
    """The config to test and the folder it belongs to: ``<run>/best.yaml`` (written if missing), or a file."""
    target = Path(target)
    if target.is_dir():
        path = target / BEST_NAME
        if not path.is_file():
            from sweep.run.checks import stability_limits

            from .best import write_best
            from .run import load_run

            run = load_run(target)
            path, _ = write_best(run, stability_limits(run.config))
            print(f"wrote {path} (the run's fastest stable cell)")
    else:
        path = target
    if not path.is_file():
        raise RunError(f"no config at {target} (pass a run directory or a best.yaml)")
    try:
        cfg = OmegaConf.load(path)
    except (yaml.YAMLError, UnicodeDecodeError, ValueError) as exc:
        raise RunError(
            f"{path} is not a YAML config ({type(exc).__name__}): pass a run directory or a best.yaml"
        ) from None
    if not isinstance(cfg, DictConfig) or "robot" not in cfg:
        raise RunError(f"{path} is not a run's config (no robot group): pass a run directory or a best.yaml")
    for key in ("defaults", "hydra"):
        cfg.pop(key, None)
    return cfg, path.resolve().parent


def condition_config(base: DictConfig, overrides: dict, seeds: int, nominal_perturb: dict) -> DictConfig:
    """``base`` as one cell (no grid, no resume, no study) with the perturb group at none.yaml, then ``overrides``."""
    cfg = OmegaConf.create(OmegaConf.to_container(base, resolve=True))  # plain data: no schema, no interpolation
    cfg.grid = {"name": "none", "axes": {}}
    cfg.resume = None
    cfg.seeds = seeds
    if "search" in cfg:
        cfg.search.name = "none"
    cfg.perturb = dict(nominal_perturb)
    for key, value in overrides.items():
        OmegaConf.update(cfg, str(key), value, merge=False)
    return cfg


def nominal_perturb(conf_dir: Path = CONF_DIR) -> dict:
    data = yaml.safe_load((Path(conf_dir) / "perturb" / "none.yaml").read_text())
    data["randomize"] = {}
    return data


def run_suite(
    target: Path | str,
    suite: Suite | None = None,
    seeds: int | None = None,
    out: Path | None = None,
    only: list[str] | None = None,
    n_jobs: int | None = None,
    say=print,
) -> tuple[Path, pd.DataFrame]:
    """Run (or complete) the suite on the tested config; return the suite's directory and its table."""
    from sweep.cli import run_sweep

    base, folder = tested_config(target)
    robot = str(base.robot.name)
    suite = suite or load_suite(suite_path(robot))
    if suite.robot != robot:
        raise RunError(f"{suite.path} is the suite of the {suite.robot}, the config is of the {robot} (pass --suite)")
    seeds = seeds or suite.seeds
    skipped = not_applicable(base, suite)
    names = [n for n in _condition_names(suite, only) if n not in skipped]
    configs = _checked_configs(base, suite, names, seeds)
    nominal_cfg = condition_config(base, {}, seeds, nominal_perturb())
    out = Path(out) if out else folder / "robust" / f"{suite.name}-{cell_key(trial_config(nominal_cfg))[:8]}"
    out.mkdir(parents=True, exist_ok=True)
    (out / SUITE_NAME).write_text(
        f"# {suite.path} run on {target}\n" + yaml.safe_dump({"seeds": seeds, "conditions": suite.conditions})
    )
    with _latest_kept(out):  # the suite is not a new sweep: outputs/latest keeps pointing at what it was
        for i, name in enumerate(names, 1):
            cfg = configs[name]
            if n_jobs is not None:
                cfg.n_jobs = n_jobs
            cfg.progress = False
            try:
                summary = run_sweep(cfg, out / name, say=say)
            except ConfigError as exc:
                raise RunError(f"condition {name!r} of {suite.path}: {exc}") from None
            df = condition_frame(out / name, seeds)  # what the table counts: this suite's seeds, stored
            say(
                f"[{i}/{len(names)}] {name}: {int((df['status'] == 'ok').sum())} of {len(df)} up "
                f"({summary['trials_run']} run now, {summary['wall_s']:.0f} s)"
            )
    for name, why in skipped.items():
        say(f"[-] {name}: {why}")
    shown = [n for n in suite.conditions if n in skipped or (out / n / "results").is_dir()]
    ran = [NOMINAL, *(n for n in shown if n != NOMINAL)]
    table = suite_table(out, ran, seeds, skipped)  # every condition run so far (--only adds to it, never shrinks it)
    table.to_csv(out / CSV_NAME, index=False)
    title = suite_title(suite.name, robot, out.name.rpartition("-")[2], seeds, str(base.controller.name))
    draw_suite(table, title).savefig(out / PNG_NAME, dpi=110)
    return out, table


NOT_APPLICABLE = "not applicable: "
"""How the ``note`` column starts for a condition that has nothing to act on in the tested gait's delivery."""


def not_applicable(base: DictConfig, suite: Suite) -> dict[str, str]:
    """The suite's conditions that have nothing to act on in the tested config (a latency of the host's commands
    for a gait the board plays), each with its ``note``: they are not run, and their rows say why."""
    perturb = nominal_perturb()
    out = {}
    for name, overrides in suite.conditions.items():
        why = spec_not_applicable(condition_config(base, overrides, 1, perturb))
        if why:
            out[name] = NOT_APPLICABLE + why
    return out


def _condition_names(suite: Suite, only: list[str] | None) -> list[str]:
    """The conditions to run, the nominal (the reference) first: the suite's, or ``only`` those (--only)."""
    names = [NOMINAL, *(n for n in suite.conditions if n != NOMINAL)]
    if not only:
        return names
    unknown = [n for n in only if n not in suite.conditions]
    if unknown:
        raise RunError(f"--only: no condition {unknown[0]!r} in {suite.path} (conditions: {', '.join(names)})")
    return [NOMINAL, *(n for n in only if n != NOMINAL)]


def _checked_configs(base: DictConfig, suite: Suite, names: list[str], seeds: int) -> dict[str, DictConfig]:
    """Each condition's config, every one checked before the first trial of any; RunError naming the condition."""
    perturb = nominal_perturb()
    configs = {}
    for name in names:
        configs[name] = cfg = condition_config(base, suite.conditions[name], seeds, perturb)
        try:
            trial_spec(cfg)
        except ConfigError as exc:
            raise RunError(f"condition {name!r} of {suite.path}: {exc}") from None
    return configs


@contextmanager
def _latest_kept(out: Path) -> Iterator[None]:
    """Whatever the sweeps inside do to ``outputs/latest``, it points where it pointed before, afterwards."""
    latest = _latest_link(out)
    before = os.readlink(latest) if latest is not None and latest.is_symlink() else None
    try:
        yield
    finally:
        if before is not None:
            tmp = latest.with_name(f".latest.{os.getpid()}")
            os.symlink(before, tmp)
            os.replace(tmp, latest)


def _latest_link(run_dir: Path) -> Path | None:
    for parent in run_dir.resolve().parents:
        if parent.name == "outputs":
            return parent / "latest"
    return None


def condition_row(df: pd.DataFrame, nominal_speed: float) -> dict:
    """The table's row of one condition's trials (``nominal_speed``: median BL/s of the nominal's survivors)."""
    up = df[df["status"] == "ok"]
    speed = float(up["speed_bls"].median()) if len(up) else float("nan")
    causes = df.loc[df["status"] == "fell", "fall_cause"].value_counts()
    feasible = feasible_rows(df)
    infeasible = df.loc[~feasible, "infeasible_cause"].value_counts() if "infeasible_cause" in df else pd.Series()
    return {
        "seeds": len(df),
        "survival": float((df["status"] == "ok").mean()),
        "feasible_share": float(feasible.mean()) if len(df) else float("nan"),
        "up_feasible": float(((df["status"] == "ok") & feasible).mean()) if len(df) else float("nan"),
        "speed_bls": speed,
        "speed_retained": speed / nominal_speed if nominal_speed > 0 else float("nan"),
        "heading_change_rad": float(df["yaw_rad"].abs().median()),
        "lateral_frac": float((up["lateral_m"].abs() / up["distance_m"].abs()).median()) if len(up) else float("nan"),
        "push_n_s": float(df["push_impulse_n_s"].median()),
        "mass_kg": float(df["mass_kg"].median()),
        "fall_time_s": float(df["fall_time_s"].median()) if causes.sum() else float("nan"),
        "fall_causes": ", ".join(f"{c} {n}" for c, n in causes.items()),
        "infeasible_causes": ", ".join(f"{c} {n}" for c, n in infeasible.items()),
        "errors": int((df["status"] == "error").sum()),
    }


def condition_frame(run_dir: Path, seeds: int) -> pd.DataFrame:
    """A condition's stored trials of seeds ``0 .. seeds - 1`` (a folder may hold more from an earlier call)."""
    try:
        df = load_results(run_dir)
    except (FileNotFoundError, StoreError) as exc:
        raise RunError(str(exc)) from None
    return df[df["seed_index"] < seeds]


def suite_table(out: Path, names: list[str], seeds: int, skipped: dict[str, str] | None = None) -> pd.DataFrame:
    """One row per condition (``names``, the nominal first) from the condition runs under ``out``, ``seeds`` each;
    a condition of ``skipped`` (name -> note) has no trials: its row says why in ``note`` and never meets the bar."""
    skipped = skipped or {}
    frames = {name: condition_frame(out / name, seeds) for name in names if name not in skipped}
    nominal = frames[NOMINAL]
    up = nominal[nominal["status"] == "ok"]
    ref = float(up["speed_bls"].median()) if len(up) else float("nan")
    rows = [
        {"condition": name, **condition_row(frames[name], ref), "note": ""}
        if name not in skipped
        else {
            "condition": name,
            "seeds": 0,
            "fall_causes": "",
            "infeasible_causes": "",
            "errors": 0,
            "note": skipped[name],
        }
        for name in names
    ]
    table = pd.DataFrame(rows)
    table["meets"] = (table["up_feasible"] >= SURVIVAL_TARGET) & (table["speed_retained"] >= SPEED_TARGET)
    return table


def applies(table: pd.DataFrame) -> pd.Series:
    """True for the rows of conditions that apply to the tested gait (all of a table from before ``note``)."""
    if "note" not in table:
        return pd.Series(True, index=table.index)
    return ~table["note"].astype(object).fillna("").astype(str).str.startswith(NOT_APPLICABLE)


def read_table(path: Path) -> pd.DataFrame:
    """A suite's ``robust.csv`` as :func:`run_suite` wrote it; ValueError naming the column and the conditions if
    ``meets`` is missing or not True or False in a row (a file cut short is refused, never read as passing)."""
    table = pd.read_csv(path)
    if "meets" not in table.columns:
        raise ValueError("no column 'meets'")
    meets = table["meets"].map(lambda v: v if isinstance(v, bool) else {"True": True, "False": False}.get(v))
    bad = meets.isna()
    if bad.any():
        names = table["condition"] if "condition" in table.columns else pd.Series(range(len(table)))
        shown = ", ".join(f"{n} ({table['meets'][i]!r})" for i, n in names[bad].items())
        raise ValueError(f"column 'meets' is not True or False for {shown} (a file cut short?)")
    table["meets"] = meets.astype(bool)
    return table


def bar_line(table: pd.DataFrame, ge: str = ">=") -> str:
    """How many conditions meet the suite's bar, in one sentence (``ge``: how >= is written)."""
    ok = applies(table)
    met = int(table.loc[ok, "meets"].sum())
    names = table["condition"] if "condition" in table else table.index.to_series(index=table.index)
    skipped = names[~ok].astype(str).tolist()
    return (
        f"{met} of {int(ok.sum())} conditions keep {ge} {SURVIVAL_TARGET:.0%} of seeds up and feasible at {ge} "
        f"{SPEED_TARGET:.0%} of the nominal speed"
        + (f" ({len(skipped)} not applicable to this gait: {', '.join(skipped)})" if skipped else "")
    )


def suite_title(suite: str, robot: str, cell_key: str, seeds: int, controller: str = "") -> str:
    """What a suite's figure is of, by what it is (robot, controller, cell), never by the folder it lay in."""
    by = f", controller {controller}" if controller else ""
    return f"{suite} suite on the {robot}'s tested cell (key {cell_key}{by}), {seeds} seed(s)"


def draw_suite(table: pd.DataFrame, title: str):
    """Survival, feasible share and speed retained per condition, with the suite's bars (SURVIVAL_TARGET for
    the seeds up and feasible, SPEED_TARGET)."""
    plt = headless_pyplot()
    fig, ax = plt.subplots(figsize=(max(6.0, 0.7 * len(table) + 2), 4.2))
    x = range(len(table))
    bars = [("survival", "survival (share of seeds up)", "#4c72b0")]
    if "feasible_share" in table:  # a table of a suite from before the column has none
        bars.append(("feasible_share", "feasible (share of seeds inside the envelope)", "#55a868"))
    bars.append(("speed_retained", "speed retained (median / nominal)", "#dd8452"))
    width = 0.8 / len(bars)
    for k, (col, label, color) in enumerate(bars):
        offset = (k - (len(bars) - 1) / 2) * width
        ax.bar([i + offset for i in x], table[col].fillna(0), width, label=label, color=color)
    ax.axhline(SURVIVAL_TARGET, color="#4c72b0", ls="--", lw=0.8)
    ax.axhline(SPEED_TARGET, color="#dd8452", ls="--", lw=0.8)
    labels = [
        f"{c} (not applicable)" if not a else str(c) for c, a in zip(table["condition"], applies(table), strict=True)
    ]
    ax.set_xticks(list(x), labels, rotation=45, ha="right", fontsize=8)
    ax.set_ylim(0, max(1.2, float(table["speed_retained"].max(skipna=True) or 0) + 0.1))
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return fig


SHOWN = [
    "condition",
    "survival",
    "speed_bls",
    "speed_retained",
    "heading_change_rad",
    "push_n_s",
    "mass_kg",
    "fall_causes",
    "feasible_share",
    "infeasible_causes",
    "meets",
]


EXIT_REFUSED = 2  # a target, suite or condition refused: nothing ran
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143  # 128 + SIGTERM


class _Terminated(KeyboardInterrupt):
    """SIGTERM in the main thread: the suite stops as on Ctrl-C (workers stopped, finished trials kept)."""


def _terminate(signum: int, frame: object) -> None:
    raise _Terminated(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis.robust", description=__doc__.splitlines()[0])
    ap.add_argument("target", nargs="?", default="outputs/latest", help="a run directory or a best.yaml")
    ap.add_argument("--suite", help="suite file (default conf/robust/<robot>.yaml)")
    ap.add_argument("--seeds", type=int, help="seeds per condition (default: the suite's)")
    ap.add_argument("--out", help="the suite's run directory (default <run>/robust/<suite>-<cell key>)")
    ap.add_argument("--only", help="comma-separated conditions to run (with the nominal)")
    ap.add_argument("--n-jobs", type=int, help="worker processes (default: the config's n_jobs)")
    args = ap.parse_args(argv)
    if args.seeds is not None and args.seeds < 1:
        ap.error(f"--seeds must be >= 1, got {args.seeds}")
    if args.n_jobs is not None and (args.n_jobs == 0 or args.n_jobs < -1):  # else blamed on the first condition
        ap.error(f"--n-jobs must be >= 1 or -1 (all cores), got {args.n_jobs}")
    signal.signal(signal.SIGTERM, _terminate)
    try:
        suite = load_suite(args.suite) if args.suite else None
        out, table = run_suite(
            args.target,
            suite,
            args.seeds,
            Path(args.out) if args.out else None,
            args.only.split(",") if args.only else None,
            args.n_jobs,
            say=lambda m: print(m, file=sys.stderr),
        )
    except RunError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return EXIT_REFUSED
    except OSError as exc:
        if exc.errno is None:
            raise
        stop_workers()
        sys.stderr.write(cannot_write(exc))
        return 1
    except KeyboardInterrupt as exc:
        stop_workers()
        what = "terminated (SIGTERM)" if isinstance(exc, _Terminated) else "interrupted"
        sys.stderr.write(f"{what}: the finished trials are kept; the same command completes the suite\n")
        return EXIT_TERMINATED if isinstance(exc, _Terminated) else EXIT_INTERRUPTED
    shown = SHOWN + (["note"] if (~applies(table)).any() else [])
    print(markdown_table(table[shown], floatfmt=".2f"))
    print(f"\n{bar_line(table)}")
    print(f"wrote {out / CSV_NAME}\nwrote {out / PNG_NAME}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
