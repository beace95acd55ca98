"""Command-line entry of ``python -m sweep``: Hydra composes the config, :func:`main` hands it to :func:`run_sweep`.

Exit status: 0 done; 1 the sweep ended with trials that no worker could run (resume the run), or the disk
refused a write (one line: which file, why); 2 a bad command line or config (nothing run); 130 Ctrl-C;
143 SIGTERM. Stopped either way, the finished trials are kept and a ``resume=`` completes the run.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import os
import shlex
import signal
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

import hydra
import yaml
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from sweep.commands import python_command
from sweep.config.compose import CONF_DIR, GROUPS, HYDRA_VERSION_BASE, default_option, options
from sweep.config.errors import ConfigError, StoreError
from sweep.config.schema import RobotConfig, register_schemas
from sweep.config.typed import typed
from sweep.overrides import check_overrides
from sweep.run.checks import search_name
from sweep.run.grid import count_cells, parse_axes
from sweep.run.grid_run import run_grid
from sweep.run.runner import stop_workers
from sweep.run.store import load_results
from sweep.run.summary import format_summary
from sweep.trial.delivery import SKILL, delivery_of

EXIT_NOT_FINISHED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143  # 128 + SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread: the sweep stops as on Ctrl-C (workers stopped, finished trials kept)."""


def _terminate(signum: int, frame: object) -> None:
    raise Terminated(f"signal {signum}")


SHOWN_METRICS = (
    "controller",
    "status",
    "fall_cause",
    "fall_time_s",
    "distance_m",
    "speed_mps",
    "speed_bls",
    "lateral_m",
    "yaw_rad",
    "roll_rms_rad",
    "pitch_rms_rad",
    "height_rms_m",
    "duty_LF",
    "duty_RF",
    "duty_LH",
    "duty_RH",
    "stride_hz",
    "contact_lag_RF",
    "contact_lag_LH",
    "contact_lag_RH",
    "cost_of_transport",
    "sim_steps",
    "wall_s",
    "error",
)


def resume_command(run_dir: Path, overrides: list[str]) -> str:
    """The command that completes this run, as a user pastes it: the run's own arguments and ``resume=<dir>``
    (a resume with other fixed values, or a search's without its search group, is refused)."""
    kept = [a for a in overrides if not a.startswith(("resume=", "hydra.run.dir="))]
    return shlex.join([python_command(), "-m", "sweep", *kept, f"resume={run_dir}"])


def resume_argv(argv: list[str]) -> list[str]:
    """``resume=<dir>`` means: run into that directory (Hydra's run dir), completing what is missing there."""
    resume = [a.split("=", 1)[1] for a in argv if a.startswith("resume=")]
    if not resume or resume[-1] in ("", "null"):
        return argv
    run = Path(resume[-1])
    if not (run / "results").is_dir():
        sys.stderr.write(f"error: resume={resume[-1]} is not a run directory (no results/ in it)\n")
        raise SystemExit(2)
    return [*(a for a in argv if not a.startswith("hydra.run.dir=")), f"hydra.run.dir={run}"]


HYDRA_FILES = {"config.yaml", "hydra.yaml", "overrides.yaml"}


def _drop_empty_run_dir(run_dir: Path) -> None:
    """A run refused before its first trial leaves no folder behind, if Hydra's own files are all it holds.

    Anything else in it (a user's folder passed as hydra.run.dir, an earlier run) is left untouched.
    """
    if not run_dir.is_dir() or {p.name for p in run_dir.iterdir()} != {".hydra"}:
        return
    hydra_dir = run_dir / ".hydra"
    if not hydra_dir.is_dir() or not {p.name for p in hydra_dir.iterdir()} <= HYDRA_FILES:
        return
    for p in hydra_dir.iterdir():
        p.unlink()
    hydra_dir.rmdir()
    run_dir.rmdir()


def stop_message(what: str, run_dir: Path, overrides: list[str]) -> str:
    """The line a stopped run ends with: where its trials are kept, or, stopped before any (its folder removed),
    that nothing was stored, with the run's command rather than a folder that is not there."""
    if run_dir.is_dir():
        resume = resume_command(run_dir, overrides)
        return f"{what}: the finished trials are kept in {run_dir}; complete the run with {resume}"
    kept = [a for a in overrides if not a.startswith("resume=")]  # a run dir given is made again, as asked
    command = shlex.join([python_command(), "-m", "sweep", *kept])
    return f"{what} before any trial was stored (no run directory is left): run it again with {command}"


