"""Sphinx extension: the configuration and result-column reference, generated at build time.

When the builder starts, this writes two MyST Markdown files under ``docs/reference/_generated/`` (git-ignored),
which ``reference/config.md`` and ``reference/columns.md`` include:

- ``config.md``: every group of ``conf/`` and every file of it, key by key: the type from the group's schema
  (:mod:`sweep.config.schema`, or the controller's own schema from :data:`sweep.trial.controllers.CONTROLLERS`),
  what the schema's comment says, and the value and comment written in the YAML file. Values are never copied
  into the docs: a changed YAML file changes the page at the next build.
- ``columns.md``: the columns of a result row (:mod:`sweep.trial.row`, metrics from
  :data:`sweep.trial.metrics.METRIC_COLUMNS`) with their types and comments, and the config columns a trial of
  each shipped robot adds (:func:`sweep.run.store.config_columns` on the composed default config).

Anything that cannot be read is a Sphinx warning, so ``make docs`` (warnings as errors) fails rather than
publishing a reference with a hole in it.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
import types
import typing
from pathlib import Path
from typing import Any

import yaml
from sphinx.util import logging

LOG = logging.getLogger(__name__)

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
CONF = ROOT / "conf"
OUT = DOCS / "reference" / "_generated"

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
    # every physics step of the run phase, judged against robot.envelope (sweep/trial/effort.py)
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
    "friction_cone_share": "share of the feet's stance contact samples (contact points with normal force) at the "
    "friction limit: friction force ≥ 0.99 µN, µ the floor's times the foot's",
    "slip_speed_median_mps": "m/s, median horizontal speed of a foot while it is down, read at each control step",
    "grf_peak_bw": "largest total normal force of the feet in a step over the robot's weight",
    "flight_share": "share of steps with no foot down",
    "feasible": "no limit of `robot.feasibility` crossed over the run (false without a run phase); a fall is "
    "separate (`fell`)",
    "infeasible_cause": "the `robot.feasibility` limit whose allowance ran out first: envelope, range, "
    "friction_cone or flight; no_run without a run phase (fell while settling, or failed); empty if feasible",
}


# ---------------------------------------------------------------- Markdown text


def md(text: str) -> str:
    """Plain text for a Markdown table cell: code spans kept, everything else escaped; a docstring's Sphinx role
    (``:data:`X```) becomes MyST's (``{py:data}`X```), a link where the name resolves."""
    text = re.sub(r":(?:py:)?(\w+):`([^`]+)`", r"{py:\1}`\2`", text)
    parts = re.split(r"(`[^`]*`)", text)
    out = []
    for part in parts:
        if part.startswith("`") and part.endswith("`") and len(part) > 1:
            out.append(part.replace("|", "\\|"))
        else:
            out.append(re.sub(r"([\\*_\[\]<>|$~#])", r"\\\1", part))
    return "".join(out)


def code(value: Any) -> str:
    """A value as inline code in a table cell."""
    if isinstance(value, str):
        text = value
    else:
        text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
        if text.endswith("\n..."):
            text = text[:-4].strip()
        text = text.removesuffix("...").strip()
    if len(text) > 200:  # a long value (a leg's joint names) is in its file; the table stays readable
        text = text[:197] + "..."
    text = text.replace("|", "\\|").replace("`", "'")
    return f"`{text}`" if text else "`''`"


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell.replace("\n", " ") for cell in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- schemas


def type_name(hint: Any) -> str:
    if hint is Any:
        return "any"
    if hint is type(None):
        return "null"
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_name(a) for a in typing.get_args(hint))
    if origin is not None:
        args = ", ".join(type_name(a) for a in typing.get_args(hint))
        return f"{getattr(origin, '__name__', str(origin))}[{args}]"
    return getattr(hint, "__name__", str(hint))


def field_comments(cls: type) -> dict[str, str]:
    """The comment after each field of a dataclass (and comment lines right below it), from its source."""
    try:
        lines = inspect.getsource(cls).splitlines()
    except (OSError, TypeError):
        return {}
    out: dict[str, str] = {}
    last = None
    for line in lines:
        m = re.match(r"\s+(\w+)\s*:[^#]*?(?:#\s?(.*))?$", line)
        if m and not line.strip().startswith("#"):
            last = m.group(1)
            if m.group(2):
                out[last] = m.group(2).strip()
            continue
        c = re.match(r"\s+#\s?(.*)$", line)
        if c and last is not None and last in out:
            out[last] += " " + c.group(1).strip()
        else:
            last = None if not c else last
    return out


def hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def inner(hint: Any) -> Any:
    """``X | None`` -> X."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return hint


def lookup(cls: Any, path: list[str]) -> tuple[Any, str]:
    """(type hint, schema comment) of a dotted path below a schema; (None, "") when the schema does not say."""
    hint: Any = cls
    comment = ""
    for name in path:
        h = inner(hint)
        if dataclasses.is_dataclass(h):
            fields = hints(h)
            if name not in fields:
                return None, ""
            comment = field_comments(h).get(name, "")
            hint = fields[name]
        elif typing.get_origin(h) is dict:
            hint, comment = typing.get_args(h)[1], ""
        elif h is Any:
            return Any, ""
        else:
            return None, ""
    return hint, comment


# ---------------------------------------------------------------- YAML with its comments

KEY = re.compile(r"""^(?P<indent>\s*)(?P<key>[A-Za-z_+][\w.+\-]*|"[^"]*"|'[^']*')\s*:(?P<rest>.*)$""")


def split_comment(rest: str) -> tuple[str, str, int]:
    """(value text, comment, column of '#' within rest or -1) of the text after a key's colon."""
    quote = None
    for i, ch in enumerate(rest):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "#" and (i == 0 or rest[i - 1].isspace()):
            return rest[:i].strip(), rest[i + 1 :].strip(), i
    return rest.strip(), "", -1


def bracket_balance(text: str) -> int:
    """Opening minus closing brackets of a YAML flow value, quotes skipped."""
    text = re.sub(r"\"[^\"]*\"|'[^']*'", "", text)
    return text.count("{") + text.count("[") - text.count("}") - text.count("]")


@dataclasses.dataclass
class YamlKey:
    path: list[str]
    comment: str
    leaf: bool  # False: a block mapping whose keys follow


@dataclasses.dataclass
class YamlFile:
    header: str  # the comment block at the top
    package: str  # "# @package X", or ""
    defaults: list[Any]
    keys: list[YamlKey]
    data: Any


def read_yaml(path: Path) -> YamlFile:
    """The keys of a YAML file in order, each with its dotted path and its comments (the lines above it and the
    text after it), plus the file's header comment. Only the block style the files of conf/ use is read."""
    text = path.read_text()
    data = yaml.safe_load(text)
    header: list[str] = []
    package = ""
    pending: list[str] = []
    keys: list[YamlKey] = []
    stack: list[tuple[int, str]] = []
    in_header = True
    inline_col = -1
    in_defaults = False
    depth = 0  # open brackets of a flow collection that continues on the next lines
    for raw in text.splitlines():
        stripped = raw.strip()
        if depth > 0:  # inside a flow mapping or list written over several lines: part of the last key's value
            depth += bracket_balance(split_comment(raw)[0])
            continue
        if not stripped:
            if in_header and header:
                in_header = False
            pending = []
            continue
        if stripped.startswith("#"):
            body = stripped[1:].strip()
            col = len(raw) - len(raw.lstrip())
            if body.startswith("@package"):
                package = body.split(None, 1)[1].strip() if " " in body else ""
            elif in_header:
                header.append(body)
            elif inline_col >= 0 and col == inline_col and keys:
                keys[-1].comment += " " + body
            else:
                pending.append(body)
            continue
        in_header = False
        if stripped.startswith("- "):
            inline_col = -1
            continue
        m = KEY.match(raw)
        if not m:
            inline_col = -1
            continue
        indent = len(m.group("indent"))
        key = m.group("key").strip("\"'")
        value, comment, at = split_comment(m.group("rest"))
        while stack and stack[-1][0] >= indent:
            stack.pop()
        path_ = [k for _, k in stack] + [key]
        if path_ == ["defaults"]:
            in_defaults = True
        elif indent == 0:
            in_defaults = False
        inline_col = (len(raw) - len(m.group("rest")) + at) if at >= 0 else -1
        if not in_defaults:
            note = " ".join([*pending, comment]).strip()
            keys.append(YamlKey(path_, note, leaf=bool(value)))
        pending = []
        stack.append((indent, key))
        depth = max(0, bracket_balance(value))
    defaults = data.pop("defaults", []) if isinstance(data, dict) else []
    return YamlFile(" ".join(header), package, defaults, keys, data)


def value_at(data: Any, path: list[str]) -> Any:
    for name in path:
        data = data[name]
    return data


