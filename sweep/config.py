"""Typed configuration: the schemas of every config group, composition, validation and trial keys.

The schemas are dataclasses registered in Hydra's ConfigStore as ``base_config``; the YAML files in ``conf/``
fill them in. Hydra rejects unknown keys and wrong types; :func:`trial_spec` checks ranges and relations and
turns a resolved config into the typed objects a trial uses. Every error names the dotted key, what was
expected and what was found.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

import cpg
from cpg.gaits import CONF_DIR

HYDRA_VERSION_BASE = "1.3"
HYDRA_RUN = {
    "run": {"dir": "outputs/${now:%Y-%m-%d}/${now:%H-%M-%S.%f}"},  # sub-second: two runs never collide
    "job": {"chdir": False},
    "output_subdir": ".hydra",
}
"""Hydra's run settings, as in ``conf/config.yaml``; written into every primary config we generate (best.yaml)."""
TRIAL_GROUPS = ("gait", "cpg", "mapping", "robot", "sim", "trial")
"""Top-level keys that define one trial: the trial key hashes exactly these (and the seed)."""
FAULTS = ("none", "raise", "exit", "nan")
BACKENDS = ("loky", "dask")


class ConfigError(ValueError):
    """A config value is missing, of the wrong kind or out of range. The message starts with the dotted key."""


# ----------------------------------------------------------------------------------------------- schemas
@dataclass
class GaitConfig:
    name: str = MISSING
    coupling: list[Any] = MISSING  # 4x4 numbers, rows/columns LF, RF, LH, RH (checked by cpg.validate_coupling)


@dataclass
class CpgConfig:
    """The oscillator network (fields of :class:`cpg.HopfParams`) and how it is integrated."""

    alpha: float = 20.0
    beta: float = 20.0
    b: float = 100.0
    gamma: float = 5.0
    mu: float = 1.0
    omega_stance: float = 4.0
    omega_swing: float = 2.0
    omega_scale: float = 6.0
    ramp_s: float = 0.0
    normalize: bool = False
    dt: float = 1 / 300  # s
    integrator: str = "rk4"
    init_scale: float = 0.1


@dataclass
class MappingConfig:
    hip_base: float = 0.3
    hip_range: float = 0.25
    knee_base: float = -0.8
    knee_range: float = 1.0


@dataclass
class LegConfig:
    """Joints of one leg and the conversion from mapping angles to URDF angles: urdf = sign*angle + offset."""

    hip: str = MISSING
    knee: str = MISSING
    foot_links: list[str] = MISSING  # links whose contact with the ground is this foot's contact
    hip_sign: float = 1.0
    hip_offset: float = 0.0  # rad
    knee_sign: float = 1.0
    knee_offset: float = 0.0  # rad


@dataclass
class PoseConfig:
    hip: float = MISSING  # rad, URDF space, all legs
    knee: float = MISSING


@dataclass
class MotorConfig:
    """Position-controlled joints: PyBullet's motor, optionally with a hobby-servo model on top."""

    force_nm: float = MISSING  # N*m, maximum motor torque
    # s: how fast a joint closes on its target. PyBullet's POSITION_CONTROL gain is a fraction of the error
    # corrected per physics step (desired velocity = kp * error / dt), so a fixed kp is a different actuator at
    # another dt; the harness sets kp = sim.dt / time_constant_s and the actuator stays the same when dt changes.
    time_constant_s: float = MISSING
    velocity_gain: float = 1.0  # PyBullet POSITION_CONTROL kd
    max_speed_rad_s: float | None = None  # servo speed limit; null = only the torque limits speed
    latency_s: float = 0.0  # s between a command and its reaching the motor
    resolution_rad: float = 0.0  # targets rounded to this step (a Bittle takes whole degrees); 0 = exact


@dataclass
class BodyLengthConfig:
    link: str = MISSING  # link whose collision box defines the length
    axis: str = "x"  # axis of the model along which it is measured, at spawn
    definition: str = MISSING  # said in titles and summaries next to every BL/s figure


@dataclass
class FirmwareLegConfig:
    hip_index: int = MISSING
    knee_index: int = MISSING


@dataclass
class FirmwareConfig:
    """How model angles become the OpenCat firmware's joint angles (whole degrees): deg = sign*deg(angle) + offset."""

    legs: dict[str, FirmwareLegConfig] = MISSING
    hip_sign: float = 1.0
    knee_sign: float = 1.0
    hip_offset_deg: float = 0.0
    knee_offset_deg: float = 0.0
    hip_limits_deg: list[float] = field(default_factory=lambda: [-60.0, 100.0])
    knee_limits_deg: list[float] = field(default_factory=lambda: [-60.0, 100.0])
    source: str = ""


