"""``python -m bittle calibrate``: fit the Bittle model's servo and feet to replay records.

Each record's gait is replayed in the simulation as the sweep's trial (the record's ``best.yaml``, its delivery and
board, its duration), through the same board model; the trial's body attitude is turned into what the board's IMU
prints (:func:`opencat.imu.imu_deg`) and compared with what the robot printed, from the start of motion
(the record's first gait command, the trial's t = 0), after :data:`SKIP_S`:

- the pitch and roll at the gait's frequency (the strongest line of the robot's spectrum): amplitude and phase (as a
  time lag, s: a dead time shifts every gait's line by the same time), and the amplitude at twice it; their RMS;
- the cadence (the simulated body's own strongest line);
- the yaw drift, deg/s, where the board prints yaw (the BiBoard);
- the speed: the track's (``--track``: columns ``t_s, x_m, y_m, heading_rad, visible``) or ``measured.yaml``'s
  ``walked_m`` over the record's duration.

Each difference is divided by its tolerance (:data:`TOLERANCES`, about a replay's spread) and squared; the residual is
their sum over the records (a chi-square with those tolerances as the errors). Optuna's CMA-ES searches the
parameters (:data:`PARAMETERS`, each by the dotted config key a sweep takes, over its plausible range, on a log scale
where marked) from the model's own values, a generation at a time: its models' simulations run in parallel worker
processes (joblib). Each fitted value gets a profile uncertainty: the residual is evaluated a step either side with
the others held, a parabola through the three gives the half-width where the residual rises by 1; a parameter whose
half-width exceeds a quarter of its range, or whose residual does not rise, is reported as not pinned down and keeps
the model's own value in the file (the search's end is kept beside it, as information only).
"""

from __future__ import annotations

import copy
import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from opencat.boards import BYTE_S
from opencat.imu import PRINTS_YAW, imu_deg
from sweep.config.errors import ConfigError
from sweep.trial.episode import simulate
from sweep.trial.spec import trial_spec

from .config_file import load_config
from .record import Record, RecordError, read_record

SKIP_S = 1.0
"""s after the start of motion left out of the comparison: the move into the gait and the amplitude ramp."""
GRID_HZ = 50.0
"""Hz of the common time grid the robot's IMU lines are resampled to (the simulation's control rate)."""
GAIT_BAND_HZ = (0.5, 8.0)
"""Hz: where the gait's line is looked for in the IMU's spectrum."""
TOLERANCES = {
    "amp_deg": 0.3,  # deg, plus AMP_REL of the robot's amplitude
    "amp_rel": 0.05,
    "lag_s": 0.005,  # the line's phase as a time lag: the same dead time weighs alike at every gait frequency
    "cadence_rel": 0.03,
    "yaw_rate_deg_s": 3.0,
    "speed_rel": 0.06,  # plus SPEED_FLOOR_M_S
}
"""The error of each compared quantity: about the spread of one gait replayed again on the virtual Bittle (whose
board runs on the wall clock: its start and its turns vary from run to run), so a term of 1 is a difference a
second replay could show (docs/guide/robot-to-model.md has the spreads)."""
SPEED_FLOOR_M_S = 0.004
STILL_DEG = 0.3
"""deg RMS of pitch and roll below which a record's IMU shows a body that did not walk: nothing to fit."""
CALIBRATION_FORMAT = 1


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


class CalibrationError(ValueError):
    """Input the calibration refuses; one line for the user."""


# ------------------------------------------------------------------------------------------ what is compared
@dataclass(frozen=True)
class Features:
    """What a record (or its simulation) shows, in the units of TOLERANCES."""

    freq_hz: float  # the gait line's frequency
    pitch: complex  # deg, the pitch's complex amplitude at the gait frequency (phase from the start of motion)
    roll: complex
    pitch2: float  # deg, amplitude at twice the frequency
    roll2: float
    pitch_rms: float
    roll_rms: float
    cadence_hz: float  # the strongest line of this signal's own spectrum
    yaw_rate_deg_s: float | None
    speed_m_s: float | None


