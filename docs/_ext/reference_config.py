"""The configuration reference: every group and file of conf/, key by key, with the schema's type and comment."""

from __future__ import annotations

import dataclasses
import inspect
import re
import types
import typing
from pathlib import Path
from typing import Any

from reference_markdown import code, md, table
from reference_yaml import YamlFile, read_yaml, value_at
from sphinx.util import logging

LOG = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "conf"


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
