"""How a user types this project's commands: the interpreter that runs them, as a path they can paste."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def python_command() -> str:
    """``.venv/bin/python`` (relative, when the interpreter lives below the working directory), else its path."""
    exe = Path(sys.executable)
    try:
        rel = exe.relative_to(Path.cwd())
    except ValueError:
        return str(exe) if "venv" in str(exe) else "python"
    return os.path.join(".", str(rel)) if not str(rel).startswith(".") else str(rel)