def planning_note(cfg: DictConfig) -> str:
    """What a grid does before its first trial when that takes a while ("" otherwise): a CPG played on the board
    is sampled into a skill table once per cell (:func:`sweep.trial.controllers.skill_table.cpg_skill`)."""
    if search_name(cfg) != "none":
        return ""
    try:
        robot = typed(cfg.robot, RobotConfig, "robot")
        n = count_cells(parse_axes(cfg.grid.axes))
    except (ConfigError, KeyError, AttributeError):
        return ""  # the plan says what is wrong
    if n < 2 or str(cfg.controller.get("name")) != "cpg" or delivery_of(robot, "cpg") != SKILL:
        return ""
    return (
        f"robot.delivery=skill: sampling the CPG's limit cycle into the {robot.board.name}'s skill table for each of "
        f"the {n} cells before the first trial"
    )


def run_sweep(
    cfg: DictConfig, run_dir: Path | str, overrides: list[str] = (), say: Callable[[str], None] | None = None
) -> dict:
    """Run ``cfg`` into ``run_dir`` as the command line does: its study if it sets ``search``
    (:func:`sweep.run.search.run_search`), else its grid (:func:`sweep.run.grid_run.run_grid`); return the summary."""
    if search_name(cfg) == "none":
        return run_grid(cfg, run_dir, overrides, say)
    from sweep.run.search import run_search  # Optuna is imported by a study only, not by a grid's run

    return run_search(cfg, run_dir, overrides, say)


def summary_text(summary: dict) -> str:
    """The summary's lines, the study's among them for a search."""
    if not summary.get("search"):
        return format_summary(summary, "")
    from sweep.run.search import format_search

    return format_summary(summary, format_search(summary["search"]))


def report_single_cell(run_dir: Path) -> str:
    """Every shown metric of each seed, for a run of one cell ("" otherwise, or with nothing stored)."""
    try:
        df = load_results(run_dir)
    except FileNotFoundError:
        return ""
    if df["cell_key"].nunique() != 1:
        return ""
    cols = [c for c in SHOWN_METRICS if c in df.columns]
    table = df.sort_values("seed_index")[["seed_index", "seed", *cols]].set_index("seed_index").T
    return table.to_string(float_format=lambda v: f"{v:.4g}")


MULTIRUN = ("-m", "--multirun")


def help_text(conf_dir: Path = CONF_DIR) -> str:
    """``python -m sweep --help``: the config groups and their options, the grids and their axes, examples."""
    py = python_command()
    lines = [
        f"usage: {py} -m sweep [group=option ...] [key=value ...] [resume=<run dir>]",
        "",
        "Runs every cell of a grid (seeds trials each) in parallel and stores one row per trial under",
        "outputs/<date>/<time>/results/ (Parquet); trials already stored there are skipped.",
        "",
        "config groups (group=option; the default first):",
    ]
    for group in GROUPS:
        default = default_option(group, conf_dir)
        rest = [o for o in options(group, conf_dir) if o != default]
        lines.append(f"  {group:<11} {', '.join([default or '(none)', *rest])}")
    lines += ["", "grids (grid=<name>; an axis is swept, every other key keeps its value):"]
    for name in options("grid", conf_dir):
        axes = parse_axes(yaml.safe_load((conf_dir / "grid" / f"{name}.yaml").read_text()).get("axes") or {})
        shown = ", ".join(f"{a.key} ({len(a.values)} values)" for a in axes) or "a single cell"
        lines.append(f"  {name:<11} {shown}")
    lines += [
        "",
        "keys (see conf/config.yaml and conf/<group>/): seeds, n_jobs, backend=loky|dask, dask.address,",
        "  trial_timeout_s, retry_errors, wait_for_workers, progress, trial.duration_s, cpg.*, mapping.*, ...",
        "",
        "examples:",
        f"  {py} -m sweep                                        the paper's omega grid, trot, Laikago",
        f"  {py} -m sweep grid.axes.cpg.omega_swing=[2.5,3.5]    replace an axis's values",
        f"  {py} -m sweep +grid.axes.mapping.hip_range=[0.3,0.4] add an axis",
        f"  {py} -m sweep grid=none robot=bittle seeds=1         one cell on the Bittle",
        f"  {py} -m sweep resume=outputs/latest                  complete a stopped run (lost trials rerun)",
        f"  {py} -m sweep backend=dask dask.address=tcp://127.0.0.1:8786",
        "",
        "Hydra's multirun (-m) is not used: sweep values with grid axes, one group option per run.",
        "Hydra's own options: --hydra-help.",
    ]
    return "\n".join(lines)


def _asks_multirun(arg: str) -> bool:
    """``-m``, ``--multirun`` or a prefix argparse takes for it (``--mu``), or any override of ``hydra.mode``
    (``+hydra.mode=``, ``++hydra.mode=``, ``~hydra.mode``)."""
    if arg in MULTIRUN or (arg.startswith("--mu") and "--multirun".startswith(arg)):
        return True
    return arg.lstrip("+~").split("=", 1)[0] == "hydra.mode"