# ---------------------------------------------------------------- the config page


def group_schema(group: str, yf: YamlFile, path: Path | None = None) -> tuple[Any, str]:
    """(schema class or None, its dotted name) of one file of a group."""
    from sweep.config.schema import Config

    if group == "controller":
        from sweep.trial.controllers import CONTROLLERS

        name = (yf.data or {}).get("name") if isinstance(yf.data, dict) else None
        if name is None and path is not None and path.parent.name == "feedback":  # a robot's cpg_feedback gains
            name = "cpg_feedback"
        if name not in CONTROLLERS:
            return None, ""
        cls = CONTROLLERS[name].schema
        return cls, f"{cls.__module__}.{cls.__qualname__}"
    if yf.package == "_global_":  # an experiment: keys of any group, from the top
        return Config, "sweep.config.schema.Config"
    target = yf.package or group
    hint, _ = lookup(Config, target.split("."))
    h = inner(hint) if hint is not None else None
    if h is not None and dataclasses.is_dataclass(h):
        return h, f"{h.__module__}.{h.__qualname__}"
    if h is not None:  # a dict-typed key (perturb.randomize)
        return hint, f"sweep.config.schema.Config: {target}"
    return None, ""


def describe_defaults(defaults: list[Any]) -> str:
    items = []
    for d in defaults:
        if isinstance(d, dict):
            for k, v in d.items():
                items.append(f"`{k}: {v}`")
        elif d != "_self_":
            items.append(f"`{d}`")
    return ", ".join(items)


def file_section(group: str, path: Path, default: str) -> list[str]:
    yf = read_yaml(path)
    schema, schema_name = group_schema(group, yf, path)
    option = path.stem
    rel = path.relative_to(ROOT).as_posix()
    title = f"`{group}={option}`" if group not in ("robust",) and path.parent.name == group else f"`{rel}`"
    if option == default:
        title += " (default)"
    out = [f"### {title}\n", f"File `{rel}`."]
    if yf.package:
        out[-1] += f" Fills `{yf.package}`."
    if schema_name:
        out[-1] += f" Schema: `{schema_name}`."
    if yf.defaults:
        out[-1] += f" Starts from {describe_defaults(yf.defaults)}."
    out.append("")
    if yf.header:
        out += [md(yf.header), ""]
    rows = []
    for k in yf.keys:
        if not k.leaf and not k.comment:
            continue
        dotted = ".".join(k.path)
        if schema is not None:
            hint, scomment = lookup(schema, k.path)
            if hint is None:
                LOG.warning("%s: key %s is not in the schema %s", rel, dotted, schema_name)
                tname = "?"
            else:
                tname = type_name(hint)
        else:
            tname, scomment = "", ""
        prefix = "" if yf.package == "_global_" else yf.package or (group if group not in ("robust",) else "")
        full = f"{prefix}.{dotted}" if prefix else dotted
        try:
            value = code(value_at(yf.data, k.path)) if k.leaf else ""
        except (KeyError, TypeError):
            value = ""
        note = k.comment or (f"(schema) {scomment}" if scomment else "")
        rows.append([f"`{full}`", md(tname), value, md(note)])
    if rows:
        out.append(table(["key", "type", "value", "comment (the YAML file's, else the schema's)"], rows))
    elif isinstance(yf.data, dict) and not yf.data:
        out.append("Empty: `{}`.\n")
    return out


