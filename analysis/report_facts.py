"""What the report shows, computed from a run: its header's facts, the grid's tables, the best cell.

Nothing here is new analysis: the tables are :mod:`analysis.heatmap`'s, :mod:`sweep.run.selection`'s and
:mod:`analysis.feasibility`'s.
"""

from __future__ import annotations

import shlex
from pathlib import Path

import pandas as pd
import yaml
from omegaconf import OmegaConf

from sweep.config.errors import ConfigError
from sweep.config.identity import HARNESS_VERSION
from sweep.run.checks import stability_limits
from sweep.run.search import JOURNAL_NAME
from sweep.run.selection import NoStableCell
from sweep.run.summary import best_yaml_cell as yaml_cell

from .best import controller_line
from .feasibility import Best, cell_feasibility, choose, needs
from .heatmap import heatmap_table
from .report_html import fmt
from .run import PAPER_PHYSICAL_BLS, PAPER_SIM_BLS, Run, RunError, load_run

GRID_METRICS = (
    ("speed_bls", "speed (BL/s)"),
    ("survival", "survival (share of seeds up)"),
    ("cost_of_transport", "cost of transport"),
    ("abs_yaw_rad", "|yaw| at the end (rad)"),
    ("envelope_exceeded_share", "outside the robot's envelope (share of joint samples)"),
)
"""The heatmaps of a grid: (metric of :func:`grid_tables`, its heading)."""
SEED_COLUMNS = (
    "seed_index",
    "seed",
    "status",
    "speed_bls",
    "speed_mps",
    "distance_m",
    "cost_of_transport",
    "yaw_rad",
    "fall_cause",
    "error_kind",
    "feasible",
    "infeasible_cause",
    "envelope_exceeded_share",
)
"""The per-seed table's columns after the gait and the grid's axes."""


def load_checked(run_dir: Path | str) -> tuple[Run, list[tuple[Path, str]]]:
    """The run and the results files skipped as unreadable; RunError if it has no rows or another harness's."""
    damaged: list[tuple[Path, str]] = []
    run = load_run(run_dir, on_damaged=lambda p, why: damaged.append((p, why)))
    if run.results.empty:
        raise RunError(f"{run.path}: its results hold no rows (no trial has finished yet)")
    versions = sorted({int(v) for v in run.results["harness_version"].dropna()})
    if versions != [HARNESS_VERSION]:
        raise RunError(
            f"{run.path} was made by harness version {', '.join(map(str, versions)) or 'unknown'}, this is version "
            f"{HARNESS_VERSION} (its metrics may mean something else; see sweep/config/identity.py): report it from "
            "a checkout of that version, or rerun the sweep"
        )
    return run, damaged


def is_search(run: Run) -> bool:
    return run.config.grid.get("name") == "search" or (run.path / JOURNAL_NAME).is_file()


def run_command(run_dir: Path) -> str | None:
    """The command that made the run, as a user pastes it (from Hydra's ``.hydra/overrides.yaml``), or None."""
    path = run_dir / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return None
    overrides = yaml.safe_load(path.read_text()) or []
    return shlex.join(["python", "-m", "sweep", *map(str, overrides)])


def gait_fact(run: Run) -> tuple[str, str]:
    """The header's gait row: the CPG's gaits, or the skills controller=skill plays (it reads no gait group)."""
    df = run.results
    if str(df.iloc[0]["controller"]) == "skill" and "controller.skill" in df.columns:
        return ("skill", ", ".join(sorted(df["controller.skill"].astype(str).unique())))
    return ("gait", ", ".join(sorted(df["gait"].unique())))


def space_text(run: Run) -> str:
    """The searched space (``key low..high``) of a search run, else the grid's axes (``key [values]``)."""
    if is_search(run):
        space = OmegaConf.to_container(run.config.search.space, resolve=True)
        parts: list[str] = []

        def walk(prefix: str, node: object) -> None:
            if isinstance(node, dict) and ("low" in node or "choices" in node):
                span = f"{node['low']:g}..{node['high']:g}" if "low" in node else str(node["choices"])
                parts.append(f"{prefix} {span}" + (" (log)" if node.get("log") else ""))
            elif isinstance(node, dict):
                for k, v in node.items():
                    walk(f"{prefix}.{k}" if prefix else str(k), v)

        walk("", space)
        return f"search={run.config.search.name}: " + "; ".join(parts)
    if not run.axes:
        return "a single cell (grid=none)"
    return "; ".join(f"{a.key} [{', '.join(fmt(v) for v in a.values)}]" for a in run.axes)


