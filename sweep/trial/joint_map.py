"""Model joint angles (rad) to the OpenCat firmware's joint array (whole degrees), clamped to safe limits.

The robot description's ``firmware:`` section (``conf/robot/bittle.yaml``) says, per leg, which firmware joints
are the hip (shoulder, 8-11) and the knee (12-15), and how a model angle becomes firmware degrees:
``deg = sign * degrees(model angle) + offset``, rounded to whole degrees (the serial protocol carries integers),
then clamped to the description's safe limits, which lie well inside the firmware's own clamps. Joints 0-7
(head pan, head tilt, tail, unused) are held at their calibrated zero, as in the firmware's ``balance`` posture.
Pure numpy, no I/O. Used by the Bittle replay (:mod:`bittle.plan`) and by the skill tables a board plays
(:mod:`sweep.trial.delivery`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpg import LEGS
from opencat.boards import FIRST_JOINT, JOINT_LIMITS_DEG, KNEE_SHIFT, N_JOINTS, SHOULDERS
from opencat.protocol import MAX_BINARY_ANGLE
from sweep.config.errors import ConfigError
from sweep.config.schema import FirmwareConfig

CLAMP_TOLERANCE_DEG = 3
"""deg of clamping to the safe limits a gait may need and still be played: within the firmware's own random posture
shift (-5..+4 deg on a NyBoard, -3..+2 on a BiBoard). The sweep refuses a skill table past it, and the replay and
export refuse it without ``--allow-clamp`` (:func:`clamp_refusal`), so all three play the same tables."""


def clamp_refusal(clamped: int, worst_deg: int, what: str) -> str | None:
    """Why ``what`` (e.g. "the biboard's skill") may not be played as it is: ``clamped`` angles need clamping to the
    safe limits, the worst by ``worst_deg`` deg, more than CLAMP_TOLERANCE_DEG; None if it may."""
    if worst_deg <= CLAMP_TOLERANCE_DEG:
        return None
    return (
        f"{clamped} angle(s) of {what} would need clamping to the safe limits, by up to {worst_deg} deg "
        f"(more than {CLAMP_TOLERANCE_DEG})"
    )


IDLE_DEG = 0
"""deg sent to joints 0-7 (head, tail, unused on a Bittle): their calibrated zero, as in ``balance``."""


@dataclass(frozen=True)
class FirmwareMap:
    """Where each leg's hip and knee go in the firmware's joint array, and how their angles convert (deg)."""

    hip_index: np.ndarray  # (4,) int, firmware joint of each leg's hip, legs LF, RF, LH, RH
    knee_index: np.ndarray  # (4,) int
    hip_sign: float
    knee_sign: float
    hip_offset_deg: float
    knee_offset_deg: float
    lower_deg: np.ndarray  # (16,) int, safe lower limit of every firmware joint
    upper_deg: np.ndarray  # (16,) int
    balance_deg: np.ndarray  # (16,) int, the firmware's ``balance`` posture (leg joints at firmware.balance_deg)

    @classmethod
    def of(cls, firmware: FirmwareConfig, key: str = "robot.firmware") -> FirmwareMap:
        """Check a robot description's ``firmware`` section and build the map; ConfigError naming the key."""
        if set(firmware.legs) != set(LEGS):
            raise ConfigError(f"{key}.legs must hold exactly the legs {', '.join(LEGS)}, got {sorted(firmware.legs)}")
        hips = np.array([firmware.legs[leg].hip_index for leg in LEGS], dtype=int)
        knees = np.array([firmware.legs[leg].knee_index for leg in LEGS], dtype=int)
        for leg, hip, knee in zip(LEGS, hips, knees, strict=True):
            if hip not in SHOULDERS:
                raise ConfigError(f"{key}.legs.{leg}.hip_index must be a shoulder joint 8-11, got {hip}")
            if knee != hip + KNEE_SHIFT:
                raise ConfigError(
                    f"{key}.legs.{leg}.knee_index must be its shoulder's index + {KNEE_SHIFT} = {hip + KNEE_SHIFT}, "
                    f"got {knee}"
                )
        if len(set(hips.tolist())) != len(LEGS):
            raise ConfigError(f"{key}.legs: hip_index must differ between legs, got {hips.tolist()} for {LEGS}")
        for name in ("hip_sign", "knee_sign"):
            if getattr(firmware, name) not in (-1.0, 1.0):
                raise ConfigError(f"{key}.{name} must be +1 or -1, got {getattr(firmware, name)!r}")
        lower = np.full(N_JOINTS, IDLE_DEG, dtype=int)
        upper = np.full(N_JOINTS, IDLE_DEG, dtype=int)
        for joint, limits, indices in (
            ("hip", firmware.hip_limits_deg, hips),
            ("knee", firmware.knee_limits_deg, knees),
        ):
            name = f"{key}.{joint}_limits_deg"
            if len(limits) != 2 or not all(math.isfinite(v) for v in limits) or not limits[0] < limits[1]:
                raise ConfigError(f"{name} must be [lower, upper] in deg with lower < upper, got {list(limits)}")
            lo, hi = math.ceil(limits[0]), math.floor(limits[1])
            for j in indices:
                fw_lo, fw_hi = JOINT_LIMITS_DEG[int(j)]
                ok_lo, ok_hi = max(fw_lo, -MAX_BINARY_ANGLE), min(fw_hi, MAX_BINARY_ANGLE)
                if lo < ok_lo or hi > ok_hi:
                    raise ConfigError(
                        f"{name} must lie within {ok_lo}..{ok_hi} deg for joint {j} (firmware clamp {fw_lo}..{fw_hi}, "
                        f"frame bytes +-{MAX_BINARY_ANGLE}), got {list(limits)}"
                    )
            lower[indices], upper[indices] = lo, hi
        for name in ("hip_offset_deg", "knee_offset_deg", "balance_deg"):
            if not math.isfinite(getattr(firmware, name)):
                raise ConfigError(f"{key}.{name} must be finite (deg), got {getattr(firmware, name)!r}")
        balance = np.full(N_JOINTS, IDLE_DEG, dtype=int)
        balance[np.concatenate((hips, knees))] = round(firmware.balance_deg)
        return cls(
            hip_index=hips,
            knee_index=knees,
            hip_sign=float(firmware.hip_sign),
            knee_sign=float(firmware.knee_sign),
            hip_offset_deg=float(firmware.hip_offset_deg),
            knee_offset_deg=float(firmware.knee_offset_deg),
            lower_deg=lower,
            upper_deg=upper,
            balance_deg=balance,
        )

    def joint_names(self) -> dict[int, str]:
        """Firmware joint index -> ``"LF hip"`` etc. for the eight leg joints."""
        names = {int(j): f"{leg} hip" for leg, j in zip(LEGS, self.hip_index, strict=True)}
        names |= {int(j): f"{leg} knee" for leg, j in zip(LEGS, self.knee_index, strict=True)}
        return names

    def degrees(self, model_hip: np.ndarray, model_knee: np.ndarray) -> np.ndarray:
        """Firmware angles, whole degrees, not clamped: shape (..., 16) int from model angles (..., 4) in rad."""
        model_hip, model_knee = np.asarray(model_hip, dtype=float), np.asarray(model_knee, dtype=float)
        out = np.full((*model_hip.shape[:-1], N_JOINTS), float(IDLE_DEG))
        out[..., self.hip_index] = self.hip_sign * np.degrees(model_hip) + self.hip_offset_deg
        out[..., self.knee_index] = self.knee_sign * np.degrees(model_knee) + self.knee_offset_deg
        return np.round(out).astype(int)

    @property
    def gait_columns(self) -> np.ndarray:
        """(8,) int: the column of a gait frame (joints 8-15) holding each model target, hips LF, RF, LH, RH, knees."""
        return np.concatenate((self.hip_index, self.knee_index)) - FIRST_JOINT

    def gait_model_rad(self, frames_deg: np.ndarray) -> np.ndarray:
        """Model targets (..., 8) rad, hips then knees in leg order, from gait frames (..., 8) deg of joints 8-15."""
        deg = np.asarray(frames_deg, dtype=float)[..., self.gait_columns]
        sign = np.repeat([self.hip_sign, self.knee_sign], 4)
        offset = np.repeat([self.hip_offset_deg, self.knee_offset_deg], 4)
        return np.radians((deg - offset) / sign)

    def gait_degrees(self, model_rad: np.ndarray) -> np.ndarray:
        """Gait-frame degrees (..., 8) of joints 8-15, not rounded, from model targets (..., 8) rad (hips, knees)."""
        q = np.asarray(model_rad, dtype=float)
        sign = np.repeat([self.hip_sign, self.knee_sign], 4)
        offset = np.repeat([self.hip_offset_deg, self.knee_offset_deg], 4)
        out = np.empty(q.shape)
        out[..., self.gait_columns] = sign * np.degrees(q) + offset
        return out

    def clamp(self, degrees: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(clamped angles, excess): excess = angle - clamped, deg, signed (> 0 above the upper limit)."""
        clamped = np.clip(degrees, self.lower_deg, self.upper_deg)
        return clamped, degrees - clamped


@dataclass(frozen=True)
class JointClamp:
    """The worst clamping of one firmware joint over a run."""

    joint: int
    name: str
    excess_deg: int  # signed: > 0 above the upper limit, < 0 below the lower one
    limit_deg: int  # the limit it was clamped to
    t_s: float  # s, the first time the worst excess occurred
    frames: int  # frames in which this joint was clamped at all

    def describe(self) -> str:
        side = "above its upper" if self.excess_deg > 0 else "below its lower"
        return (
            f"joint {self.joint} ({self.name}) by {abs(self.excess_deg)} deg {side} limit {self.limit_deg} "
            f"(at t = {self.t_s:.2f} s; {self.frames} frames clamped)"
        )


class ClampTracker:
    """Collects the worst clamping per joint over a sequence of frames."""

    def __init__(self, fw: FirmwareMap) -> None:
        self._fw = fw
        self._names = fw.joint_names()
        self._worst = np.zeros(N_JOINTS, dtype=int)
        self._worst_t = np.zeros(N_JOINTS)
        self._frames = np.zeros(N_JOINTS, dtype=int)

    def add(self, excess: np.ndarray, t_s: float) -> None:
        """Record one frame's excess (16,) deg at time ``t_s``."""
        worse = np.abs(excess) > np.abs(self._worst)
        self._worst[worse] = excess[worse]
        self._worst_t[worse] = t_s
        self._frames += excess != 0

    def report(self) -> list[JointClamp]:
        """The joints that were clamped, largest excess first."""
        out = []
        for j in np.flatnonzero(self._worst):
            e = int(self._worst[j])
            limit = int(self._fw.upper_deg[j] if e > 0 else self._fw.lower_deg[j])
            out.append(JointClamp(int(j), self._names[int(j)], e, limit, float(self._worst_t[j]), int(self._frames[j])))
        return sorted(out, key=lambda c: (-abs(c.excess_deg), c.joint))
