"""The OpenCat firmware's serial protocol as a state machine in board time: what a NyBoard or a BiBoard reads, runs
and prints. One implementation, used by the virtual Bittle (``python -m bittle.virtual``) and by the tests' fake
board; written from the firmware sources, not from the driver (``bittle.link``), so that the driver is tested
against the firmware's rules and not against itself.

Read from the firmware sources named in :mod:`opencat` (NyBoard src/io.h, BiBoard src/moduleManager.h, both
boards' src/reaction.h, src/skill.h, src/OpenCat.h); the numbers are :mod:`opencat`'s:

- **The wire.** Bytes arrive at the boards' baud (10 bits a byte) into the UART receive buffer
  (:data:`opencat.boards.UART_BYTES`); bytes that arrive while it is full are lost.
- **Reading** (``read_serial()``): the first byte is the token; ``delay(1)``; then every byte waiting is taken,
  and more as they come, until the last byte taken is the terminator (``~`` after an upper-case token, ``\\n``
  after any other) or no byte came for ``SERIAL_TIMEOUT`` (``SERIAL_TIMEOUT_LONG`` after ``K`` and ``b``).
  Commands queued together are therefore read as one. Past the command buffer (``BUFF_LEN``) the NyBoard prints
  ``OVF``, waits 500 ms, drops what is waiting, prints the token and runs ``kup``; the BiBoard prints
  ``Cmd Length: <n>OVF<token>`` and does the same.
  The NyBoard keeps a ``\\r`` before the ``\\n``; the BiBoard strips line ends and leading spaces of a lower-case
  command.
- **Running** (``reaction()``, :mod:`bittle.virtual.reaction`): the command after ``d`` (or ``c``) turns gyro
  balance back on and prints ``G``; the command after a pause prints ``p``. ``?`` model and version; ``L`` a
  blocking eased ``transform()`` to the first 16 angles (:mod:`opencat.motion`: the same rule the sweep and the
  replay's dry run use), echoed when done; ``k<posture>`` the same kind of move with one random protective shift on
  all joints (NyBoard -5..+4 deg, BiBoard -3..+2), echoed ``k``; ``k<gait>`` and ``K`` (a skill array) are played by
  the board on its own (the :class:`Motion` plays them); an unknown skill prints ``?<name>`` and ``k``; ``d`` the
  ``rest`` posture, servos off, balance off, prints ``g`` then ``d``; ``i``/``I`` (simultaneous) and ``m``/``M``
  (sequential) indexed moves; ``j`` the commanded angles (a row of indices, then the angles); ``v`` pitch and roll;
  ``p`` pause (``P``) and resume; any other token is echoed as it came.
- **Gyro balance, by firmware** (:mod:`opencat.versions`): ``G`` toggles balance where the firmware has it, else
  ``g`` toggles the gyro (an older NyBoard) or takes sub-commands and prints its state line (a later BiBoard).

Times are board seconds (a float clock the caller owns: ``time.monotonic()`` for the fake board, the virtual
Bittle's scaled clock for the virtual one). The board never reads a clock: :meth:`Board.run` does everything due by
the time it is given, so what it does depends on when bytes arrived, not on when the caller got round to it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from opencat.boards import BYTE_S, NYBOARD
from opencat.imu import imu_sample
from opencat.motion import TRANSFORM_SPEED, BoardModel, frame_time_s
from opencat.postures import posture
from opencat.protocol import BOOT_LINES, OVERFLOW, READY_BANNER, print_lines

from .reaction import Reactions
from .rules import OVERFLOW_WAIT_S, Counters, Faults, Identity, Message, Motion, NoMotion, StoredSkill, _Read


class Board(Reactions):
    """One OpenCat board: bytes in (:meth:`feed`), time passes (:meth:`run`), lines out (:meth:`output`)."""

    def __init__(
        self,
        identity: Identity,
        motion: Motion | None = None,
        faults: Faults | None = None,
        gyro_on: bool = True,
        seed: int = 0,
        start_t: float = 0.0,
        motion_model: BoardModel | None = None,
        gaits: Callable[[str], StoredSkill | None] | None = None,
        extra: dict[str, Callable[[float, bytes], list[str]]] | None = None,
    ) -> None:
        """``motion_model`` replaces the board's own L timing (a measured pass time); ``gaits`` looks up the gait
        skills ``k<name>`` plays (None: the board knows only postures); ``extra`` answers tokens the firmware
        does not have (the virtual Bittle's report): token -> function(t, args) -> lines printed before its echo."""
        self.identity, self.rules = identity, identity.rules
        self.motion = motion if motion is not None else NoMotion()
        self.faults = faults = faults or Faults()
        self.model = motion_model or self.rules.motion
        self.gaits = gaits or (lambda name: None)
        self.extra = dict(extra or {})
        self.uart_capacity = faults.uart_bytes or self.rules.uart_bytes
        self.rng = np.random.default_rng(seed)
        self.gyro_on, self.fine = gyro_on, True
        self.after_rest = False  # the last command was d (or c): the next one turns balance on
        self.paused = False
        self.current = posture("rest")  # commanded angles (currentAng), deg
        self.playing: StoredSkill | None = None  # the gait the board plays on its own
        self.messages: list[Message] = []
        self.move_s: list[float] = []  # duration of each L move, s
        self.counters = Counters()
        self.banner_t: float | None = None  # when the boot banner was last printed
        self.on_frame: Callable[[int], None] | None = None  # called with the L frame's number once it is read
        self.on_reset: Callable[[float], None] | None = None
        self.imu_printing = False  # gP (BiBoard) or V (NyBoard) asked for the continuous IMU print
        self.has_imu = True  # False: a board whose IMU prints nothing (absent, or its gyro off)
        self.imu_lines = 0  # IMU lines printed
        self.last_imu: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None  # the last read
        self.reboot_on_token: str | None = None  # a brown-out: the board resets once it has run this token (once)
        self._wire = bytearray()  # bytes on their way, not yet in the UART buffer
        self._wire_t: list[float] = []  # when each arrives
        self._uart = bytearray()
        self._uart_t: list[float] = []  # arrival time of each byte in _uart
        self._wire_free = start_t  # when the wire can carry the next byte
        self._wire_count = 0  # bytes carried (for the Bluetooth-like gaps)
        self._read: _Read | None = None
        self._busy_until = start_t
        self._sent = start_t  # when the host wrote the command being run
        self._move_began = start_t
        self._outbox: list[tuple[float, str]] = []
        self._frames = 0  # L commands read
        self._last_echo: float | None = None  # when the last L frame's echo was printed (None: the last was no L)
        self._booting_until: float | None = None
        self._boot_waits_first_byte = False
        if faults.banner_after_s is not None:
            self.boot(start_t, faults.banner_after_s, from_first_byte=faults.boot_from_first_byte)

    # ------------------------------------------------------------------------------------------ the host's side
    def feed(self, data: bytes, t: float) -> None:
        """Bytes the host wrote at ``t``: they arrive one after another at the baud rate (with the fault's pauses)
        and enter the UART buffer then; those that find it full are lost (see :meth:`_fill`)."""
        self.counters.bytes_received += len(data)
        at = max(t, self._wire_free)
        every = self.faults.gap_every_bytes
        for b in data:
            if every and self._wire_count and self._wire_count % every == 0:
                at += self.faults.gap_s
            self._wire_count += 1
            at += BYTE_S
            self._wire.append(b)
            self._wire_t.append(at)
        self._wire_free = at

    def _fill(self, t: float) -> None:
        """The bytes that arrived by ``t`` enter the UART buffer; past its capacity they are lost. Called at the
        times the firmware looks at the buffer, in time order, so the buffer fills only while the board is not
        reading (moving, booting, in a delay)."""
        n = 0
        while n < len(self._wire_t) and self._wire_t[n] <= t:
            n += 1
        for b, at in zip(self._wire[:n], self._wire_t[:n], strict=True):
            if len(self._uart) >= self.uart_capacity:
                self.counters.lost_bytes += 1
                continue
            self._uart.append(b)
            self._uart_t.append(at)
        del self._wire[:n]
        del self._wire_t[:n]

    def _first_arrival(self) -> float | None:
        if self._uart_t:
            return self._uart_t[0]
        return self._wire_t[0] if self._wire_t else None

    def take_output(self, t: float) -> list[tuple[float, str]]:
        """The lines printed by ``t``, in order, with the board time each was printed at."""
        due = sorted((item for item in self._outbox if item[0] <= t), key=lambda item: item[0])
        if due:
            self._outbox = [item for item in self._outbox if item[0] > t]
        return due

    def output(self, t: float) -> bytes:
        """The lines printed by ``t``, in order, each ended by ``\\r\\n``."""
        return print_lines([text for _, text in self.take_output(t)])

    def next_due(self) -> float | None:
        """The next board time at which something happens without a new byte (None: nothing pending)."""
        times = [at for at, _ in self._outbox]
        if self._booting_until is not None:
            times.append(self._booting_until)
        if self._read is not None:
            times.append(self._read.last + self._read.timeout if self._read.began else self._read.started)
        elif self._first_arrival() is not None:
            times.append(max(self._first_arrival(), self._busy_until))
        return min(times) if times else None

    def settled(self, t: float) -> bool:
        """Idle at ``t``: nothing waiting to be read or run, not moving, every line printed."""
        return (
            not self._uart
            and not self._wire
            and self._read is None
            and t >= self._busy_until
            and self._booting_until is None
            and not any(at > t for at, _ in self._outbox)
        )

    @property
    def waiting(self) -> bool:
        """Bytes wait in the UART buffer or a command is being read."""
        return bool(self._uart) or bool(self._wire) or self._read is not None

    # ------------------------------------------------------------------------------------------ events
    def boot(self, t: float, boot_s: float, from_first_byte: bool = False) -> None:
        """A reset at ``t``: input dropped, balance on, the rest posture; the banner ``boot_s`` later (or
        ``boot_s`` after the host's first byte), and until then bytes wait unread."""
        self._fill(t)
        self._uart.clear()
        self._uart_t.clear()
        self._read = None
        self._outbox.clear()
        self.gyro_on, self.fine, self.after_rest, self.paused = True, True, False, False
        self.imu_printing = False
        self.playing = None
        self.counters.resets += 1
        rest = posture("rest")
        # initRobot() (OpenCat src/OpenCat.h) leaves T_REST as the first token: reaction() moves to the rest
        # posture, then shutServos() (src/reaction.h, case T_REST)
        self.motion.move(t, rest, TRANSFORM_SPEED, "boot")
        self.motion.rest(t + float(frame_time_s(self.current, rest, self.model)))
        self.current = rest
        self._busy_until = t
        self._booting_until = t + boot_s
        self._boot_waits_first_byte = from_first_byte
        self._boot_s = boot_s
        if self.on_reset is not None:
            self.on_reset(t)

    def imu_sample(self, t: float, rpy: tuple[float, float, float], accel: tuple[float, float, float]) -> None:
        """The body was read at board time ``t`` (rad, the model's frame; accel m/s^2, body frame, gravity-free):
        the line the firmware prints after an IMU read while its print is on (:func:`opencat.imu.imu_sample`)."""
        self.last_imu = (rpy, accel)
        if self.imu_printing and self.has_imu and self._booting_until is None:
            self._say(imu_sample(self.rules.name, rpy[0], rpy[1], rpy[2], accel), t)
            self.imu_lines += 1

    def standing(self, name: str = "balance") -> None:
        """The board found holding a posture (set up before the host came: a BiBoard does not reset on open)."""
        self.current = posture(name)

    def rest_now(self, t: float) -> None:
        """What ``d`` does, without a host to answer: the rest posture and servos off (a client that left), once the
        board is free."""
        self._sent = max(t, self._busy_until)
        self._rest(self._sent, echo=False)

    # ------------------------------------------------------------------------------------------ the loop
    def run(self, t: float) -> None:
        """Do everything due by board time ``t``: the boot banner, reading commands, running them."""
        while True:
            if self._booting_until is not None:
                if self._boot_waits_first_byte:
                    first = self._first_arrival()
                    if first is None or first > t:
                        return
                    self._booting_until = first + self._boot_s
                    self._boot_waits_first_byte = False
                if t < self._booting_until:
                    return
                self._banner(self._booting_until)
                self._busy_until = max(self._busy_until, self._booting_until)  # bytes that waited are read now
                self._booting_until = None
            if self._read is None:
                first = self._first_arrival()
                if first is None:
                    return
                start = max(first, self._busy_until)
                if start > t:
                    return
                self._fill(start)
                if not self._uart:  # all lost
                    continue
                token = chr(self._uart.pop(0))
                arrived = self._uart_t.pop(0)
                long = token == "K" or token.lower() == "b"
                timeout = self.rules.long_gap_s if long else self.rules.gap_s
                self._read = _Read(token, start, timeout, sent=arrived - BYTE_S)
            done = self._advance_read(t)
            if done is None:
                return
            read, self._read = self._read, None
            if read is not None:
                self._sent = read.sent
                self._handle(read.token, bytes(read.cmd), done)

    def _take(self, until: float) -> bool:
        """Move the bytes that arrived by ``until`` into the command; False on an overflow (handled)."""
        r = self._read
        self._fill(until)
        n = 0
        while n < len(self._uart_t) and self._uart_t[n] <= until:
            n += 1
        limit = self.rules.buffer_bytes
        for i in range(n):
            if len(r.cmd) >= limit if self.rules.name == NYBOARD else len(r.cmd) > limit:
                del self._uart[:i]
                del self._uart_t[:i]
                self._overflow(until)
                return False
            r.cmd.append(self._uart[i])
        del self._uart[:n]
        del self._uart_t[:n]
        return True

    def _advance_read(self, t: float) -> float | None:
        """Go on reading the command up to ``t``; the time it was complete, or None if it is not yet."""
        r = self._read
        terminator = ord("~") if "A" <= r.token <= "Z" else ord("\n")
        if not r.began:
            at = r.started + self.model.read_s  # delay(1)
            if t < at:
                return None
            if not self._take(at):
                return None
            r.began, r.last = True, at
        while True:
            if r.cmd and r.cmd[-1] == terminator:
                return r.last
            deadline = r.last + r.timeout
            nxt = self._first_arrival()
            if nxt is not None and nxt < deadline:
                if nxt > t:
                    return None
                if not self._take(nxt):
                    return None
                r.last = nxt
                continue
            return deadline if t >= deadline else None

    def _overflow(self, t: float) -> None:
        """The command buffer is full: print it, wait, drop what waits, print the token, run ``kup``."""
        token = self._read.token
        size = len(self._read.cmd)
        self._read = None
        self.counters.overflows += 1
        wait = OVERFLOW_WAIT_S[self.rules.name]
        if self.rules.name == NYBOARD:
            self._say(OVERFLOW, t)
            self._say(token, t + wait)
        else:
            self._say(f"Cmd Length: {size}{OVERFLOW}{token}", t + wait)
        self._busy_until = t + wait
        self._drop_waiting(t + wait)
        self._sent = t + wait
        self._handle("k", b"up", t + wait)

    def _drop_waiting(self, t: float) -> None:
        self._fill(t)
        n = sum(1 for at in self._uart_t if at <= t)
        del self._uart[:n]
        del self._uart_t[:n]

    # ------------------------------------------------------------------------------------------ running a command
    def _say(self, text: str, t: float) -> None:
        self._outbox.append((t, text))

    def _banner(self, t: float) -> None:
        for line in (*BOOT_LINES, self.identity.model, self.identity.version, READY_BANNER):
            self._say(line, t)
        self.banner_t = t
