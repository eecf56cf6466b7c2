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
  their force is the impact load, not the sample's force network).
* Strong/weak threshold (scene key ``analysis.strong_threshold``, :mod:`postproc.settings`):
  ``sample`` (default): mean_fn of the frame, the paper's "average contact force" read as a
  whole-sample average: a contact is strong if it carries more than the sample does on average
  now, so a load rising anywhere re-classes unchanged contacts everywhere; ``crown``: the mean
  Fn of the grain-grain contacts of the contact's own crown (by contact point) at the frame,
  a local average that follows the wave (contacts outside every crown use mean_fn);
  ``release``: the whole-sample mean_fn at release, a fixed force level: strong means loaded
  above the settled deposit's average, so the class changes only when the contact's own force
  changes. Strong contact: a grain-grain contact with Fn > its threshold; weak otherwise.
* Per grain: number of grain-grain contacts and largest grain-grain Fn. Strongly loaded
  particle: carries at least one strong contact (with the ``sample`` and ``release``
  thresholds: largest Fn > threshold); every other grain (including grains without contacts,
  the rattlers) is weakly loaded.
* Ejected grain (:func:`ejected`): touches nothing and its lowest point lies above the bed's
  free surface under it. With ``analysis.crowns = bed`` (default) ejected grains are in no
  crown (``particle_crown`` = :data:`~postproc.geometry.EJECTED`); ``distance`` keeps every grain
  in the crown of its centre (``distance_crown``). A frame without contact dump has no ejecta.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from postproc.frames import ContactFrame, ParticleFrame
from postproc.geometry import EJECTED, NO_CROWN, Crowns
from postproc.material import Material, kinetic_energy, normal_energy, reduced_radius
from postproc.settings import DEFAULT, AnalysisSettings
from postproc.walls import WallContacts, Walls, wall_contacts


def ejected(x: np.ndarray, y: np.ndarray, r: np.ndarray, free: np.ndarray,
            bed: np.ndarray) -> np.ndarray:
    """Which grains are ejected (see :mod:`postproc.analysis.ejecta`).

    Parameters
    ----------
    x, y, r : numpy.ndarray
        Shape ``(n,)``: centres and radii of the grains, m.
    free : numpy.ndarray
        Shape ``(n,)`` bool: the grain touches nothing.
    bed : numpy.ndarray
        Shape ``(n,)`` bool: the grain is in at least one contact.

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)`` bool.
    """
    out = np.zeros(x.size, bool)
    cand = np.flatnonzero(free)
    if cand.size == 0:
        return out
    bx, btop, br = x[bed], y[bed] + r[bed], r[bed]
    if bx.size == 0:
        out[cand] = True
        return out
    # (candidates, bed grains): a few contact-free grains against the bed, no Python loop
    over = np.abs(x[cand, None] - bx[None, :]) < (r[cand, None] + br[None, :])
    surface = np.where(over, btop[None, :], -np.inf).max(axis=1)
    out[cand] = (y[cand] - r[cand]) > surface
    return out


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
        #: analysis settings (given by the Runner; the defaults otherwise)
        self.settings: AnalysisSettings = DEFAULT

    # ------------------------------------------------------------ particles
    @cached_property
    def is_grain(self) -> np.ndarray:
        """Shape (n,) bool: not the projectile."""
        return ~self.p.is_projectile

    @cached_property
    def distance_crown(self) -> np.ndarray:
        """Shape (n,) int64 crown of each particle by centre, by distance only; projectile -1."""
        k = self.crowns.index(self.p.x, self.p.y)
        k[self.p.is_projectile] = NO_CROWN
        return k

    @cached_property
    def is_ejected(self) -> np.ndarray:
        """Shape (n,) bool: ejected grain (see :func:`ejected`; none without contact dump)."""
        out = np.zeros(len(self.p), bool)
        if not self.has_contacts:
            return out
        grain, touching = self.is_grain, self.touches_anything
        p = self.p
        mask = ejected(p.x[grain], p.y[grain], p.radius[grain], ~touching[grain], touching[grain])
        out[np.flatnonzero(grain)[mask]] = True
        return out

    @cached_property
    def particle_crown(self) -> np.ndarray:
        """Shape (n,) int64 crown of each particle by centre; projectile -1; ejected grains -3
        unless ``settings.crowns == "distance"``."""
        if self.settings.crowns == "distance":
            return self.distance_crown
        k = self.distance_crown.copy()
        k[self.is_ejected] = EJECTED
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
    def crown_mean_fn(self) -> np.ndarray:
        """Shape (n_crowns,): mean Fn of the grain-grain contacts of each crown (by contact
        point), N (NaN for a crown without contact)."""
        from postproc.geometry import crown_sum

        gg = self.is_grain_grain
        n = self.crowns.n
        cc = self.contact_crown[gg]
        count = crown_sum(cc, None, n)
        total = crown_sum(cc, self.fn[gg], n)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, total / np.where(count > 0, count, 1.0), np.nan)

    @cached_property
    def fn_threshold(self) -> np.ndarray:
        """Shape (m,): the strong/weak threshold of each contact, N (``settings.strong_threshold``)."""
        mode = self.settings.strong_threshold
        m = len(self.c)
        if mode == "release":
            level = self.settings.release_mean_fn
            return np.full(m, self.mean_fn if level is None else level)
        if mode == "crown":
            cc = self.contact_crown
            inside = cc >= 0
            out = np.full(m, self.mean_fn)
            out[inside] = self.crown_mean_fn[cc[inside]]
            return out
        return np.full(m, self.mean_fn)

    @cached_property
    def is_strong(self) -> np.ndarray:
        """Shape (m,) bool: grain-grain contact with Fn > its threshold (:attr:`fn_threshold`)."""
        return self.is_grain_grain & (self.fn > self.fn_threshold)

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
        """Shape (n,) bool: grain carrying at least one strong contact (with a uniform
        threshold: its largest grain-grain Fn exceeds it)."""
        i, j = self.rows
        strong = self.is_strong
        n = len(self.p)
        count = np.bincount(i[strong], minlength=n) + np.bincount(j[strong], minlength=n)
        return self.is_grain & (count > 0)

    # ------------------------------------------------------------ walls
    @cached_property
    def wall(self) -> WallContacts:
        """Particle-wall contacts."""
        return wall_contacts(self.p, self.walls, self.material)

    @cached_property
    def wall_crown(self) -> np.ndarray:
        """Shape (w,) int64: crown of each wall contact point."""
        return self.crowns.index(self.wall.px, self.wall.py)
