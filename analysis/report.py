"""One page per run: a self-contained HTML report of a sweep, a search or a robustness suite.

``python -m analysis.report [RUN] [--render]`` (``make report [RUN=...]``) writes ``<run>/report.html``: the
run's header (command, robot, controller, space, provenance, counts), its heatmaps and per-seed table, the best
cell's card with its gait plots and GIF, the search's figures, the robustness suites' tables, and the Bittle's
replay command. Figures are embedded as PNG data URIs and the CSS is inline: the file opens offline, with no
JavaScript. A section the run cannot fill is left out, saying why in one line.

It computes nothing of its own: the tables are those of :mod:`analysis.heatmap`, :mod:`sweep.run.selection`,
:mod:`analysis.optimize_report` and :mod:`analysis.robust`, drawn by their draw functions into memory (nothing is
written into the run but the report). ``--render`` reruns the best cell to make its missing gait plots and GIF
(:mod:`analysis.plots`, :mod:`analysis.video`), which are then kept in the run as those commands keep them.
"""

import argparse
import functools
import subprocess
import sys
import tempfile
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from sweep.config.errors import ConfigError, first_line
from sweep.run.search import JOURNAL_NAME, load_study

from .feasibility import excluded_text
from .heatmap import draw_heatmap, gait_label, title_for
from .optimize_report import (
    TABLE_COLUMNS,
    draw_importance,
    draw_points,
    draw_progress,
    point_axes,
    study_title,
    trials_table,
)
from .report_facts import (
    GRID_METRICS,
    best_choice,
    best_yaml_cell,
    feasibility_facts,
    grid_tables,
    header_facts,
    infeasible_note,
    is_search,
    load_checked,
    paper_reference,
    seed_table,
)
from .report_html import CSS, Section, esc, facts_html, figure_uri, file_img, fmt, frame_html, img, section_html
from .robust import CSV_NAME as ROBUST_CSV
from .robust import SHOWN as ROBUST_SHOWN
from .robust import bar_line, draw_suite, read_table, suite_title
from .run import BEST_NAME, DEFAULT_RUN, Run, RunError, completion, write_and_report
from .sim_vs_robot import sim_vs_robot

REPORT_NAME = "report.html"
EXIT_REFUSED = 2  # not a run, no rows, another harness version: nothing written
BEST_FIGURES = ("best_footfall.png", "best_trajectory.png", "best_joints.png", "best_limit_cycle.png", "best.gif")
"""What ``make plots`` and ``make video`` leave in a run, in the order shown."""


def header_section(run: Run, damaged: list[tuple[Path, str]]) -> str:
    warn = "".join(
        f'<p class="warn">skipped results file <code>{esc(p.name)}</code>, which cannot be read ({esc(why)}): the '
        "tables and figures below do not count its trials (a resume of the run sets it aside and reruns them)</p>"
        for p, why in damaged
    )
    return warn + facts_html(header_facts(run), code=("command", "git commit"))


def grid_section(run: Run) -> Section:
    title = "Grid"
    if is_search(run):
        return Section("grid", title, why="a search run: its points lie on no grid (the search section shows them)")
    if not run.axis_keys:
        return Section("grid", "The trial", single_cell_figures(run))
    tables = grid_tables(run)
    note = infeasible_note(run)
    parts = [f'<p class="warn">{esc(note)}</p>'] if note else []
    for gait in sorted(run.results["gait"].unique()):
        figs = [
            img(figure_uri(draw_heatmap(tables[m], gait, run.axis_keys, title_for(run, gait, m))), heading)
            for m, heading in GRID_METRICS
            if m in tables
        ]
        parts.append(f'<h3>{esc(gait_label(run, gait))}</h3><div class="figs">{"".join(figs)}</div>')
    seeds = seed_table(run)
    parts.append(
        f"<details open><summary>each cell's seeds ({len(seeds)} trials)</summary>{frame_html(seeds)}</details>"
    )
    return Section("grid", title, "".join(parts))


