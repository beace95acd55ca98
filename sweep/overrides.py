"""Command-line overrides checked against the schema before Hydra composes them, with suggestions.

Hydra rejects a misspelt key too, but its message proposes ``+key=value`` (which would add the typo) and it
exits before a run can say anything about grids. Here each ``key=value`` is looked up in the dataclass schema
(`sweep.config.Config`), in the config groups' files and in the selected grid's axes; an unknown one fails with
the key, what exists nearby, and how to add a grid axis.
"""

from __future__ import annotations

import dataclasses
import difflib
import re
import typing
from pathlib import Path
from typing import Any

import yaml

from sweep.config.compose import CONF_DIR, GROUPS, default_option, options
from sweep.config.errors import ConfigError
from sweep.config.schema import Config
from sweep.config.typed import optional_inner, schema_hints
from sweep.run.grid import parse_axes
from sweep.trial.controllers import CONTROLLERS
from sweep.trial.delivery import HOST_LOOP, SKILL, host_loop_refusal


def schema_keys(schema: type = Config, prefix: str = "") -> list[str]:
    """Every dotted key of the schema down to scalars (mappings with free keys end in ``.<name>``)."""
    out = (
        [] if schema is not Config else [f"controller.{k}" for c in CONTROLLERS.values() for k in schema_keys(c.schema)]
    )
    for f in dataclasses.fields(schema):
        key = f"{prefix}{f.name}"
        hint = optional_inner(schema_hints(schema)[f.name])
        if dataclasses.is_dataclass(hint):
            out += schema_keys(hint, key + ".")
        else:
            out.append(key)
    return out


_UNKNOWN = object()


def _hint(key: str, controller: str) -> Any:
    """The schema's type of a dotted key (Any below a free value), or _UNKNOWN if the schema has no such key."""
    node: Any = Config
    parts = key.split(".")
    if parts[0] == "controller" and len(parts) > 1:  # the keys of the controller the command line selects
        node, parts = CONTROLLERS[controller].schema if controller in CONTROLLERS else Any, parts[1:]
    for part in parts:
        node = optional_inner(node)
        if dataclasses.is_dataclass(node):
            hints = schema_hints(node)
            if part not in hints:
                return _UNKNOWN
            node = hints[part]
        elif typing.get_origin(node) is dict:
            node = typing.get_args(node)[1]  # any name is a key of a free mapping (robot.legs.LF, ...)
        else:
            return _UNKNOWN  # a scalar has no sub-keys
        if node is Any:
            return Any
    return node


def _known(key: str, controller: str) -> bool:
    return _hint(key, controller) is not _UNKNOWN


_INTEGER = re.compile(r"[+-]?\d[\d_]*")
_WORDS = {int: "an integer", float: "a number", bool: "true or false"}
_SHAPES = {str: "a string", list: "a list", dict: "a mapping"}


def check_value(key: str, value: str, hint: Any) -> None:
    """ConfigError if the command line's ``value`` cannot be of the schema's scalar type ``hint`` (int, float, bool).

    Hydra would refuse it too, but with a traceback-like page and exit status 1; null, interpolations, quoted
    strings and lists are left to Hydra.
    """
    hint = optional_inner(hint)
    if hint not in _WORDS or value in ("null", "~", "") or value.startswith(("${", "'", '"', "[", "{")):
        return
    if hint is int:
        ok = bool(_INTEGER.fullmatch(value))
    elif hint is bool:
        ok = value.lower() in ("true", "false")
    else:
        try:
            float(value)
            ok = value.lower() not in ("true", "false")
        except ValueError:
            ok = False
    if not ok:
        raise ConfigError(f"{key} must be {_WORDS[hint]}, got {value!r}")


def _selected(group: str, argv: list[str], conf_dir: Path) -> str:
    for arg in reversed(argv):
        if arg.startswith(f"{group}="):
            return arg.split("=", 1)[1]
    return default_option(group, conf_dir)


def _controller_name(option: str, conf_dir: Path) -> str:
    """The controller an option file of ``conf/controller`` names (its ``name`` key)."""
    path = conf_dir / "controller" / f"{option}.yaml"
    data = yaml.safe_load(path.read_text()) if path.is_file() else None
    return str(data.get("name", option)) if isinstance(data, dict) else option


