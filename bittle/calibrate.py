"""``python -m bittle calibrate``: fit the Bittle model's servo and feet to replay records.

Each record's gait is replayed in the simulation as the sweep's trial (the record's ``best.yaml``, its delivery and
board, its duration), through the same board model; the trial's body attitude is turned into what the board's IMU
prints (:func:`opencat.imu.imu_deg`) and compared with what the robot printed, from the start of motion
(the record's first gait command, the trial's t = 0), after :data:`bittle.observation.SKIP_S`:

- the pitch and roll at the gait's frequency (the strongest line of the robot's spectrum): amplitude and phase (as a
  time lag, s: a dead time shifts every gait's line by the same time), and the amplitude at twice it; their RMS;
- the cadence (the simulated body's own strongest line);
- the yaw drift, deg/s, where the board prints yaw (the BiBoard);
- the speed: the track's (``--track``: columns ``t_s, x_m, y_m, heading_rad, visible``) or ``measured.yaml``'s
  ``walked_m`` over the gait's span (from the start of motion to the rest command).

Each difference is divided by its tolerance (:data:`TOLERANCES`, about a replay's spread) and squared; the residual is
their sum over the records (a chi-square with those tolerances as the errors). The search over the parameters
(:data:`PARAMETERS`, each by the dotted config key a sweep takes, over its plausible range, on a log scale where
marked) starts from the model's own values with a scan of each parameter in turn over its range, the others held
(the residual's valleys in the friction are narrower than a search in all parameters at once finds), and ends with
Optuna's CMA-ES over all of them from the scans' best; a scan's models, or a generation's, are simulated together in
parallel worker processes (joblib). Each fitted value gets a profile uncertainty: the residual is evaluated a step
either side with the others held, a parabola through the three gives the half-width where the residual rises by 1; a
parameter whose half-width exceeds a quarter of its range, or whose residual does not rise, is reported as not pinned
down and keeps the model's own value in the file (the search's end is kept beside it, as information only).
"""

from __future__ import annotations

import copy
import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from opencat.gait import SkillPlayer
from opencat.imu import PRINTS_YAW, imu_deg
from sweep.trial.controllers.on_board import OnBoard
from sweep.trial.episode import simulate
from sweep.trial.spec import trial_spec

from .gait_signal import Features, features, resample, residual_terms
from .observation import CalibrationError, Observed


@dataclass(frozen=True)
class Parameter:
    """A fitted model parameter: its dotted config key, its plausible range, and whether it is searched on a log
    scale."""

    key: str
    low: float
    high: float
    log: bool = False
    what: str = ""
    step: float | None = None  # the value is a whole number of this (a delay of whole physics steps)


PARAMETERS = (
    Parameter("robot.motor.max_speed_rad_s", 1.6, 15.0, True, "servo slew, rad/s"),
    Parameter("robot.motor.time_constant_s", 0.015, 0.09, True, "servo first-order lag, s"),
    Parameter("robot.motor.latency_s", 0.005, 0.06, False, "dead time command -> joint motion, s", step=0.001),
    Parameter("robot.foot_friction", 0.11, 1.25, True, "foot friction, x sim.ground_friction"),
    Parameter("robot.motor.force_nm", 0.12, 0.35, False, "servo torque limit, N*m"),
)
"""The ranges: conf/robot/bittle.yaml's comments and bittlejuice's randomisation (slew 92-166 deg/s through the stock
firmware's ramp up to the datasheet's 857 deg/s; lag 20-90 ms; dead time widened around the measured 22 ms; foot
friction mu 0.05-0.55 on the 0.44 floor; torque 0.85-1.0 of 0.18 up to the 0.29 N*m stall, widened)."""


def _set(config: dict, key: str, value: object) -> None:
    node = config
    *parents, last = key.split(".")
    for p in parents:
        node = node[p]
    node[last] = value


def _get(config: dict, key: str) -> object:
    node = config
    for p in key.split("."):
        node = node[p]
    return node


def trial_config(obs: Observed, values: dict[str, float]) -> dict:
    """The trial that replays ``obs``'s gait in the simulation with the model ``values`` (dotted keys)."""
    cfg = copy.deepcopy(obs.config)
    cfg["robot"]["delivery"] = obs.record.delivery
    cfg["robot"]["board"] = {**cfg["robot"]["board"], "name": obs.record.board}
    cfg["trial"]["duration_s"] = sim_gait_s(obs)
    cfg["trial"]["record"] = True
    for key, value in values.items():
        _set(cfg, key, float(value))
    return cfg