def single_cell_figures(run: Run) -> str:
    """A one-cell run's own trial (its first seed) rerun with its time series, drawn in memory: its path, footfalls
    and joint angles (and a CPG's limit cycle); nothing is written into the run."""
    from sweep.trial.spec import trial_spec

    from .plots import describe, draw_figures
    from .rerun import record_trial

    rows = run.results.sort_values("seed_index")
    stored = rows.iloc[0]
    seed = int(stored["seed"])
    try:
        spec = trial_spec(run.config)
        row, rec = record_trial(spec, seed)
    except Exception as exc:  # a trial that cannot be rerun: said, the rest of the page still made
        return f'<p class="why">the trial\'s figures are left out: its rerun failed ({esc(first_line(exc))})</p>'
    again = "as stored" if row["distance_m"] == stored["distance_m"] else f"stored {stored['distance_m']:.3f} m"
    title = f"{describe(spec)}\nseed index {int(stored['seed_index'])} (seed {seed}): {row['speed_bls']:.2f} BL/s"
    figs = [
        img(figure_uri(fig), name.removeprefix("best_").removesuffix(".png"))
        for name, fig in draw_figures(rec, title).items()
    ]
    return (
        f"<p>a single cell (grid=none): its trial of seed index {int(stored['seed_index'])} (seed {seed}), rerun "
        f"with its time series, walked {row['distance_m']:.3f} m ({again})</p>"
        f'<div class="figs">{"".join(figs)}</div>'
    )


def best_section(run: Run, render: bool = False, say: Callable[[str], None] = print) -> Section:
    title = "Best cell"
    try:
        best = best_choice(run)
    except RunError as exc:
        return Section("best", title, why=f"no best cell: {exc}")
    choice = best.choice
    first = run.results.iloc[0]
    paper, which = paper_reference(str(first["robot"]))
    where = ", ".join(f"{k}={fmt(v)}" for k, v in choice.values.items()) or "the single cell"
    facts = [
        ("cell", where),
        ("speed", f"{choice.speed_bls:.3f} BL/s = {choice.speed_mps:.3f} m/s ({choice.distance_m:.2f} m)"),
        ("against the paper", f"{choice.speed_bls / paper:.0%} of {paper} BL/s, {which}"),
        ("seeds", f"mean of {choice.seeds}{planned_seeds(run, choice.seeds)}, none fell"),
        ("stable and feasible cells", f"{choice.stable_cells} of {choice.cells}"),
        *feasibility_facts(run, best),
    ]
    if choice.excluded:
        facts.append(("excluded", excluded_text(choice)))
    if choice.on_edge and not is_search(run):  # a search's points have no grid edge: its bounds are the header's
        facts.append(("note", f"at the edge of the grid in {', '.join(choice.on_edge)}: the optimum may lie beyond"))
    made_from = best_yaml_cell(run)
    if made_from is None:
        rerun = f"make best RUN={run.path} writes best.yaml, which reruns it"
    elif made_from != choice.cell_key:  # stale (made before a resume) or by another objective: not this card's
        rerun = f"make best RUN={run.path} rewrites best.yaml, which now holds another cell than this card's"
    else:
        rerun = f"python -m sweep --config-dir {run.path} --config-name best"
    facts.append(("rerun", rerun))
    partial = completion(run).line()
    body = (f'<p class="warn">partial: {esc(partial)}</p>' if partial else "") + facts_html(facts, code=("rerun",))
    if render:
        body += _render_missing(run, say)
        made_from = best_yaml_cell(run)
    present = [run.path / name for name in BEST_FIGURES if (run.path / name).is_file()]
    if not present:
        body += (
            '<p class="why">no gait plots or GIF in the run: <code>make plots video RUN=...</code> or '
            "<code>python -m analysis.report &lt;run&gt; --render</code> makes them</p>"
        )
    else:
        if made_from is not None and made_from != choice.cell_key:
            body += (
                "<p class=\"warn\">the plots below are of best.yaml's cell, another cell than this card's (chosen "
                "by another objective or other limits)</p>"
            )
        body += f'<div class="figs">{"".join(file_img(p) for p in present)}</div>'
    return Section("best", title, body)


def planned_seeds(run: Run, seeds: int) -> str:
    """`` of 3 planned`` when the best cell has fewer seeds in than the run's ``seeds``, else ""."""
    planned = int(run.config.get("seeds") or 1)
    return f" of {planned} planned" if seeds < planned else ""


