"""The schemas of the config groups: types only. Every value lives in the YAML files of ``conf/``.

Hydra composes ``conf/config.yaml`` onto :class:`Config` (registered by :func:`register_schemas` as
``base_config``) and rejects unknown keys and wrong types; :mod:`sweep.trial.spec` checks ranges and relations. A field
here has no default value: a default said here and again in a YAML file drifts (a test keeps it so), and a file
that lacks a key is refused naming it rather than filled in silently.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING

TRIAL_GROUPS = ("controller", "gait", "cpg", "mapping", "robot", "sim", "trial", "perturb")
"""Top-level groups that define one trial: a trial's key hashes exactly these (and the seed)."""
FAULTS = ("none", "raise", "exit", "nan")
"""trial.fault: injected failures that test the harness itself."""
BACKENDS = ("loky", "dask")
SAMPLERS = ("tpe", "cmaes", "random")
"""search.name: the Optuna samplers of sweep/run/search/study.py (``none``: no search, the grid runs)."""
OBJECTIVES = ("speed", "cot")
"""search.objective: mean speed_bls (maximised), or mean cost_of_transport at a speed floor (minimised)."""
MOTOR_LAWS = ("position", "pd")
"""robot.motor.law: the engine's position servo (the paper's), or an explicit PD torque (:mod:`sweep.trial.motor`)."""
TERRAINS = ("bumps", "boxes")
"""perturb.terrain: a smooth seeded heightfield, or seeded boxes on the floor (:mod:`sweep.trial.perturb`)."""


@dataclass
class GaitConfig:
    name: str = MISSING
    coupling: list[Any] = MISSING  # 4x4 numbers, rows/columns LF, RF, LH, RH (checked by cpg.validate_coupling)


@dataclass
class CpgConfig:
    """The oscillator network (fields of :class:`cpg.HopfParams`) and how it is integrated."""

    alpha: float = MISSING  # 1/s
    beta: float = MISSING  # 1/s
    b: float = MISSING
    gamma: float = MISSING  # 1/s, coupling gain
    mu: float = MISSING
    omega_stance: float = MISSING  # grid units (x omega_scale = rad/s)
    omega_swing: float = MISSING
    omega_scale: float = MISSING  # rad/s per grid unit
    ramp_s: float = MISSING  # s
    normalize: bool = MISSING
    dt: float = MISSING  # s, integration step
    integrator: str = MISSING
    init_scale: float = MISSING


@dataclass
class MappingConfig:
    hip_base: float = MISSING  # rad
    hip_range: float = MISSING  # rad
    knee_base: float = MISSING  # rad
    knee_range: float = MISSING  # rad


@dataclass
class LegConfig:
    """Joints of one leg and the conversion from mapping angles to URDF angles: urdf = sign*angle + offset."""

    hip: str = MISSING
    knee: str = MISSING
    foot_links: list[str] = MISSING  # links whose contact with the ground is this foot's contact
    hip_sign: float = MISSING
    hip_offset: float = MISSING  # rad
    knee_sign: float = MISSING
    knee_offset: float = MISSING  # rad


@dataclass
class PoseConfig:
    hip: float = MISSING  # rad, URDF space, all legs
    knee: float = MISSING


@dataclass
class MotorConfig:
    """How a command reaches a joint (:mod:`sweep.trial.actuator`): quantisation, latency, then a position servo."""

    force_nm: float = MISSING  # N*m, maximum motor torque
    time_constant_s: float = MISSING  # s, first-order lag of the position servo (independent of sim.dt)
    velocity_gain: float = MISSING  # the physics engine's position-control kd
    max_speed_rad_s: float | None = MISSING  # servo speed limit, rad/s; null = only the torque limits speed
    latency_s: float = MISSING  # s between a command and its reaching the motor
    resolution_rad: float = MISSING  # targets rounded to this step (a Bittle takes whole degrees); 0 = exact
    name: str = MISSING  # the model's name: one of robot.motors (conf/robot/motor/)
    law: str = MISSING  # one of MOTOR_LAWS
    envelope_clip: bool = MISSING  # torque limited by robot.envelope's torque-speed line every physics step
    pd: PdConfig | None = MISSING  # gains of law pd; null for law position


