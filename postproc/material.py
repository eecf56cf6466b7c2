"""Contact law of the decks (LIGGGHTS ``model hertz tangential history``) and its energies.

LIGGGHTS 3.8.0, equal materials (grains, projectile and walls share Y and nu):

* Y = 2 G (1 + nu); Y* = 1 / (2 (1 - nu^2) / Y) = Y / (2 (1 - nu^2));
  G* = 1 / (2 (2 - nu)(1 + nu) / Y + 2 (2 - nu)(1 + nu) / Y) = Y / (4 (2 - nu)(1 + nu));
  R* = r1 r2 / (r1 + r2) for two spheres, R* = r for a sphere on a primitive wall.
* Normal force Fn = kn delta with kn = (4/3) Y* sqrt(R* delta), i.e.
  Fn = (4/3) Y* sqrt(R*) delta^(3/2) (no damping: restitution 1).
* Normal strain energy, the exact integral of Fn d(delta):
  (8/15) Y* sqrt(R*) delta^(5/2) = (2/5) Fn delta.
* Tangential stiffness kt = 8 G* sqrt(R* delta); the tangential spring stores Ft^2 / (2 kt)
  (the Coulomb cap rescales the spring, so the stored energy is that of the current Ft).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np


@dataclass(frozen=True)
class Material:
    """Elastic constants of the (single) material.

    Attributes
    ----------
    youngs : float
        Young's modulus Y, Pa.
    poisson : float
        Poisson ratio nu, -.
    """

    youngs: float
    poisson: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> Material:
        """From run.json params: ``G`` (shear modulus, Pa) and ``NU``."""
        g, nu = float(params["G"]), float(params["NU"])
        return cls(youngs=2.0 * g * (1.0 + nu), poisson=nu)

    @property
    def y_star(self) -> float:
        """Effective Young's modulus Y* of two equal materials, Pa."""
        return self.youngs / (2.0 * (1.0 - self.poisson ** 2))

    @property
    def g_star(self) -> float:
        """Effective shear modulus G* of two equal materials (LIGGGHTS), Pa."""
        nu = self.poisson
        return self.youngs / (4.0 * (2.0 - nu) * (1.0 + nu))

    def hertz_force(self, r_star: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """Normal force (4/3) Y* sqrt(R*) delta^(3/2), N; arrays of any equal shape (m)."""
        d = np.maximum(delta, 0.0)
        return (4.0 / 3.0) * self.y_star * np.sqrt(r_star) * d ** 1.5

    def hertz_energy(self, r_star: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """Normal strain energy (8/15) Y* sqrt(R*) delta^(5/2), J."""
        d = np.maximum(delta, 0.0)
        return (8.0 / 15.0) * self.y_star * np.sqrt(r_star) * d ** 2.5

    def kt(self, r_star: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """Tangential stiffness 8 G* sqrt(R* delta), N/m."""
        return 8.0 * self.g_star * np.sqrt(r_star * np.maximum(delta, 0.0))

    def tangential_energy(self, ft: np.ndarray, r_star: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """Tangential spring energy Ft^2 / (2 kt), J (0 where kt = 0)."""
        k = self.kt(r_star, delta)
        with np.errstate(divide="ignore", invalid="ignore"):
            e = np.where(k > 0.0, ft ** 2 / (2.0 * k), 0.0)
        return e


def normal_energy(fn: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Normal strain energy (2/5) Fn delta from the dumped force and overlap, J; shape (m,)."""
    return 0.4 * fn * np.maximum(delta, 0.0)


def reduced_radius(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """R* = r1 r2 / (r1 + r2), m."""
    return r1 * r2 / (r1 + r2)


def kinetic_energy(mass: np.ndarray, radius: np.ndarray, vx: np.ndarray, vy: np.ndarray,
                   omegaz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translational 1/2 m v^2 and rotational 1/2 I w^2 (I = 2/5 m r^2) energies, J; shape (n,)."""
    trans = 0.5 * mass * (vx * vx + vy * vy)
    rot = 0.2 * mass * radius * radius * omegaz * omegaz
    return trans, rot


def gravity_of(params: Mapping[str, Any]) -> float:
    """Gravity acceleration of a run, m/s2: ``G_ACC`` (default 9.81) if ``GRAVITY == 1``, else 0.

    The one place the rule is written: potential energy, free flight and the projectile table
    all use it.
    """
    return float(params.get("G_ACC", 9.81)) if int(params.get("GRAVITY", 0)) == 1 else 0.0
