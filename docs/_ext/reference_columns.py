"""The result-column reference: a row's columns with their types and meanings, and the config columns per robot."""

from __future__ import annotations

import importlib
import inspect
import re
from typing import Any

from reference_markdown import md, table
from sphinx.util import logging

LOG = logging.getLogger(__name__)

# What each metric column means. The names come from sweep.trial.metrics.METRIC_COLUMNS at build time; a note
# for a column that no longer exists is a warning (the build fails), a new metric without a note shows a dash.
METRIC_NOTES = {
    "distance_m": "m, forward along the initial heading, at the end of the run",
    "speed_mps": "m/s, `distance_m` over the time walked (`walked_s`)",
    "speed_bls": "body lengths per second: `speed_mps` / `body_length_m` (BL as `robot.body_length` defines it)",
    "lateral_m": "m, sideways from the initial heading at the end (left positive)",
    "yaw_rad": "rad, heading change at the end, unwrapped (a full circle is 2π)",
    "yaw_max_rad": "rad, the largest heading change during the run, unwrapped",
    "height_rms_m": "m, RMS of the base height about the nominal standing height H",
    "roll_rms_rad": "rad, RMS roll",
    "roll_max_rad": "rad, largest absolute roll",
    "pitch_rms_rad": "rad, RMS pitch",
    "pitch_max_rad": "rad, largest absolute pitch",
    "duty_LF": "share of samples the foot is on the ground (after the first second, or the ramp if longer)",
    "duty_RF": "as `duty_LF`",
    "duty_LH": "as `duty_LF`",
    "duty_RH": "as `duty_LF`",
    "stride_hz": "Hz, 1 / median interval between LF's touchdowns",
    "contact_lag_RF": "cycles, touchdown phase against LF's",
    "contact_lag_LH": "cycles, touchdown phase against LF's",
    "contact_lag_RH": "cycles, touchdown phase against LF's",
    "contact_in_stance_half": "share of samples with the foot down while the oscillator is in its ω_stance half "
    "(y > 0), all legs pooled",
    "contact_in_swing_half": "the same in the ω_swing half (y ≤ 0)",
    "cost_of_transport": "Σ|τω|dt / (m g distance); only past 5 cm forward",
    "energy_j": "J, joint work: |τω| summed after every physics step",
    "tracking_rms_rad": "rad, RMS of measured minus commanded joint angle",
    "walked_s": "s, time walked (the run phase, up to a fall)",
    "slew_saturation": "share of the time the busiest servo is at its speed limit (0..1)",
    "torque_saturation": "share of the time the busiest servo is at its torque limit (0..1)",
    "frame_rate_hz": "Hz, frames the firmware board took per second; NaN without a board",
    "frames_skipped": "frames replaced by a newer one while the board was busy; NaN without a board",
}


# Row columns whose declaration in sweep/trial/row.py carries no comment (a comment there wins).
COLUMN_NOTES = {
    "trial_key": "hash of the trial's physical config, its seed, the model's fingerprint and the harness version",
    "cell_key": "hash of the cell's config (the trial key without the seed)",
    "gait": "`gait.name`",
    "robot": "`robot.name`",
    "controller": "`controller.name`",
    "seed": "the trial's seed, derived from the cell and `seed_index`; sets the oscillators' initial state",
    "seed_index": "0 .. `seeds` - 1 within the cell",
    "error": "the error's text; empty unless status is error",
    "fell": "a fall rule ended the trial",
    "fall_time_s": "s after the controller started; NaN if it stayed up",
    "fall_cause": "body_contact, roll, pitch or height; empty if it stayed up",
    "sim_steps": "physics steps simulated, settle included",
    "wall_s": "s of wall time the trial took",
    "body_length_m": "m, BL measured from the model at spawn (`robot.body_length`)",
    "harness_version": "`sweep.config.identity.HARNESS_VERSION`: bumped when a result changes meaning",
    "project_version": "the package's version",
    "git_commit": "the checkout's commit",
    "engine_version": "PyBullet's version",
    "host": "the machine's name",
    # the run phase, judged against robot.envelope (sweep/trial/effort.py): the joints every physics step, the
    # contacts with the floor and the feet at the last physics step of every control step
    "torque_peak_nm_abduction": "N·m, largest absolute torque of an abduction joint; NaN on a robot without them",
    "torque_peak_nm_hip": "N·m, largest absolute torque of a hip joint",
    "torque_peak_nm_knee": "N·m, largest absolute torque of a knee joint",
    "torque_rms_nm_abduction": "N·m, RMS torque of the abduction joints",
    "torque_rms_nm_hip": "N·m, RMS torque of the hip joints",
    "torque_rms_nm_knee": "N·m, RMS torque of the knee joints",
    "joint_speed_peak_rad_s": "rad/s, largest absolute speed of a driven joint",
    "envelope_exceeded_share": "share of joint samples above the real robot's torque-speed line (`robot.envelope`, "
    "at the speed the torque was applied at) or past its no-load speed",
    "range_exceeded_share": "share of joint samples outside the joint range of `robot.envelope`",
    "power_mean_w": "W, mean over steps of the joints' positive mechanical power Σ max(0, τω)",
    "power_peak_w": "W, its largest value in a step",
    "friction_cone_share": "share of the feet's stance contact samples (contact points with normal force, read at "
    "each control step) at the friction limit: friction force ≥ 0.99 µN, µ the floor's times the foot's",
    "slip_speed_median_mps": "m/s, median horizontal speed of a foot while it is down, read at each control step",
    "grf_peak_bw": "largest total normal force of the feet at a control step's reading over the robot's weight",
    "flight_share": "share of control steps with no foot down",
    "feasible": "no limit of `robot.feasibility` crossed over the run (false without a run phase); a fall is "
    "separate (`fell`)",
    "infeasible_cause": "the `robot.feasibility` limit whose allowance ran out first: envelope, range, "
    "friction_cone or flight; no_run without a run phase (fell while settling, or failed); empty if feasible",
}