@dataclass
class GroupGains:
    abduction: float = MISSING
    hip: float = MISSING
    knee: float = MISSING


@dataclass
class PdConfig:
    """An explicit PD torque law, computed every physics step (:mod:`sweep.trial.motor`)."""

    kp: GroupGains = field(default_factory=GroupGains)  # N*m/rad, per joint group
    kd: GroupGains = field(default_factory=GroupGains)  # N*m*s/rad, per joint group
    torque_lag_s: float = MISSING  # s, first-order lag of the applied torque; 0 = none


@dataclass
class JointEnvelope:
    """What one joint group of the real robot can do: a torque-speed line and a range."""

    peak_torque_nm: float = MISSING  # N*m at standstill
    no_load_speed_rad_s: float = MISSING  # rad/s at zero torque
    corner_speed_rad_s: float = MISSING  # rad/s up to which the peak torque holds; 0 = a straight line
    range_rad: list[float] = MISSING  # [low, high], the model's joint angles


@dataclass
class EnvelopeConfig:
    """The real robot's joints, the yardstick of every row whatever motor model ran."""

    abduction: JointEnvelope | None = MISSING  # null: a robot without abduction joints
    hip: JointEnvelope = field(default_factory=JointEnvelope)
    knee: JointEnvelope = field(default_factory=JointEnvelope)
    source: str = MISSING


@dataclass
class FeasibilityConfig:
    """Limits a trial must keep to be ``feasible``: shares of the run's samples (0..1); null = not checked."""

    envelope_exceeded_max: float | None = MISSING  # joint samples outside the torque-speed envelope
    range_exceeded_max: float | None = MISSING  # joint samples outside the joint range
    friction_cone_max: float | None = MISSING  # stance contact samples at the friction limit
    flight_max: float | None = MISSING  # time with no foot down


@dataclass
class BoardConfig:
    """The firmware board between the host and the servos (:class:`sweep.trial.actuator.BoardPlant`)."""

    name: str = MISSING  # one of opencat.motion.BOARDS: nyboard | biboard | immediate
    pass_s: float | None = MISSING  # s per eased pass of an L move; null = the board's figure (opencat.motion)
    loop_ms: float | None = MISSING  # BiBoard: ms of the loop per gait frame besides its delay; null = onboard.py's
    skill_pass_ms: float | None = MISSING  # NyBoard: ms of a loop pass while a gait plays; null = onboard.py's
    run_delay_ms: float = MISSING  # BiBoard: the firmware's runDelay, 0..20 ms (the `.` and `,` tokens move it)
    link_latency_s: float = MISSING  # s of robot.motor.latency_s that is the host's link: a board-played skill skips it
    balance: bool = MISSING  # the firmware's gyro balance while a skill plays (its adjust() corrections)


@dataclass
class BodyLengthConfig:
    link: str = MISSING  # link whose collision box defines the length
    axis: str = MISSING  # axis of the model along which it is measured, at spawn
    definition: str = MISSING  # said in titles and summaries next to every BL/s figure


@dataclass
class FirmwareLegConfig:
    hip_index: int = MISSING
    knee_index: int = MISSING


@dataclass
class FirmwareConfig:
    """How model angles become the OpenCat firmware's joint angles (whole degrees): deg = sign*deg(angle) + offset."""

    legs: dict[str, FirmwareLegConfig] = MISSING
    hip_sign: float = MISSING
    knee_sign: float = MISSING
    hip_offset_deg: float = MISSING
    knee_offset_deg: float = MISSING
    hip_limits_deg: list[float] = MISSING  # safe limits of streamed angles, deg
    knee_limits_deg: list[float] = MISSING
    balance_deg: float = MISSING  # the firmware's `balance` posture, deg on every shoulder and knee
    source: str = MISSING


