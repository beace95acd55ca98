"""The board's end of a pseudo-terminal, and the loop that carries bytes between it and a :class:`Board`.

A client opens the pty's path as it would a USB serial port (pyserial sets the line up; nothing here depends on
termios settings). The board's end is the pty master. When the board does not hold the client's end open itself,
the master reports a hang-up while no client has the path open, so the loop sees a client come and go: a NyBoard
resets when the port is opened, and a board whose client has left rests (see :class:`Link`).
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import tty
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from opencat.protocol import print_lines

from .board import Board


class PortError(Exception):
    """The pseudo-terminal could not be made or used; the message is one line for the user."""


class Pty:
    """A pseudo-terminal: ``path`` is what a client opens; the board reads and writes the master."""

    def __init__(self, hold_client_end: bool = False) -> None:
        """``hold_client_end``: keep the client's end open here too (the path then never hangs up: a test's fake
        board, which cuts the line by closing the master)."""
        try:
            self.master, slave = os.openpty()
        except OSError as exc:
            raise PortError(f"cannot open a pseudo-terminal: {exc.strerror or exc}") from None
        tty.setraw(slave)  # no echo or line editing before the client configures the port
        self.path = os.ttyname(slave)
        os.set_blocking(self.master, False)
        self._slave: int | None = slave
        if not hold_client_end:
            os.close(slave)
            self._slave = None
        self._poll = select.poll()
        self._poll.register(self.master, select.POLLIN)
        self.closed = False
        self.dropped_output = 0  # bytes not written: no client, or its input buffer full

    def client_open(self) -> bool:
        """A client has the path open (always True while this end holds it)."""
        if self.closed:
            return False
        if self._slave is not None:
            return True
        return not any(ev & select.POLLHUP for _, ev in self._poll.poll(0))

    def wait(self, timeout_s: float) -> None:
        """Until bytes wait to be read or ``timeout_s`` passed (returns at once while no client is there)."""
        if not self.closed:
            with contextlib.suppress(OSError, ValueError):
                select.select([self.master], [], [], max(0.0, timeout_s))

    def pending(self) -> bool:
        """Bytes from the client wait to be read."""
        if self.closed:
            return False
        try:
            return bool(select.select([self.master], [], [], 0)[0])
        except (OSError, ValueError):
            return False

    def read(self) -> bytes | None:
        """What the client wrote (b"" if nothing); None once the line is gone (no client, or closed)."""
        if self.closed:
            return None
        try:
            return os.read(self.master, 4096)
        except BlockingIOError:
            return b""
        except OSError as exc:
            if exc.errno == errno.EIO:  # no client has the path open
                return None
            raise

    def write(self, data: bytes) -> None:
        """Write to the client; what it cannot take (no client, a full buffer) is dropped and counted."""
        if self.closed or not data:
            return
        try:
            n = os.write(self.master, data)
        except (BlockingIOError, OSError):
            n = 0
        self.dropped_output += len(data) - n

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        with contextlib.suppress(OSError):
            os.close(self.master)
        if self._slave is not None:
            with contextlib.suppress(OSError):
                os.close(self._slave)
            self._slave = None


def link_refusal(path: Path) -> str | None:
    """Why ``--link`` cannot make a link to the port at ``path``, or None: anything there but a link (one a killed
    run left) is kept, and the folder must exist and take a new entry."""
    if os.path.lexists(path) and not path.is_symlink():
        return f"--link {path} exists and is not a link: it is not replaced (remove it, or give another path)"
    if not path.parent.is_dir():
        return f"--link {path}: folder {path.parent} does not exist"
    if not os.access(path.parent, os.W_OK | os.X_OK):
        return f"--link {path}: folder {path.parent} is not writable (/dev needs root)"
    return None


def make_link(path: Path, target: str) -> None:
    """A symbolic link to ``target`` at ``path``, made beside it and renamed over it (a link a killed run left is
    replaced in one step); OSError if it cannot be."""
    if (why := link_refusal(path)) is not None:  # checked again: something may have appeared since the start
        raise OSError(why)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.link")
    os.symlink(target, tmp)
    try:
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def remove_link(path: Path, target: str) -> None:
    """Remove the link at ``path`` if it still points to ``target`` (not one another run made since)."""
    with contextlib.suppress(OSError):
        if path.is_symlink() and os.readlink(path) == target:
            os.unlink(path)


@dataclass
class LinkEvents:
    """What the line did, for the report."""

    connects: int = 0
    disconnects: int = 0
    rests_on_disconnect: int = 0
    lines_written: int = 0
    worst_line_late_s: float = 0.0  # board s: a line written after the time the board printed it
    total_line_late_s: float = 0.0


class Link:
    """Carries bytes between a :class:`Pty` and a :class:`Board` in board time (``clock()``).

    When the client opens the port, ``on_open`` runs (a NyBoard resets: :meth:`Board.boot`); when it leaves, the
    board rests as on ``d`` (it never keeps walking with no one at the other end) and what was on its way is lost.
    """

    def __init__(self, board: Board, pty: Pty, clock: Callable[[], float], boot_on_open_s: float | None) -> None:
        self.board, self.pty, self.clock = board, pty, clock
        self.boot_on_open_s = boot_on_open_s
        self.connected = False
        self.events = LinkEvents()

    def service(self) -> float:
        """Read what came, let the board run, write what it printed; the board time it did so at."""
        t = self.clock()
        board = self.board
        if self.connected:  # what the client wrote before it left is still there to read
            data = self.pty.read()
            if data:
                board.feed(data, t)
        now_open = self.pty.client_open()
        if now_open != self.connected:
            self.connected = now_open
            if now_open:
                self.events.connects += 1
                if self.boot_on_open_s is not None:
                    board.boot(t, self.boot_on_open_s)
            else:
                self.events.disconnects += 1
                board.run(t)
                if not board.after_rest:
                    self.events.rests_on_disconnect += 1
                    board.rest_now(t)
        board.run(t)
        due = board.take_output(t)
        if due and self.connected:
            self.pty.write(print_lines([text for _, text in due]))
            ev = self.events
            for at, _ in due:
                ev.lines_written += 1
                ev.worst_line_late_s = max(ev.worst_line_late_s, t - at)
                ev.total_line_late_s += t - at
        return t
