"""How an OpenCat board plays a gait skill on its own (``k<gait>``, or a table uploaded with ``K``): pure numpy.

- **No easing inside a gait.** ``Skill::perform()`` (src/skill.h) writes a gait frame's angles straight to the
  servos (``calibratedPWM``), plus the gyro's ``adjust()`` when balance is on (:mod:`opencat.balance`). Only the
  move *into* the gait, ``transformToSkill()`` / ``loadFrame()``, is a cosine-eased ``transform()``
  (:func:`opencat.motion.eased_targets`, as an ``L`` frame is).
- **BiBoard pace** (src/reaction.h, after ``skill->perform()``): the whole frame in one pass, then
  ``delay(delayShort + max(0, int(runDelay - balance * max(|pitch| / 2, |roll|) / 20)))``: delayShort and runDelay
  from src/OpenCat.h, runDelay moved by the ``.``/``,`` tokens; the tilt term (IMU degrees) shortens the delay when
  balance is on and the body is tilted. Then the rest of the loop (serial poll, IMU task, the head joints' sine):
  not in the source, see :data:`BIBOARD_LOOP_MS`.
- **NyBoard pace** (src/skill.h): one joint per ``loop()`` pass; a Bittle (``HEAD``, ``TAIL``, ``WALKING_DOF 8`` in
  src/OpenCat.h) visits joints 0, 1, 2, 3, then 8..15: 12 passes a frame, walking joint 8 + j on pass 4 + j. The
  pass time is the loop's: not in the source, see :data:`NYBOARD_PASS_MS`.
- **Into the gait.** BiBoard: ``formatSkill()`` sets the skill's ``transformSpeed = 1`` and ``transformToSkill()``
  calls ``transform(frame 0, ratio, 1, offset 8)``: ``steps + 1`` passes, each ``delay((DOF - offset) / 2)``
  (src/motion.h). NyBoard: ``loadFrame()`` sets ``transformSpeed = 2`` and calls ``transform(frame 0, ratio, 2, 8)``:
  no delay, a pass as long as writing 8 servos (half of :data:`opencat.motion.NYBOARD_PASS_S`, the estimate for 16).
  The echo comes after the move.

Angles are firmware degrees of joints 8-15 (shoulders LF, RF, RB, LB, then knees LF, RF, RB, LB), the skill
format's gait columns, angleRatio applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from opencat.balance import BALANCE_RULES, adjust, deviation
from opencat.boards import BIBOARD, BUFFER_BYTES, FIRST_JOINT, GAIT_JOINTS, N_JOINTS, NYBOARD
from opencat.motion import NYBOARD_PASS_S, eased_targets

DELAY_SHORT_MS = 3.0
"""``delayShort`` (BiBoard src/OpenCat.h): the fixed part of the BiBoard's wait after each gait frame."""
RUN_DELAY_MS = 8.0
"""``runDelay = delayMid`` (BiBoard src/OpenCat.h), the default; ``.``/``,`` move it within 0..20."""
RUN_DELAY_RANGE_MS = (0.0, 20.0)
"""``runDelay`` stays within 0 (``max(0, runDelay - 1)``) and ``delayLong`` 20 (BiBoard src/reaction.h)."""
BIBOARD_LOOP_MS = 1.0
"""ms of the BiBoard's loop besides the delay, per gait frame: not in the source. The ESP32 writes the servos through
its LEDC PWM in microseconds and reads the IMU in its own task, so the loop is mostly the serial poll and the head
joints' ``sin``; chosen so that Petoi's tables of one gait for the two boards run at about the same cycle time
(docs/results/bittle.md, "Gaits played on the board")."""
BIBOARD_LOOP_RANGE_MS = (0.0, 5.0)
"""The loop times ``robot.board.loop_ms`` may take, ms: from nothing besides the delay to five times the default.
The source has no number; the fit of Petoi's twin tables (docs/guide/bittle-model.md, "Gaits played on the board")
puts it near 1 ms, and 5 ms would already make the BiBoard's trF 25 % slower than its NyBoard twin."""
NYBOARD_PASS_MS = 2.5
"""ms of one NyBoard ``loop()`` pass while a gait plays (one joint written): not in the source. The pass that makes
Petoi's NyBoard tables run at the cycle time of their BiBoard twins (docs/results/bittle.md, "Gaits played on the
board"): a PCA9685 write over I2C, the float ``adjust()`` on the AVR, the serial poll and the MPU6050 read."""
NYBOARD_PASS_RANGE_MS = (1.0, 6.0)
"""The pass times ``robot.board.skill_pass_ms`` may take, ms: the fit of Petoi's twin tables gives 2.0-3.0 ms per
gait (docs/guide/bittle-model.md); one PCA9685 write over 500 kHz I2C is about 0.15 ms, so below 1 ms the AVR would
do nothing else in a pass, and above 6 ms every NyBoard table would play at under half its BiBoard twin's pace."""
NYBOARD_PASSES_PER_FRAME = 12
"""Loop passes per gait frame on a NyBoard Bittle: joints 0, 1, 2, 3 (``HEAD``, ``TAIL``), then 8..15 (src/skill.h)."""
NYBOARD_FIRST_WALKING_PASS = 4
BIBOARD_TRANSFORM_PASS_MS = 4.0
"""``delay((DOF - offset) / 2)`` per pass of ``transform()`` into a gait, offset 8 (BiBoard src/motion.h)."""
NYBOARD_TRANSFORM_PASS_MS = NYBOARD_PASS_S * 1000.0 * GAIT_JOINTS / N_JOINTS
"""ms per pass of the NyBoard's ``transform()`` into a gait: 8 servo writes, half the 16-joint estimate."""
INTO_GAIT_SPEED = {BIBOARD: 1.0, NYBOARD: 2.0}
"""deg of maxDiff per pass into a gait: ``formatSkill()`` (BiBoard), ``loadFrame()`` (NyBoard)."""