def _render_missing(run: Run, say: Callable[[str], None]) -> str:
    """Make the best cell's missing gait plots and GIF (reruns its first seed); a line saying what was made."""
    from .plots import write_plots
    from .video import render_best

    made: list[Path] = []
    if not all((run.path / n).is_file() for n in BEST_FIGURES[:3]):
        made += write_plots(run.path)
    if not (run.path / "best.gif").is_file():
        made += list(render_best(run.path))
    for p in made:
        say(f"wrote {p}")
    return f'<p class="why">made by --render: {esc(", ".join(p.name for p in made))}</p>' if made else ""


def search_section(run: Run) -> Section:
    title = "Search"
    if not (run.path / JOURNAL_NAME).is_file():
        return Section("search", title, why=f"not a search run (no {JOURNAL_NAME})")
    try:
        study = load_study(run.path)
        df = trials_table(study)
    except (FileNotFoundError, RunError, ConfigError) as exc:  # ConfigError: a journal damaged inside
        return Section("search", title, why=f"the study cannot be read: {exc}")
    identity = study.user_attrs.get("identity", {})
    objective = identity.get("objective", "speed")
    space = list(identity.get("space") or [c for c in df.columns if c not in TABLE_COLUMNS])
    text = study_title(run, df, identity)
    any_stable = bool((df["result"] == "stable").any())
    figs = [img(figure_uri(draw_progress(df, objective, None, text)), "best so far against trials")]
    axes = point_axes(space)
    if axes is not None:
        maximize = study.direction.name == "MAXIMIZE"
        figs.append(img(figure_uri(draw_points(df, None, text, axes, maximize)), "the sampled points"))
    importance, _ = draw_importance(study, text, any_stable)
    figs.append(img(figure_uri(importance), "parameter importances"))
    notes = [
        '<p class="why">no grid run to compare with: <code>make optimize-report RUN=... ARGS="--grid &lt;grid '
        'run&gt;"</code> draws its best as a line</p>'
    ]
    if axes is None:
        notes.append(f'<p class="why">the sampled points are left out: the study searches one key ({esc(space)})</p>')
    ranked = df.sort_values(["result", "value"], ascending=[True, objective != "speed"], key=_stable_first)
    return Section(
        "search",
        title,
        f'<div class="figs">{"".join(figs)}</div>{"".join(notes)}'
        f"<details open><summary>trials, stable ones first, best first ({len(df)})</summary>"
        f"{frame_html(ranked)}</details>",
    )


def _stable_first(col: pd.Series) -> pd.Series:
    return col.ne("stable") if col.name == "result" else col


def robust_section(run: Run) -> Section:
    title = "Robustness"
    suites = sorted(run.path.glob(f"robust/*/{ROBUST_CSV}"))
    if not suites:
        return Section("robust", title, why=f"no robustness suite in the run (no robust/*/{ROBUST_CSV}): make robust")
    first = run.results.iloc[0]
    parts = []
    for csv in suites:
        try:
            table = read_table(csv)
        except (OSError, ValueError, KeyError) as exc:  # a damaged or foreign CSV: said, the others still shown
            why = f"no column {exc}" if isinstance(exc, KeyError) else first_line(exc)
            parts.append(
                f'<h3>{esc(csv.parent.name)}</h3><p class="warn">{esc(csv.name)} cannot be read: {esc(why)}</p>'
            )
            continue
        name, _, key = csv.parent.name.rpartition("-")
        seeds = int(table["seeds"].max()) if len(table) else 0
        text = suite_title(name or csv.parent.name, str(first["robot"]), key, seeds, str(first.get("controller", "")))
        parts.append(
            f"<h3>{esc(csv.parent.name)}</h3><p>{esc(bar_line(table, '≥'))}</p>"
            f"{frame_html(table[[c for c in ROBUST_SHOWN if c in table.columns]])}"
            f'<div class="figs">{img(figure_uri(draw_suite(table, text)), "survival and speed retained")}</div>'
        )
    return Section("robust", title, "".join(parts))


