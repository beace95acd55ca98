"""How an OpenCat board plays a gait skill on its own (``k<gait>``, or a table uploaded with ``K``): pure numpy.

Read from the firmware sources, PetoiCamp/OpenCat 54da7b7 (NyBoard, ``N_250224``) and PetoiCamp/OpenCatEsp32
9cac32e (BiBoard, ``B10_250712``); the file and function are named next to each rule and number.

- **No easing inside a gait.** ``Skill::perform()`` (``src/skill.h``) writes a gait frame's angles straight to the
  servos (``calibratedPWM``), plus the gyro's ``adjust()`` when balance is on. Only the move *into* the gait,
  ``transformToSkill()`` / ``loadFrame()``, is a cosine-eased ``transform()`` (as an ``L`` frame is).
- **BiBoard pace** (OpenCatEsp32 ``src/reaction.h``, after ``skill->perform()``): the whole frame in one pass, then
  ``delay(delayShort + max(0, int(runDelay - balance * max(|pitch| / 2, |roll|) / 20)))``: delayShort 3 ms,
  runDelay 8 ms by default (``src/OpenCat.h``), moved within 0..20 ms by the ``.``/``,`` tokens; the tilt term
  (IMU degrees) shortens the delay when balance is on and the body is tilted. Then the rest of the loop
  (``loop_ms``: serial poll, IMU task, the head joints' sine): not in the source, see :data:`BIBOARD_LOOP_MS`.
- **NyBoard pace** (OpenCat ``src/skill.h``): one joint per ``loop()`` pass; a Bittle (``HEAD``, ``TAIL``,
  ``WALKING_DOF 8`` in ``src/OpenCat.h``) visits joints 0, 1, 2, 3, then 8..15: 12 passes a frame, walking joint
  8 + j on pass 4 + j. The pass time is the loop's (serial poll, IMU read, one PCA9685 write over I2C): not in the
  source, see :data:`NYBOARD_PASS_MS`.
- **Into the gait.** BiBoard: ``formatSkill()`` sets the skill's ``transformSpeed = 1`` and ``transformToSkill()``
  calls ``transform(frame 0, ratio, 1, offset 8)``: ``round(maxDiff / 1)`` steps, ``steps + 1`` passes, each
  ``delay((DOF - offset) / 2)`` = 4 ms (``src/motion.h``). NyBoard: ``loadFrame()`` sets ``transformSpeed = 2`` and
  calls ``transform(frame 0, ratio, 2, 8)``: ``round(maxDiff / 2)`` steps, no delay, a pass as long as writing 8
  servos (half of :data:`sweep.trial.firmware.NYBOARD_PASS_S`, the estimate for 16). The echo comes after the move.
- **Balance** (``adjust()``, BiBoard ``src/motion.h``, NyBoard ``src/motion.h``): each joint gets a correction from
  the IMU's roll and pitch deviation from the skill's expected posture (less a level tolerance of 5 deg roll,
  3 deg pitch), through the Bittle's (``>>`` leg) coefficient table, moved at most 5 deg per call (the damper);
  on the BiBoard limited to -45..15 deg (front joints) or -45..45. Each board's coefficients below.

Angles are firmware degrees of joints 8-15 (shoulders LF, RF, RB, LB, then knees LF, RF, RB, LB), the skill
format's gait columns, angleRatio applied. No I/O and no imports from the rest of ``sweep``: the trial's actuator,
the Bittle replay and the virtual Bittle use this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sweep.trial.firmware import BAUD, NYBOARD_PASS_S

FIRST_JOINT = 8
"""A gait frame starts at firmware joint 8 (``firstMotionJoint = DOF - WALKING_DOF``, OpenCat src/skill.h)."""
GAIT_JOINTS = 8
HEADER = 4
"""{period, expected roll, expected pitch, angleRatio} before a skill's frames (OpenCat src/skill.h)."""