def check_overrides(argv: list[str], conf_dir: Path = CONF_DIR) -> None:
    """Raise ConfigError for the first override naming a key, group option or grid axis that does not exist."""
    for arg in argv:
        if arg == "~search.space":  # deletion without a value
            arg = "~search.space=null"
        if arg.startswith("-") or "=" not in arg:
            continue
        key, value = arg.split("=", 1)
        if key.lstrip("+").startswith("search.space."):
            check_space_key(key, value, argv, conf_dir)
            continue
        if key.lstrip("+~") == "search.space" or arg.startswith("~search.space"):
            raise ConfigError(
                "search.space cannot be replaced or deleted as a whole (Hydra merges a mapping into the default "
                "space and refuses a deletion): set the keys to search, search.space.<key>={low: .., high: ..}, "
                "and take a default key out with ~search.space.<key>"
            )
        if key == "randomize":
            _check_preset_robot(value, _selected("robot", argv, conf_dir), conf_dir)
        if key.startswith(("+", "~", "hydra.", "hydra/")) or "@" in key:
            continue
        if key in GROUPS or ("/" in key and key.split("/", 1)[0] in GROUPS and (conf_dir / key).is_dir()):
            known = options(key, conf_dir)  # a group, or a group's own group (robot/motor)
            if value not in known:
                raise ConfigError(f"{key} must be one of {', '.join(known)} (files in conf/{key}/), got {value!r}")
            continue
        if key.startswith("grid.axes."):
            grid = _selected("grid", argv, conf_dir)
            path = conf_dir / "grid" / f"{grid}.yaml"
            axes = [a.key for a in parse_axes(yaml.safe_load(path.read_text()).get("axes") or {})]
            axis = key[len("grid.axes.") :]
            if axis not in axes and not any(a.startswith(axis + ".") for a in axes):
                raise ConfigError(
                    f"{key} is not an axis of grid {grid!r} (its axes: {', '.join(axes) or 'none'}); "
                    f"to add one, write +{key}={value}"
                )
            continue
        controller = _controller_name(_selected("controller", argv, conf_dir), conf_dir)
        hint = _hint(key, controller)
        if hint is _UNKNOWN:
            raise ConfigError(_unknown_key(key, arg, controller, conf_dir))
        _check_group_value(key, value, hint)
        _check_null(key, value, hint, arg)
        check_value(key, value, hint)
    _check_robot_files(argv, conf_dir)
    _check_delivery(argv, conf_dir)


def _check_robot_files(argv: list[str], conf_dir: Path) -> None:
    """A controller option whose values are the robot's own (``feedback@_here_: ${robot}`` in its defaults) needs
    a file for the selected robot: say which, in one line, rather than Hydra's missing-config page."""
    option, robot = _selected("controller", argv, conf_dir), _selected("robot", argv, conf_dir)
    path = conf_dir / "controller" / f"{option}.yaml"
    data = yaml.safe_load(path.read_text()) if path.is_file() else None
    for item in data.get("defaults") or [] if isinstance(data, dict) else []:
        if isinstance(item, dict):
            for group, choice in item.items():
                sub = str(group).split("@", 1)[0]
                if choice == "${robot}" and not (conf_dir / "controller" / sub / f"{robot}.yaml").is_file():
                    known = ", ".join(options(f"controller/{sub}", conf_dir))
                    raise ConfigError(
                        f"controller={option} takes the robot's own values from conf/controller/{sub}/<robot>.yaml, "
                        f"and robot={robot} has none (robots with one: {known}): write "
                        f"conf/controller/{sub}/{robot}.yaml"
                    )


def _check_delivery(argv: list[str], conf_dir: Path) -> None:
    """A skill played on the board cannot close a feedback controller's loop: name the option the command line
    chose (controller=cpg_imu is controller=cpg_feedback with the IMU's gains; the trial's check sees only the
    latter)."""
    delivery = [a.split("=", 1)[1] for a in argv if a.lstrip("+").startswith("robot.delivery=")]
    option = _selected("controller", argv, conf_dir)
    if delivery and delivery[-1] == SKILL and _controller_name(option, conf_dir) in HOST_LOOP:
        raise ConfigError(host_loop_refusal(option))


def _check_preset_robot(preset: str, robot: str, conf_dir: Path) -> None:
    """A randomisation preset named for one robot has that robot's ranges (1 m/s pushes are the Laikago's):
    refuse it on another robot."""
    robots = options("robot", conf_dir)
    if preset in robots and preset != robot:
        raise ConfigError(
            f"randomize={preset} holds the ranges of robot={preset}, got robot={robot}: use randomize={robot}"
            + ("" if robot in options("randomize", conf_dir) else " (or write conf/randomize/<name>.yaml)")
        )