@dataclass(frozen=True)
class SkillPace:
    """How fast one board plays a gait skill (see the module docstring for where each number comes from)."""

    board: str  # opencat.boards.BIBOARD | NYBOARD
    loop_ms: float = BIBOARD_LOOP_MS  # BiBoard: the loop's own time per frame, besides the delay
    pass_ms: float = NYBOARD_PASS_MS  # NyBoard: one loop pass (one joint written)
    run_delay_ms: float = RUN_DELAY_MS  # BiBoard: runDelay
    balance: bool = False  # the firmware's gyro balance on (its adjust() and, BiBoard, the tilt term)

    def __post_init__(self) -> None:
        if self.board not in BALANCE_RULES:
            raise ValueError(f"board must be one of {', '.join(BALANCE_RULES)} to play a skill, got {self.board!r}")
        for key in ("loop_ms", "pass_ms", "run_delay_ms"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"SkillPace.{key} must be a finite number of ms >= 0, got {value!r}")
        if self.pass_ms <= 0:
            raise ValueError(f"SkillPace.pass_ms must be > 0 ms (a loop pass takes time), got {self.pass_ms!r}")
        if self.run_delay_ms != int(self.run_delay_ms):
            raise ValueError(
                f"SkillPace.run_delay_ms must be a whole number of ms (runDelay is an int), got {self.run_delay_ms!r}"
            )

    @property
    def frame_s(self) -> float:
        """s per gait frame: BiBoard delayShort + runDelay + loop (with balance on, runDelay less 1 ms: any tilt
        below 20 deg truncates ``runDelay - tilt / 20`` to ``runDelay - 1``); NyBoard 12 passes."""
        if self.board == BIBOARD:
            run = max(0, int(self.run_delay_ms) - (1 if self.balance and self.run_delay_ms >= 1 else 0))
            return (DELAY_SHORT_MS + run + self.loop_ms) / 1000.0
        return NYBOARD_PASSES_PER_FRAME * self.pass_ms / 1000.0

    def cycle_s(self, n_frames: int) -> float:
        """s one cycle of an ``n_frames`` gait takes on level ground."""
        return n_frames * self.frame_s

    @property
    def transform_pass_s(self) -> float:
        return (BIBOARD_TRANSFORM_PASS_MS if self.board == BIBOARD else NYBOARD_TRANSFORM_PASS_MS) / 1000.0

    @property
    def buffer_bytes(self) -> int:
        return BUFFER_BYTES[self.board]