@dataclass
class RobotConfig:
    name: str = MISSING
    urdf: str = MISSING  # path relative to urdf_root
    urdf_root: str = "pybullet_data"  # pybullet_data | project (the project's sweep/robots) | a folder
    legs: dict[str, LegConfig] = MISSING  # LF, RF, LH, RH
    fixed_joints: dict[str, float] = field(default_factory=dict)  # joint name -> angle held (rad)
    standing_pose: PoseConfig = field(default_factory=PoseConfig)
    spawn_height_m: float = MISSING
    nominal_height_m: float = MISSING  # H: base height standing in the standing pose
    body_length: BodyLengthConfig = field(default_factory=BodyLengthConfig)
    body_links: list[str] = field(default_factory=list)  # links whose ground contact is a fall
    motor: MotorConfig = field(default_factory=MotorConfig)
    self_collision: bool = False
    foot_friction: float | None = None  # lateral friction of the foot links; null = the URDF's
    foot_spinning_friction: float | None = None  # m, torsional friction of the feet; null = the URDF's
    foot_stiffness: float | None = None  # N/m, contact stiffness of the feet (compliant feet/legs); null = rigid
    foot_damping: float | None = None  # N*s/m, contact damping of the feet, with foot_stiffness
    firmware: FirmwareConfig | None = None


@dataclass
class FallConfig:
    """Fall rules (paper, section II): any one ends the trial."""

    h_min_frac: float = 0.6  # base below h_min = h_min_frac * H
    roll_max_rad: float = 0.6  # the paper's gamma_max
    pitch_max_rad: float = 0.6
    body_contact: bool = True  # a body link touching the ground


@dataclass
class SimConfig:
    dt: float = 1 / 240  # s, physics step
    control_every: int = 4  # physics steps per control step
    gravity: float = 9.81  # m/s^2, downwards
    ground_friction: float = 1.0  # lateral friction of the plane
    solver_iterations: int = 50
    fall: FallConfig = field(default_factory=FallConfig)


@dataclass
class TrialConfig:
    settle_s: float = 1.0  # s standing with the CPG held at rest before it starts
    duration_s: float = 10.0  # s of CPG locomotion
    spawn_rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # rad, initial roll, pitch, yaw
    record: bool = False  # keep the time series (for plots and video); sweeps leave it off
    fault: str = "none"  # fault injection for testing the harness: none | raise | exit | nan


@dataclass
class GridConfig:
    """Axes as nested keys: ``axes.cpg.omega_stance: [2.0, 2.5]`` or ``{start: 2.0, stop: 4.5, step: 0.5}``."""

    name: str = MISSING
    axes: dict[str, Any] = field(default_factory=dict)


@dataclass
class DaskConfig:
    address: str | None = None  # tcp://host:port of a running scheduler
    timeout_s: float = 600.0  # a trial that has not come back after this long becomes an error row


@dataclass
class StabilityConfig:
    """Limits a cell must keep (mean over seeds) to count as stable when picking the best one."""

    lateral_max_frac: float = 0.5  # mean |lateral drift| over mean forward distance (0.5: ~27 deg off course)
    yaw_max_rad: float = 1.0  # mean |final heading change|
    roll_rms_max_rad: float = 0.15
    pitch_rms_max_rad: float = 0.15


