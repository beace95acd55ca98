"""A fake OpenCat board on a pseudo-terminal, written from the protocol notes and the firmware facts, not from bittle/.

What it does, as the firmware does (OpenCat for the NyBoard ``N...``, OpenCatEsp32 for the BiBoard ``B...``):
- Boot: until ``banner_after_s`` it is booting: bytes wait in its UART buffer, nothing runs; then it prints its
  banner ending in ``Ready!`` and runs what waited.
- UART receive buffer of 64 bytes (NyBoard's AVR) or 256 (BiBoard's ESP32): bytes arriving while it is full are lost.
- Reading a command (``read_serial``): the first byte waiting is the token; after 1 ms it takes every byte waiting,
  then keeps taking bytes until the last one is the terminator (``~`` after an upper-case token, ``\\n`` after any
  other) or no byte came for 5 ms (NyBoard) / 10 ms (BiBoard). So commands queued together are read as one.
- ``L``: the first 16 bytes are the angles (a merged command runs its oldest frame). A blocking eased move from the
  current angles: round(maxDiff / 2) + 1 passes of ``pass_s``; nothing is read meanwhile; the echo ``L`` comes after
  the move.
- ``K`` + a skill array + ``~``: read with the long gap of 200 ms (``SERIAL_TIMEOUT_LONG``); over the command buffer
  (467 bytes NyBoard, 2507 BiBoard) it prints ``OVF`` and runs ``kup``; else an eased move into frame 0, then the
  echo: ``k`` on the NyBoard (the token becomes T_SKILL first), ``K`` on the BiBoard. The board plays it until the
  next command (``skill`` holds the array).
- ``k<name>``: a posture, the same kind of move, with a random shift on every joint (-5..+4 deg NyBoard, -3..+2
  BiBoard); echo ``k``. ``?``: model, version, echo. ``d``: rest, balance off; the next command turns balance back
  on and prints ``G``. Any other token is echoed.
- Gyro balance, by firmware: NyBoard from 230305 and BiBoard before 241101: ``G`` toggles balance and echoes ``G``
  (on) or ``g`` (off), ``g`` toggles gyro fineness (echo ``G`` fine, ``g`` coarse; it starts fine). NyBoard before
  230305: no ``G`` (an unknown token, echoed), ``g`` toggles the gyro. BiBoard from 241101: ``g`` alone toggles
  balance; ``g`` + letters: ``b``/``B`` balance off/on, ``f``/``F`` fineness, ``?`` prints
  ``Gyro state: Balance-<0|1> Print-0 Frequency-<0|1>`` (241101-241104 print it after any letters).
It records every command it ran, with its arrival time, the gyro state then and how many frames were merged in it.
"""

from __future__ import annotations

import os
import re
import select
import threading
import time
import tty
from dataclasses import dataclass

import numpy as np

BANNER = ("Flush the serial buffer...", "* Start *", "Bittle", "Ready!")
REST_POSE = np.array([0] * 8 + [75] * 4 + [-55] * 4)
BALANCE_POSE = np.array([0] * 8 + [30] * 8)
FRAME_BYTES = 18
DRAIN_S = 5.0
"""s the board may take, when the test ends it, to read and run what the host has sent (see ``__exit__``)."""


@dataclass
class Message:
    t: float  # monotonic time the command was read, s
    token: str
    args: bytes  # without the terminator
    gyro_on: bool  # gyro balance state when it was read
    frames: int = 0  # L commands: how many 18-byte frames were read together as this one
    skill: list[int] | None = None  # K commands: the skill array as int8 values


@dataclass(frozen=True)
class Firmware:
    board: str  # "N" or "B"
    date: int  # YYMMDD