def resample(t: np.ndarray, values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``values`` (n,) at times ``t`` linearly interpolated onto ``grid`` (NaN samples dropped)."""
    ok = np.isfinite(values) & np.isfinite(t)
    return np.interp(grid, t[ok], values[ok])


def line(t: np.ndarray, x: np.ndarray, f_hz: float) -> complex:
    """Complex amplitude (deg) of ``x`` at ``f_hz`` by least squares on cos and sin, with a mean and a slope."""
    w = 2 * math.pi * f_hz
    a = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t), t - t.mean()])
    c, *_ = np.linalg.lstsq(a, x, rcond=None)
    return complex(c[0], -c[1])


def strongest_hz(t: np.ndarray, x: np.ndarray, band: tuple[float, float] = GAIT_BAND_HZ) -> float:
    """Frequency of the strongest line of ``x`` in ``band``: the periodogram's peak, refined on a fine grid."""
    dt = float(np.median(np.diff(t)))
    n = len(x)
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(n), 8 * n))
    f = np.fft.rfftfreq(8 * n, dt)
    inside = (f >= band[0]) & (f <= band[1])
    if not inside.any():
        return math.nan
    f0 = float(f[inside][np.argmax(spec[inside])])
    fine = np.linspace(max(band[0], f0 * 0.95), f0 * 1.05, 41)
    return float(fine[np.argmax([abs(line(t, x, fi)) for fi in fine])])


def features(
    t: np.ndarray,
    pitch: np.ndarray,
    roll: np.ndarray,
    yaw: np.ndarray | None,
    speed_m_s: float | None,
    freq_hz: float | None = None,
) -> Features:
    """The features of an IMU trace on a uniform grid ``t`` (s from the start of motion, after SKIP_S); the gait
    frequency is this trace's own strongest line unless ``freq_hz`` (the robot's) is given."""
    own = _cadence(t, pitch, roll)
    f0 = own if freq_hz is None else freq_hz
    yaw_rate = None
    if yaw is not None and np.isfinite(yaw).all():
        yaw_rate = float(np.polyfit(t, np.unwrap(np.radians(yaw)), 1)[0] * 180 / math.pi)
    return Features(
        freq_hz=f0,
        pitch=line(t, pitch, f0),
        roll=line(t, roll, f0),
        pitch2=abs(line(t, pitch, 2 * f0)),
        roll2=abs(line(t, roll, 2 * f0)),
        pitch_rms=float(np.std(pitch)),
        roll_rms=float(np.std(roll)),
        cadence_hz=own,
        yaw_rate_deg_s=yaw_rate,
        speed_m_s=speed_m_s,
    )


