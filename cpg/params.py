"""Parameters of the Hopf oscillator network and of the joint mapping (the paper's Table I is ``conf/cpg/table1.yaml``
and ``conf/mapping/table1.yaml``: values are said there, not here).

Every check raises ``ValueError`` naming the parameter, what was expected and what was found, e.g.
``omega_swing must be > 0, got -2.0``. The config layer prefixes the group (``cpg.omega_swing ...``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
"""Leg order of every array of shape (4,): left front, right front, left hind, right hind."""


def _require(name: str, value: float, condition: bool, expected: str) -> None:
    if not condition:
        raise ValueError(f"{name} must be {expected}, got {value!r}")


def _check_real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class HopfParams:
    """Modified Hopf oscillator, equations (1)-(3) of the paper.

    ``omega_stance`` and ``omega_swing`` are the paper's unscaled grid values (2.0-4.5); the frequencies
    used in equation (3) are ``omega_* * omega_scale`` in rad/s (Table I's eff_req = 6).
    Under equation (3) the oscillator runs at omega_stance while y > 0 and at omega_swing while y < 0.
    """

    alpha: float  # 1/s, convergence rate of x towards the limit cycle
    beta: float  # 1/s, convergence rate of y
    b: float  # sharpness of the stance/swing sigmoid, per unit of y
    gamma: float  # 1/s, coupling gain
    mu: float  # squared radius of the limit cycle (the paper's u)
    omega_stance: float  # grid units; rad/s after scaling
    omega_swing: float  # grid units; rad/s after scaling
    omega_scale: float  # rad/s per grid unit (Table I eff_req)
    ramp_s: float  # s, amplitude ramp-in from zero; 0 = off (the paper)
    normalize: bool  # divide x, y by sqrt(mu) before the mapping; False = the paper

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "normalize":
                if not isinstance(self.normalize, bool):
                    raise ValueError(f"normalize must be true or false, got {self.normalize!r}")
                continue
            value = _check_real(f.name, getattr(self, f.name))
            object.__setattr__(self, f.name, value)
        for name in ("alpha", "beta", "b", "mu", "omega_stance", "omega_swing", "omega_scale"):
            value = getattr(self, name)
            _require(name, value, value > 0, "> 0")
        _require("gamma", self.gamma, self.gamma >= 0, ">= 0")
        _require("ramp_s", self.ramp_s, self.ramp_s >= 0, ">= 0")

    @property
    def omega_stance_rad_s(self) -> float:
        """Frequency in the y > 0 half of the cycle, rad/s."""
        return self.omega_stance * self.omega_scale

    @property
    def omega_swing_rad_s(self) -> float:
        """Frequency in the y < 0 half of the cycle, rad/s."""
        return self.omega_swing * self.omega_scale

    def uncoupled_period_s(self) -> float:
        """Period of one uncoupled oscillator in the high-b limit: pi/omega_stance + pi/omega_swing, s."""
        return math.pi / self.omega_stance_rad_s + math.pi / self.omega_swing_rad_s

    def uncoupled_y_positive_share(self) -> float:
        """Share of the uncoupled cycle with y > 0 (run at omega_stance), high-b limit."""
        return (math.pi / self.omega_stance_rad_s) / self.uncoupled_period_s()


@dataclass(frozen=True)
class MappingParams:
    """Joint mapping, equations (4)-(5): hip = hip_base + hip_range*x, knee = knee_base - knee_range*max(0, y).

    Angles in rad, in the mapping's own joint space; a robot description converts them to its joints.
    """

    hip_base: float  # rad
    hip_range: float  # rad
    knee_base: float  # rad
    knee_range: float  # rad

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _check_real(f.name, getattr(self, f.name)))
        _require("hip_range", self.hip_range, self.hip_range >= 0, ">= 0")
        _require("knee_range", self.knee_range, self.knee_range >= 0, ">= 0")
