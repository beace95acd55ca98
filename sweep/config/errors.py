"""The errors the harness raises for bad input, each naming what was expected and what was found."""

from __future__ import annotations


class ConfigError(ValueError):
    """A config value is missing, of the wrong kind or out of range. The message starts with the dotted key."""


class StoreError(RuntimeError):
    """A run directory's data cannot take these rows (another schema, another harness version): one line, why."""


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message ("" for none): one line for a row or a refusal."""
    text = str(exc)
    return text.splitlines()[0] if text else ""


def error_line(exc: BaseException, empty: str = "") -> str:
    """``Type: first line of the message`` (``empty`` stands in for a message that is empty)."""
    return f"{type(exc).__name__}: {first_line(exc) or empty}".strip()
