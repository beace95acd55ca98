"""The board's pace for a plan: the rate each board sustains for this gait, predicted by :mod:`opencat.motion`.

The prediction runs the plan's frames through the firmware's move rule (one frame in flight, the frame due when the
board is ready, starting from the firmware's ``balance``). It counts the move, the read delay and the wire, not the
host's or the USB adapter's latency, so a real board runs at most this fast.
"""

from __future__ import annotations

import numpy as np

from opencat.boards import BIBOARD, DISPLAY_NAMES, NYBOARD
from opencat.motion import BIBOARD_MOVE, NYBOARD_MOVE, BoardModel, StreamForecast, forecast_stream

from .plan import ReplayPlan, balance_degrees, frames

BOARD_MODELS: dict[str, BoardModel] = {NYBOARD: NYBOARD_MOVE, BIBOARD: BIBOARD_MOVE}
"""The firmware model of each board the handshake can report."""


def plan_angles(plan: ReplayPlan) -> np.ndarray:
    """Every frame's angles, (n_frames, joints) int deg, in order."""
    return np.array([f.angles for f in frames(plan)], dtype=int)


def forecast(plan: ReplayPlan, board: str, angles: np.ndarray | None = None) -> StreamForecast:
    """The predicted stream of ``plan`` on ``board`` (``nyboard`` or ``biboard``); ``angles`` saves recomputing."""
    angles = plan_angles(plan) if angles is None else angles
    return forecast_stream(angles, BOARD_MODELS[board], plan.rate_hz, start_deg=balance_degrees(plan.firmware))


def forecasts(plan: ReplayPlan) -> dict[str, StreamForecast]:
    """The predicted stream on each board, by board name."""
    angles = plan_angles(plan)
    return {board: forecast(plan, board, angles) for board in BOARD_MODELS}


def describe_forecast(fc: StreamForecast, board: str) -> str:
    """One line: the rate a board sustains for this gait, and what keeping time costs."""
    model = BOARD_MODELS[board]
    pass_ms = ("an estimated " if model is NYBOARD_MOVE else "") + f"{1e3 * model.pass_s:g} ms per eased pass"
    name = DISPLAY_NAMES[board]
    text = f"{name}: sustains about {fc.rate_hz:.1f} Hz of the planned {fc.planned_rate_hz:g} Hz ({pass_ms})"
    if fc.skipped:
        text += (
            f"; {fc.skipped} of {fc.n_frames} frames skipped so that each frame runs at its planned time "
            f"(lag at most {1e3 * fc.worst_lag_s:.0f} ms)"
        )
    return text


def pace_lines(found: dict[str, StreamForecast]) -> list[str]:
    """The lines a dry run and a live run print before the port opens."""
    return [
        "predicted pace (each L frame is a blocking eased move: round(maxDiff/2)+1 passes, opencat/motion.py):",
        *(f"  {describe_forecast(fc, board)}" for board, fc in found.items()),
    ]