def run_delivery(run: Run) -> str:
    """How the run's gait reached the board: ``robot.delivery``, or null (the controller's own way: controller=skill
    plays on the board, the CPGs are streamed)."""
    delivery = OmegaConf.select(run.config, "robot.delivery")
    if delivery in ("stream", "skill"):
        return str(delivery)
    return "skill" if OmegaConf.select(run.config, "controller.name") == "skill" else "stream"


VIRTUAL_LINE = "python -m bittle.virtual --report virtual.json   # no robot: a virtual Bittle; it prints its port"


def _replay_lines(config: Path, delivery: str) -> list[str]:
    """The commands that replay ``config`` as the run delivered it (and the other way, said as such)."""
    if delivery == "skill":
        replay = f"python -m bittle replay {config}"
        return [
            f"{replay} --as-skill --dry-run skill.h   # no robot: the skill as a C array and its cycle",
            f"python -m bittle export {config} -o cpgF.h   # the same table for the firmware's Instinct file",
            VIRTUAL_LINE,
            f"{replay} --as-skill --port /dev/ttyUSB0   # uploads it with K: the board plays it",
            f"{replay} --stream --port /dev/ttyUSB0   # L frames instead: another gait than the sweep's",
        ]
    return [
        f"python -m bittle replay {config} --dry-run frames.txt   # no robot: the plan, every frame with its time",
        VIRTUAL_LINE,
        f"python -m bittle replay {config} --port /dev/ttyUSB0",
    ]


def _best_cell(run: Run) -> str | None:
    try:
        return best_choice(run).choice.cell_key
    except RunError:
        return None


def bittle_section(run: Run) -> Section:
    title = "Bittle"
    robot = str(run.results.iloc[0]["robot"])
    if robot != "bittle":
        return Section("bittle", title, why=f"a run of the {robot}, not the Bittle: nothing to replay on a board")
    config = run.path / BEST_NAME
    made_from = best_yaml_cell(run)
    if made_from is not None and made_from != _best_cell(run):  # never offer a best.yaml that is not this run's best
        return Section(
            "bittle",
            title,
            f'<p class="warn">{esc(config)} holds another cell than this run\'s best (made before a resume, or '
            f"by another objective or limits): <code>make best RUN={esc(run.path)}</code> rewrites it, then "
            "<code>python -m bittle replay</code> it</p>",
        )
    delivery = run_delivery(run)
    how = "as a skill the board plays (robot.delivery=skill)" if delivery == "skill" else "streamed as L frames"
    return Section(
        "bittle",
        title,
        f"<p>replay the best cell on a Bittle, {how}"
        + ("" if config.is_file() else " (after <code>make best</code> writes best.yaml)")
        + f":</p><pre>{esc(chr(10).join(_replay_lines(config, delivery)))}</pre>"
        + (predicted_cycle(config) if delivery == "skill" else predicted_pace(config)),
    )


DRY_RUN_TIMEOUT_S = 120.0
"""s: the replay's dry run plans the frames in seconds; bounded all the same."""


def predicted_pace(config: Path) -> str:
    """The frame pace per board that the replay's dry run predicts for ``config``, as it prints it.

    The replay's command is run (its frames go to a temporary folder, nothing to a robot), not imported: the
    analysis package does not import ``bittle`` (the layers contract), and the numbers are then the replay's own.
    """
    if not config.is_file():
        return '<p class="why">the predicted frame pace per board needs best.yaml (<code>make best</code>)</p>'
    with tempfile.TemporaryDirectory(prefix="report-dry-run-") as tmp:
        cmd = [sys.executable, "-m", "bittle", "replay", str(config), "--dry-run", str(Path(tmp) / "frames.txt")]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=DRY_RUN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return f'<p class="why">the predicted pace is left out: the dry run took over {DRY_RUN_TIMEOUT_S:g} s</p>'
    out = done.stdout.splitlines()
    start = next((i for i, line in enumerate(out) if line.startswith("predicted pace")), None)
    if done.returncode != 0 or start is None:
        why = (done.stderr.strip().splitlines() or ["no pace in its output"])[-1]
        return f'<p class="why">the predicted pace is left out: the dry run said {esc(why)}</p>'
    pace = [line for line in out[start:] if not line.startswith("dry run:")]
    return f"<p>predicted frame pace per board (the replay's dry run):</p><pre>{esc(chr(10).join(pace))}</pre>"