def sim_gait_s(obs: Observed) -> float:
    """s the simulation replays ``obs``'s gait: its span rounded to whole control periods."""
    period = float(obs.config["sim"]["dt"]) * int(obs.config["sim"]["control_every"])
    return round(round(obs.gait_s / period) * period, 9)


START_SEEDS = 64
"""Trial seeds tried for the one whose ``kbalance`` shift moves into the gait as long as the record's board did."""
ECHO_EARLY_S = 0.0005
"""s by which a record's echo may seem to come before the board's move into the gait was over: the start of motion
is the upload's last byte on the wire as the host reckons it, which the board may read a little sooner."""


def start_seed(obs: Observed) -> int:
    """The trial seed that starts ``obs``'s gait as its board started it: a seed whose ``kbalance`` shift
    (:class:`~sweep.trial.controllers.on_board.OnBoard`) makes the move into the gait's first frame take as long as
    the record says it took, never one that mirrors the table (a ``K`` upload plays it as sent). The echo reaches
    the host after the move (its line on the wire, the host's read), never before: the longest move that ends by
    the echo (:data:`ECHO_EARLY_S`), the lowest such seed among equals; the nearest if none does; without an echo,
    the lowest seed that does not mirror. Two shifts can take equally long (a first frame on either side of the
    posture): then the move's length is the record's, the posture may be a few degrees off."""
    spec = trial_spec(trial_config(obs, {}))
    if spec.onboard is None:
        return 0
    board = OnBoard(spec.onboard, spec.robot)
    into: dict[int, float] = {}
    for seed in range(START_SEEDS):
        board.reset(seed)
        if not board.mirrored:
            skill = board.play()
            start = np.rint(skill.to_firmware(board.targets(None)))
            into[seed] = SkillPlayer(skill.frames_deg, skill.pace, start, skill.expected_rp).transform_s
    if not into:
        return 0
    if obs.into_s is None:
        return min(into)
    ended = {s: v for s, v in into.items() if v <= obs.into_s + ECHO_EARLY_S}
    if ended:
        longest = max(ended.values())
        return min(ended, key=lambda s: (ended[s] < longest - 1e-9, s))
    return min(into, key=lambda s: (abs(into[s] - obs.into_s), s))


def simulated(obs: Observed, values: dict[str, float], seed: int | None = None) -> tuple[Features, pd.DataFrame]:
    """The model's features of ``obs``'s gait (the robot's gait frequency), and its trace on the robot's grid; the
    trial's seed is :func:`start_seed`'s unless given."""
    return _simulate(_job(obs, values, seed))


@dataclass(frozen=True)
class _Job:
    """One simulation of a record's gait: what a worker process needs, without the record's tables."""

    config: dict
    grid: np.ndarray
    freq_hz: float
    prints_yaw: bool
    speed_from_s: float
    gait_s: float
    what: str
    seed: int  # the trial's: where the gait starts from (start_seed)


def _job(obs: Observed, values: dict[str, float], seed: int | None = None) -> _Job:
    return _Job(
        trial_config(obs, values),
        obs.trace["t_s"].to_numpy(),
        obs.features.freq_hz,
        PRINTS_YAW[obs.record.board],
        obs.speed_from_s,
        sim_gait_s(obs),
        str(obs.record.path),
        start_seed(obs) if seed is None else seed,
    )


def _simulate(job: _Job) -> tuple[Features, pd.DataFrame]:
    row, rec = simulate(trial_spec(job.config), job.seed, record=True)
    if rec is None or len(rec.t) < 2:
        raise CalibrationError(f"the simulation of {job.what} failed: {row.get('error', '')[:200]}")
    roll, pitch = np.vectorize(imu_deg)(rec.rpy[:, 0], rec.rpy[:, 1])
    yaw = np.degrees(np.unwrap(rec.rpy[:, 2]))
    p, r = resample(rec.t, pitch, job.grid), resample(rec.t, roll, job.grid)
    y = resample(rec.t, yaw, job.grid) if job.prints_yaw else None
    speed = walked_speed(rec.t, rec.pos, job.speed_from_s, job.gait_s)
    f = features(job.grid, p, r, y, speed, freq_hz=job.freq_hz)
    return f, pd.DataFrame({"t_s": job.grid, "pitch_deg": p, "roll_deg": r})