def firmware_of(version: str) -> Firmware:
    m = re.fullmatch(r"([NB])[A-Z0-9]*?_?(\d{6})", version)
    assert m is not None, version
    return Firmware(m[1], int(m[2]))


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
    ) -> None:
        self.model, self.version, self.answer_query = model, version, answer_query
        self.fw = firmware_of(version)
        nyboard = self.fw.board == "N"
        self.uart_capacity = 64 if nyboard else 256
        self.gap_s = 0.005 if nyboard else 0.010
        self.buffer_bytes = 467 if nyboard else 2507  # BUFF_LEN
        self.shift_range = (-5, 4) if nyboard else (-3, 2)
        self.gyro_on, self.fine = gyro_on, True
        self.echo_frames, self.pass_s = echo_frames, pass_s
        self.banner_after_s, self.close_after_frames, self.on_frame = banner_after_s, close_after_frames, on_frame
        # the boot clock starts at the host's first byte, not at the port's creation: a boot that is late for the
        # host whatever the host did before it opened the port (a slow start on a loaded machine)
        self.boot_from_first_byte = boot_from_first_byte
        self.drop_echoes, self.reset_after_frames, self.gb_ignored = set(drop_echoes), reset_after_frames, gb_ignored
        self.rng = np.random.default_rng(seed)
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # no echo or line editing before the driver configures the port
        self.port = os.ttyname(self.slave)
        self.messages: list[Message] = []
        self.banner_t: float | None = None  # when the boot banner was last printed
        self.after_rest = False
        self.current = REST_POSE.copy()  # joint angles, deg
        self.lost_bytes = 0
        self.move_s: list[float] = []  # duration of each L move
        self._uart = bytearray()
        self._outbox: list[tuple[float, str]] = []
        self._busy_until = 0.0
        self._n_frames = 0
        self.playing: list[int] | None = None  # the skill array the board plays since a K
        self.reboot_on_token: str | None = None  # a brown-out: the board resets once it has run this token
        self._stop = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._serve, daemon=True)

    # ------------------------------------------------------------------ what it received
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

    # ------------------------------------------------------------------ the board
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
        self._close_master()
        os.close(self.slave)

    def _drained(self) -> bool:
        """Nothing left to run: no byte waiting on the wire nor in the UART buffer (or the cable is pulled, or the
        board thread has ended). A command being read when this is true is still run: the loop ends after it."""
        if self._closed or not self._thread.is_alive():
            return True
        try:
            waiting = select.select([self.master], [], [], 0)[0]
        except (OSError, ValueError):
            return True
        return not waiting and not self._uart

    def settled(self) -> bool:
        """Idle: nothing waiting to be read or run, not moving, and every reply said (an echo waits for its move)."""
        now = time.monotonic()
        return self._drained() and now >= self._busy_until and not any(at > now for at, _ in self._outbox)

    def _close_master(self):
        if not self._closed:
            self._closed = True
            os.close(self.master)

    def _say(self, text: str, at: float | None = None) -> None:
        self._outbox.append((time.monotonic() if at is None else at, text))
        self._flush()

    def _flush(self) -> None:
        now = time.monotonic()
        due = [item for item in self._outbox if item[0] <= now]
        self._outbox = [item for item in self._outbox if item[0] > now]
        for _, text in sorted(due, key=lambda item: item[0]):
            os.write(self.master, text.encode() + b"\r\n")

    def _receive(self, timeout_s: float, reading: bool = False) -> bool:
        """Move bytes from the wire into the UART buffer (those past its capacity are lost, unless the board is
        ``reading`` a command: then it drains the buffer as fast as the wire fills it); False if closed."""
        try:
            ready, _, _ = select.select([self.master], [], [], timeout_s)
            if not ready:
                return True
            data = os.read(self.master, 4096)
        except OSError:
            return False
        room = self.uart_capacity - len(self._uart) if not reading else len(data)
        self._uart += data[: max(room, 0)]
        self.lost_bytes += max(len(data) - max(room, 0), 0)
        return True

    def _boot_banner(self) -> None:
        for line in BANNER:
            self._say(line)
        self.banner_t = time.monotonic()

    def _serve(self) -> None:
        boot_done = time.monotonic() + (self.banner_after_s or 0.0)
        booting = self.banner_after_s is not None
        while not self._stop.is_set() and not self._closed:
            self._flush()
            idle = not booting and time.monotonic() >= self._busy_until  # its loop reads the port as bytes come
            if not self._receive(0.0005, reading=idle and not self._uart):
                return
            now = time.monotonic()
            if booting and self.boot_from_first_byte:
                if not self._uart:
                    boot_done = now + self.banner_after_s
                    continue
                self.boot_from_first_byte = False  # the clock runs from this first byte on
            if booting and now >= boot_done:
                booting = False
                self._boot_banner()
            if booting or now < self._busy_until or not self._uart:
                continue
            command = self._read_command()
            if command is None:
                return
            self._handle(command)

    def _read_command(self) -> bytes | None:
        token = self._uart[:1]
        del self._uart[:1]
        end = time.monotonic() + 0.001  # delay(1) after the token
        while time.monotonic() < end:
            if not self._receive(0.0002):
                return None
        terminator = ord("~") if chr(token[0]).isupper() else ord("\n")
        gap_s = 0.2 if token == b"K" else self.gap_s  # SERIAL_TIMEOUT_LONG for skill data
        command = bytearray(token)
        last_byte = time.monotonic()
        while True:
            if self._uart:
                command += self._uart
                self._uart.clear()
                last_byte = time.monotonic()
            if len(command) > 1 and command[-1] == terminator:
                return bytes(command)
            if time.monotonic() - last_byte > gap_s:
                return bytes(command)
            if not self._receive(0.0005, reading=True):
                return None

    def _move(self, target: np.ndarray) -> float:
        """Start a blocking eased move to ``target``; the time it takes, s."""
        max_diff = int(np.max(np.abs(self.current - target)))
        duration = ((max_diff + 1) // 2 + 1) * self.pass_s  # round(maxDiff / 2), halves up, plus one pass
        self.current = target.copy()
        self._busy_until = time.monotonic() + duration
        return duration

    def _gyro(self, token: str, args: bytes) -> str | None:
        """Gyro commands by firmware; the echo token, or None if ``token`` is not a gyro command here."""
        fw = self.fw
        old_style = (fw.board == "N" and fw.date >= 230305) or (fw.board == "B" and fw.date < 241101)
        if old_style:
            if token == "G":
                self.gyro_on = not self.gyro_on
                return "G" if self.gyro_on else "g"
            if token == "g":  # fineness, whatever the arguments
                self.fine = not self.fine
                return "G" if self.fine else "g"
            return None
        if fw.board == "N":  # NyBoard before the G token: g toggles the gyro
            if token == "g":
                self.gyro_on = not self.gyro_on
                return "G" if self.gyro_on else "g"
            return None
        if token != "g":
            return None
        if not args:
            self.gyro_on = not self.gyro_on
            return "G" if self.gyro_on else "g"
        echo = "g"
        for c in args.decode():
            if c in "bB" and not self.gb_ignored:
                self.gyro_on = c == "B"
            elif c in "fF":
                self.fine = c == "F"
                echo = "G" if self.fine else "g"
        if "?" in args.decode() or fw.date < 241105:
            self._say(f"Gyro state: Balance-{int(self.gyro_on)} Print-0 Frequency-{int(self.fine)}")
        return echo

    def _handle(self, raw: bytes) -> None:
        token = chr(raw[0])
        binary = token.isupper()
        args = raw[1:]
        if binary and args.endswith(b"~"):
            args = args[:-1]
        elif not binary:
            args = args.rstrip(b"\n")
        message = Message(time.monotonic(), token, args, self.gyro_on)
        self.messages.append(message)
        if self.after_rest:  # the command after a rest turns balance back on
            self.after_rest = False
            self.gyro_on = True
            self._say("G")
        gyro_echo = self._gyro(token, args)
        if gyro_echo is not None:
            self._say(gyro_echo)
            return
        if token == "?":
            if not self.answer_query:
                return
            self._say(self.model)
            self._say(self.version)
        elif token == "k":
            shift = self.rng.integers(self.shift_range[0], self.shift_range[1] + 1, size=16)
            done = self._move(BALANCE_POSE + shift)
            self._say("k", at=time.monotonic() + done)
            if self.reboot_on_token == "k":
                self.reboot_on_token = None
                self.gyro_on = True  # a reset: the firmware starts with balance on
                for line in BANNER:
                    self._say(line, at=time.monotonic() + done)
            return
        elif token == "K":
            values = [b - 256 if b > 127 else b for b in args]
            if len(args) + 1 > self.buffer_bytes:  # the array and its terminator past BUFF_LEN
                self._say("OVF")
                done = self._move(BALANCE_POSE)  # kup
                self._say("k", at=time.monotonic() + done)
                return
            message.skill = values
            self.playing = values
            first = np.concatenate((self.current[:8], np.array(values[4:12]) * values[3]))
            done = self._move(first)
            self._say("k" if self.fw.board == "N" else "K", at=time.monotonic() + done)
            return
        elif token == "d":
            self.playing = None
            self.current = REST_POSE.copy()
            self.gyro_on = False
            self.after_rest = True
            self._say("g")
        elif token == "L":
            message.frames = len(raw) // FRAME_BYTES
            self._n_frames += 1
            n = self._n_frames
            angles = np.array([b - 256 if b > 127 else b for b in args[:16]] + list(self.current[len(args[:16]) :]))
            self.move_s.append(self._move(angles))
            if self.on_frame is not None:
                self.on_frame(len(self.frames()))
            if self.close_after_frames is not None and n >= self.close_after_frames:
                self._close_master()  # the cable is pulled
                return
            if self.reset_after_frames is not None and n == self.reset_after_frames:
                self.gyro_on = True  # a reset: the firmware starts with balance on
                self._boot_banner()
                return
            if self.echo_frames and n not in self.drop_echoes:
                self._say("L", at=self._busy_until)
            return
        self._say(token)


def angles_of(m: Message) -> list[int]:
    return [b - 256 if b > 127 else b for b in m.args[:16]]
