"""The central pattern generator: coupled modified Hopf oscillators, gait coupling matrices, joint mapping.

Pure math (numpy, integrator compiled by numba): no simulator, no files, no config. The harness (``sweep``) reads
the gait files and Table I's values from ``conf/`` and hands them in.
"""

from .mapping import joint_angles
from .network import INTEGRATORS, HopfNetwork, amplitude_ramp, hopf_derivative, initial_state, validate_coupling
from .params import LEGS, HopfParams, MappingParams

__all__ = [
    "INTEGRATORS",
    "LEGS",
    "HopfNetwork",
    "HopfParams",
    "MappingParams",
    "amplitude_ramp",
    "hopf_derivative",
    "initial_state",
    "joint_angles",
    "validate_coupling",
]