def _features_of(job: _Job) -> Features:
    return _simulate(job)[0]


def walked_speed(t: np.ndarray, pos: np.ndarray, from_s: float, gait_s: float) -> float:
    """m/s of straight-line displacement from ``from_s`` to the end of the gait (a tape's or a track's)."""
    i0 = min(int(np.searchsorted(t, from_s)), len(t) - 1)
    start_pos = pos[0] if from_s <= 0 else pos[i0]
    span = gait_s - (0.0 if from_s <= 0 else t[i0])
    return float(np.hypot(*(pos[-1, :2] - start_pos[:2])) / max(span, 1e-9))


def residuals(
    observed: Sequence[Observed], values_list: Sequence[dict[str, float]], n_jobs: int = 1
) -> list[tuple[float, dict[str, float]]]:
    """For each model in ``values_list``: the sum of squared terms over the records, and the terms (named
    ``<record #>.<term>``). The simulations (models x records) run in ``n_jobs`` worker processes (1: in this
    one; -1: one a core)."""
    seeds = [start_seed(o) for o in observed]
    jobs = [_job(o, v, seed) for v in values_list for o, seed in zip(observed, seeds, strict=True)]
    if n_jobs == 1 or len(jobs) == 1:
        models = [_features_of(j) for j in jobs]
    else:
        from joblib import Parallel, delayed

        models = Parallel(n_jobs=n_jobs)(delayed(_features_of)(j) for j in jobs)
    out = []
    for k in range(len(values_list)):
        terms: dict[str, float] = {}
        for i, obs in enumerate(observed):
            for name, v in residual_terms(models[k * len(observed) + i], obs.features).items():
                terms[f"{i}.{name}"] = v
        out.append((float(sum(v * v for v in terms.values())), terms))
    return out


def residual(observed: Sequence[Observed], values: dict[str, float], n_jobs: int = 1) -> tuple[float, dict[str, float]]:
    """The sum of squared terms over the records, and the terms (named ``<record #>.<term>``)."""
    return residuals(observed, [values], n_jobs)[0]


# ------------------------------------------------------------------------------------------ the fit
Evaluate = Callable[[list[dict[str, float]]], list[tuple[float, dict[str, float]]]]
"""Residuals and terms of each model in a list (:func:`residuals` with the records bound), evaluated together."""


@dataclass
class Fit:
    """The values written (the search's best, and the model's own value for a parameter not pinned down), their
    residual and terms; the search's own best."""

    values: dict[str, float]  # the unpinned keep the model's own value unless that fits worse (residual + 1)
    residual: float
    terms: dict[str, float]
    start_residual: float
    trials: int
    uncertainty: dict[str, float | None]
    pinned: dict[str, bool]
    wall_s: float
    searched: dict[str, float]  # the search's best, unpinned parameters included
    search_residual: float
    evaluations: int  # models simulated (the search, the start, the profile, the values written)


def _normalised(p: Parameter, v: float) -> float:
    if p.log:
        return (math.log(v) - math.log(p.low)) / (math.log(p.high) - math.log(p.low))
    return (v - p.low) / (p.high - p.low)


def _value(p: Parameter, u: float) -> float:
    u = min(1.0, max(0.0, u))
    lo, hi = (math.log(p.low), math.log(p.high)) if p.log else (p.low, p.high)
    v = lo + u * (hi - lo)
    v = math.exp(v) if p.log else v
    return v if p.step is None else round(round(v / p.step) * p.step, 9)


