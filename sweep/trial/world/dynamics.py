"""A trial's world as its perturbations make it: the floor's friction and restitution, the masses, a slope as
tilted gravity (values ``restoreState`` does not undo, so every trial sets them all), and a shifted centre of mass
or a heightfield instead of the plane (the world is rebuilt in place when these change)."""

from __future__ import annotations

import math

import pybullet as pb

from sweep.trial.model import Heightfield, Physics


class Dynamics:
    """The world's per-trial physics (a mixin of :class:`sweep.trial.world.core.World`)."""

    def nominal_physics(self) -> Physics:
        """The world as configured (sim and robot groups): no perturbation."""
        return Physics(self.sim_cfg.ground_friction, 0.0, 1.0, 0.0, 0.0)

    def set_physics(self, p: Physics) -> None:
        """Make this trial's floor, masses and gravity ``p``. ``restoreState`` keeps changed dynamics, so every trial
        calls this (with :meth:`nominal_physics` when unperturbed); values already in place are not set again."""
        c, old = self.client, self.physics
        if p.ground_friction != old.ground_friction:
            pb.changeDynamics(self.plane, -1, lateralFriction=p.ground_friction, physicsClientId=c)
        if p.restitution != old.restitution:
            self._set_restitution(p.restitution)
        if (p.mass_scale, p.added_mass_kg) != (old.mass_scale, old.added_mass_kg):
            masses = self._nominal_masses * p.mass_scale
            masses[0] += p.added_mass_kg
            for j, m in zip([-1, *self._link_ids], masses, strict=True):
                if m > 0:  # massless links (a fixed toe frame) stay massless
                    pb.changeDynamics(self.body, j, mass=float(m), physicsClientId=c)
            self._link_masses = masses
            self.mass_kg = float(masses.sum())
        g, yaw, s = self.sim_cfg.gravity, self._spawn_rpy[2], math.sin(p.slope_rad)
        gravity = (-g * s * math.cos(yaw), -g * s * math.sin(yaw), -g * math.cos(p.slope_rad)) if s else (0, 0, -g)
        if gravity != self._gravity:
            pb.setGravity(*gravity, physicsClientId=c)
            self._gravity = gravity
        self.physics = p

    def _set_restitution(self, restitution: float) -> None:
        """PyBullet's restitution of a contact is the product of both bodies': ``restitution`` on the floor and 1 on
        every link, or (0) the values as loaded."""
        c = self.client
        if restitution > 0:
            ground, links = restitution, [1.0] * len(self._restitution)
        else:
            ground, links = self._ground_restitution, self._restitution
        pb.changeDynamics(self.plane, -1, restitution=ground, physicsClientId=c)
        for j, e in zip([-1, *self._link_ids], links, strict=True):
            pb.changeDynamics(self.body, j, restitution=e, physicsClientId=c)

    def set_model(self, com_offset_m: tuple[float, float, float], heightfield: Heightfield | None) -> bool:
        """Shift the base's centre of mass (m, body frame) and lay ``heightfield`` instead of the plane (None: the
        plane). The world is rebuilt (and reset to the last spawn orientation) when either changes; True if it was.

        PyBullet reports the base's position at its centre of mass, so a shifted one moves the measured height too.
        """
        com = tuple(float(v) for v in com_offset_m)
        key = (com, heightfield.key if heightfield is not None else None)
        if key == (self.com_offset_m, self.heightfield.key if self.heightfield is not None else None):
            return False
        rpy, length = self._spawn_rpy, self.body_length_m  # the length is the unperturbed model's
        self.close()
        self.com_offset_m, self.heightfield = com, heightfield
        self._connect_and_build()
        self.body_length_m = length
        self.reset(rpy)
        return True