DELAY_SHORT_MS = 3.0
"""``delayShort`` (OpenCatEsp32 src/OpenCat.h): the fixed part of the BiBoard's wait after each gait frame."""
RUN_DELAY_MS = 8.0
"""``runDelay = delayMid`` (OpenCatEsp32 src/OpenCat.h), the default; ``.``/``,`` move it within 0..20."""
RUN_DELAY_RANGE_MS = (0.0, 20.0)
"""``runDelay`` stays within 0 (``max(0, runDelay - 1)``) and ``delayLong`` 20 (OpenCatEsp32 src/reaction.h)."""
BIBOARD_LOOP_MS = 1.0
"""ms of the BiBoard's loop besides the delay, per gait frame: not in the source. 1 ms: the ESP32 at 240 MHz writes
the servos through its LEDC PWM in microseconds and reads the IMU in its own task, so the loop is mostly the serial
poll and the head joints' ``sin``; with it Petoi's BiBoard tables (trF 48 frames, wkF 116, bk 43, crF 103) and
NyBoard tables (21, 39, 22, 34) of the same gaits run at about the same cycle time with :data:`NYBOARD_PASS_MS`
(docs/results/bittle.md, "Gaits played on the board"). Plausible range 0-5 ms."""
BIBOARD_LOOP_RANGE_MS = (0.0, 5.0)
NYBOARD_PASS_MS = 2.5
"""ms of one NyBoard ``loop()`` pass while a gait plays (one joint written): not in the source. 2.5 ms: the pass
that makes Petoi's NyBoard tables run at the cycle time of their BiBoard twins (trF 2.3, wkF 3.0, bk 2.0, crF 3.0 ms
with a 1 ms BiBoard loop; mean 2.6): a PCA9685 write over 500 kHz I2C (~0.15 ms), the float ``adjust()`` on the
AVR, the serial poll and the MPU6050 read. Plausible range 1-6 ms."""
NYBOARD_PASS_RANGE_MS = (1.0, 6.0)
NYBOARD_PASSES_PER_FRAME = 12
"""Loop passes per gait frame on a NyBoard Bittle: joints 0, 1, 2, 3 (``HEAD``, ``TAIL``), then 8..15 (src/skill.h)."""
NYBOARD_FIRST_WALKING_PASS = 4
BIBOARD_TRANSFORM_PASS_MS = 4.0
"""``delay((DOF - offset) / 2)`` per pass of ``transform()`` into a gait, offset 8 (OpenCatEsp32 src/motion.h)."""
NYBOARD_TRANSFORM_PASS_MS = NYBOARD_PASS_S * 1000.0 * GAIT_JOINTS / 16
"""ms per pass of the NyBoard's ``transform()`` into a gait: 8 servo writes, half the 16-joint estimate."""
TRANSFORM_SPEED = {"biboard": 1.0, "nyboard": 2.0}
"""deg of maxDiff per pass into a gait: ``formatSkill()`` (BiBoard), ``loadFrame()`` (NyBoard)."""
BUFFER_BYTES = {"nyboard": 467, "biboard": 2507}
"""``BUFF_LEN``, the command buffer a ``K`` array must fit (OpenCat src/OpenCat.h; OpenCatEsp32 src/OpenCat.h)."""
MAX_GAIT_FRAMES = 125
"""Frames of a gait at most: the period is an int8 (``period = (int8_t)newCmd[0]``, src/skill.h: 128 and more read
as a behaviour), and a period of 126 would be the byte of the terminator ``~``; 125 keeps clear of both (127 would
do too). Petoi's longest Bittle gait, the BiBoard's wkF, has 116."""
K_GAP_MS = 200.0
"""``SERIAL_TIMEOUT_LONG``: the gap between bytes that closes a ``K`` message (both boards' src/OpenCat.h)."""

LEVEL_TOLERANCE_DEG = (5.0, 3.0)
"""(roll, pitch) deg within which the body counts as level: ``ROLL/PITCH_LEVEL_TOLERANCE`` (both src/motion.h)."""
ADJUSTMENT_DAMPER_DEG = 5.0
"""deg a joint's correction moves at most per ``adjust()`` call (``ADJUSTMENT_DAMPER``, both src/motion.h)."""
POSTURE_WALKING_FACTOR = 0.5
"""The roll term's factor on joints past 3 (``POSTURE_WALKING_FACTOR``): always on the BiBoard, gaits on the NyBoard."""


