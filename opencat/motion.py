"""What an OpenCat board does with an ``L`` frame: a blocking, cosine-eased move of every joint (pure numpy).

- The ``L`` handler (src/reaction.h ``case T_LISTED_BIN``) calls ``transform(newCmd, 1, transformSpeed)`` with
  ``transformSpeed = 2`` (src/OpenCat.h). ``transform()`` (src/motion.h) takes ``maxDiff = max |current - target|``
  over the joints (whole degrees), ``steps = round(maxDiff / 2)`` (Arduino ``round``: halves away from zero), then
  makes ``steps + 1`` passes; pass ``s`` writes every joint at
  ``target + (1 + cos(pi s / steps)) / 2 * (current - target)``: pass 0 re-writes the current angles, the last pass
  the target. The echo is printed after the last pass, so one frame blocks the board for the whole move.
- BiBoard: ``delay((DOF - offset) / 2)`` after each pass, 8 ms with 16 joints (src/motion.h ``transform()``).
- NyBoard: no delay; a pass lasts as long as writing 16 servos through the PCA9685 (``PCA9685servo.h``, I2C at
  500 kHz from ``Wire.setClock(500000L)`` in ``OpenCat.ino``) plus the AVR's software-float ``cos`` per joint. The
  source gives no number: NYBOARD_PASS_S is an estimate, and a parameter.
- Both boards wait ``delay(1)`` after reading a command's token (:data:`opencat.boards.READ_DELAY_S`).
- An ``immediate`` board stands for patched firmware that writes the frame at once: no passes, no wait.

Angles are degrees, any number of joints on the last axis; functions broadcast over leading axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from opencat.boards import BAUD, BIBOARD, BITS_PER_BYTE, NYBOARD, READ_DELAY_S
from opencat.protocol import ECHO_BYTES, FRAME_BYTES

TRANSFORM_SPEED = 2.0
"""``transformSpeed`` of both boards (``src/OpenCat.h``): an ``L`` move takes one pass per 2 deg of maxDiff."""
BIBOARD_PASS_S = 0.008
"""s per pass on a BiBoard: ``delay((DOF - offset) / 2)``, DOF = 16 (src/motion.h ``transform()``)."""
NYBOARD_PASS_S = 0.005
"""s per pass on a NyBoard, an estimate: 16 servo writes, each a PCA9685 ``setPWM`` of 6 bytes over 500 kHz I2C
plus the AVR's software-float ``cos`` and scaling; src/motion.h has no delay."""
PASS_RANGE_S = (0.002, 0.020)
"""The pass times ``robot.board.pass_s`` may take, s: at least a NyBoard's 16 servo writes over I2C (about 0.15 ms
each, 2.4 ms); at most the 15-20 ms echo round trip bittlejuice measured for a small move on a BiBoard, which holds
a whole pass."""


@dataclass(frozen=True)
class BoardModel:
    """How long a board takes over one frame; see the module docstring for where each number comes from."""

    name: str
    pass_s: float  # s per eased pass (all joints written once)
    read_s: float = READ_DELAY_S  # s between the command's first byte being read and the move starting
    speed_ratio: float = TRANSFORM_SPEED  # deg of maxDiff per pass
    immediate: bool = False  # patched firmware: the frame is written at once (no passes)
    baud: int = BAUD

    def __post_init__(self) -> None:
        for key in ("pass_s", "read_s"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"BoardModel.{key} must be a finite number of seconds >= 0, got {value!r}")
        if not (math.isfinite(self.speed_ratio) and self.speed_ratio > 0):
            raise ValueError(f"BoardModel.speed_ratio must be > 0 deg per pass, got {self.speed_ratio!r}")
        if self.baud <= 0:
            raise ValueError(f"BoardModel.baud must be > 0, got {self.baud!r}")

    @property
    def wire_s(self) -> float:
        """s on the wire per frame and its echo at ``baud`` (8N1: 10 bits a byte)."""
        return (FRAME_BYTES + ECHO_BYTES) * BITS_PER_BYTE / self.baud


