"""The perturbation seam: disturbances of a trial's world, chosen by the ``perturb`` group, without touching the loop.

``checks`` checks the group before the first trial (:func:`check_perturb`); ``runtime`` holds what a trial does
with it: a :class:`Perturbations` is built from the checked group for one trial. ``setup`` makes the
per-trial changes: the floor (friction, restitution, a slope as tilted gravity, a seeded heightfield or boxes), the
body (mass scale, payload, centre of mass), the motors (torque limit) and the command path (extra latency); it sets
every one of them each trial, nominal when unperturbed, because the engine's ``restoreState`` does not undo
dynamics changes (a gait the board plays takes no commands to delay: :func:`check_board_played` refuses
latency for it). ``due`` hands the trial loop the events whose time has come (pushes). With ``perturb.randomize``
(``randomize=<preset>``, ``conf/randomize/``) the keys it names are drawn per trial from their ranges.

All randomness (draws, terrain) comes from the trial's seed through generators of their own, so a trial stays a
pure function of (config, seed), resume and keys keep working, and a trial's seed (which ignores this group) gives
a perturbed trial the same start as the unperturbed one.
"""

from sweep.trial.perturb.checks import NotApplicable, PerturbSpec, check_board_played, check_perturb, check_terrain
from sweep.trial.perturb.runtime import Perturbations, PerturbedActuator, Push, draw, terrain

__all__ = [
    "NotApplicable",
    "PerturbSpec",
    "Perturbations",
    "PerturbedActuator",
    "Push",
    "check_board_played",
    "check_perturb",
    "check_terrain",
    "draw",
    "terrain",
]