def _unknown_key(key: str, arg: str, controller: str, conf_dir: Path) -> str:
    """The refusal of a key the schema does not have: the controllers that do have it, or the nearest keys."""
    if key.startswith("controller."):
        owners = [o for o in options("controller", conf_dir) if _known(key, _controller_name(o, conf_dir))]
        if owners:
            return (
                f"{key} is not a key of controller={controller}; it is a key of "
                f"{', '.join(f'controller={o}' for o in owners)}; got {arg!r}"
            )
    near = [k for k in difflib.get_close_matches(key, schema_keys(), n=4, cutoff=0.6) if k != key][:3]
    hint = f" (did you mean {' or '.join(near)}?)" if near else " (see conf/config.yaml and conf/<group>/)"
    return f"{key} is not a config key{hint}; got {arg!r}"


def _check_null(key: str, value: str, hint: Any, arg: str) -> None:
    """null on a key the schema does not make optional: one line naming the key (Hydra's page exits 1)."""
    if value not in ("null", "~") or hint is Any or optional_inner(hint) is not hint:
        return
    if dataclasses.is_dataclass(hint):
        expected = f"a group of the keys {', '.join(f.name for f in dataclasses.fields(hint))}"
    else:
        expected = _WORDS.get(hint) or _SHAPES.get(typing.get_origin(hint) or hint, "set")
    raise ConfigError(f"{key} must be {expected}, not null (the key is not optional); got {arg!r}")


def _check_group_value(key: str, value: str, hint: Any) -> None:
    """A key that holds a group of keys (``robot.board``) takes a mapping or null, not a scalar: say which keys."""
    inner = optional_inner(hint)
    if not dataclasses.is_dataclass(inner) or value in ("null", "~") or value.startswith(("{", "${")):
        return
    names = [f.name for f in dataclasses.fields(inner)]
    raise ConfigError(
        f"{key} holds the keys {', '.join(names)}, got {value!r}: set one of them, e.g. {key}.{names[0]}={value}"
        + (" (or null for none)" if inner is not hint else "")
    )


SPACE_LEAF = ("low", "high", "log")


def _search_space(option: str, conf_dir: Path) -> dict:
    """``space`` of ``conf/search/<option>.yaml``, or of the file of the group it starts from (its defaults)."""
    path = conf_dir / "search" / f"{option}.yaml"
    data = yaml.safe_load(path.read_text()) if path.is_file() else None
    if not isinstance(data, dict):
        return {}
    if "space" in data:
        return data["space"] or {}
    for item in data.get("defaults") or []:
        if isinstance(item, str) and item != "_self_" and item != option:
            return _search_space(item, conf_dir)
    return {}


def check_space_key(key: str, value: str, argv: list[str], conf_dir: Path) -> None:
    """A ``search.space.<config key>[.low|.high|.log]`` override must name a trial key, and an existing entry of
    the selected search's space unless it adds one with ``+``; ConfigError with the nearest keys otherwise."""
    from sweep.config.schema import TRIAL_GROUPS

    parts = key.lstrip("+")[len("search.space.") :].split(".")
    if parts[-1] in SPACE_LEAF:
        parts = parts[:-1]
    target = ".".join(parts)
    if target in TRIAL_GROUPS:
        return  # a whole group's entries, as a mapping
    controller = _controller_name(_selected("controller", argv, conf_dir), conf_dir)
    if parts[0] not in TRIAL_GROUPS or _hint(target, controller) in (_UNKNOWN, Any):
        trial_keys = [k for k in schema_keys() if k.split(".", 1)[0] in TRIAL_GROUPS]
        near = difflib.get_close_matches(target, trial_keys, n=3, cutoff=0.6)
        hint = f" (did you mean {' or '.join(near)}?)" if near else " (a scalar key of a trial group, e.g. cpg.gamma)"
        raise ConfigError(f"search.space.{target} is not a config key{hint}; got {key}={value}")
    if key.startswith("+"):
        return
    node: Any = _search_space(_selected("search", argv, conf_dir), conf_dir)
    for part in parts:
        node = node.get(part) if isinstance(node, dict) else None
    if node is None:
        raise ConfigError(
            f"search.space.{target} is not in the search space (see conf/search/none.yaml); to add it, write "
            f"+search.space.{target}={{low: .., high: ..}} (or a list of choices)"
        )
