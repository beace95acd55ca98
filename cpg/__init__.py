"""The central pattern generator: coupled modified Hopf oscillators, gait coupling matrices, joint mapping.

Pure math (numpy, integrator compiled by numba); no simulator, no I/O except reading gait files.
"""

from .gaits import CONF_DIR, available_gaits, coupling_matrix
from .mapping import joint_angles
from .network import INTEGRATORS, HopfNetwork, amplitude_ramp, hopf_derivative, initial_state, validate_coupling
from .params import LEGS, HopfParams, MappingParams

__all__ = [
    "CONF_DIR",
    "INTEGRATORS",
    "LEGS",
    "HopfNetwork",
    "HopfParams",
    "MappingParams",
    "amplitude_ramp",
    "available_gaits",
    "coupling_matrix",
    "hopf_derivative",
    "initial_state",
    "joint_angles",
    "validate_coupling",
]