@dataclass(frozen=True)
class BalanceRule:
    """One board's ``adjust()``: (roll, pitch) coefficients per joint 8-15 (x pi/180 deg per IMU deg) and limits."""

    coefficients: tuple[tuple[float, float], ...]  # joints 8..15
    left_right_factor: float  # the higher side (left when roll > 0) gets this x more of the roll term
    roll_abs_from: int  # joints from this index take |roll| (the sign only picks the side)
    pitch_cutoff_deg: float | None  # gaits: the pitch deviation is clipped to +- this (BiBoard 15)
    front_max_deg: float | None  # BiBoard: front joints' correction at most this, the others 45, all >= -45
    imu_skip: int  # the correction is recomputed on frames k with k % imu_skip == 0 (``IMU_SKIP``)
    walking_factor_in_postures: bool  # the roll term's POSTURE_WALKING_FACTOR also in postures (BiBoard)


_U, _L = (50.0, 50.0), (-75.0, 37.5)
BIBOARD_BALANCE = BalanceRule(
    coefficients=(_U, _U, _U, _U, _L, _L, (_L[0], -_L[1]), (_L[0], -_L[1])),
    left_right_factor=2.0,  # LEFT_RIGHT_FACTOR 2 x |balanceSlope| 1
    roll_abs_from=8,  # `i == 1 || i > 7 ? fabs(roll) : roll`
    pitch_cutoff_deg=15.0,  # cutOff 15 for non-posture skills
    front_max_deg=15.0,  # thres = (i > 3 && i % 4 < 2) ? 15 : 45
    imu_skip=1,  # IMU_SKIP 1 (OpenCatEsp32 src/imu.h)
    walking_factor_in_postures=True,  # `(i > 3 ? POSTURE_WALKING_FACTOR : 1)`
)
"""OpenCatEsp32 src/motion.h, ``>>`` leg: uRF 50, uPF 50 (shoulders); lRF -75, +-0.5 x lPF -75 (knees)."""
_NU, _NL = (60.0, 30.0), (-90.0, 23.0)
NYBOARD_BALANCE = BalanceRule(
    coefficients=(_NU, _NU, _NU, _NU, _NL, _NL, (_NL[0], -_NL[1]), (_NL[0], -_NL[1])),
    left_right_factor=1.2,  # LEFT_RIGHT_FACTOR 1.2
    roll_abs_from=4,  # `i == 1 || i > 3`: fabs(roll) on every leg joint
    pitch_cutoff_deg=None,
    front_max_deg=None,
    imu_skip=3,  # IMU_SKIP 3 (OpenCat src/imu.h)
    walking_factor_in_postures=False,  # postureOrWalkingFactor: 1 for a posture (src/skill.h)
)
"""OpenCat src/motion.h, ``>>`` leg: uRF 60, uPF 30, lRF -90, +-0.5 x lPF -45; stored in EEPROM as
``(int8_t)round(...)`` (src/skill.h), so +-22.5 is +-23."""
BALANCE_RULES = {"biboard": BIBOARD_BALANCE, "nyboard": NYBOARD_BALANCE}


@dataclass(frozen=True)
class SkillPace:
    """How fast one board plays a gait skill (see the module docstring for where each number comes from)."""

    board: str  # "biboard" | "nyboard"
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
        if self.board == "biboard":
            run = max(0, int(self.run_delay_ms) - (1 if self.balance and self.run_delay_ms >= 1 else 0))
            return (DELAY_SHORT_MS + run + self.loop_ms) / 1000.0
        return NYBOARD_PASSES_PER_FRAME * self.pass_ms / 1000.0

    def cycle_s(self, n_frames: int) -> float:
        """s one cycle of an ``n_frames`` gait takes on level ground."""
        return n_frames * self.frame_s

    @property
    def transform_pass_s(self) -> float:
        return (BIBOARD_TRANSFORM_PASS_MS if self.board == "biboard" else NYBOARD_TRANSFORM_PASS_MS) / 1000.0

    @property
    def buffer_bytes(self) -> int:
        return BUFFER_BYTES[self.board]


