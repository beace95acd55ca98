"""The physics adapter: one PyBullet client with a floor and one robot. The only package that imports PyBullet.

The trial talks to a :class:`World` in four verbs: :meth:`World.command` (joint targets, through the world's
:class:`~sweep.trial.actuator.Actuator`), :meth:`World.advance` (physics steps), :meth:`World.sense` and
:meth:`World.push` (an impulse on the base, for :mod:`sweep.trial.perturb`). The perturbations change a world per
trial through :meth:`World.set_physics` and :meth:`World.set_model`. Modules by concern: ``loading`` (engine,
floor, robot, the model's parts by name), ``core`` (the world: build, reset), ``drive`` (commands, the motor model
of every physics step), ``readings`` (sensing, effort and feasibility), ``dynamics`` (per-trial physics),
``camera`` (poses and frames), ``cache`` (this process's worlds).
"""

import pybullet as pb  # the engine itself, for the tools and tests that read it beside a world

from sweep.trial.world.cache import close_worlds, get_world, measure_body
from sweep.trial.world.camera import CAMERA_FOV_DEG, BodyPose
from sweep.trial.world.core import World
from sweep.trial.world.loading import connect
from sweep.trial.world.readings import SATURATED

__all__ = [
    "CAMERA_FOV_DEG",
    "SATURATED",
    "BodyPose",
    "World",
    "close_worlds",
    "connect",
    "get_world",
    "measure_body",
    "pb",
]