def fit(
    observed: Sequence[Observed],
    parameters: Sequence[Parameter] = PARAMETERS,
    trials: int = 120,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    n_jobs: int = -1,
) -> Fit:
    """From the records' own model values: a scan of each parameter in turn over its whole range, the others held
    (:func:`scan`), then CMA-ES (Optuna) over all of them from the scans' best for the rest of ``trials``; then the
    profile of each. The models of a scan's pass, or of a generation, are simulated together in parallel (``n_jobs``
    processes)."""
    wall0 = time.perf_counter()
    base = observed[0].config
    start = {p.key: float(min(p.high, max(p.low, _get(base, p.key)))) for p in parameters}
    cache: dict[tuple, tuple[float, dict[str, float]]] = {}

    def evaluate_all(models: list[dict[str, float]]) -> list[tuple[float, dict[str, float]]]:
        keys = [tuple(round(m[p.key], 9) for p in parameters) for m in models]
        todo = {k: m for k, m in zip(keys, models, strict=True) if k not in cache}
        for k, r in zip(todo, residuals(observed, list(todo.values()), n_jobs), strict=True):
            cache[k] = r
        return [cache[k] for k in keys]

    def evaluate(values: dict[str, float]) -> tuple[float, dict[str, float]]:
        return evaluate_all([values])[0]

    def told(what: str, r: float) -> None:
        if progress is not None:
            progress(f"{what}: best residual {r:.2f} ({time.perf_counter() - wall0:.0f} s)")

    start_r, _ = evaluate(start)
    scanned, scanned_r = scan(evaluate_all, start, start_r, parameters, trials, told)
    best, best_r = search(evaluate_all, scanned, scanned_r, parameters, trials - (len(cache) - 1), seed, told)
    best_r, terms = evaluate(best)
    uncertainty, pinned, vertex = profile(evaluate_all, best, best_r, parameters)
    best, best_r, terms = polish(evaluate_all, best, best_r, terms, vertex)
    written = {k: (v if pinned[k] else start[k]) for k, v in best.items()}  # no number the records do not support
    written_r, written_terms = evaluate(written)
    if written_r > best_r + 1.0:  # the records do tell the model's own values from the search's: keep the search's
        written, written_r, written_terms = best, best_r, terms
    wall = time.perf_counter() - wall0
    return Fit(written, written_r, written_terms, start_r, trials, uncertainty, pinned, wall, best, best_r, len(cache))


SCAN_ORDER = (
    "robot.motor.max_speed_rad_s",
    "robot.foot_friction",
    "robot.motor.latency_s",
    "robot.motor.time_constant_s",
    "robot.motor.force_nm",
)
"""The order of the scans: the slew first (it sets every amplitude), then the friction (whose residual has narrow
valleys a search in all parameters at once steps over), the dead time, the lag, the torque; others after, in order."""
SCAN_POINTS = 8
"""Models of a parameter's first scan: evenly over its normalised range (a pass runs together)."""
FINE_POINTS = 4
"""Models of its second scan, at a quarter and half of the first scan's spacing either side of the best."""


