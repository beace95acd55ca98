"""A fake OpenCat board on a pseudo-terminal: the firmware's protocol of ``bittle.virtual.board`` with no robot behind
it, run in a thread on the monotonic clock.

The protocol (reading with the board's gaps and buffers, tokens, echoes, gyro by firmware, faults) is the virtual
Bittle's, written from the firmware sources and not from the driver (``bittle.link``); this file
only runs it on a pty and keeps the names the driver's tests read (``messages``, ``summary()``, ``settled()``...).
It holds the client's end of the pty itself, so a test opens and closes the port freely; ``close_after_frames``
pulls the cable (closes the board's end).
"""

from __future__ import annotations

import dataclasses
import threading
import time

from bittle.virtual.board import Board
from bittle.virtual.port import Link, Pty
from bittle.virtual.rules import Faults, Identity, Message

DRAIN_S = 5.0
"""s the board may take, when the test ends it, to read and run what the host has sent (see ``__exit__``)."""
WAIT_S = 0.0005
"""s the thread waits for bytes between two looks at the board."""


class FakeBoard:
    def __init__(
        self,
        model: str = "Bittle",
        version: str = "N_250224",
        answer_query: bool = True,
        gyro_on: bool = True,
        echo_frames: bool = True,
        banner_after_s: float | None = None,
        boot_from_first_byte: bool = False,
        close_after_frames: int | None = None,
        on_frame=None,
        pass_s: float = 0.0005,
        drop_echoes: tuple[int, ...] = (),
        reset_after_frames: int | None = None,
        gb_ignored: bool = False,
        seed: int = 0,
        gap_every_bytes: int | None = None,
        gap_s: float = 0.0,
    ) -> None:
        identity = Identity.of(model, version)
        faults = Faults(
            answer_query=answer_query,
            echo_frames=echo_frames,
            drop_echoes=frozenset(drop_echoes),
            banner_after_s=banner_after_s,
            boot_from_first_byte=boot_from_first_byte,
            reset_after_frames=reset_after_frames,
            gb_ignored=gb_ignored,
            gap_every_bytes=gap_every_bytes,
            gap_s=gap_s,
        )
        motion = dataclasses.replace(identity.rules.motion, pass_s=pass_s)
        self.board = Board(
            identity, faults=faults, gyro_on=gyro_on, seed=seed, start_t=time.monotonic(), motion_model=motion
        )
        self.board.on_frame = self._frame
        self.close_after_frames, self.on_frame = close_after_frames, on_frame
        self.pty = Pty(hold_client_end=True)
        self.port = self.pty.path
        self._link = Link(self.board, self.pty, time.monotonic, boot_on_open_s=None)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    # ------------------------------------------------------------------ what it received and did
    @property
    def messages(self) -> list[Message]:
        return self.board.messages

    @property
    def gyro_on(self) -> bool:
        return self.board.gyro_on

    @property
    def after_rest(self) -> bool:
        return self.board.after_rest

    @property
    def lost_bytes(self) -> int:
        return self.board.counters.lost_bytes

    @property
    def move_s(self) -> list[float]:
        return self.board.move_s

    @property
    def reboot_on_token(self) -> str | None:
        """A brown-out: the board resets once it has run this token (a fault a test sets)."""
        return self.board.reboot_on_token

    @reboot_on_token.setter
    def reboot_on_token(self, token: str | None) -> None:
        self.board.reboot_on_token = token

    @property
    def playing(self):
        """The gait skill the board plays on its own (after a ``K`` or ``k<gait>``), None if none."""
        return self.board.playing

    @property
    def banner_t(self) -> float | None:
        return self.board.banner_t

    def tokens(self) -> list[str]:
        return [m.token for m in self.messages]

    def frames(self) -> list[Message]:
        return [m for m in self.messages if m.token == "L"]

    def summary(self) -> list[str]:
        """Tokens with runs of L frames collapsed: ['?', 'k', 'G', 'L*100', 'd']."""
        out: list[str] = []
        for tok in self.tokens():
            if tok == "L" and out and out[-1].startswith("L"):
                n = int(out[-1][2:]) + 1 if "*" in out[-1] else 2
                out[-1] = f"L*{n}"
            else:
                out.append(tok)
        return [("L*1" if t == "L" else t) for t in out]

    def settled(self) -> bool:
        """Idle: nothing waiting to be read or run, not moving, and every reply said (an echo waits for its move)."""
        return self._drained() and self.board.settled(time.monotonic())

    # ------------------------------------------------------------------ the board
    def _frame(self, n: int) -> None:
        if self.on_frame is not None:
            self.on_frame(n)
        if self.close_after_frames is not None and n >= self.close_after_frames:
            self.pty.close()  # the cable is pulled

    def _drained(self) -> bool:
        """Nothing left to run: no byte waiting on the pty nor in the board (or the cable is pulled, or the board
        thread has ended). A command being read when this is true is still run: the loop ends after it."""
        if self.pty.closed or not self._thread.is_alive():
            return True
        return not self.pty.pending() and not self.board.waiting

    def _serve(self) -> None:
        while not self._stop.is_set() and not self.pty.closed:
            self._link.service()
            due = self.board.next_due()
            wait = WAIT_S if due is None else min(WAIT_S, max(0.0, due - time.monotonic()))
            self.pty.wait(wait)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        # the host may have written its last command (a rest, d) without waiting for the echo: let the board read
        # what is on the wire first, so that what it records is what the host sent, however loaded the machine
        deadline = time.monotonic() + DRAIN_S
        while not self._drained() and time.monotonic() < deadline:
            time.sleep(0.005)
        self._stop.set()
        self._thread.join(timeout=2)
        self.pty.close()


def angles_of(m: Message) -> list[int]:
    return [b - 256 if b > 127 else b for b in m.args[:16]]
