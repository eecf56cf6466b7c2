"""Derived quantities of one frame, computed once and shared by every analysis.

:class:`FrameState` wraps a ParticleFrame and its ContactFrame and computes, lazily and at most
once, what several analyses need: touching contacts, normals, Fn and Ft, contact points and
their crowns, the strong/weak classification, per-particle contact counts and largest force,
kinetic energies and the wall contacts.

Definitions
-----------
* Contact: a contact-dump row with delta > 0. ``grain-grain`` contacts join two type-1
  particles; ``projectile`` contacts involve the projectile (type 2).
* n = (x2 - x1) / |x2 - x1|; Fn = |F . n|; Ft = |F - (F . n) n| (F is the force on id1).
* Contact point: x1 + (r1 - delta/2) n.
* mean_fn: mean Fn over the grain-grain contacts of the frame (projectile contacts excluded:
  their force is the impact load, not the sample's force network). Strong contact: a
  grain-grain contact with Fn > mean_fn; weak otherwise.
* Per grain: number of grain-grain contacts and largest grain-grain Fn. Strongly loaded
  particle: largest Fn > mean_fn; every other grain (including grains without contacts, the
  rattlers) is weakly loaded.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from postproc.frames import ContactFrame, ParticleFrame
from postproc.geometry import NO_CROWN, Crowns
from postproc.material import Material, kinetic_energy, normal_energy, reduced_radius
from postproc.walls import WallContacts, Walls, wall_contacts


class FrameState:
    """Lazily derived quantities of one frame.

    Parameters
    ----------
    particles : ParticleFrame
    contacts : ContactFrame or None
        None (no contact dump at this step) behaves as a frame without contacts.
    crowns : Crowns
    material : Material
    walls : Walls
    snapshot : bool
        True when the frame's table rows are recorded (every frame read from dumps; in a live
        run, every ``table_every`` steps and the last step). Frames between snapshots feed only
        the per-step accumulations (events, spring source, KE peaks).
    """

    def __init__(self, particles: ParticleFrame, contacts: ContactFrame | None, crowns: Crowns,
                 material: Material, walls: Walls, snapshot: bool = True) -> None:
        self.p = particles
        self.step = particles.step
        self.snapshot = snapshot
        self.has_contacts = contacts is not None
        self._raw_contacts = contacts if contacts is not None else ContactFrame.empty(self.step)
        self.crowns = crowns
        self.material = material
        self.walls = walls

    # ------------------------------------------------------------ particles
    @cached_property
    def is_grain(self) -> np.ndarray:
        """Shape (n,) bool: not the projectile."""
        return ~self.p.is_projectile

    @cached_property
    def particle_crown(self) -> np.ndarray:
        """Shape (n,) int64 crown of each particle by centre; projectile -1."""
        k = self.crowns.index(self.p.x, self.p.y)
        k[self.p.is_projectile] = NO_CROWN
        return k

    @cached_property
    def ek_parts(self) -> tuple[np.ndarray, np.ndarray]:
        """(translational, rotational) kinetic energy per particle, J, shape (n,) each."""
        p = self.p
        return kinetic_energy(p.mass, p.radius, p.vx, p.vy, p.omegaz)

    # ------------------------------------------------------------ contacts
    @cached_property
    def c(self) -> ContactFrame:
        """Touching contacts (delta > 0)."""
        return self._raw_contacts.touching()

    @cached_property
    def rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Particle-frame rows of id1 and id2, shape (m,) each.

        Same rows as ``ParticleFrame.index_of``; when the ids are a dense range (the decks'
        1..N) a direct lookup replaces the two binary searches.
        """
        ids = self.p.id
        c = self.c
        n = ids.size
        if n and len(c) and int(ids[-1]) - int(ids[0]) + 1 == n:
            lo = int(ids[0])
            i, j = c.id1 - lo, c.id2 - lo
            if (i.min() >= 0 and j.min() >= 0 and i.max() < n and j.max() < n):
                return i, j
        return self.p.index_of(c.id1), self.p.index_of(c.id2)

    # The contact geometry in parts, each computed when first asked for: a live run's frames
    # between table rows need Fn and the contact points (events) and R* (spring source) only.
    @cached_property
    def _normal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(nx, ny, F.n) of the touching contacts, shape (m,) each."""
        i, j = self.rows
        p, c = self.p, self.c
        dx, dy = p.x[j] - p.x[i], p.y[j] - p.y[i]
        dist = np.hypot(dx, dy)
        nx, ny = dx / dist, dy / dist
        return nx, ny, c.fx * nx + c.fy * ny

    @cached_property
    def fn(self) -> np.ndarray:
        """Shape (m,): normal force |F.n|, N."""
        return np.abs(self._normal[2])

    @cached_property
    def ft(self) -> np.ndarray:
        """Shape (m,): tangential force |F - (F.n) n|, N."""
        nx, ny, fdotn = self._normal
        c = self.c
        tx, ty = c.fx - fdotn * nx, c.fy - fdotn * ny
        return np.sqrt(tx * tx + ty * ty + c.fz * c.fz)

    @cached_property
    def contact_point(self) -> tuple[np.ndarray, np.ndarray]:
        """(px, py) = x1 + (r1 - delta/2) n, shape (m,) each, m."""
        i, _ = self.rows
        nx, ny, _ = self._normal
        arm = self.p.radius[i] - 0.5 * self.c.delta
        return self.p.x[i] + arm * nx, self.p.y[i] + arm * ny

    @cached_property
    def r_star(self) -> np.ndarray:
        """Shape (m,): reduced radius r1 r2 / (r1 + r2), m."""
        i, j = self.rows
        return reduced_radius(self.p.radius[i], self.p.radius[j])

    @cached_property
    def geometry(self) -> dict[str, np.ndarray]:
        """Normals, Fn, Ft, contact points and R* of the touching contacts, shape (m,) each."""
        nx, ny, _ = self._normal
        px, py = self.contact_point
        return {"nx": nx, "ny": ny, "fn": self.fn, "ft": self.ft, "px": px, "py": py,
                "r_star": self.r_star}

    @cached_property
    def is_grain_grain(self) -> np.ndarray:
        """Shape (m,) bool: contact between two grains."""
        i, j = self.rows
        return self.is_grain[i] & self.is_grain[j]

    @cached_property
    def contact_crown(self) -> np.ndarray:
        """Shape (m,) int64: crown of each contact point."""
        return self.crowns.index(*self.contact_point)

    @cached_property
    def contact_energy(self) -> tuple[np.ndarray, np.ndarray]:
        """(normal, tangential) strain energy per touching contact, J, shape (m,) each."""
        en = normal_energy(self.fn, self.c.delta)
        et = self.material.tangential_energy(self.ft, self.r_star, self.c.delta)
        return en, et

    @cached_property
    def mean_fn(self) -> float:
        """Mean Fn over grain-grain contacts, N (NaN without contacts)."""
        fn = self.fn[self.is_grain_grain]
        return float(fn.mean()) if fn.size else float("nan")

    @cached_property
    def is_strong(self) -> np.ndarray:
        """Shape (m,) bool: grain-grain contact with Fn > mean_fn."""
        return self.is_grain_grain & (self.fn > self.mean_fn)

    @cached_property
    def keys(self) -> np.ndarray:
        """Unordered pair keys of the touching contacts, shape (m,) int64 (computed once)."""
        return self.c.keys

    @cached_property
    def key_order(self) -> np.ndarray:
        """Shape (m,): the order that sorts :attr:`keys` (stable; computed once per frame and
        shared by the events and the spring source)."""
        return np.argsort(self.keys, kind="stable")

    @cached_property
    def sorted_keys(self) -> np.ndarray:
        """Shape (m,) int64: :attr:`keys` sorted."""
        return self.keys[self.key_order]

    @cached_property
    def _gg_in_order(self) -> np.ndarray:
        return self.is_grain_grain[self.key_order]

    @cached_property
    def gg_keys(self) -> np.ndarray:
        """Sorted unordered pair keys of the grain-grain contacts, shape (g,) int64."""
        return self.sorted_keys[self._gg_in_order]

    def gg_sorted(self, values: np.ndarray) -> np.ndarray:
        """Per-contact ``values`` restricted to grain-grain contacts, in ``gg_keys`` order."""
        return values[self.key_order][self._gg_in_order]

    # ------------------------------------------------------------ per particle loading
    @cached_property
    def n_contacts_per_particle(self) -> np.ndarray:
        """Shape (n,) float64: grain-grain contacts of each particle (0 for the projectile)."""
        i, j = self.rows
        gg = self.is_grain_grain
        n = len(self.p)
        return (np.bincount(i[gg], minlength=n) + np.bincount(j[gg], minlength=n)).astype(float)

    @cached_property
    def max_fn_per_particle(self) -> np.ndarray:
        """Shape (n,) float64: largest grain-grain Fn of each particle, N (0 without contacts)."""
        i, j = self.rows
        gg = self.is_grain_grain
        out = np.zeros(len(self.p))
        fn = self.fn[gg]
        np.maximum.at(out, i[gg], fn)
        np.maximum.at(out, j[gg], fn)
        return out

    @cached_property
    def touches_anything(self) -> np.ndarray:
        """Shape (n,) bool: particle in at least one contact (grain, projectile or wall)."""
        i, j = self.rows
        n = len(self.p)
        count = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
        count += np.bincount(self.wall.row, minlength=n)
        return count > 0

    @cached_property
    def strongly_loaded(self) -> np.ndarray:
        """Shape (n,) bool: grain whose largest grain-grain Fn exceeds mean_fn."""
        return self.is_grain & (self.max_fn_per_particle > self.mean_fn)

    # ------------------------------------------------------------ walls
    @cached_property
    def wall(self) -> WallContacts:
        """Particle-wall contacts."""
        return wall_contacts(self.p, self.walls, self.material)

    @cached_property
    def wall_crown(self) -> np.ndarray:
        """Shape (w,) int64: crown of each wall contact point."""
        return self.crowns.index(self.wall.px, self.wall.py)