def dict_comments(module: Any, name: str) -> dict[str, str]:
    """Comments after the entries ``"key": type,`` of a dict literal ``name`` in a module's source."""
    src = inspect.getsource(module).splitlines()
    out: dict[str, str] = {}
    inside = False
    for line in src:
        if re.match(rf"^{name}\b.*=\s*\{{", line):
            inside = True
            continue
        if inside:
            if line.startswith("}"):
                break
            m = re.match(r'\s+"(\w+)":\s*[\w.]+,\s*(?:#\s?(.*))?$', line)
            if m and m.group(2):
                out[m.group(1)] = m.group(2).strip()
    return out


def check_notes(row: Any, metrics: Any) -> None:
    """A warning (the build fails) for each note whose column no longer exists."""
    declared = {**row.KEY_COLUMNS, **row.OUTCOME_COLUMNS, **row.PROVENANCE_COLUMNS}
    for name in COLUMN_NOTES:
        if name not in declared:
            LOG.warning("docs/_ext/reference_columns.py: COLUMN_NOTES names %s, not a column of sweep.trial.row", name)
    for name in METRIC_NOTES:
        if name not in metrics.METRIC_COLUMNS:
            LOG.warning("docs/_ext/reference_columns.py: METRIC_NOTES names %s, not a metric column", name)


def row_columns(row: Any, metrics: Any) -> list[str]:
    """The identity, outcome and provenance sections: each column of sweep.trial.row with its type and meaning."""

    def rows_of(cols: dict[str, type], notes: dict[str, str]) -> list[list[str]]:
        rows = []
        for name, typ in cols.items():
            note = notes.get(name) or METRIC_NOTES.get(name) or COLUMN_NOTES.get(name, "—")
            kind = "metric" if name in metrics.METRIC_COLUMNS else ""
            rows.append([f"`{name}`", typ.__name__, kind, md(note)])
        return rows

    return [
        "## Identity\n",
        "Added by the runner: which trial this is (`sweep.trial.row.KEY_COLUMNS`).\n",
        table(["column", "type", "", "meaning"], rows_of(row.KEY_COLUMNS, dict_comments(row, "KEY_COLUMNS"))),
        "## Outcome and metrics\n",
        "Filled by the trial (`sweep.trial.row.OUTCOME_COLUMNS`; the metrics are "
        "`sweep.trial.metrics.METRIC_COLUMNS`, computed by `episode_metrics` and `actuator_metrics`). SI units; "
        "NaN where a metric is undefined (no strides, no board).\n",
        table(["column", "type", "", "meaning"], rows_of(row.OUTCOME_COLUMNS, dict_comments(row, "OUTCOME_COLUMNS"))),
        "`error_kind` is one of " + ", ".join(f"`{k}`" for k in row.ERROR_KINDS) + "; "
        "a resume reruns " + ", ".join(f"`{k}`" for k in row.RETRIED_KINDS) + " rows.\n",
        "## Provenance\n",
        "Where and with what the trial ran (`sweep.trial.row.PROVENANCE_COLUMNS`).\n",
        table(
            ["column", "type", "", "meaning"],
            rows_of(row.PROVENANCE_COLUMNS, dict_comments(row, "PROVENANCE_COLUMNS")),
        ),
    ]


def config_columns() -> list[str]:
    """The config columns section: the dotted keys of both shipped robots' default configs, with Arrow types."""
    from omegaconf import OmegaConf

    from sweep.config.compose import compose_config
    from sweep.config.schema import TRIAL_GROUPS

    out = [
        "## Config columns\n",
        "Every parameter of the trial groups (" + ", ".join(f"`{g}`" for g in TRIAL_GROUPS) + ") is a column "
        "named by its dotted key, typed by the schema; lists are JSON text. The keys of the two shipped robots' "
        "default configs (`python -m sweep` and `python -m sweep robot=bittle`):\n",
    ]
    try:
        store = importlib.import_module("sweep.run.store")
        per_robot = {}
        for robot in ("laikago", "bittle"):
            cfg = OmegaConf.to_container(compose_config([f"robot={robot}"]), resolve=True)
            _, arrow = store.config_columns({g: cfg[g] for g in TRIAL_GROUPS})
            per_robot[robot] = {k: str(t) for k, t in arrow.items()}
    except Exception as exc:  # noqa: BLE001 - any failure is a docs build failure, said as a warning
        LOG.warning("docs: could not list the config columns (%s: %s)", type(exc).__name__, exc)
        return out
    keys = sorted(set(per_robot["laikago"]) | set(per_robot["bittle"]))
    rows = []
    for k in keys:
        types_ = {per_robot[r].get(k) for r in per_robot} - {None}
        where = [r for r in per_robot if k in per_robot[r]]
        rows.append([f"`{k}`", " / ".join(sorted(types_)), "both" if len(where) == 2 else where[0]])
    return [*out, table(["column", "Arrow type", "robots"], rows)]


def columns_page() -> str:
    row = importlib.import_module("sweep.trial.row")
    metrics = importlib.import_module("sweep.trial.metrics")
    check_notes(row, metrics)
    out = [
        "<!-- generated by docs/_ext/harness_reference.py at build time: edit sweep/trial/row.py -->\n",
        md(" ".join((inspect.getdoc(row) or "").split())) + "\n",
    ]
    return "\n".join([*out, *row_columns(row, metrics), *config_columns()])