def _cadence(t: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> float:
    """The gait's frequency: the strongest line of whichever of pitch and roll swings more."""
    x = pitch if np.std(pitch) >= np.std(roll) else roll
    return strongest_hz(t, x)


def residual_terms(model: Features, robot: Features) -> dict[str, float]:
    """Each compared quantity's difference over its tolerance (see TOLERANCES)."""
    tol = TOLERANCES
    out: dict[str, float] = {}
    for name in ("pitch", "roll"):
        r, m = getattr(robot, name), getattr(model, name)
        scale = tol["amp_deg"] + tol["amp_rel"] * abs(r)
        out[f"{name}_amp"] = (abs(m) - abs(r)) / scale
        if abs(r) > 3 * tol["amp_deg"]:  # a phase only where there is a line to have one
            lag_s = -_wrap(np.angle(m) - np.angle(r)) / (2 * math.pi * robot.freq_hz)
            out[f"{name}_lag"] = lag_s / tol["lag_s"]
        r2, m2 = getattr(robot, f"{name}2"), getattr(model, f"{name}2")
        out[f"{name}_2f_amp"] = (m2 - r2) / (tol["amp_deg"] + tol["amp_rel"] * r2)
        rr, mr = getattr(robot, f"{name}_rms"), getattr(model, f"{name}_rms")
        out[f"{name}_rms"] = (mr - rr) / (tol["amp_deg"] + tol["amp_rel"] * rr)
    out["cadence"] = (model.cadence_hz - robot.cadence_hz) / (tol["cadence_rel"] * robot.cadence_hz)
    if robot.yaw_rate_deg_s is not None and model.yaw_rate_deg_s is not None:
        out["yaw_rate"] = (model.yaw_rate_deg_s - robot.yaw_rate_deg_s) / tol["yaw_rate_deg_s"]
    if robot.speed_m_s is not None and model.speed_m_s is not None:
        scale = tol["speed_rel"] * abs(robot.speed_m_s) + SPEED_FLOOR_M_S
        out["speed"] = (model.speed_m_s - robot.speed_m_s) / scale
    return {k: float(v) for k, v in out.items() if math.isfinite(v)}


def _wrap(a: float) -> float:
    return float((a + math.pi) % (2 * math.pi) - math.pi)


# ------------------------------------------------------------------------------------------ the robot's side
@dataclass(frozen=True)
class Observed:
    """A record ready to compare: its config, the window, and the robot's features."""

    record: Record
    config: dict
    gait_s: float  # s of gait: from the start of motion to the end of the replay
    features: Features
    trace: pd.DataFrame  # t_s from the start of motion, pitch_deg, roll_deg, yaw_deg (the robot's, on the grid)
    speed_from_s: float  # s after the start of motion from which the speed is measured: 0 (a tape), SKIP_S (a track)


def read_track(path: Path) -> pd.DataFrame:
    """The track CSV (``t_s, x_m, y_m, heading_rad, visible``); CalibrationError naming what is wrong."""
    try:
        track = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise CalibrationError(f"--track {path} cannot be read: {' '.join(str(exc).split())[:100]}") from None
    need = ["t_s", "x_m", "y_m", "heading_rad", "visible"]
    missing = [c for c in need if c not in track.columns]
    if missing:
        raise CalibrationError(f"--track {path} lacks the columns {', '.join(missing)}")
    return track


def track_speed(track: pd.DataFrame, start_s: float, end_s: float, path: Path) -> float:
    """m/s along the track's mean heading between ``start_s`` and ``end_s`` (the record's times), from the visible
    samples; CalibrationError if the track does not overlap the window."""
    seen = track[track["visible"].astype(bool)]
    inside = seen[(seen["t_s"] >= start_s) & (seen["t_s"] <= end_s)]
    if len(inside) < 2 or inside["t_s"].iloc[-1] - inside["t_s"].iloc[0] < 0.5 * (end_s - start_s):
        have = f"{seen['t_s'].min():.1f}..{seen['t_s'].max():.1f} s" if len(seen) else "no visible sample"
        raise CalibrationError(
            f"--track {path} does not overlap the record's gait ({start_s:.1f}..{end_s:.1f} s on the record's "
            f"clock; the track has {have}): line it up with `bittle track --sync RECORD`"
        )
    t = inside["t_s"].to_numpy()
    xy = inside[["x_m", "y_m"]].to_numpy()
    d = xy[-1] - xy[0]
    return float(np.hypot(*d) / (t[-1] - t[0]))


def observe(path: Path, track: pd.DataFrame | None = None, track_path: Path | None = None) -> Observed:
    """A record read and reduced to what the calibration compares; CalibrationError (one line) if it cannot be."""
    try:
        rec = read_record(path)
    except RecordError as exc:
        raise CalibrationError(str(exc)) from None
    if not rec.imu_available:
        why = rec.meta.get("imu_reason") or "the board printed none"
        raise CalibrationError(f"record {path} has no IMU samples ({why}): nothing to calibrate against")
    start = gait_start_s(rec)
    if start is None:
        raise CalibrationError(f"record {path} has no gait command (no L frame, no K upload): nothing was walked")
    end_cmd = rec.commands[rec.commands["t_s"] > start]
    ends = end_cmd[end_cmd["token"] == "d"]["t_s"]
    end = float(ends.iloc[0]) if len(ends) else float(rec.imu["t_s"].iloc[-1])
    gait_s = min(rec.duration_s, end - start)
    if gait_s < SKIP_S + 2.0:
        raise CalibrationError(f"record {path} holds {gait_s:.1f} s of gait: at least {SKIP_S + 2:g} s are needed")
    config_path = rec.config_path
    if config_path is None or not config_path.is_file():
        raise CalibrationError(f"record {path}: the config it replayed ({config_path}) is not there to replay again")
    try:
        config = load_config(config_path)
    except ConfigError as exc:
        raise CalibrationError(f"record {path}: {exc}") from None
    imu = rec.imu
    grid = np.arange(SKIP_S, gait_s, 1 / GRID_HZ)
    t = imu["t_s"].to_numpy() - start
    pitch = resample(t, imu["pitch_deg"].to_numpy(float), grid)
    roll = resample(t, imu["roll_deg"].to_numpy(float), grid)
    yaw_col = imu["yaw_deg"].to_numpy(float)
    yaw = resample(t, yaw_col, grid) if np.isfinite(yaw_col).any() else None
    speed, speed_from = None, 0.0
    if track is not None:
        speed, speed_from = track_speed(track, start + SKIP_S, start + gait_s, track_path or Path("track")), SKIP_S
    elif rec.walked_m is not None:
        speed = rec.walked_m / gait_s
    if max(np.std(pitch), np.std(roll)) < STILL_DEG:
        raise CalibrationError(
            f"record {path}: the IMU's pitch and roll swing less than {STILL_DEG:g} deg RMS during the gait: the "
            "body did not walk while the board printed (a robot held up, or a virtual Bittle whose physics lagged)"
        )
    trace = pd.DataFrame({"t_s": grid, "pitch_deg": pitch, "roll_deg": roll})
    if yaw is not None:
        trace["yaw_deg"] = yaw
    return Observed(rec, config, gait_s, features(grid, pitch, roll, yaw, speed), trace, speed_from)


def gait_start_s(rec: Record) -> float | None:
    """t_s the simulation's t = 0 stands for: a stream's first ``L`` written (the board model carries it from
    there); a skill's ``K`` once on the board (its bytes on the wire), where the trial starts the move into it."""
    start = rec.motion_start_s
    if start is None or rec.delivery != "skill":
        return start
    c = rec.commands
    upload = c[(c["t_s"] >= start) & (c["token"] == "K")]
    if not len(upload) or "bytes" not in c.columns:
        return start
    return float(upload["t_s"].iloc[0] + upload["bytes"].iloc[0] * BYTE_S)


def check_same_board(observed: Sequence[Observed]) -> tuple[str, str | None]:
    """(board, firmware) the records share; CalibrationError naming the odd one out."""
    first = observed[0].record
    for o in observed[1:]:
        r = o.record
        if (r.board, r.firmware) != (first.board, first.firmware):
            raise CalibrationError(
                f"record {r.path} is from a {r.board} with firmware {r.firmware}, record {first.path} from a "
                f"{first.board} with {first.firmware}: a calibration is of one board and firmware"
            )
    return first.board, first.firmware


# ------------------------------------------------------------------------------------------ the model's side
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
    cfg["trial"]["duration_s"] = float(obs.gait_s)
    cfg["trial"]["record"] = True
    for key, value in values.items():
        _set(cfg, key, float(value))
    return cfg


def simulated(obs: Observed, values: dict[str, float], seed: int = 0) -> tuple[Features, pd.DataFrame]:
    """The model's features of ``obs``'s gait (the robot's gait frequency), and its trace on the robot's grid."""
    return _simulate(_job(obs, values), seed)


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


def _job(obs: Observed, values: dict[str, float]) -> _Job:
    return _Job(
        trial_config(obs, values),
        obs.trace["t_s"].to_numpy(),
        obs.features.freq_hz,
        PRINTS_YAW[obs.record.board],
        obs.speed_from_s,
        obs.gait_s,
        str(obs.record.path),
    )


def _simulate(job: _Job, seed: int = 0) -> tuple[Features, pd.DataFrame]:
    row, rec = simulate(trial_spec(job.config), seed, record=True)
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
    jobs = [_job(o, v) for v in values_list for o in observed]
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
    """CMA-ES (Optuna) over ``parameters``, each on its normalised (log where marked) range, from the records' own
    model values; then the profile of each. A generation's models are asked together and simulated in parallel
    (``n_jobs`` processes) before they are told."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    wall0 = time.perf_counter()
    base = observed[0].config
    start = {p.key: float(min(p.high, max(p.low, _get(base, p.key)))) for p in parameters}
    x0 = {p.key: _normalised(p, start[p.key]) for p in parameters}
    popsize = 4 + int(3 * math.log(len(parameters)))
    with warnings.catch_warnings():  # Optuna marks x0 and sigma0 deprecated, with no replacement yet
        warnings.simplefilter("ignore", FutureWarning)
        sampler = optuna.samplers.CmaEsSampler(
            x0=x0, sigma0=SIGMA0, seed=seed, n_startup_trials=0, popsize=popsize, warn_independent_sampling=False
        )
    study = optuna.create_study(sampler=sampler, direction="minimize")
    study.enqueue_trial(x0)
    cache: dict[tuple, tuple[float, dict[str, float]]] = {}

    def evaluate_all(models: list[dict[str, float]]) -> list[tuple[float, dict[str, float]]]:
        keys = [tuple(round(m[p.key], 9) for p in parameters) for m in models]
        todo = {k: m for k, m in zip(keys, models, strict=True) if k not in cache}
        for k, r in zip(todo, residuals(observed, list(todo.values()), n_jobs), strict=True):
            cache[k] = r
        return [cache[k] for k in keys]

    def evaluate(values: dict[str, float]) -> tuple[float, dict[str, float]]:
        return evaluate_all([values])[0]

    done = 0
    while done < trials:
        batch = [study.ask() for _ in range(min(popsize, trials - done))]
        models = [{p.key: _value(p, t.suggest_float(p.key, 0.0, 1.0)) for p in parameters} for t in batch]
        for t, (r, _) in zip(batch, evaluate_all(models), strict=True):
            study.tell(t, r)
        done += len(batch)
        if progress is not None:
            progress(
                f"trial {done}/{trials}: best residual {study.best_value:.2f} ({time.perf_counter() - wall0:.0f} s)"
            )
    best = {p.key: _value(p, study.best_params[p.key]) for p in parameters}
    best_r, terms = evaluate(best)
    start_r, _ = evaluate(start)
    uncertainty, pinned = profile(evaluate_all, best, best_r, parameters)
    written = {k: (v if pinned[k] else start[k]) for k, v in best.items()}  # no number the records do not support
    written_r, written_terms = evaluate(written)
    if written_r > best_r + 1.0:  # the records do tell the model's own values from the search's: keep the search's
        written, written_r, written_terms = best, best_r, terms
    wall = time.perf_counter() - wall0
    return Fit(written, written_r, written_terms, start_r, trials, uncertainty, pinned, wall, best, best_r, len(cache))


SIGMA0 = 0.25
"""CMA-ES's initial step, as a share of each parameter's normalised range."""


PROFILE_STEP = 0.08
"""The profile's step either side of the best value, as a share of the (normalised) range."""
PINNED_SHARE = 0.25
"""A parameter whose profile half-width exceeds this share of its range is not pinned down by the records."""


def profile(
    evaluate_all: Callable[[list[dict[str, float]]], list[tuple[float, dict[str, float]]]],
    best: dict[str, float],
    best_r: float,
    parameters: Sequence[Parameter],
) -> tuple[dict[str, float | None], dict[str, bool]]:
    """Each parameter's half-width (its units) where the residual rises by 1, the others held; and whether the
    records pin it down. The steps either side of every parameter are evaluated together."""
    sigma: dict[str, float | None] = {}
    pinned: dict[str, bool] = {}
    steps = {}
    for p in parameters:
        u0 = _normalised(p, best[p.key])
        steps[p.key] = (u0, [min(1.0, max(0.0, u0 + s * PROFILE_STEP)) for s in (-1, 1)])
    models = [{**best, p.key: _value(p, u)} for p in parameters for u in steps[p.key][1]]
    results = iter(evaluate_all(models))
    for p in parameters:
        u0, us = steps[p.key]
        rs = [next(results)[0] for _ in us]
        xs = np.array([us[0], u0, us[1]])
        ys = np.array([rs[0], best_r, rs[1]])
        if len(set(np.round(xs, 12))) < 3:
            sigma[p.key], pinned[p.key] = None, False
            continue
        a = np.polyfit(xs, ys, 2)[0]
        if a <= 0:
            sigma[p.key], pinned[p.key] = None, False
            continue
        half_u = 1.0 / math.sqrt(a)
        lo, hi = _value(p, u0 - half_u), _value(p, u0 + half_u)
        sigma[p.key] = float((hi - lo) / 2)
        pinned[p.key] = half_u <= PINNED_SHARE
    return sigma, pinned


# ------------------------------------------------------------------------------------------ the file
def calibration_data(result: Fit, observed: Sequence[Observed], parameters: Sequence[Parameter] = PARAMETERS) -> dict:
    """The calibration file's content: what a sweep takes (``robot.calibration=<file>``)."""
    board, firmware = check_same_board(observed)
    return {
        "format": CALIBRATION_FORMAT,
        "robot": "bittle",
        "board": board,
        "firmware": firmware,
        "records": [str(o.record.path) for o in observed],
        "residual": round(result.residual, 4),
        "start_residual": round(result.start_residual, 4),
        "terms": len(result.terms),
        "search_residual": round(result.search_residual, 4),
        "trials": result.trials,
        "evaluations": result.evaluations,
        "wall_s": round(result.wall_s, 1),
        "parameters": {
            p.key: {
                "value": _round(result.values[p.key]),
                "low": p.low,
                "high": p.high,
                "uncertainty": None if result.uncertainty[p.key] is None else _round(result.uncertainty[p.key]),
                "pinned": bool(result.pinned[p.key]),
                "search_ended_at": _round(result.searched[p.key]),
                "what": p.what,
            }
            for p in parameters
        },
        "not_pinned_down": [p.key for p in parameters if not result.pinned[p.key]],
    }


def _round(v: float) -> float:
    return float(f"{v:.5g}")


def write_calibration(data: dict, path: Path) -> None:
    path.write_text(yaml.safe_dump(data, sort_keys=False))


TRACES_SUFFIX = ".traces.csv"
TRACE_COLUMNS = ("record", "t_s", "robot_pitch_deg", "robot_roll_deg", "model_pitch_deg", "model_roll_deg")


def write_traces(observed: Sequence[Observed], values: dict[str, float], calibration: Path) -> Path:
    """``<calibration>.traces.csv``: each record's IMU pitch and roll beside the calibrated model's, on the grid (s
    from the start of motion), and a row per record of speeds in ``<calibration>.speeds.csv``; the traces' path."""
    rows, speeds = [], []
    for o in observed:
        model, trace = simulated(o, values)  # one record at a time: the traces are wanted, not just the features
        rows.append(
            pd.DataFrame(
                {
                    "record": str(o.record.path),
                    "t_s": o.trace["t_s"],
                    "robot_pitch_deg": o.trace["pitch_deg"],
                    "robot_roll_deg": o.trace["roll_deg"],
                    "model_pitch_deg": trace["pitch_deg"],
                    "model_roll_deg": trace["roll_deg"],
                }
            )
        )
        speeds.append(
            {
                "record": str(o.record.path),
                "gait": o.record.gait,
                "delivery": o.record.delivery,
                "robot_speed_m_s": o.features.speed_m_s,
                "model_speed_m_s": model.speed_m_s,
                "robot_cadence_hz": o.features.cadence_hz,
                "model_cadence_hz": model.cadence_hz,
            }
        )
    path = calibration.with_name(calibration.name + TRACES_SUFFIX)
    pd.concat(rows).to_csv(path, index=False, float_format="%.4f")
    pd.DataFrame(speeds).to_csv(calibration.with_name(calibration.name + ".speeds.csv"), index=False)
    return path


def describe(data: dict) -> list[str]:
    """The lines ``calibrate`` prints about a calibration."""
    r, r0, n = data["residual"], data["start_residual"], data["terms"]
    lines = [f"residual {r:.2f} over {n} terms (the model's own values: {r0:.2f})"]
    for key, p in data["parameters"].items():
        u = p["uncertainty"]
        pm = f" +- {u:.3g}" if u is not None else ""
        kept = "the model's own value" if p["value"] != p.get("search_ended_at") else "where the search ended"
        note = "" if p["pinned"] else f"  (not pinned down by these records: kept at {kept})"
        lines.append(f"  {key} = {p['value']:.4g}{pm}  [{p['low']:g}, {p['high']:g}]{note}")
    return lines


__all__ = [
    "PARAMETERS",
    "CalibrationError",
    "Features",
    "Fit",
    "Observed",
    "Parameter",
    "calibration_data",
    "check_same_board",
    "describe",
    "features",
    "fit",
    "observe",
    "residual",
    "residuals",
    "simulated",
]