def posture_shift(board: str, rng: np.random.Generator) -> float:
    """deg added to every joint of a posture from ``k<name>`` (``protectiveShift``): on a NyBoard
    ``random() % 100 / 10.0 - 5`` (OpenCat src/skill.h ``loadFrame``), -5.0..+4.9 in tenths; on a BiBoard
    ``int8_t(esp_random() % 60 / 10.0 - 3)`` (OpenCatEsp32 src/skill.h ``loadBySkillName``), a whole -3..+2."""
    if board == "nyboard":
        return int(rng.integers(0, 100)) / 10.0 - 5.0
    return float(math.trunc(int(rng.integers(0, 60)) / 10.0 - 3.0))


MIRROR_COLUMNS = (1, 0, 3, 2, 5, 4, 7, 6)
"""``Skill::mirror()`` on a gait frame: LF <-> RF and RB <-> LB, shoulders and knees (both boards' src/skill.h)."""
MIRROR_P = {"nyboard": 0.5, "biboard": 0.08}
"""Chance that ``k<name>`` of a gait not named ...L plays it mirrored: NyBoard ``random(100) % 2`` (src/skill.h
``loadFrame``); BiBoard ``(random(10) > 7 && random(10) > 5) || coinFace``, with ``coinFace`` true at boot and
flipped by every load (src/skill.h ``loadBySkillName``), so false for the first gait after boot and ``kbalance``:
2/10 x 4/10. Names ending in R always mirror (their L table); ``K`` uploads never do."""


def mirror(frames_deg: np.ndarray, expected_rp: tuple[float, float]) -> tuple[np.ndarray, tuple[float, float]]:
    """A gait mirrored left for right, as ``Skill::mirror()`` does: columns swapped, the expected roll negated."""
    return np.asarray(frames_deg)[:, list(MIRROR_COLUMNS)], (-expected_rp[0], expected_rp[1])


def skill_array(frames_deg: np.ndarray, expected_rp: tuple[int, int] = (0, 0)) -> tuple[list[int], int]:
    """The firmware's flat int8 array of a gait ``{period, roll, pitch, angleRatio, frames...}`` and its angleRatio.

    ``frames_deg`` (n, 8) whole degrees of joints 8-15. angleRatio 2 (angles halved) when an angle is past +-125:
    126 would read as the terminator ``~`` (OpenCat src/io.h) and int8 stops at 127.
    """
    frames = np.rint(np.asarray(frames_deg, dtype=float)).astype(int)
    if frames.ndim != 2 or frames.shape[1] != GAIT_JOINTS or len(frames) < 2:
        raise ValueError(f"a gait skill needs (frames >= 2, 8) angles, got shape {frames.shape}")
    ratio = 2 if np.abs(frames).max() > 125 else 1
    if ratio == 2:
        frames = np.trunc(frames / 2).astype(int)
        if np.abs(frames).max() > 125:
            raise ValueError("a gait angle past +-250 deg cannot be written in the skill format")
    return [len(frames), int(expected_rp[0]), int(expected_rp[1]), ratio, *frames.ravel().tolist()], ratio


def message_bytes(array: list[int]) -> int:
    """Bytes of the ``K`` message's body the board buffers: the array and the terminator ``~``."""
    return len(array) + 1