def config_page() -> str:
    from sweep.config.compose import default_option
    from sweep.config.schema import Config

    out = [
        "<!-- generated by docs/_ext/harness_reference.py at build time: edit conf/ or the schemas, not this -->\n",
        "## Top level: `conf/config.yaml`\n",
    ]
    yf = read_yaml(CONF / "config.yaml")
    out += [md(yf.header), "", f"Defaults list: {describe_defaults(yf.defaults)}.", ""]
    rows = []
    for k in yf.keys:
        if k.path[0] == "hydra" or (not k.leaf and not k.comment):
            continue
        hint, scomment = lookup(Config, k.path)
        if hint is None:
            LOG.warning("conf/config.yaml: key %s is not in sweep.config.schema.Config", ".".join(k.path))
        note = k.comment or (f"(schema) {scomment}" if scomment else "")
        value = code(value_at(yf.data, k.path)) if k.leaf else ""
        rows.append([f"`{'.'.join(k.path)}`", md(type_name(hint) if hint else "?"), value, md(note)])
    out.append(table(["key", "type", "value", "comment (the YAML file's, else the schema's)"], rows))
    groups = sorted(p for p in CONF.iterdir() if p.is_dir() and not p.name.startswith(("_", ".")))
    for gdir in groups:
        group = gdir.name
        default = default_option(group) if group != "robust" else ""
        files = sorted(gdir.glob("*.yaml"))
        if group == "robust":
            out.append("## Robustness suites: `conf/robust/`\n")
            out.append(
                "Not a Hydra group: `python -m analysis.robust` (`make robust`) reads the file of the tested "
                "config's robot. Each condition is a set of overrides on the tested config.\n"
            )
        else:
            names = ", ".join(f"`{f.stem}`" for f in files)
            out.append(f"## `{group}`\n")
            out.append(f"Options: {names}; `conf/config.yaml` selects `{default or '—'}`.\n")
            hint, scomment = lookup(Config, [group])
            h = inner(hint) if hint is not None else None
            if h is not None and dataclasses.is_dataclass(h):
                doc = inspect.getdoc(h) or ""
                if doc and not doc.startswith(h.__name__ + "("):
                    out.append(md(doc) + "\n")
            elif scomment:
                out.append(md(scomment) + "\n")
        for f in files:
            out += file_section(group, f, default)
        for sub in sorted(d for d in gdir.iterdir() if d.is_dir()):  # values a group's option picks by robot
            out.append(f"### `conf/{group}/{sub.name}/`: per robot\n")
            out.append(f"Picked by the robot group (`{sub.name}@_here_: ${{robot}}` in an option's defaults).\n")
            for f in sorted(sub.glob("*.yaml")):
                out += file_section(group, f, "")
    return "\n".join(out)


# ---------------------------------------------------------------- the columns page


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


def columns_page() -> str:
    from omegaconf import OmegaConf

    row = importlib.import_module("sweep.trial.row")
    metrics = importlib.import_module("sweep.trial.metrics")
    from sweep.config.compose import compose_config
    from sweep.config.schema import TRIAL_GROUPS

    declared = {**row.KEY_COLUMNS, **row.OUTCOME_COLUMNS, **row.PROVENANCE_COLUMNS}
    for name in COLUMN_NOTES:
        if name not in declared:
            LOG.warning("docs/_ext/harness_reference.py: COLUMN_NOTES names %s, not a column of sweep.trial.row", name)
    for name in METRIC_NOTES:
        if name not in metrics.METRIC_COLUMNS:
            LOG.warning("docs/_ext/harness_reference.py: METRIC_NOTES names %s, not a metric column", name)

    def rows_of(cols: dict[str, type], notes: dict[str, str]) -> list[list[str]]:
        rows = []
        for name, typ in cols.items():
            note = notes.get(name) or METRIC_NOTES.get(name) or COLUMN_NOTES.get(name, "—")
            kind = "metric" if name in metrics.METRIC_COLUMNS else ""
            rows.append([f"`{name}`", typ.__name__, kind, md(note)])
        return rows

    out = [
        "<!-- generated by docs/_ext/harness_reference.py at build time: edit sweep/trial/row.py -->\n",
        md(" ".join((inspect.getdoc(row) or "").split())) + "\n",
    ]
    out += [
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
        return "\n".join(out)
    keys = sorted(set(per_robot["laikago"]) | set(per_robot["bittle"]))
    rows = []
    for k in keys:
        types_ = {per_robot[r].get(k) for r in per_robot} - {None}
        where = [r for r in per_robot if k in per_robot[r]]
        rows.append([f"`{k}`", " / ".join(sorted(types_)), "both" if len(where) == 2 else where[0]])
    out.append(table(["column", "Arrow type", "robots"], rows))
    return "\n".join(out)


# ---------------------------------------------------------------- Sphinx hooks


def write_if_changed(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def generate(app: Any) -> None:
    for name, build in (("config.md", config_page), ("columns.md", columns_page)):
        try:
            text = build()
        except Exception as exc:  # noqa: BLE001 - said as a warning: the build fails under -W
            LOG.warning("docs: generating reference/_generated/%s failed: %s: %s", name, type(exc).__name__, exc)
            text = f"*(generation failed: {type(exc).__name__})*\n"
        write_if_changed(OUT / name, text)


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", generate)
    # the included files are read by the including pages: a change to conf/ must rebuild them
    app.connect("env-get-outdated", lambda app, env, added, changed, removed: ["reference/config", "reference/columns"])
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
