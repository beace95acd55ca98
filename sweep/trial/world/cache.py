"""This process's worlds: one built on first use per robot and physics, replaced by the next one asked for."""

from __future__ import annotations

from sweep.config.schema import RobotConfig, SimConfig
from sweep.trial.model import world_key
from sweep.trial.world.core import World

_WORLDS: dict[str, World] = {}


def get_world(robot: RobotConfig, sim: SimConfig, visual: bool = False) -> World:
    """This process's world for this robot and physics (with its visual shapes if ``visual``, for a camera), built
    on first use; a different one replaces it."""
    key = f"{world_key(robot, sim)}|visual={visual}"
    world = _WORLDS.get(key)
    if world is None:
        for old in _WORLDS.values():
            old.close()
        _WORLDS.clear()
        world = _WORLDS[key] = World(robot, sim, visual=visual)
    return world


def close_worlds() -> None:
    """Disconnect this process's cached worlds."""
    for world in _WORLDS.values():
        world.close()
    _WORLDS.clear()


def measure_body(robot: RobotConfig, sim: SimConfig) -> float:
    """Build this robot's world once, checking its joints, links and URDF (ConfigError naming the key), and close
    it; its body length, m (what a floor's size is checked against)."""
    world = World(robot, sim)
    try:
        return world.body_length_m
    finally:
        world.close()