def max_frames(board: str) -> int:
    """The most gait frames a ``K`` table may hold on ``board``: its command buffer, and the int8 period."""
    return min((BUFFER_BYTES[board] - 1 - HEADER) // GAIT_JOINTS, MAX_GAIT_FRAMES)


def check_fits(array: list[int], board: str) -> None:
    """ValueError naming the board's buffer and the table's size when a ``K`` array does not fit."""
    if array[0] > MAX_GAIT_FRAMES:
        raise ValueError(
            f"a skill of {array[0]} frames is over the firmware's {MAX_GAIT_FRAMES} (its period is an int8, and 126 "
            "would read as the terminator ~)"
        )
    need, limit = message_bytes(array), BUFFER_BYTES[board]
    if need > limit:
        frames = (limit - 1 - HEADER) // GAIT_JOINTS
        raise ValueError(
            f"a skill of {array[0]} frames takes {need} bytes with its terminator, over the {board}'s command buffer "
            f"of {limit} bytes (BUFF_LEN; at most {frames} gait frames)"
        )


def upload_s(array: list[int], baud: int = BAUD) -> float:
    """s on the wire for a ``K`` message (token, array, ``~``) at ``baud``, 8N1."""
    return (1 + message_bytes(array)) * 10 / baud


def imu_deg(roll_rad: float, pitch_rad: float) -> tuple[float, float]:
    """(roll, pitch) deg as the firmware's IMU reports them, from the model's base roll and pitch (rad, x forward,
    y left, z up). The firmware's corrections level the body when roll > 0 is the left side up (the left legs'
    knees fold more) and pitch > 0 is the nose up (the front knees fold, the hind knees extend): roll as the model's,
    pitch negated."""
    return math.degrees(roll_rad), -math.degrees(pitch_rad)


def deviation(imu: tuple[float, float], expected: tuple[float, float]) -> tuple[float, float]:
    """``RollPitchDeviation`` (deg): each axis's distance from the expected posture less the level tolerance, signed
    by the reading itself (``sign(ypr) * max(|ypr - expected| - tolerance, 0)``, both boards' src/skill.h)."""
    out = []
    for value, want, tol in zip(imu, expected, LEVEL_TOLERANCE_DEG, strict=True):
        out.append(math.copysign(1.0, value) * max(abs(value - want) - tol, 0.0) if value != 0 else 0.0)
    return out[0], out[1]


def adjust(rule: BalanceRule, joint: int, dev: tuple[float, float], current: float, gait: bool = True) -> float:
    """One call of ``adjust(i)`` for firmware joint ``joint`` (8..15): the new correction (deg) from ``current``."""
    roll, pitch = dev
    c_roll, c_pitch = rule.coefficients[joint - FIRST_JOINT]
    if rule.pitch_cutoff_deg is not None:
        cutoff = rule.pitch_cutoff_deg if gait else 45.0
        pitch = max(-cutoff, min(cutoff, pitch))
    left = (joint - 1) % 4 > 1
    factor = rule.left_right_factor if (left and roll > 0) or (not left and roll < 0) else 1.0
    roll_term = (abs(roll) if joint >= rule.roll_abs_from else roll) * c_roll * factor
    walking = POSTURE_WALKING_FACTOR if (gait or rule.walking_factor_in_postures) else 1.0
    ideal = math.radians(walking * roll_term - c_pitch * pitch)
    new = current + max(-ADJUSTMENT_DAMPER_DEG, min(ADJUSTMENT_DAMPER_DEG, ideal - current))
    if rule.front_max_deg is not None:
        top = rule.front_max_deg if joint % 4 < 2 else 45.0
        new = max(-45.0, min(top, new))
    return new


def transform_path(current_deg: np.ndarray, target_deg: np.ndarray, speed: float) -> np.ndarray:
    """The passes of ``transform()`` from ``current_deg`` to ``target_deg`` (8 joints): (steps + 1, 8) deg,
    ``steps = round(maxDiff / speed)``, cosine-eased, the last row the target."""
    cur = np.asarray(current_deg, dtype=float)
    target = np.asarray(target_deg, dtype=float)
    diff = np.trunc(cur - target)  # `int *diff`
    steps = int(math.floor(np.max(np.abs(diff)) / speed + 0.5))
    if steps == 0:
        return target[None, :].copy()
    weight = (1.0 + np.cos(np.pi * np.arange(steps + 1) / steps)) / 2.0
    return target[None, :] + weight[:, None] * diff[None, :]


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
        path = transform_path(self.written, self.frames[0], TRANSFORM_SPEED[pace.board])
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
            if self.pace.board == "biboard":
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


__all__ = [
    "BALANCE_RULES",
    "BUFFER_BYTES",
    "SkillPace",
    "SkillPlayer",
    "adjust",
    "check_fits",
    "deviation",
    "imu_deg",
    "max_frames",
    "message_bytes",
    "mirror",
    "posture_shift",
    "skill_array",
    "transform_path",
    "upload_s",
]
