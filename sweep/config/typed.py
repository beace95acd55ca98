"""Plain config data checked against a schema dataclass: unknown keys, missing values and wrong types are errors.

A plain-Python walk over the schema's fields, far cheaper than an OmegaConf merge; Hydra applies the same
schemas when it composes a config. Every error names the dotted key, what was expected and what was found.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from typing import Any

from omegaconf import DictConfig, OmegaConf

from sweep.config.errors import ConfigError


def fail(key: str, expected: str, found: object) -> typing.NoReturn:
    raise ConfigError(f"{key} must be {expected}, got {found!r}")


def positive(key: str, value: float, allow_zero: bool = False) -> None:
    """ConfigError naming ``key`` unless ``value`` is a finite number > 0 (>= 0 with ``allow_zero``)."""
    ok = value >= 0 if allow_zero else value > 0
    if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
        fail(key, ">= 0" if allow_zero else "> 0", value)


CONTROL_PERIOD = "control period (sim.dt * sim.control_every)"


def steps_per(key_a: str, a: float, key_b: str, b: float) -> int:
    """The whole number of ``b`` in ``a`` (e.g. CPG steps per control period); ConfigError naming both if not whole."""
    ratio = a / b
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise ConfigError(f"{key_a} = {a!r} s is not a whole number of {key_b} = {b!r} s (ratio {ratio:.6g})")
    return int(n)


@functools.cache
def schema_hints(schema: type) -> dict[str, Any]:
    """Field name -> type of a schema dataclass (evaluated once per class)."""
    return typing.get_type_hints(schema)


def optional_inner(hint: Any) -> Any:
    """X for Optional[X] (``X | None``); the hint itself otherwise."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return hint


def typed(node: DictConfig | dict, schema: type, key: str):
    """``node`` as an instance of dataclass ``schema``; ConfigError naming the first bad key under ``key``."""
    data = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    return convert(data, schema, key)


def convert(value: Any, hint: Any, key: str) -> Any:
    """``value`` converted to the type ``hint`` (dataclass, list, dict, Optional, scalar); ConfigError otherwise."""
    if dataclasses.is_dataclass(hint):
        return _convert_record(value, hint, key)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if value == "???":
        raise ConfigError(f"{key} must be set, got nothing")
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return convert(value, inner, key)
    if value is None:
        raise ConfigError(f"{key} must be set, got None")
    if origin is list:
        if not isinstance(value, (list, tuple)):
            fail(key, "a list", value)
        return [convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            fail(key, "a mapping", value)
        return {str(k): convert(v, args[1], f"{key}.{k}") for k, v in value.items()}
    if hint is Any:
        return value
    return _convert_scalar(value, hint, key)


def _convert_record(value: Any, schema: type, key: str) -> Any:
    """A mapping into the dataclass ``schema``: every field set, no unknown key."""
    names = [f.name for f in dataclasses.fields(schema)]
    if not isinstance(value, dict):
        fail(key, f"a mapping of {', '.join(names)}", value)
    hints = schema_hints(schema)
    unknown = sorted(set(value) - set(names))
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]} is not a config key (known keys of {key}: {', '.join(sorted(names))})")
    out = {}
    for name in names:
        if name not in value:
            raise ConfigError(f"{key}.{name} must be set, got nothing")
        out[name] = convert(value[name], hints[name], f"{key}.{name}")
    return schema(**out)


def _convert_scalar(value: Any, hint: Any, key: str) -> Any:
    """A bool, a finite float (an int is one), an int or a str, as ``hint`` says; a bool is no number."""
    if hint is bool:
        if not isinstance(value, bool):
            fail(key, "true or false", value)
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(key, "a number", value)
        if not math.isfinite(value):
            fail(key, "a finite number", value)
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(key, "an integer", value)
        return value
    if hint is str:
        if not isinstance(value, str):
            fail(key, "a string", value)
        return value
    raise TypeError(f"{key}: unsupported schema type {hint!r}")  # pragma: no cover - a schema bug