@dataclass
class Config:
    gait: GaitConfig = field(default_factory=GaitConfig)
    cpg: CpgConfig = field(default_factory=CpgConfig)
    mapping: MappingConfig = field(default_factory=MappingConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    trial: TrialConfig = field(default_factory=TrialConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    seeds: int = 3  # trials per grid cell
    n_jobs: int = -1  # worker processes; -1 = all cores
    backend: str = "loky"  # loky | dask
    dask: DaskConfig = field(default_factory=DaskConfig)
    resume: str | None = None  # run directory to complete
    progress: bool = True
    stability: StabilityConfig = field(default_factory=StabilityConfig)


def register_schemas() -> None:
    """Register the schema so that ``conf/config.yaml`` can extend it (``defaults: [base_config, ...]``)."""
    ConfigStore.instance().store(name="base_config", node=Config)


register_schemas()


def compose_config(overrides: list[str] | tuple[str, ...] = (), config_dir: Path | str = CONF_DIR) -> DictConfig:
    """Compose ``config.yaml`` with Hydra overrides, outside a Hydra app (tests, tools). Raises Hydra's errors."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(Path(config_dir).resolve()), version_base=HYDRA_VERSION_BASE):
        cfg = compose(config_name="config", overrides=list(overrides))
    return cfg


# ----------------------------------------------------------------------------------------------- checks
def _fail(key: str, expected: str, found: object) -> None:
    raise ConfigError(f"{key} must be {expected}, got {found!r}")


def _positive(key: str, value: float, allow_zero: bool = False) -> None:
    ok = value >= 0 if allow_zero else value > 0
    if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
        _fail(key, ">= 0" if allow_zero else "> 0", value)


def steps_per(key_a: str, a: float, key_b: str, b: float) -> int:
    """The whole number of ``b`` in ``a`` (e.g. CPG steps per control period); ConfigError naming both if not whole."""
    ratio = a / b
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise ConfigError(f"{key_a} = {a!r} s is not a whole number of {key_b} = {b!r} s (ratio {ratio:.6g})")
    return int(n)


@dataclass(frozen=True)
class TrialSpec:
    """Everything one trial needs, typed and checked."""

    gait: str
    coupling: np.ndarray
    hopf: cpg.HopfParams
    cpg_dt: float
    integrator: str
    init_scale: float
    mapping: cpg.MappingParams
    robot: RobotConfig
    sim: SimConfig
    trial: TrialConfig
    cpg_steps_per_control: int
    control_dt: float


def _typed(node: DictConfig | dict, schema: type, key: str):
    """``node`` as an instance of dataclass ``schema``: unknown keys, missing values and wrong types are errors.

    A plain-Python walk over the schema's fields (about 100x faster than an OmegaConf merge, which matters once
    per trial); Hydra applies the same schema when it composes the config.
    """
    data = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    return _convert(data, schema, key)


@functools.cache
def schema_hints(schema: type) -> dict[str, Any]:
    """Field name -> type of a schema dataclass (evaluated once per class)."""
    return typing.get_type_hints(schema)


def optional_inner(hint: Any) -> Any:
    """X for Optional[X] (``X | None``); the hint itself otherwise."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return hint


def _convert(value: Any, hint: Any, key: str) -> Any:
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            _fail(key, f"a mapping of {', '.join(f.name for f in dataclasses.fields(hint))}", value)
        hints = schema_hints(hint)
        names = {f.name for f in dataclasses.fields(hint)}
        unknown = sorted(set(value) - names)
        if unknown:
            raise ConfigError(
                f"{key}.{unknown[0]} is not a config key (known keys of {key}: {', '.join(sorted(names))})"
            )
        out = {}
        for f in dataclasses.fields(hint):
            if f.name in value:
                out[f.name] = _convert(value[f.name], hints[f.name], f"{key}.{f.name}")
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{key}.{f.name} must be set, got nothing")
        return hint(**out)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _convert(value, inner, key)
    if value is None or value == "???":
        raise ConfigError(f"{key} must be set, got {value!r}")
    if origin is list:
        if not isinstance(value, (list, tuple)):
            _fail(key, "a list", value)
        return [_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            _fail(key, "a mapping", value)
        return {str(k): _convert(v, args[1], f"{key}.{k}") for k, v in value.items()}
    if hint is Any:
        return value
    if hint is bool:
        if not isinstance(value, bool):
            _fail(key, "true or false", value)
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            _fail(key, "a number", value)
        if not math.isfinite(value):
            _fail(key, "a finite number", value)
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            _fail(key, "an integer", value)
        return value
    if hint is str:
        if not isinstance(value, str):
            _fail(key, "a string", value)
        return value
    raise TypeError(f"{key}: unsupported schema type {hint!r}")  # pragma: no cover - a schema bug


def trial_spec(cfg: DictConfig | dict) -> TrialSpec:
    """Check the trial part of a resolved config and return its typed form. Raises ConfigError naming the key."""
    if isinstance(cfg, DictConfig):
        cfg = {g: OmegaConf.to_container(cfg[g], resolve=True) if g in cfg else None for g in TRIAL_GROUPS}
    for group in TRIAL_GROUPS:
        if cfg.get(group) is None:
            raise ConfigError(f"{group} must be a config group, got nothing")
    gait = _typed(cfg["gait"], GaitConfig, "gait")
    try:
        K = cpg.validate_coupling(gait.coupling, source=f"gait.coupling (gait {gait.name!r})")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    _check_gait_name(gait.name, K)
    c = _typed(cfg["cpg"], CpgConfig, "cpg")
    try:
        hopf = cpg.HopfParams(**{f.name: getattr(c, f.name) for f in dataclasses.fields(cpg.HopfParams)})
    except ValueError as exc:
        raise ConfigError(f"cpg.{exc}") from None
    if c.integrator not in cpg.INTEGRATORS:
        _fail("cpg.integrator", f"one of {', '.join(cpg.INTEGRATORS)}", c.integrator)
    _positive("cpg.dt", c.dt)
    _positive("cpg.init_scale", c.init_scale)
    m = _typed(cfg["mapping"], MappingConfig, "mapping")
    try:
        mapping = cpg.MappingParams(
            hip_base=m.hip_base, hip_range=m.hip_range, knee_base=m.knee_base, knee_range=m.knee_range
        )
    except ValueError as exc:
        raise ConfigError(f"mapping.{exc}") from None
    robot = _typed(cfg["robot"], RobotConfig, "robot")
    _check_robot(robot)
    sim = _typed(cfg["sim"], SimConfig, "sim")
    _positive("sim.dt", sim.dt)
    if sim.control_every < 1:
        _fail("sim.control_every", "an integer >= 1", sim.control_every)
    _positive("sim.gravity", sim.gravity, allow_zero=True)
    _positive("sim.ground_friction", sim.ground_friction)
    if sim.solver_iterations < 1:
        _fail("sim.solver_iterations", "an integer >= 1", sim.solver_iterations)
    f = sim.fall
    if not 0 < f.h_min_frac < 1:
        _fail("sim.fall.h_min_frac", "between 0 and 1 (a fraction of robot.nominal_height_m)", f.h_min_frac)
    _positive("sim.fall.roll_max_rad", f.roll_max_rad)
    _positive("sim.fall.pitch_max_rad", f.pitch_max_rad)
    trial = _typed(cfg["trial"], TrialConfig, "trial")
    _positive("trial.settle_s", trial.settle_s, allow_zero=True)
    _positive("trial.duration_s", trial.duration_s)
    if len(trial.spawn_rpy) != 3 or not all(math.isfinite(v) for v in trial.spawn_rpy):
        _fail("trial.spawn_rpy", "three finite angles [roll, pitch, yaw] in rad", list(trial.spawn_rpy))
    if trial.fault not in FAULTS:
        _fail("trial.fault", f"one of {', '.join(FAULTS)}", trial.fault)
    if robot.motor.time_constant_s < sim.dt:
        raise ConfigError(
            f"robot.motor.time_constant_s must be >= sim.dt ({sim.dt!r} s; PyBullet's gain dt/tau must be <= 1), "
            f"got {robot.motor.time_constant_s!r}"
        )
    control_dt = sim.dt * sim.control_every
    n_cpg = steps_per("control period (sim.dt * sim.control_every)", control_dt, "cpg.dt", c.dt)
    if trial.settle_s > 0:
        steps_per("trial.settle_s", trial.settle_s, "control period (sim.dt * sim.control_every)", control_dt)
    steps_per("trial.duration_s", trial.duration_s, "control period (sim.dt * sim.control_every)", control_dt)
    if robot.motor.latency_s > 0:
        steps_per("robot.motor.latency_s", robot.motor.latency_s, "sim.dt", sim.dt)
    return TrialSpec(
        gait=gait.name,
        coupling=K,
        hopf=hopf,
        cpg_dt=c.dt,
        integrator=c.integrator,
        init_scale=c.init_scale,
        mapping=mapping,
        robot=robot,
        sim=sim,
        trial=trial,
        cpg_steps_per_control=n_cpg,
        control_dt=control_dt,
    )


def _check_gait_name(name: str, K: np.ndarray) -> None:
    """A gait named after a file in conf/gait must have that file's matrix: the name labels results."""
    if name in cpg.available_gaits() and not np.array_equal(cpg.coupling_matrix(name), K):
        raise ConfigError(
            f"gait.name must match gait.coupling: {name!r} names conf/gait/{name}.yaml, whose matrix differs "
            "(choose the gait with gait=<name>, or give a new gait its own name)"
        )


def _check_robot(robot: RobotConfig) -> None:
    if set(robot.legs) != set(cpg.LEGS):
        _fail("robot.legs", f"exactly the legs {', '.join(cpg.LEGS)}", sorted(robot.legs))
    for leg, spec in robot.legs.items():
        for joint in ("hip", "knee"):
            sign = getattr(spec, f"{joint}_sign")
            if sign not in (-1.0, 1.0):
                _fail(f"robot.legs.{leg}.{joint}_sign", "+1 or -1", sign)
    _positive("robot.spawn_height_m", robot.spawn_height_m)
    _positive("robot.nominal_height_m", robot.nominal_height_m)
    m = robot.motor
    _positive("robot.motor.force_nm", m.force_nm)
    _positive("robot.motor.time_constant_s", m.time_constant_s)
    _positive("robot.motor.velocity_gain", m.velocity_gain, allow_zero=True)
    if m.max_speed_rad_s is not None:
        _positive("robot.motor.max_speed_rad_s", m.max_speed_rad_s)
    _positive("robot.motor.latency_s", m.latency_s, allow_zero=True)
    _positive("robot.motor.resolution_rad", m.resolution_rad, allow_zero=True)
    if robot.body_length.axis not in ("x", "y", "z"):
        _fail("robot.body_length.axis", "x, y or z", robot.body_length.axis)
    for name in ("foot_friction", "foot_spinning_friction", "foot_stiffness", "foot_damping"):
        value = getattr(robot, name)
        if value is not None:
            _positive(f"robot.{name}", value, allow_zero=name == "foot_spinning_friction")
    if (robot.foot_stiffness is None) != (robot.foot_damping is None):
        _fail("robot.foot_damping", "set together with robot.foot_stiffness (both or neither)", robot.foot_damping)


# ----------------------------------------------------------------------------------------------- keys
def trial_config(cfg: DictConfig | dict) -> dict[str, Any]:
    """The part of a resolved config that defines a trial, as plain data (the groups in TRIAL_GROUPS)."""
    if not isinstance(cfg, DictConfig):
        cfg = OmegaConf.create(cfg)
    return {g: OmegaConf.to_container(cfg[g], resolve=True) for g in TRIAL_GROUPS}


def _canonical(data: Any) -> str:
    def norm(v: Any) -> Any:
        if isinstance(v, dict):
            return {str(k): norm(v[k]) for k in sorted(v)}
        if isinstance(v, (list, tuple)):
            return [norm(x) for x in v]
        if isinstance(v, bool) or v is None or isinstance(v, str):
            return v
        if isinstance(v, (int, float, np.integer, np.floating)):
            return float(v)  # 2 and 2.0 are the same value in a config
        return str(v)

    return json.dumps(norm(data), sort_keys=True, separators=(",", ":"))


def config_hash(data: Any, length: int = 16) -> str:
    """A stable hex digest of plain config data (key order and int/float spelling do not matter)."""
    return hashlib.sha256(_canonical(data).encode()).hexdigest()[:length]


NOT_IN_KEYS = ("trial.record", "robot.firmware", "robot.body_length.definition")
"""Trial parameters that do not change what is simulated (what is kept, the replay's firmware map, a label)."""


def physical_config(trial_cfg: dict[str, Any]) -> dict[str, Any]:
    """The trial config without NOT_IN_KEYS: what decides the simulation."""
    out = {g: dict(v) if isinstance(v, dict) else v for g, v in trial_cfg.items()}
    for dotted in NOT_IN_KEYS:
        group, _, rest = dotted.partition(".")
        node = out.get(group)
        *path, leaf = rest.split(".")
        for part in path:  # copy along the path so that the caller's dicts stay as they are
            if not isinstance(node, dict) or not isinstance(node.get(part), dict):
                node = None
                break
            node[part] = dict(node[part])
            node = node[part]
        if isinstance(node, dict):
            node.pop(leaf, None)
    return out


def cell_key(trial_cfg: dict[str, Any]) -> str:
    """Stable key of a grid cell: the hash of its physical config (seeds derive from it)."""
    return config_hash(physical_config(trial_cfg))


def trial_key(trial_cfg: dict[str, Any], seed: int, model: str = "") -> str:
    """Stable key of one trial: its physical config, its seed and the model's fingerprint (URDF, engine)."""
    return config_hash({"config": physical_config(trial_cfg), "seed": int(seed), "model": model})


def derive_seed(cell_key: str, seed_index: int) -> int:
    """The seed of trial ``seed_index`` of a cell: fixed by the cell's config and the index (0 <= seed < 2**31)."""
    digest = hashlib.sha256(f"{cell_key}/{int(seed_index)}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF
