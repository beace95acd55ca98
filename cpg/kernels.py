"""The oscillator network's integrator compiled by numba: :func:`cpg.hopf.hopf_derivative`'s own source, RK4 and
forward Euler, one step, many steps, and a recorded rollout. Imported by :class:`cpg.network.HopfNetwork` when it
first integrates (numba's import is slow: a process that never integrates does not pay it)."""

import numba
import numpy as np

from .hopf import hopf_derivative

_derivative = numba.njit(cache=True, error_model="numpy")(hopf_derivative)


@numba.njit(cache=True, error_model="numpy")
def _step(x, y, dt, rk4, alpha, beta, b, mu, w_stance, w_swing, gK):
    if not rk4:
        dx, dy = _derivative(x, y, alpha, beta, b, mu, w_stance, w_swing, gK)
        return x + dt * dx, y + dt * dy
    h = 0.5 * dt
    k1x, k1y = _derivative(x, y, alpha, beta, b, mu, w_stance, w_swing, gK)
    k2x, k2y = _derivative(x + h * k1x, y + h * k1y, alpha, beta, b, mu, w_stance, w_swing, gK)
    k3x, k3y = _derivative(x + h * k2x, y + h * k2y, alpha, beta, b, mu, w_stance, w_swing, gK)
    k4x, k4y = _derivative(x + dt * k3x, y + dt * k3y, alpha, beta, b, mu, w_stance, w_swing, gK)
    s = dt / 6.0
    return (x + s * (k1x + 2.0 * k2x + 2.0 * k3x + k4x), y + s * (k1y + 2.0 * k2y + 2.0 * k3y + k4y))


@numba.njit(cache=True, error_model="numpy")
def advance(x, y, dt, steps, rk4, alpha, beta, b, mu, w_stance, w_swing, gK):
    for _ in range(steps):
        x, y = _step(x, y, dt, rk4, alpha, beta, b, mu, w_stance, w_swing, gK)
    return x, y


@numba.njit(cache=True, error_model="numpy")
def rollout(x, y, dt, steps, rk4, alpha, beta, b, mu, w_stance, w_swing, gK):
    xs = np.empty((steps + 1, x.shape[0]))
    ys = np.empty((steps + 1, x.shape[0]))
    xs[0] = x
    ys[0] = y
    for i in range(steps):
        x, y = _step(x, y, dt, rk4, alpha, beta, b, mu, w_stance, w_swing, gK)
        xs[i + 1] = x
        ys[i + 1] = y
    return xs, ys
