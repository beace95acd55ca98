"""A conf/ YAML file's keys in order, each with its dotted path and its comments, which PyYAML drops."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import yaml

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


@dataclasses.dataclass
class _LineReader:
    """What reading a file line by line carries from one line to the next."""

    header: list[str] = dataclasses.field(default_factory=list)
    package: str = ""
    pending: list[str] = dataclasses.field(default_factory=list)  # comment lines above the next key
    keys: list[YamlKey] = dataclasses.field(default_factory=list)
    stack: list[tuple[int, str]] = dataclasses.field(default_factory=list)  # (indent, key) of the open mappings
    in_header: bool = True
    inline_col: int = -1  # column of the last key's inline '#': comment lines there continue it
    in_defaults: bool = False
    depth: int = 0  # open brackets of a flow collection that continues on the next lines

    def line(self, raw: str) -> None:
        stripped = raw.strip()
        if self.depth > 0:  # inside a flow mapping or list written over several lines: part of the last key's value
            self.depth += bracket_balance(split_comment(raw)[0])
        elif not stripped:
            if self.in_header and self.header:
                self.in_header = False
            self.pending = []
        elif stripped.startswith("#"):
            self.comment(stripped[1:].strip(), len(raw) - len(raw.lstrip()))
        else:
            self.in_header = False
            m = None if stripped.startswith("- ") else KEY.match(raw)
            if m is None:
                self.inline_col = -1
            else:
                self.key(raw, m)

    def comment(self, body: str, col: int) -> None:
        if body.startswith("@package"):
            self.package = body.split(None, 1)[1].strip() if " " in body else ""
        elif self.in_header:
            self.header.append(body)
        elif self.inline_col >= 0 and col == self.inline_col and self.keys:
            self.keys[-1].comment += " " + body
        else:
            self.pending.append(body)

    def key(self, raw: str, m: re.Match[str]) -> None:
        indent = len(m.group("indent"))
        key = m.group("key").strip("\"'")
        value, comment, at = split_comment(m.group("rest"))
        while self.stack and self.stack[-1][0] >= indent:
            self.stack.pop()
        path = [k for _, k in self.stack] + [key]
        if path == ["defaults"]:
            self.in_defaults = True
        elif indent == 0:
            self.in_defaults = False
        self.inline_col = (len(raw) - len(m.group("rest")) + at) if at >= 0 else -1
        if not self.in_defaults:
            note = " ".join([*self.pending, comment]).strip()
            self.keys.append(YamlKey(path, note, leaf=bool(value)))
        self.pending = []
        self.stack.append((indent, key))
        self.depth = max(0, bracket_balance(value))


def read_yaml(path: Path) -> YamlFile:
    """The keys of a YAML file in order, each with its dotted path and its comments (the lines above it and the
    text after it), plus the file's header comment. Only the block style the files of conf/ use is read."""
    text = path.read_text()
    data = yaml.safe_load(text)
    reader = _LineReader()
    for raw in text.splitlines():
        reader.line(raw)
    defaults = data.pop("defaults", []) if isinstance(data, dict) else []
    return YamlFile(" ".join(reader.header), reader.package, defaults, reader.keys, data)


def value_at(data: Any, path: list[str]) -> Any:
    for name in path:
        data = data[name]
    return data
