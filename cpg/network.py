"""The network of four coupled modified Hopf oscillators (paper, equations (1)-(3)), integrated at a fixed step.

State is two arrays ``x, y`` of shape (4,) in leg order LF, RF, LH, RH; every operation is vectorised over legs.

The integrator is compiled with numba from the same numpy source as :func:`hopf_derivative` (:mod:`cpg.kernels`):
on (4,) arrays numpy's call overhead would cost a sizeable share of a physics step. No fast-math: results are
IEEE-exact and repeat bit for bit. numba is imported by the first network that integrates, not by ``import cpg``
(a process that only checks configs never pays for it), and :func:`warm_up` loads the compiled code from numba's
cache ahead of a first trial.

RK4 is not stiff here (y crosses zero at a finite speed, however sharp b makes the switch). The default ``cpg.dt``
of 1/300 s is converged (``tests/test_cpg_network.py::test_rk4_step_size_is_converged``) and a whole number of
steps in both a 60 Hz and a 50 Hz control period; the step-size study is on docs/results/cpg-rhythm.md. Forward
Euler (``integrator="euler"``) is offered for comparison only.
"""

from __future__ import annotations

import math

import numpy as np

from .hopf import hopf_derivative
from .params import LEGS, HopfParams

N_LEGS = len(LEGS)
INTEGRATORS = ("rk4", "euler")


def _kernels():
    """:mod:`cpg.kernels`, the compiled integrator (numba), imported on first use."""
    from cpg import kernels

    return kernels


def warm_up() -> None:
    """Load the compiled integrator ahead of a first trial: numba's cache is read, and its typing set up, on a
    kernel's first call, which a worker can pay while it waits for its first task."""
    params = HopfParams(5.0, 5.0, 100.0, 5.0, 1.0, 4.0, 2.0, 6.0, 0.0, False)  # any values: the types matter
    x, y = initial_state(0)
    HopfNetwork(params, np.zeros((N_LEGS, N_LEGS))).advance(x, y, 1.0 / 300.0, 1)


def validate_coupling(K: object, source: str = "coupling matrix") -> np.ndarray:
    """Return K as a float (4, 4) array; raise ValueError naming ``source`` if it is not 4x4 with a zero diagonal."""
    try:
        arr = np.asarray(K, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{source}: coupling must be a 4x4 matrix of numbers, got {K!r}") from exc
    if arr.shape != (N_LEGS, N_LEGS):
        raise ValueError(f"{source}: coupling must be a 4x4 matrix (legs {', '.join(LEGS)}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{source}: coupling must be finite, got {arr.tolist()}")
    diag = np.diag(arr)
    if np.any(diag != 0):
        raise ValueError(f"{source}: coupling diagonal must be zero (no self-coupling), got {diag.tolist()}")
    return arr


def amplitude_ramp(t: np.ndarray | float, ramp_s: float) -> np.ndarray | float:
    """Smooth 0 -> 1 gain over ``ramp_s`` seconds (smoothstep 3s^2 - 2s^3); 1 everywhere when ramp_s = 0."""
    if ramp_s <= 0:
        return np.ones_like(t, dtype=float) if isinstance(t, np.ndarray) else 1.0
    s = np.clip(np.asarray(t, dtype=float) / ramp_s, 0.0, 1.0)
    out = s * s * (3.0 - 2.0 * s)
    return out if isinstance(t, np.ndarray) else float(out)


def _state(name: str, value: object) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape != (N_LEGS,):
        raise ValueError(f"{name} must have shape (4,) (legs {', '.join(LEGS)}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


class HopfNetwork:
    """Four coupled Hopf oscillators with coupling matrix ``K`` (k_ij: influence of oscillator j on i)."""

    def __init__(self, params: HopfParams, K: object, integrator: str = "rk4") -> None:
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
        self.params = params
        self.K = validate_coupling(K)
        self.integrator = integrator
        self._gK = np.ascontiguousarray(params.gamma * self.K)
        self._args = (
            integrator == "rk4",
            params.alpha,
            params.beta,
            params.b,
            params.mu,
            params.omega_stance_rad_s,
            params.omega_swing_rad_s,
            self._gK,
        )

    def derivative(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """dx/dt, dy/dt at state (x, y), 1/s (plain numpy)."""
        _, alpha, beta, b, mu, ws, wsw, gK = self._args
        return hopf_derivative(_state("x", x), _state("y", y), alpha, beta, b, mu, ws, wsw, gK)

    def step(self, x: np.ndarray, y: np.ndarray, dt: float, steps: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """State after ``steps`` fixed steps of ``dt`` seconds."""
        _check_step(dt, steps)
        return _kernels().advance(_state("x", x), _state("y", y), float(dt), int(steps), *self._args)

    def advance(self, x: np.ndarray, y: np.ndarray, dt: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` without argument checks, for a control loop that passes float arrays of shape (4,)."""
        return _kernels().advance(x, y, dt, steps, *self._args)

    def advance_modulated(
        self, x: np.ndarray, y: np.ndarray, dt: float, steps: int, rate: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`advance` with each leg's frequency (both halves) scaled by ``rate`` (4,) >= 0: sensory feedback
        that slows or holds an oscillator. ``rate`` of ones gives :meth:`advance` exactly (it is called then)."""
        if np.all(rate == 1.0):
            return _kernels().advance(x, y, dt, steps, *self._args)
        rk4, alpha, beta, b, mu, ws, wsw, gK = self._args
        return _kernels().advance(x, y, dt, steps, rk4, alpha, beta, b, mu, ws * rate, wsw * rate, gK)

    def rollout(self, x0: np.ndarray, y0: np.ndarray, dt: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """Trajectory (x, y), each of shape (steps + 1, 4); row 0 is the initial state, row k time k*dt."""
        _check_step(dt, steps)
        return _kernels().rollout(_state("x0", x0), _state("y0", y0), float(dt), int(steps), *self._args)

    def outputs(self, x: np.ndarray, y: np.ndarray, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Oscillator outputs handed to the mapping: normalised by sqrt(mu) if asked, scaled by the ramp at t (s).

        ``t`` is the time since the CPG started: a scalar, or one value per row of ``x``.
        """
        p = self.params
        gain = amplitude_ramp(t, p.ramp_s)
        if p.normalize:
            gain = gain / math.sqrt(p.mu)
        if isinstance(gain, np.ndarray) and np.ndim(x) == 2:
            gain = gain[:, None]
        return x * gain, y * gain


def initial_state(seed: int, scale: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Small random start (x0, y0), each uniform in [-scale, scale], from its own generator seeded with ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise ValueError(f"init_scale must be > 0, got {scale!r}")
    rng = np.random.default_rng(int(seed))
    xy = rng.uniform(-scale, scale, size=(2, N_LEGS))
    return xy[0].copy(), xy[1].copy()


def _check_step(dt: float, steps: int) -> None:
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be > 0 (s), got {dt!r}")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
        raise ValueError(f"steps must be an integer >= 0, got {steps!r}")
