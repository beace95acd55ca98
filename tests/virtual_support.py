"""Helpers for the tests of ``python -m bittle.virtual``: start one in its own process, talk to it with plain
pyserial as Petoi's own tool does, stop it with a signal and read its report. Every wait has a deadline and says
what it waited for."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import serial

START_S = 60.0
"""s a virtual Bittle may take to print its port (imports, the world's build) on a loaded machine."""
STOP_S = 60.0
"""s it may take to stop: the physics catches up with the board's clock first."""


@dataclass
class Virtual:
    proc: subprocess.Popen
    port: str
    report_path: Path
    info: str  # its second line

    def stop(self, sig: int = signal.SIGTERM) -> dict:
        """Send ``sig``, wait for the exit (status 0), and return the report it wrote."""
        self.proc.send_signal(sig)
        try:
            out, err = self.proc.communicate(timeout=STOP_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise AssertionError(f"the virtual Bittle did not stop within {STOP_S:g} s of {sig!r}") from None
        assert self.proc.returncode == 0, err.decode()
        self.proc_out = out.decode()
        self.last_line = self.proc_out.strip().splitlines()[-1]
        return json.loads(self.report_path.read_text())


def cpu_wait_s(pid: int | str = "self") -> float | None:
    """s the process has waited, runnable, for a CPU (another job on the cores): the second field of Linux's
    ``/proc/<pid>/schedstat`` (ns); None where there is none."""
    try:
        return int(Path(f"/proc/{pid}/schedstat").read_text().split()[1]) / 1e9
    except (OSError, IndexError, ValueError):
        return None


def read_line(proc: subprocess.Popen, timeout_s: float, what: str) -> str:
    """One line of the process's stdout (a binary pipe, read a byte at a time: nothing is buffered unseen)."""
    deadline = time.monotonic() + timeout_s
    line = b""
    fd = proc.stdout.fileno()
    while time.monotonic() < deadline:
        if select.select([fd], [], [], 0.1)[0]:
            byte = os.read(fd, 1)
            if byte == b"\n":
                return line.decode().strip()
            line += byte
            if byte:
                continue
        if proc.poll() is not None:
            err = proc.stderr.read().decode()
            raise AssertionError(f"the virtual Bittle exited ({proc.returncode}) before {what}: {err}")
    raise AssertionError(f"waited {timeout_s:g} s for {what}")


@contextmanager
def virtual(tmp_path: Path, *args: str):
    """A running ``python -m bittle.virtual --report <tmp>/virtual.json *args``; killed if the test did not stop it."""
    report = tmp_path / "virtual.json"
    proc = subprocess.Popen(
        [sys.executable, "-m", "bittle.virtual", "--report", str(report), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        port = read_line(proc, START_S, "the port's path on the first line")
        info = read_line(proc, START_S, "the line saying what it is")
        yield Virtual(proc, port, report, info)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


class Client(serial.Serial):
    """A plain pyserial port, with the lines read but not yet asked for kept for the next read."""

    pending: list[str]
    partial: bytes


def open_client(port: str) -> Client:
    """The port opened as Petoi's own serial tool opens it: 115200 8N1, a short read timeout."""
    client = Client(port, 115200, timeout=0.05)
    client.pending, client.partial = [], b""
    return client


def read_until(client: Client, accept, timeout_s: float, what: str) -> list[str]:
    """Lines read until one that ``accept`` takes (it included); AssertionError after ``timeout_s``."""
    seen: list[str] = []
    deadline = time.monotonic() + timeout_s
    while True:
        while client.pending:
            line = client.pending.pop(0)
            seen.append(line)
            if accept(line):
                return seen
        if time.monotonic() >= deadline:
            raise AssertionError(f"waited {timeout_s:g} s for {what}; got {seen[-5:]}")
        *done, client.partial = (client.partial + client.read(client.in_waiting or 1)).split(b"\n")
        client.pending += [raw.rstrip(b"\r").decode("latin-1") for raw in done]


def command(client: serial.Serial, text: bytes, echo: str, timeout_s: float = 10.0) -> list[str]:
    """Write ``text`` and read up to its echo line ``echo``."""
    client.write(text)
    return read_until(client, lambda line: line == echo, timeout_s, f"the echo {echo!r} of {text!r}")


def query(client: serial.Serial, timeout_s: float = 10.0) -> dict:
    """The virtual Bittle's report now, through its ``@`` token."""
    client.write(b"@\n")
    lines = read_until(client, lambda line: line.startswith("{"), timeout_s, "the report line after '@'")
    read_until(client, lambda line: line == "@", timeout_s, "the echo '@'")
    return json.loads(lines[-1])