def precheck(argv: list[str]) -> None:
    """Check the command line before Hydra runs (and before it makes a run directory); exit 2 with the reason.

    ``--help`` prints :func:`help_text` and exits 0.
    """
    if "--help" in argv or "-h" in argv:
        print(help_text())
        raise SystemExit(0)
    if any(_asks_multirun(a) for a in argv):
        sys.stderr.write(
            "error: python -m sweep runs one grid per run, so Hydra's multirun (-m) is not supported: sweep a key "
            "with a grid axis (grid.axes.cpg.omega_swing=[2,3], +grid.axes.mapping.hip_range=[0.3,0.4]) and "
            "run each group option (gait=, robot=) as its own sweep\n"
        )
        raise SystemExit(EXIT_USAGE)
    try:
        check_overrides(argv)
    except ConfigError as exc:
        sys.stderr.write(f"error: {exc}\n")
        raise SystemExit(EXIT_USAGE) from None
    runs = [a.split("=", 1)[1] for a in argv if a.startswith(("resume=", "hydra.run.dir="))]
    if runs and runs[-1] not in ("", "null"):
        check_writable(Path(runs[-1]))


def exit_now(status: int | str | None) -> NoReturn:
    """End the process with ``status`` as ``SystemExit(status)`` would, without the interpreter's teardown.

    Once the run is stored and its summary printed, tearing down every module and object the run imported (pandas,
    pyarrow, Hydra) is a noticeable share of a one-cell run; nothing of the run is left to it. The exit
    handlers still run (logging's flush, joblib's temporary folders), then standard output and error are flushed,
    Python's and the C library's.
    """
    if isinstance(status, str):
        sys.stderr.write(status + "\n")
        status = 1
    code = 0 if status is None else int(status)
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed or broken pipe: nothing more can be said
        code = code or 1
    _flush_c_stdio()
    os._exit(code)


def _flush_c_stdio() -> None:
    """Flush the C library's output buffers (PyBullet prints through them), which ``os._exit`` does not."""
    import ctypes

    with contextlib.suppress(OSError, AttributeError, TypeError):  # no C library to look up by None (Windows)
        ctypes.CDLL(None).fflush(None)


def check_writable(run: Path) -> None:
    """An existing run directory must take writes (Hydra's ``.hydra/``, the results, config.yaml) before Hydra
    writes into it: exit 1 with one line (a read-only folder gave Hydra's traceback)."""
    if not run.is_dir():
        return
    probe = run / f".write-probe-{os.getpid()}"
    try:
        if (run / ".hydra").exists() and not (run / ".hydra").is_dir():
            raise NotADirectoryError(errno.ENOTDIR, "not a folder", str(run / ".hydra"))
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        where = exc.filename or run
        sys.stderr.write(f"error: cannot write in the run directory {run} ({where}: {exc.strerror or exc})\n")
        raise SystemExit(EXIT_NOT_FINISHED) from None


register_schemas()


@hydra.main(version_base=HYDRA_VERSION_BASE, config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> None:
    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    signal.signal(signal.SIGTERM, _terminate)
    # joblib warns, on a stop, that the trials in flight were cancelled: the one line below says what happened
    warnings.filterwarnings("ignore", message=r".*tasks which were still being processed", category=UserWarning)
    resume = resume_command(run_dir, list(hc.overrides.task))
    note = planning_note(cfg)
    if note:
        sys.stderr.write(note + "\n")
    try:
        summary = run_sweep(cfg, run_dir, overrides=list(hc.overrides.task))
    except (ConfigError, StoreError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        _drop_empty_run_dir(run_dir)
        raise SystemExit(EXIT_USAGE) from None
    except KeyboardInterrupt as exc:
        stop_workers()
        what = "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted"
        _drop_empty_run_dir(run_dir)
        sys.stderr.write(stop_message(what, run_dir, list(hc.overrides.task)) + "\n")
        raise SystemExit(EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED) from None
    except OSError as exc:
        if exc.errno is None:  # not the disk's refusal (a timeout, a lost connection): a bug to report in full
            raise
        stop_workers()
        where = f" {exc.filename}" if exc.filename else ""
        sys.stderr.write(
            f"error: cannot write{where}: {exc.strerror or exc}; the trials stored before are kept, "
            f"complete the run with {resume} once the disk takes writes\n"
        )
        raise SystemExit(EXIT_NOT_FINISHED) from None
    single = report_single_cell(run_dir)
    if single:
        print(single)
    print(summary_text(summary))
    if summary.get("damaged_in_run"):
        sys.stderr.write(
            f"error: {summary['damaged_in_run']} results files could not be read whole when they were merged and "
            f"were set aside (listed above): their trials are missing; {resume} runs them again\n"
        )
        raise SystemExit(EXIT_NOT_FINISHED)
    if summary.get("stranded"):
        sys.stderr.write(
            f"error: {summary['stranded']} trials were not run: no Dask worker was left for trial_timeout_s; they "
            f"are stored as infrastructure errors, which {resume} runs again once workers are back\n"
        )
        raise SystemExit(EXIT_NOT_FINISHED)
