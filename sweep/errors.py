"""The errors the harness raises for bad input, each naming what was expected and what was found."""

from __future__ import annotations


class ConfigError(ValueError):
    """A config value is missing, of the wrong kind or out of range. The message starts with the dotted key."""


class StoreError(RuntimeError):
    """A run directory's data cannot take these rows (another schema, another harness version): one line, why."""