SKILL_LINES = ("skill for the", "predicted cycle on the", "K message")
"""The lines of a skill's dry run that say what the board plays and how long a cycle takes."""


def predicted_cycle(config: Path) -> str:
    """The gait cycle per board that the replay's skill dry run predicts for ``config``, as it prints it (run as a
    command, as :func:`predicted_pace` is)."""
    if not config.is_file():
        return '<p class="why">the predicted gait cycle per board needs best.yaml (<code>make best</code>)</p>'
    out, why = _dry_run(config, "skill.h", ["--as-skill"])
    lines = [line for line in out if line.startswith(SKILL_LINES)]
    if why is not None or not lines:
        return f'<p class="why">the predicted gait cycle is left out: the dry run said {esc(why or "no cycle")}</p>'
    return f"<p>what the board plays (the replay's dry run):</p><pre>{esc(chr(10).join(lines))}</pre>"


def _dry_run(config: Path, name: str, extra: list[str]) -> tuple[list[str], str | None]:
    """The replay's dry run of ``config``: its output lines, and why it failed (None if it did not)."""
    with tempfile.TemporaryDirectory(prefix="report-dry-run-") as tmp:
        cmd = [sys.executable, "-m", "bittle", "replay", str(config), *extra, "--dry-run", str(Path(tmp) / name)]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=DRY_RUN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return [], f"nothing within {DRY_RUN_TIMEOUT_S:g} s"
    if done.returncode != 0:
        return [], (done.stderr.strip().splitlines() or [f"exit {done.returncode}"])[-1]
    return done.stdout.splitlines(), None


def build_report(run: Run, damaged: list[tuple[Path, str]], render: bool = False, say=print) -> str:
    """The page of ``run`` as one HTML string."""
    first = run.results.iloc[0]
    kind = "search" if is_search(run) else "grid" if run.axis_keys else "single-cell"
    name = "/".join(run.path.parts[-2:])
    plays = ", ".join(gait_label(run, g) for g in sorted(run.results["gait"].unique()))
    heading = f"{first['robot']}, {first['controller']}, {plays}"
    sections = [
        grid_section(run),
        best_section(run, render, say),
        search_section(run),
        robust_section(run),
        bittle_section(run),
        Section(*sim_vs_robot(run.path)),
    ]
    nav = "".join(f'<a href="#{s.anchor}">{esc(s.title)}</a>' for s in sections if s.body)
    made = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return (
        f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{esc(heading)}: {kind} run '
        f"{esc(name)}</title><style>{CSS}</style></head><body>"
        f"<h1>{esc(heading)}: {kind} run {esc(name)}</h1><nav>{nav}</nav>"
        f'<section id="header"><h2>Run</h2>{header_section(run, damaged)}</section>'
        + "".join(section_html(s) for s in sections)
        + f"<footer>python -m analysis.report, {made}, from {esc(run.path)}</footer></body></html>\n"
    )


def write_report(run_dir: Path | str, render: bool = False, say=print) -> Path:
    """Build the page and write ``<run>/report.html`` atomically; RunError (nothing written) for a bad run."""
    from sweep.run.store import atomic_write

    run, damaged = load_checked(run_dir)
    for p, why in damaged:
        say(f"warning: skipped {p}, which cannot be read ({why}); the report says so")
    page = build_report(run, damaged, render, say)
    return atomic_write(run.path / REPORT_NAME, lambda tmp: tmp.write_text(page, encoding="utf-8"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis.report", description=__doc__.splitlines()[0])
    ap.add_argument("run", nargs="?", default=str(DEFAULT_RUN), help="run directory (default outputs/latest)")
    ap.add_argument("--render", action="store_true", help="rerun the best cell to make its missing plots and GIF")
    args = ap.parse_args(argv)
    say = functools.partial(print, file=sys.stderr)  # stdout says only what was written
    return write_and_report(lambda: [write_report(args.run, args.render, say)], error_status=EXIT_REFUSED)


if __name__ == "__main__":
    raise SystemExit(main())