def header_facts(run: Run) -> list[tuple[str, str]]:
    """The header's (name, value) rows: what ran, from which code, when, and what came of it."""
    df = run.results
    first = df.iloc[0]
    start = pd.to_datetime(df["started_at"], utc=True, errors="coerce")
    end = (start + pd.to_timedelta(df["wall_s"].fillna(0), unit="s")).max()
    errors = df.loc[df["status"] == "error", "error_kind"].replace("", "unknown").value_counts()
    commits = sorted(set(df["git_commit"].fillna("")) - {""})
    controller = OmegaConf.to_container(run.config.controller, resolve=True)
    fell = int((df["status"] == "fell").sum())
    return [
        (
            "command",
            run_command(run.path) or "not recorded (no .hydra/overrides.yaml: the run was started from Python)",
        ),
        ("robot", f"{first['robot']} (BL = {first['robot.body_length.definition']} = {first['body_length_m']:.3f} m)"),
        ("controller", controller_line(controller).removeprefix("controller ")),
        gait_fact(run),
        ("search space" if is_search(run) else "grid", space_text(run)),
        ("seeds", f"{run.config.seeds} per {'point' if is_search(run) else 'cell'}"),
        ("trial", f"{first['trial.duration_s']:g} s after {first['trial.settle_s']:g} s settling"),
        ("harness version", f"{HARNESS_VERSION} (project {', '.join(sorted(set(df['project_version'].astype(str))))})"),
        ("git commit", (", ".join(commits) or "not recorded") + " (whether the tree was dirty is not recorded)"),
        ("started", f"{start.min():%Y-%m-%d %H:%M:%S} UTC" if start.notna().any() else "not recorded"),
        ("ended", f"{end:%Y-%m-%d %H:%M:%S} UTC (the last trial's end)" if pd.notna(end) else "not recorded"),
        ("trials", f"{len(df)} in {df['cell_key'].nunique()} {'points' if is_search(run) else 'cells'}"),
        ("falls", f"{fell} ({fell / len(df):.0%})"),
        ("errors", ", ".join(f"{k} {n}" for k, n in errors.items()) or "none"),
        (
            "wall time",
            f"{(end - start.min()).total_seconds():.1f} s from first start to last end; "
            f"{df['wall_s'].sum():.1f} s of trials summed over workers",
        ),
    ]


def grid_tables(run: Run) -> dict[str, pd.DataFrame]:
    """The heatmap tables of :data:`GRID_METRICS` (:func:`analysis.heatmap.heatmap_table`); survival from its
    ``up``/``seeds`` counts, |yaw| from ``yaw_rad``."""
    df = run.results.assign(abs_yaw_rad=run.results["yaw_rad"].abs())
    metrics = [m for m, _ in GRID_METRICS if m != "survival" and m in df.columns]
    tables = {m: heatmap_table(df, m, run.axis_keys) for m in metrics}
    survival = tables["speed_bls"].copy()
    survival["mean"] = survival["up"] / survival["seeds"]
    survival["std"] = float("nan")
    survival["metric"] = "survival"
    tables["survival"] = survival
    return tables


def seed_table(run: Run) -> pd.DataFrame:
    """Every trial of the grid: its cell (gait, axis values) and what it did, sorted by cell and seed."""
    keys = ["gait", *run.axis_keys]
    shown = [c for c in SEED_COLUMNS if c in run.results.columns]
    return run.results[[*keys, *shown]].sort_values([*keys, "seed_index"])


def best_choice(run: Run) -> Best:
    """The best cell as ``make best`` picks it (fastest stable feasible mean speed, the run's stability limits);
    with no stable feasible cell, the fastest stable one, flagged (:func:`analysis.feasibility.choose`)."""
    try:
        return choose(run.results, run.axis_keys, stability_limits(run.config))
    except (NoStableCell, ConfigError) as exc:
        raise RunError(str(exc)) from None


def motor_name(run: Run) -> str:
    """The run's motor model (``robot.motor.name``), or "its" for a run that does not say."""
    motor = run.config.robot.get("motor")
    return str(motor.get("name", "its")) if motor is not None else "its"


def feasibility_facts(run: Run, best: Best) -> list[tuple[str, str]]:
    """The best card's rows on the real motors: feasible or not and why (the first limit each infeasible seed
    crossed), then what its seeds asked of the motors against the run's ``robot.envelope``."""
    robot = str(run.results.iloc[0]["robot"])
    source = run.config.robot.get("envelope", {}).get("source", "robot.envelope")
    if best.feasible:
        verdict = f"yes: every seed inside the {robot}'s real envelope ({source}) within robot.feasibility"
    else:
        causes = cell_feasibility(best.rows)["infeasible_cause"].iloc[0]
        cells = best.choice.cells
        some = f"{best.feasible_cells} of {cells} cells are feasible, none of them stable"
        none = "the run's one cell is not feasible" if cells == 1 else f"none of the {cells} cells is feasible"
        verdict = (
            f"no, first limit crossed: {causes or 'not said'} (seeds); "
            f"{some if best.feasible_cells else none}, "
            f"so this is the fastest stable cell on the {motor_name(run)} "
            f"motor model, which a real {robot} could not make: it would need what the rows below say "
            f"(against the envelope of {source})"
        )
    facts = [("feasible", verdict)]
    facts += [(f"needs: {k}" if not best.feasible else k, v) for k, v in needs(best.rows, run.config)]
    return facts


def infeasible_note(run: Run) -> str:
    """One sentence for the grid when no cell of the run is feasible on the robot's envelope, else ""."""
    cells = cell_feasibility(run.results)
    if cells["feasible"].any():
        return ""
    robot = str(run.results.iloc[0]["robot"])
    return (
        f"no cell of this run is feasible on the {robot}'s real envelope (robot.envelope, {motor_name(run)} motor "
        f"model): every cell is hatched; the best cell's card says what its gait would need from a real {robot}"
    )


def paper_reference(robot: str) -> tuple[float, str]:
    """(BL/s, what it is) of the paper's figure to compare a run of ``robot`` with."""
    if robot == "bittle":
        return PAPER_PHYSICAL_BLS, "the paper's trot on the real Bittle"
    return PAPER_SIM_BLS, "the paper's best simulated trot (Laikago)"


def best_yaml_cell(run: Run) -> str | None:
    """The cell key of the run's best.yaml (which the gait plots and the GIF were made from), or None; "" for a
    best.yaml that is not a run's config."""
    return yaml_cell(run.path)
