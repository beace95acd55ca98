"""The real-time stream of ``L`` frames: one frame in flight, each frame sent at (or after) the time it was planned for.

The board runs an ``L`` frame as a blocking eased move and echoes ``L`` when it is done (:mod:`opencat.motion`);
frames sent meanwhile queue in its UART buffer and are merged, the oldest runs, and a NyBoard loses bytes past 64.
So the stream keeps one frame in flight: it sends a frame, waits for one new echo, then sends the frame due *now*
(frame ``k`` is due ``k / rate`` s after the first), skipping the frames that fell due while the board was moving.
Frame ``k`` therefore always moves the robot to the gait's pose at simulated time ``k / rate``; a board slower than
the rate runs fewer frames, which the report counts and says. A lost echo costs one echo timeout, not the stream.

Between an echo and the next frame the host does as little as it can: the frames are computed (the CPG) and encoded
ahead, while the board moves, and the wait for the echo blocks on the port, so the frame due is written as soon as
the echo is read.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from opencat import protocol

from .link import BoardLink, LinkError
from .plan import Frame

TickHook = Callable[[int], None]
"""Called with each frame's index just before it is sent (tests use it to interrupt a stream)."""
QUIET_S = 0.002
"""s the stream stays off the CPU after it wrote a frame before it computes the next ones: the kernel's driver
work that carries the bytes (a pty's, a USB adapter's) runs in a kernel thread that needs a CPU, and computing
first delays the frame's arrival. No echo comes that soon: the frame's bytes take longer on the wire, and the board
waits ``delay(1)`` after the token."""
BEHIND_FRACTION = 0.95
"""The summary says the board could not hold the rate when it ran below this share of it."""


@dataclass
class StreamReport:
    """How a stream went; filled in as it runs, so it is complete up to the point where a fault stopped it."""

    rate_hz: float  # planned
    frames_due: int
    predicted_hz: float | None = None  # from opencat.motion for this board, if known
    frames_sent: int = 0
    skipped: int = 0  # frames not sent: a newer frame was due when the board was ready
    max_lag_s: float = 0.0  # worst delay of a sent frame after its planned time
    first_send_s: float = 0.0  # monotonic clock
    last_send_s: float = 0.0
    last_t_s: float = 0.0  # CPG time of the last frame sent
    echoes: int = 0  # frames whose echo came
    echo_misses: int = 0  # frames whose echo did not come within the echo timeout
    overflows: int = 0  # "OVF" lines: the board's input buffer overflowed
    round_trip_s: list[float] = field(default_factory=list)  # send to echo, per echoed frame
    early_s: float = 0.0  # s spent waiting for a frame to fall due: the board was ready before the plan's next frame

    @property
    def achieved_hz(self) -> float:
        """Frames per second between the first and the last frame sent; NaN with fewer than two."""
        span = self.last_send_s - self.first_send_s
        return (self.frames_sent - 1) / span if self.frames_sent > 1 and span > 0 else float("nan")

    @property
    def behind(self) -> bool:
        """True when the board ran clearly slower than planned (it could not hold the rate)."""
        return self.frames_sent > 1 and self.achieved_hz < BEHIND_FRACTION * self.rate_hz

    def summary(self) -> str:
        predicted = f", predicted {self.predicted_hz:.1f} Hz for this board" if self.predicted_hz else ""
        rtt = (
            f"; echo after {1e3 * float(np.median(self.round_trip_s)):.0f} ms median "
            f"({1e3 * max(self.round_trip_s):.0f} ms worst)"
            if self.round_trip_s
            else ""
        )
        text = (
            f"sent {self.frames_sent} of {self.frames_due} frames at {self.achieved_hz:.1f} Hz (planned "
            f"{self.rate_hz:g} Hz{predicted}); skipped {self.skipped} to keep each frame at its planned time, worst "
            f"lag {1e3 * self.max_lag_s:.0f} ms; echoes {self.echoes}, missed {self.echo_misses}{rtt}"
        )
        if self.overflows:
            text += f"; input buffer overflows {self.overflows}"
        if self.behind:
            text += (
                f". The board could not hold {self.rate_hz:g} Hz: each frame it ran was the one due when it was "
                f"ready, so the gait kept its timing at {self.achieved_hz:.1f} frames per second"
            )
        return text


def stream(
    link: BoardLink,
    frame_iter: Iterable[Frame],
    report: StreamReport,
    on_tick: TickHook | None = None,
) -> StreamReport:
    """Send the frames in time, one in flight (see the module docstring); ``report`` is filled in as it goes.

    LinkError if the board is silent for ``silence_limit_s`` (no echo of any kind) or prints its boot banner (a
    reset) during the stream.
    """
    ahead = _Ahead(frame_iter)
    ahead.fill(0.0)  # set-up costs (the CPG's integrator) before the clock starts
    if not ahead:
        return report
    start = time.monotonic()
    link.last_echo_s = start
    while ahead:
        f, data = ahead.pop()
        due = start + f.t_s
        now = time.monotonic()
        if now < due:
            if report.frames_sent:
                report.early_s += due - now
            time.sleep(due - now)
            now = time.monotonic()
        ahead.fill(now - start)  # the frames due by now (computed already, unless the echo came late)
        while ahead and start + ahead.first_t_s <= now:  # the board was busy: send the frame due now
            report.skipped += 1
            f, data = ahead.pop()
        if on_tick is not None:
            on_tick(f.index)
        before = link.frame_echoes()
        link.send_frame(data)
        sent = time.monotonic()
        if report.frames_sent == 0:
            report.first_send_s = sent
        report.frames_sent += 1
        report.last_send_s, report.last_t_s = sent, f.t_s
        report.max_lag_s = max(report.max_lag_s, sent - (start + f.t_s))
        _await_echo(link, ahead, report, before, sent - start)
    return report


def _await_echo(link: BoardLink, ahead: _Ahead, report: StreamReport, before: int, sent_s: float) -> None:
    """Wait for the echo of the frame sent ``sent_s`` s into the stream, computing frames ahead meanwhile; LinkError
    on a reset or a silent board."""
    timing = link.timing
    sent = report.last_send_s
    # while the board moves: the frames that will be due when its echo comes (the last round trip), and one more;
    # computed once the frame is on its way (the driver that carries it needs the CPU too)
    echoed = link.wait_new_frame_echo(before, min(QUIET_S, timing.echo_timeout_s))
    if not echoed:
        last_trip = report.round_trip_s[-1] if report.round_trip_s else 0.0
        ahead.fill(sent_s + last_trip + 1.0 / report.rate_hz)
        echoed = link.wait_new_frame_echo(before, timing.echo_timeout_s - (time.monotonic() - sent))
    if echoed:
        report.echoes += 1
        report.round_trip_s.append(time.monotonic() - sent)
    else:
        report.echo_misses += 1
    report.overflows = link.overflows
    link.forget_lines()
    if link.board_reset:
        raise LinkError("the board reset during the stream (its boot banner came): a brown-out? check the battery")
    silent = time.monotonic() - link.last_echo_s
    if silent >= timing.silence_limit_s:
        raise LinkError(
            f"no echo from {link.name} for {silent:.1f} s (silence limit {timing.silence_limit_s:g} s, "
            f"{report.echo_misses} frames without echo): the board is not listening"
        )


class _Ahead:
    """The plan's frames, computed and encoded ahead of the clock: a queue of (frame, ``L`` message)."""

    def __init__(self, frame_iter: Iterable[Frame]) -> None:
        self._pending = iter(frame_iter)
        self._queue: deque[tuple[Frame, bytes]] = deque()
        self._done = False

    def __bool__(self) -> bool:
        return bool(self._queue)

    @property
    def first_t_s(self) -> float:
        """Plan time of the next frame, s."""
        return self._queue[0][0].t_s

    def pop(self) -> tuple[Frame, bytes]:
        return self._queue.popleft()

    def fill(self, t_s: float) -> None:
        """Compute frames until one is due after plan time ``t_s`` s (or the plan ends)."""
        while not self._done and (not self._queue or self._queue[-1][0].t_s <= t_s):
            f = next(self._pending, None)
            if f is None:
                self._done = True
                return
            self._queue.append((f, protocol.joint_frame(f.angles.tolist())))