NYBOARD_MOVE = BoardModel(NYBOARD, pass_s=NYBOARD_PASS_S)
BIBOARD_MOVE = BoardModel(BIBOARD, pass_s=BIBOARD_PASS_S)
IMMEDIATE = BoardModel("immediate", pass_s=0.0, read_s=0.0, immediate=True)
BOARDS = {b.name: b for b in (NYBOARD_MOVE, BIBOARD_MOVE, IMMEDIATE)}


def board_model(name: str) -> BoardModel:
    """The model of a board by name (``nyboard``, ``biboard``, ``immediate``); ValueError naming the choices."""
    try:
        return BOARDS[name]
    except KeyError:
        raise ValueError(f"board must be one of {', '.join(BOARDS)}, got {name!r}") from None


def _max_diff(prev_deg: np.ndarray, next_deg: np.ndarray) -> np.ndarray:
    """``maxDiff`` of ``transform()``: the largest |current - target| over the last axis, each diff cast to int."""
    diff = np.trunc(np.asarray(prev_deg, dtype=float) - np.asarray(next_deg, dtype=float))  # `int *diff`
    return np.max(np.abs(diff), axis=-1)


def move_steps(prev_deg: np.ndarray, next_deg: np.ndarray, speed_ratio: float = TRANSFORM_SPEED) -> np.ndarray:
    """``steps = round(maxDiff / speed_ratio)`` of ``transform()``, halves rounded away from zero (int array)."""
    return np.floor(_max_diff(prev_deg, next_deg) / speed_ratio + 0.5).astype(int)


def move_passes(prev_deg: np.ndarray, next_deg: np.ndarray, speed_ratio: float = TRANSFORM_SPEED) -> np.ndarray:
    """Passes of a move from ``prev_deg`` to ``next_deg`` (deg, joints on the last axis): ``steps + 1``, at least 1."""
    return move_steps(prev_deg, next_deg, speed_ratio) + 1


def move_time_s(prev_deg: np.ndarray, next_deg: np.ndarray, board: BoardModel) -> np.ndarray:
    """s the board is busy moving from ``prev_deg`` to ``next_deg``: passes x pass time; 0 on an immediate board."""
    if board.immediate:
        return np.zeros(np.shape(_max_diff(prev_deg, next_deg)))
    return move_passes(prev_deg, next_deg, board.speed_ratio) * board.pass_s


def frame_time_s(prev_deg: np.ndarray, next_deg: np.ndarray, board: BoardModel, latency_s: float = 0.0) -> np.ndarray:
    """s from sending a frame to receiving its echo: wire time, the read delay, the move, and ``latency_s``.

    ``latency_s`` is the host's and the USB or Bluetooth adapter's share of a round trip, which the firmware does
    not set.
    """
    return board.wire_s + board.read_s + latency_s + move_time_s(prev_deg, next_deg, board)


def eased_targets(prev_deg: np.ndarray, next_deg: np.ndarray, speed_ratio: float = TRANSFORM_SPEED) -> np.ndarray:
    """The angles written by each pass of one move, (passes, joints) deg: row 0 is ``prev_deg``, the last ``next_deg``.

    ``prev_deg`` and ``next_deg`` are 1-D (one move). With zero steps the one pass writes ``next_deg``.
    """
    prev = np.asarray(prev_deg, dtype=float)
    target = np.asarray(next_deg, dtype=float)
    if prev.ndim != 1 or prev.shape != target.shape:
        raise ValueError(f"eased_targets needs two 1-D angle arrays of one shape, got {prev.shape} and {target.shape}")
    steps = int(move_steps(prev, target, speed_ratio))
    diff = np.trunc(prev - target)
    if steps == 0:
        return target[None, :].copy()
    weight = (1.0 + np.cos(np.pi * np.arange(steps + 1) / steps)) / 2.0  # 1 at pass 0, 0 at the last pass
    return target[None, :] + weight[:, None] * diff[None, :]