@dataclass
class RobotConfig:
    name: str = MISSING
    urdf: str = MISSING  # path relative to urdf_root
    urdf_root: str = MISSING  # the engine's data folder (sweep.trial.model.ENGINE_DATA) | project | a folder
    legs: dict[str, LegConfig] = MISSING  # LF, RF, LH, RH
    fixed_joints: dict[str, float] = MISSING  # joint name -> angle held (rad)
    standing_pose: PoseConfig = field(default_factory=PoseConfig)
    spawn_height_m: float = MISSING
    nominal_height_m: float = MISSING  # H: base height standing in the standing pose
    body_length: BodyLengthConfig = field(default_factory=BodyLengthConfig)
    body_links: list[str] = MISSING  # links whose ground contact is a fall
    motor: MotorConfig = field(default_factory=MotorConfig)
    board: BoardConfig | None = MISSING  # null: targets reach the servos directly (no firmware)
    self_collision: bool = MISSING
    foot_friction: float | None = MISSING  # lateral friction of the foot links; null = the URDF's
    foot_spinning_friction: float | None = MISSING  # m, torsional friction of the feet; null = the URDF's
    foot_stiffness: float | None = MISSING  # N/m, contact stiffness of the feet; null = rigid
    foot_damping: float | None = MISSING  # N*s/m, contact damping of the feet, with foot_stiffness
    foot_sensors: bool = MISSING  # the real robot senses foot contact (a controller may use contacts only then)
    firmware: FirmwareConfig | None = MISSING  # null: a robot without a serial replay
    delivery: str | None = MISSING  # stream | skill: how the gait reaches the board; null = the controller's own
    motors: list[str] = MISSING  # the motor models this robot defines (robot/motor=<name>)
    envelope: EnvelopeConfig = field(default_factory=EnvelopeConfig)
    feasibility: FeasibilityConfig = field(default_factory=FeasibilityConfig)


@dataclass
class FallConfig:
    """Fall rules (paper, section II): any one ends the trial."""

    h_min_frac: float = MISSING  # base below h_min = h_min_frac * H
    roll_max_rad: float = MISSING  # the paper's gamma_max
    pitch_max_rad: float = MISSING
    body_contact: bool = MISSING  # a body link touching the ground


@dataclass
class SimConfig:
    dt: float = MISSING  # s, physics step
    control_every: int = MISSING  # physics steps per control step
    gravity: float = MISSING  # m/s^2, downwards
    ground_friction: float = MISSING  # lateral friction of the plane
    solver_iterations: int = MISSING
    fall: FallConfig = field(default_factory=FallConfig)


@dataclass
class TrialConfig:
    settle_s: float = MISSING  # s standing with the controller held at its start before it runs
    duration_s: float = MISSING  # s of locomotion
    spawn_rpy: list[float] = MISSING  # rad, initial roll, pitch, yaw
    record: bool = MISSING  # keep the time series (for plots and video); sweeps leave it off
    fault: str = MISSING  # fault injection for testing the harness: one of FAULTS


@dataclass
class PerturbConfig:
    """Disturbances applied by :mod:`sweep.trial.perturb` outside the trial loop (conf/perturb/none.yaml: units)."""

    push_dv: list[float] = MISSING  # m/s, [forward, left, up] in the body frame at the push; zeros = no push
    push_at_s: float = MISSING  # s after the controller starts
    push_every_s: float | None = MISSING  # s between pushes; null = one push
    ground_friction: float | None = MISSING  # lateral friction of the floor in this trial; null = sim.ground_friction
    restitution: float = MISSING  # restitution of the robot's contacts with the floor (0..1)
    mass_scale: float = MISSING  # every link's mass (and inertia) times this
    added_mass_kg: float = MISSING  # kg, payload spread over the base
    added_mass_frac: float = MISSING  # payload as a share of the robot's mass (added to added_mass_kg)
    com_offset_m: list[float] = MISSING  # m, shift of the base's centre of mass [forward, left, up]
    motor_strength: float = MISSING  # the motors' torque limit times this
    max_speed_rad_s: float | None = MISSING  # rad/s, the servos' speed limit in this trial; null = robot.motor's
    latency_s: float = MISSING  # s of command latency on top of robot.motor.latency_s (whole sim.dt steps)
    terrain: str = MISSING  # one of TERRAINS
    terrain_amplitude_m: float = MISSING  # m: bumps +-amplitude, boxes up to it; 0 = the flat plane
    terrain_feature_m: float = MISSING  # m: size of a bump or a box
    slope_deg: float = MISSING  # deg, uphill along the robot's initial heading (negative: downhill)
    randomize: dict[str, Any] = MISSING  # key -> [low, high] drawn per trial (conf/randomize/); {} = none