class SkillPlayer:
    """A board playing one gait skill, event by event: the eased move into frame 0, then the frames at the board's
    pace, each write with the balance correction when balance is on.

    Time ``t_s`` counts from when the board starts handling the command (after reading it). :meth:`advance` writes
    every event due by ``t_s``; ``attitude`` is called (lazily, at most once per call) for the IMU's (roll, pitch)
    deg when a correction or the BiBoard's tilt term needs it.
    """

    def __init__(
        self, frames_deg: np.ndarray, pace: SkillPace, start_deg: np.ndarray, expected_rp: tuple[float, float] = (0, 0)
    ) -> None:
        self.frames = np.asarray(frames_deg, dtype=float)
        if self.frames.ndim != 2 or self.frames.shape[1] != GAIT_JOINTS or len(self.frames) < 2:
            raise ValueError(f"a gait skill needs (frames >= 2, 8) angles, got shape {self.frames.shape}")
        self.pace, self.expected = pace, (float(expected_rp[0]), float(expected_rp[1]))
        self.rule = BALANCE_RULES[pace.board]
        self.written = np.asarray(start_deg, dtype=float).copy()  # deg, what the servos were last given
        self.correction = np.zeros(GAIT_JOINTS)  # currentAdjust, deg
        self._dev = (0.0, 0.0)
        path = eased_targets(self.written, self.frames[0], INTO_GAIT_SPEED[pace.board])
        self._transform = [(i * pace.transform_pass_s, row) for i, row in enumerate(path)]
        self.transform_s = len(path) * pace.transform_pass_s  # the last pass's delay (BiBoard) or write (NyBoard)
        self.frame = 0  # the frame being written
        self.last_frame = 0  # the frame of the last write (what the servos were given)
        self.frames_written = 0  # whole frames written since the gait began
        self._pass = 0  # NyBoard: the loop pass within the frame
        self._next_s = self.transform_s  # when the next gait event is due

    @property
    def in_gait(self) -> bool:
        return not self._transform

    def advance(self, t_s: float, attitude=None) -> np.ndarray | None:
        """Write every event due by ``t_s``; the angles written (8 deg) if any changed, else None."""
        changed = False
        while self._transform and self._transform[0][0] <= t_s + 1e-12:
            self.written = self._transform.pop(0)[1].copy()
            changed = True
        if self._transform:
            return self.written if changed else None
        imu = None
        while self._next_s <= t_s + 1e-12:
            if imu is None and attitude is not None and self.pace.balance:
                imu = attitude()
            if self.pace.board == BIBOARD:
                self._biboard_frame(imu)
            else:
                self._nyboard_pass(imu)
            changed = True
        return self.written if changed else None

    def _correct(self, joint: int, imu) -> float:
        """The balance correction of joint ``joint`` (index 0..7) on this write (0 with balance off)."""
        if not self.pace.balance or imu is None:
            return 0.0
        if self.frame % self.rule.imu_skip == 0:
            self.correction[joint] = adjust(self.rule, joint + FIRST_JOINT, self._dev, self.correction[joint])
        return float(self.correction[joint])

    def _biboard_frame(self, imu) -> None:
        if imu is not None and self.frame % self.rule.imu_skip == 0:
            self._dev = deviation(imu, self.expected)
        row = self.frames[self.frame]
        self.written = np.array([row[j] + self._correct(j, imu) for j in range(GAIT_JOINTS)])
        self.last_frame = self.frame
        tilt = 0.0
        if self.pace.balance and imu is not None:
            tilt = max(abs(imu[1]) / 2.0, abs(imu[0])) / 20.0  # degrees; `int()` truncates toward zero
        wait_ms = DELAY_SHORT_MS + max(0, int(self.pace.run_delay_ms - tilt))
        self._next_s += (wait_ms + self.pace.loop_ms) / 1000.0
        self._step_frame()

    def _nyboard_pass(self, imu) -> None:
        if imu is not None and self.frame % self.rule.imu_skip == 0:
            self._dev = deviation(imu, self.expected)
        j = self._pass - NYBOARD_FIRST_WALKING_PASS
        if j >= 0:
            self.written = self.written.copy()
            self.written[j] = self.frames[self.frame][j] + self._correct(j, imu)
            self.last_frame = self.frame
        self._pass += 1
        self._next_s += self.pace.pass_ms / 1000.0
        if self._pass == NYBOARD_PASSES_PER_FRAME:
            self._pass = 0
            self._step_frame()

    def _step_frame(self) -> None:
        self.frame = (self.frame + 1) % len(self.frames)
        self.frames_written += 1


__all__ = ["INTO_GAIT_SPEED", "SkillPace", "SkillPlayer"]