def scan(
    evaluate_all: Evaluate,
    values: dict[str, float],
    r: float,
    parameters: Sequence[Parameter],
    trials: int,
    told: Callable[[str, float], None],
) -> tuple[dict[str, float], float]:
    """Each parameter in turn (:data:`SCAN_ORDER`) set to its best over a scan of its range, the others held; then
    again finer about the best: ``SCAN_POINTS + FINE_POINTS`` models a parameter, down to ``3 + FINE_POINTS`` if
    ``trials`` are fewer."""
    order = sorted(parameters, key=lambda p: SCAN_ORDER.index(p.key) if p.key in SCAN_ORDER else len(SCAN_ORDER))
    n = len(order)
    coarse = max(3, min(SCAN_POINTS, trials // n - FINE_POINTS))
    spacing = 1.0 / coarse
    grids = [[(i + 0.5) * spacing for i in range(coarse)]]
    grids.append([s * spacing for s in (-0.5, -0.25, 0.25, 0.5)][:FINE_POINTS])
    best = dict(values)
    for k, grid in enumerate(grids):
        for p in order:
            u0 = _normalised(p, best[p.key])
            us = grid if k == 0 else [u0 + d for d in grid]
            models = [{**best, p.key: _value(p, u)} for u in us]
            for m, (rm, _) in zip(models, evaluate_all(models), strict=True):
                if rm < r:
                    best, r = m, rm
            told(f"scan {k + 1} of {p.key}", r)
    return best, r


def search(
    evaluate_all: Evaluate,
    x: dict[str, float],
    r: float,
    parameters: Sequence[Parameter],
    trials: int,
    seed: int,
    told: Callable[[str, float], None],
) -> tuple[dict[str, float], float]:
    """CMA-ES (Optuna) over ``parameters`` on their normalised ranges from ``x`` (residual ``r``), ``trials``
    models a generation at a time; the best model seen, ``x`` included."""
    if trials < 1:
        return x, r
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    x0 = {p.key: _normalised(p, x[p.key]) for p in parameters}
    popsize = 4 + int(3 * math.log(len(parameters)))
    with warnings.catch_warnings():  # Optuna marks x0 and sigma0 deprecated, with no replacement yet
        warnings.simplefilter("ignore", FutureWarning)
        sampler = optuna.samplers.CmaEsSampler(
            x0=x0, sigma0=SIGMA0, seed=seed, n_startup_trials=0, popsize=popsize, warn_independent_sampling=False
        )
    study = optuna.create_study(sampler=sampler, direction="minimize")
    best, best_r = dict(x), r
    done = 0
    while done < trials:
        batch = [study.ask() for _ in range(min(popsize, trials - done))]
        models = [{p.key: _value(p, t.suggest_float(p.key, 0.0, 1.0)) for p in parameters} for t in batch]
        for t, m, (rm, _) in zip(batch, models, evaluate_all(models), strict=True):
            study.tell(t, rm)
            if rm < best_r:
                best, best_r = m, rm
        done += len(batch)
        told(f"CMA-ES {done}/{trials}", best_r)
    return best, best_r


SIGMA0 = 0.06
"""CMA-ES's initial step, as a share of each parameter's normalised range: a refinement about the scans' best."""


PROFILE_STEP = 0.08
"""The profile's step either side of the best value, as a share of the (normalised) range."""
PINNED_SHARE = 0.25
"""A parameter whose profile half-width exceeds this share of its range is not pinned down by the records."""


def profile(
    evaluate_all: Evaluate,
    best: dict[str, float],
    best_r: float,
    parameters: Sequence[Parameter],
) -> tuple[dict[str, float | None], dict[str, bool], dict[str, float]]:
    """Each parameter's half-width (its units) where the residual rises by 1, the others held; whether the records
    pin it down; and the parabola's lowest point between the steps, where it has one. The steps either side of
    every parameter are evaluated together."""
    sigma: dict[str, float | None] = {}
    pinned: dict[str, bool] = {}
    vertex: dict[str, float] = {}
    steps = {}
    for p in parameters:
        u0 = _normalised(p, best[p.key])
        steps[p.key] = (u0, [_value(p, u0 + s * PROFILE_STEP) for s in (-1, 1)])
    models = [{**best, p.key: v} for p in parameters for v in steps[p.key][1]]
    results = iter(evaluate_all(models))
    for p in parameters:
        u0, vs = steps[p.key]
        rs = [next(results)[0] for _ in vs]
        xs = np.array([_normalised(p, vs[0]), u0, _normalised(p, vs[1])])  # where the models were (steps rounded)
        ys = np.array([rs[0], best_r, rs[1]])
        if len(set(np.round(xs, 12))) < 3:
            sigma[p.key], pinned[p.key] = None, False
            continue
        a, b, _ = np.polyfit(xs, ys, 2)
        if a <= 0:
            sigma[p.key], pinned[p.key] = None, False
            continue
        half_u = 1.0 / math.sqrt(a)
        lo, hi = _value(p, u0 - half_u), _value(p, u0 + half_u)
        sigma[p.key] = float((hi - lo) / 2)
        pinned[p.key] = half_u <= PINNED_SHARE
        low_u = -b / (2 * a)
        if xs[0] < low_u < xs[2]:
            vertex[p.key] = _value(p, low_u)
    return sigma, pinned, vertex


def polish(
    evaluate_all: Evaluate,
    best: dict[str, float],
    best_r: float,
    terms: dict[str, float],
    vertex: dict[str, float],
) -> tuple[dict[str, float], float, dict[str, float]]:
    """The best of ``best`` and the models with one parameter, or all of them, moved to its profile parabola's
    lowest point (a search's end lies on its own grid: a scan's points, a dead time's whole ms)."""
    moved = {k: v for k, v in vertex.items() if not math.isclose(v, best[k], rel_tol=1e-9)}
    if not moved:
        return best, best_r, terms
    models = [{**best, k: v} for k, v in moved.items()]
    if len(moved) > 1:
        models.append({**best, **moved})
    for m, (r, t) in zip(models, evaluate_all(models), strict=True):
        if r < best_r:
            best, best_r, terms = m, r, t
    return best, best_r, terms