@dataclass
class GridConfig:
    """Axes as nested keys: ``axes.cpg.omega_stance: [2.0, 2.5]`` or ``{start: 2.0, stop: 4.5, step: 0.5}``."""

    name: str = MISSING
    axes: dict[str, Any] = MISSING


@dataclass
class SearchConfig:
    """An Optuna study over config keys instead of a grid (:mod:`sweep.run.search`); ``name: none`` runs the grid."""

    name: str = MISSING  # none or one of SAMPLERS
    space: dict[str, Any] = MISSING  # nested config keys -> {low, high, log} or a list of choices
    budget: int = MISSING  # trials of the study
    seed: int = MISSING  # the sampler's seed
    batch: int | None = MISSING  # points proposed at once; null = n_jobs
    objective: str = MISSING  # one of OBJECTIVES
    speed_floor_bls: float = MISSING  # BL/s, the speed a point must reach with objective=cot


@dataclass
class DaskConfig:
    address: str | None = MISSING  # tcp://host:port of a running scheduler


@dataclass
class StabilityConfig:
    """Limits a cell must keep (mean over seeds) to count as stable when picking the best one."""

    lateral_max_frac: float = MISSING  # mean |lateral drift| over mean forward distance
    yaw_max_rad: float = MISSING  # mean |final heading change|
    roll_rms_max_rad: float = MISSING
    pitch_rms_max_rad: float = MISSING
    saturation_max: float = MISSING  # mean share of time the busiest servo is at its speed or torque limit


@dataclass
class Config:
    controller: dict[str, Any] = MISSING  # checked by the schema of the controller it names (sweep.trial.controllers)
    gait: GaitConfig = field(default_factory=GaitConfig)
    cpg: CpgConfig = field(default_factory=CpgConfig)
    mapping: MappingConfig = field(default_factory=MappingConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    trial: TrialConfig = field(default_factory=TrialConfig)
    perturb: PerturbConfig = field(default_factory=PerturbConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    search: SearchConfig = field(default_factory=SearchConfig)
    seeds: int = MISSING  # trials per grid cell
    seed_offset: int = MISSING  # index of a cell's first seed: seeds seed_offset .. seed_offset + seeds - 1
    n_jobs: int = MISSING  # worker processes; -1 = all cores
    backend: str = MISSING  # one of BACKENDS
    trial_timeout_s: float = MISSING  # s; a trial not back after this long becomes an error row (any backend)
    retry_errors: bool = MISSING  # a resume reruns every error row, not only those the infrastructure lost
    wait_for_workers: bool = MISSING  # dask: with no worker left, wait for one instead of ending the sweep
    dask: DaskConfig = field(default_factory=DaskConfig)
    resume: str | None = MISSING  # run directory to complete
    progress: bool = MISSING
    stability: StabilityConfig = field(default_factory=StabilityConfig)


def register_schemas() -> None:
    """Register :class:`Config` as ``base_config``, which ``conf/config.yaml`` extends. Idempotent.

    Hydra is imported here, by the process that composes, not by a worker that only reads the schema's classes.
    """
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="base_config", node=Config)