def commanded_deg(prev_deg: np.ndarray, next_deg: np.ndarray, elapsed_s: np.ndarray, board: BoardModel) -> np.ndarray:
    """The angles the board has written ``elapsed_s`` after a move began (its read delay included), deg.

    ``elapsed_s`` may be an array of times: the result is (times, joints). Before the move ``prev_deg``; pass ``s``
    is written at ``read_s + s * pass_s`` and held until the next; an immediate board writes ``next_deg`` at 0.
    """
    t = np.atleast_1d(np.asarray(elapsed_s, dtype=float))
    prev = np.asarray(prev_deg, dtype=float)
    target = np.asarray(next_deg, dtype=float)
    if board.immediate:
        out = np.where((t >= 0)[:, None], target[None, :], prev[None, :])
    else:
        path = eased_targets(prev, target, board.speed_ratio)
        since = t - board.read_s
        written = np.floor(since / board.pass_s) if board.pass_s > 0 else np.full(t.shape, len(path) - 1.0)
        index = np.clip(written, 0, len(path) - 1).astype(int)
        out = np.where((since >= 0)[:, None], path[index], prev[None, :])
    return out if np.ndim(elapsed_s) else out[0]


@dataclass(frozen=True)
class StreamForecast:
    """A stream with one frame in flight that keeps time: when the board is ready it gets the frame due then."""

    board: str
    planned_rate_hz: float
    sent: np.ndarray  # (m,) int, indices of the frames sent, increasing
    send_s: np.ndarray  # (m,) s since the first frame was due, when each was sent
    frame_s: np.ndarray  # (m,) s from sending each frame to its echo

    @property
    def n_frames(self) -> int:
        return int(self.sent[-1]) + 1 if len(self.sent) else 0

    @property
    def skipped(self) -> int:
        """Frames never sent, because a newer frame was already due when the board was ready."""
        return self.n_frames - len(self.sent)

    @property
    def rate_hz(self) -> float:
        """Frames per second the board sustains over the stream (sent frames, first to last send); NaN with one."""
        span = float(self.send_s[-1] - self.send_s[0]) if len(self.sent) > 1 else 0.0
        return (len(self.sent) - 1) / span if span > 0 else float("nan")

    @property
    def worst_lag_s(self) -> float:
        """s: the largest delay of a sent frame after the time it was planned for."""
        return float(np.max(self.send_s - self.sent / self.planned_rate_hz)) if len(self.sent) else 0.0


def forecast_stream(
    frames_deg: np.ndarray,
    board: BoardModel,
    planned_rate_hz: float,
    start_deg: np.ndarray | None = None,
    latency_s: float = 0.0,
) -> StreamForecast:
    """Simulate a stream of ``frames_deg`` ((n, joints) deg, frame ``k`` due at ``k / planned_rate_hz`` s).

    One frame in flight: a frame is sent when its echo-to-be of the previous one has come and it is due; if newer
    frames are due by then, the newest one is sent and the others are skipped. The board starts at ``start_deg``
    (default: the first frame).
    """
    frames = np.asarray(frames_deg, dtype=float)
    if frames.ndim != 2 or len(frames) == 0:
        raise ValueError(f"frames_deg must be a non-empty (frames, joints) array, got shape {frames.shape}")
    if not (math.isfinite(planned_rate_hz) and planned_rate_hz > 0):
        raise ValueError(f"planned_rate_hz must be > 0, got {planned_rate_hz!r}")
    period = 1.0 / planned_rate_hz
    current = frames[0] if start_deg is None else np.asarray(start_deg, dtype=float)
    sent, send_s, frame_s = [], [], []
    ready, k, n = 0.0, 0, len(frames)
    while k < n:
        t = max(ready, k * period)
        dt = float(frame_time_s(current, frames[k], board, latency_s))
        sent.append(k)
        send_s.append(t)
        frame_s.append(dt)
        current, ready = frames[k], t + dt
        k = max(k + 1, math.floor(ready * planned_rate_hz + 1e-9))  # the newest frame due when the board is ready
    return StreamForecast(board.name, float(planned_rate_hz), np.array(sent), np.array(send_s), np.array(frame_s))


def sustained_rate_hz(
    frames_deg: np.ndarray,
    board: BoardModel,
    planned_rate_hz: float,
    start_deg: np.ndarray | None = None,
    latency_s: float = 0.0,
) -> float:
    """Hz a stream of ``frames_deg`` runs at on ``board`` with one frame in flight, keeping time (see forecast_stream).

    At most ``planned_rate_hz``; lower when the board's moves take longer than a period.
    """
    return forecast_stream(frames_deg, board, planned_rate_hz, start_deg, latency_s).rate_hz
