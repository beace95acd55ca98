"""What the motors and the feet did over the run phase, judged against the real robot: the joints every physics
step, the contacts with the floor and the feet at every control step.

The world (:class:`sweep.trial.world.World`) keeps the readings in an :class:`EffortLog`: the numbers it needs of
the engine's tuples, appended to flat ``array`` buffers, which the garbage collector does not track (a log that
kept the tuples themselves set off collections that cost more than the log); :func:`effort_metrics` turns them
into the row's columns at the end, vectorised over every step, joint and contact at once. Pure numpy, no engine.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass, field
from itertools import chain
from operator import itemgetter

import numpy as np

from sweep.config.schema import FeasibilityConfig
from sweep.trial.motor import AT_LIMIT, GROUPS, Envelope

EFFORT_COLUMNS = (
    *(f"torque_peak_nm_{g}" for g in GROUPS),
    *(f"torque_rms_nm_{g}" for g in GROUPS),
    "joint_speed_peak_rad_s",
    "envelope_exceeded_share",
    "range_exceeded_share",
    "power_mean_w",
    "power_peak_w",
    "friction_cone_share",
    "slip_speed_median_mps",
    "grf_peak_bw",
    "flight_share",
)
"""Float columns of every row (:func:`effort_metrics`); NaN for a group the robot does not drive or an empty run."""
FEASIBILITY_COLUMNS = {"feasible": bool, "infeasible_cause": str}
NO_RUN = "no_run"
"""The cause of a trial with no run phase measured (it fell while settling, or failed): none is feasible."""
CAUSES = {
    "envelope_exceeded_max": "envelope",
    "range_exceeded_max": "range",
    "friction_cone_max": "friction_cone",
    "flight_max": "flight",
}
"""``robot.feasibility`` limit -> the ``infeasible_cause`` it gives."""

_JOINT = itemgetter(0, 1, 3)  # angle, speed, applied motor torque of a getJointStates entry
_CONTACT = itemgetter(3, 9, 10, 12)  # link, normal force, the two lateral friction forces of a contact point
_VELOCITY = itemgetter(6)  # world linear velocity of a getLinkStates entry (a 3-tuple)


@dataclass
class EffortLog:
    """Readings since :meth:`reset`: the driven joints' states (and the torques applied, when the engine does not
    report them) of every physics step; the robot's contacts with the floor and its feet's velocities at the last
    physics step of every control step (a contact read costs a large share of a physics step).

    Every reading goes into flat numeric buffers (``array``) at once: nothing the log keeps is an object for the
    garbage collector to track, so a long run triggers no more collections than an unlogged one."""

    steps: int = 0  # physics steps logged
    joints: array = field(default_factory=lambda: array("d"))  # per step and joint (angle, speed[, motor torque])
    torques: array = field(default_factory=lambda: array("d"))  # per step (n_joints,) N*m of the pd law, or empty
    contacts: array = field(default_factory=lambda: array("d"))  # (link, normal, lateral 1, lateral 2) each point
    contact_counts: array = field(default_factory=lambda: array("q"))  # per control step, its contact points
    feet: array = field(default_factory=lambda: array("d"))  # per control step, each foot's world velocity, m/s
    feet_steps: array = field(default_factory=lambda: array("q"))  # the physics step of each control step

    def reset(self) -> None:
        self.steps, self.joints, self.torques = 0, array("d"), array("d")
        self.contacts, self.contact_counts = array("d"), array("q")
        self.feet, self.feet_steps = array("d"), array("q")

    def add_joints(self, joint_states) -> None:
        """One physics step on the engine's servo: a getJointStates answer (angles, speeds, motor torques)."""
        self.joints.extend(chain.from_iterable(map(_JOINT, joint_states)))
        self.steps += 1

    def add_pd(self, angles_speeds: np.ndarray, torques: np.ndarray) -> None:
        """One physics step on the pd law: each joint's (angle, speed) after it, interleaved, as the law read them,
        and the torques it applied (N*m)."""
        self.joints.frombytes(angles_speeds.tobytes())
        self.torques.frombytes(torques.tobytes())
        self.steps += 1

    def add_contacts(self, contact_points, feet) -> None:
        """The last physics step of a control step: a getContactPoints and the feet's getLinkStates answer."""
        self.contacts.extend(chain.from_iterable(map(_CONTACT, contact_points)))
        self.contact_counts.append(len(contact_points))
        self.feet.extend(chain.from_iterable(map(_VELOCITY, feet)))
        self.feet_steps.append(self.steps - 1)

    def samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(steps, joints) each: the angle (rad), speed (rad/s) and torque (N*m: the pd law's, or the engine's motor
        torque) of every logged step; at least one step logged. Views of the buffers, for the end of a run: a buffer
        cannot grow while a view of it lives (:meth:`reset` starts new ones)."""
        if self.torques:
            qw = np.frombuffer(self.joints, dtype=float).reshape(self.steps, -1, 2)
            return qw[:, :, 0], qw[:, :, 1], np.frombuffer(self.torques, dtype=float).reshape(self.steps, -1)
        qwt = np.frombuffer(self.joints, dtype=float).reshape(self.steps, -1, 3)
        return qwt[:, :, 0], qwt[:, :, 1], qwt[:, :, 2]


@dataclass(frozen=True)
class Judge:
    """What a run is judged by: the driven joints' groups and envelope, each link's leg (-1: not a foot) and the
    friction coefficient of its contact with the floor (floor x link), both indexed by link + 1, body weight (N),
    the limits."""

    groups: list[str]
    envelope: Envelope
    leg_of_link: np.ndarray
    mu_of_link: np.ndarray
    weight_n: float
    limits: FeasibilityConfig
    dt: float


def effort_metrics(log: EffortLog, judge: Judge) -> dict[str, object]:
    """The row's effort columns (:data:`EFFORT_COLUMNS`) and ``feasible`` / ``infeasible_cause`` (the limit of
    ``robot.feasibility`` whose allowance ran out first; :data:`NO_RUN` without run samples)."""
    out: dict[str, object] = dict.fromkeys(EFFORT_COLUMNS, math.nan)
    out.update(feasible=False, infeasible_cause=NO_RUN)
    n = log.steps
    if n == 0:
        return out
    q, w, tau = log.samples()
    groups = np.array(judge.groups)
    for g in GROUPS:
        cols = groups == g
        if cols.any():
            out[f"torque_peak_nm_{g}"] = float(np.abs(tau[:, cols]).max())
            out[f"torque_rms_nm_{g}"] = float(np.sqrt(np.mean(tau[:, cols] ** 2)))
    out["joint_speed_peak_rad_s"] = float(np.abs(w).max())
    w_start = np.vstack((w[:1], w[:-1]))  # the speed a step's torque was applied at: the previous step's end
    outside = judge.envelope.outside(tau, w_start)
    off_range = judge.envelope.out_of_range(q)
    out["envelope_exceeded_share"] = float(outside.mean())
    out["range_exceeded_share"] = float(off_range.mean())
    power = np.maximum(tau * w, 0.0).sum(axis=1)  # W, positive mechanical power of all joints
    out["power_mean_w"] = float(power.mean())
    out["power_peak_w"] = float(power.max())
    at_cone, flight, contact = _contact_samples(log, judge, out)
    out["flight_share"] = float(flight.mean()) if flight.size else math.nan
    at = np.asarray(log.feet_steps, dtype=np.int64)  # the physics step of each control step's reading
    per_step = {
        "envelope_exceeded_max": (outside.sum(axis=1), outside.size, None),
        "range_exceeded_max": (off_range.sum(axis=1), off_range.size, None),
        "friction_cone_max": (at_cone, contact, at),
        "flight_max": (flight.astype(float), flight.size, at),
    }
    out.update(_feasibility(per_step, judge.limits))
    return out


def _contact_samples(log: EffortLog, judge: Judge, out: dict) -> tuple:
    """Per control step: stance samples at the friction limit, no foot down; all stance samples. Fills the
    contact columns of ``out``."""
    counts = np.frombuffer(log.contact_counts, dtype=np.int64)
    m = len(counts)
    step_of = np.repeat(np.arange(m), counts)
    c = np.frombuffer(log.contacts, dtype=float).reshape(-1, 4)
    link = c[:, 0].astype(np.int64) + 1
    leg = judge.leg_of_link[link]
    foot = (leg >= 0) & (c[:, 1] > 0)
    leg, step_of, c, link = leg[foot], step_of[foot], c[foot], link[foot]
    down = np.zeros((m, 4), dtype=bool)
    down[step_of, leg] = True
    limit = judge.mu_of_link[link] * c[:, 1]
    cone = np.hypot(c[:, 2], c[:, 3]) >= AT_LIMIT * limit  # the engine's friction cone (enableConeFriction)
    at_cone = np.bincount(step_of, weights=cone, minlength=m)
    flight = ~down.any(axis=1)
    if len(c):
        out["friction_cone_share"] = float(cone.mean())
        grf = np.bincount(step_of, weights=c[:, 1], minlength=m)
        out["grf_peak_bw"] = float(grf.max() / judge.weight_n)
        v = np.frombuffer(log.feet, dtype=float).reshape(-1, 4, 3)  # m/s
        slip = np.hypot(v[:, :, 0], v[:, :, 1])[down]
        if slip.size:
            out["slip_speed_median_mps"] = float(np.median(slip))
    elif m:
        out["grf_peak_bw"] = 0.0
    return at_cone, flight, len(c)


def _feasibility(per_step: dict[str, tuple], limits: FeasibilityConfig) -> dict[str, object]:
    """``feasible`` and the cause whose allowance (its share of all its samples) ran out at the earliest physics
    step. ``per_step``: limit -> (samples over it per reading, all its samples, each reading's physics step or None
    for one reading a physics step)."""
    first, cause = math.inf, ""
    for key, name in CAUSES.items():
        share = getattr(limits, key)
        counts, total, steps = per_step[key]
        if share is None or total == 0:
            continue
        over = np.flatnonzero(np.cumsum(counts) > share * total)
        if not over.size:
            continue
        at = over[0] if steps is None else steps[over[0]]
        if at < first:
            first, cause = at, name
    return {"feasible": cause == "", "infeasible_cause": cause}
