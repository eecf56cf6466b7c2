"""Kinetic, strain and gravitational energies, and the energy budget.

Per crown (particles by centre, contacts by contact point):

* ``ek_trans`` = sum 1/2 m v^2, ``ek_rot`` = sum 1/2 I w^2 with I = 2/5 m r^2, ``ek`` = sum (J).
* ``es_normal`` = sum (2/5) Fn delta (exact integral of the Hertz force),
  ``es_tangential`` = sum Ft^2 / (2 kt), kt = 8 G* sqrt(R* delta), over grain-grain and
  grain-wall contacts (see :mod:`postproc.material`, :mod:`postproc.walls`); ``es`` = sum.
* ``es_projectile``: strain energy of the projectile-grain contacts whose contact point is in
  the crown (kept apart because the projectile is in no crown).
* ``es_all``: the paper's Es(D) (its eq. 8 sums every contact of the domain): the strain energy
  of *every* contact whose contact point lies in the crown, grain-grain, wall and projectile:
  ``es_all = es_grain + es_wall + es_projectile``, with ``es_grain`` (grain-grain) and
  ``es_wall`` (grain-wall) the parts of ``es = es_grain + es_wall``. Only ``es_all`` leads the
  central crown's kinetic energy as in the paper's Fig. 2a: the projectile contact is where the
  energy enters.

Whole sample (one value per frame):

* ``ek_material`` (grains), ``ek_projectile``;
* ``es`` = all contact strain energy: grain-grain + projectile-grain + walls, with the parts
  ``es_wall`` and ``es_projectile``;
* ``ep_gravity`` = g sum m (y - y_release) over particles present at release (g = G_ACC if
  GRAVITY == 1 else 0): the change of potential energy since release;
* ``e_total`` = ek_material + ek_projectile + es + ep_gravity;
* ``e_input`` = e_total at release = the projectile's kinetic energy at release
  (``e_projectile_release`` = 1/2 m V^2 + 1/2 I w^2; its potential energy is the reference 0)
  plus the strain energy already stored in the settled deposit (and its residual kinetic
  energy). The deposit's stored energy is included because it can be released during the
  impact; it is reported separately so the projectile input alone is also available;
* ``e_spring_source`` = S, the energy the contact model itself injects: LIGGGHTS's tangential
  spring stores a shear displacement xi and sets Ft = kt(delta) xi, kt = 8 G* sqrt(R* delta)
  recomputed every step, so its energy 1/2 kt |xi|^2 = Ft^2/(2 kt) changes by
  dS = 1/2 |xi|^2 dkt when the overlap changes at fixed xi, without work of any contact force.
  S(t) is the sum over the intervals between consecutive dump frames of
  1/4 (|xi_a|^2 + |xi_b|^2) (kt_b - kt_a) (trapezoid in kt) over every contact present at
  either end: grain-grain, projectile and wall contacts. A contact absent at one end enters
  with xi = 0 and kt = 0 there: it starts at delta = 0 with xi = 0, and it opens through
  delta -> 0 where the Coulomb cap forces |xi| <= mu Fn / kt ~ delta -> 0. xi is the dumped
  shear history (|xi| = Ft/kt to the dump's 6 digits: zero damping, the cap rescales xi) for
  particle contacts, and Ft/kt for walls (their history is not dumped). S is integrated
  between frames, so its accuracy depends on the dump interval (docs/hard_cases.md, H4).
* ``w_friction`` = e_input + e_spring_source - e_total: the energy dissipated by friction
  (the only dissipation of the impact decks; the Coulomb cap removes spring energy), by
  difference, with the model's source. It is >= 0 and non-decreasing up to integration
  error; a frictionless run gives an independent closure check (``w_friction`` ~ 0, S = 0),
  see :mod:`postproc.summary`.
* ``ke_liggghts``: ke_trans + ke_rot of projectile.txt at the same step (LIGGGHTS's own total
  over all particles; NaN where absent, e.g. step 0), a cross-check of
  ek_material + ek_projectile.
"""

from __future__ import annotations

import logging

import numpy as np

from postproc.analysis.base import AnalysisBase, Results, column
from postproc.geometry import crown_sum
from postproc.state import FrameState

log = logging.getLogger(__name__)

def strain_energy_total(state: FrameState) -> float:
    """All contact strain energy of a frame (particle contacts + walls), J."""
    en, et = state.contact_energy
    return float(en.sum() + et.sum() + state.wall.es_normal.sum() + state.wall.es_tangential.sum())


def kinetic_energy_total(state: FrameState) -> float:
    """Kinetic energy of all particles of a frame, J."""
    tr, rot = state.ek_parts
    return float(tr.sum() + rot.sum())


def _sorted(keys: np.ndarray, *values: np.ndarray) -> tuple[np.ndarray, ...]:
    order = np.argsort(keys, kind="stable")
    return (keys[order],) + tuple(v[order] for v in values)


def spring_source_step(prev_keys: np.ndarray, prev_xi2: np.ndarray, prev_kt: np.ndarray,
                       keys: np.ndarray, xi2: np.ndarray, kt: np.ndarray) -> float:
    """Tangential-spring source 1/2 int |xi|^2 dkt between two frames, J (trapezoid in kt).

    Parameters
    ----------
    prev_keys, keys : numpy.ndarray
        Sorted unique int64 contact keys at frames a and b, shapes ``(m_a,)``, ``(m_b,)``.
    prev_xi2, xi2 : numpy.ndarray
        |xi|^2 (m^2) aligned with the keys.
    prev_kt, kt : numpy.ndarray
        Tangential stiffness kt (N/m) aligned with the keys.

    Contacts present at both frames give 1/4 (|xi_a|^2 + |xi_b|^2)(kt_b - kt_a); a contact
    present at one frame only has xi = 0, kt = 0 at the other (see the module docstring).
    """
    pos = np.searchsorted(keys, prev_keys)
    hit = pos < keys.size
    hit[hit] = keys[pos[hit]] == prev_keys[hit]
    ia = np.flatnonzero(hit)
    ib = pos[ia]
    both = 0.25 * float(((prev_xi2[ia] + xi2[ib]) * (kt[ib] - prev_kt[ia])).sum())
    new = np.ones(keys.size, bool)
    new[ib] = False
    appeared = 0.25 * float((xi2[new] * kt[new]).sum())
    vanished = 0.25 * float((prev_xi2[~hit] * prev_kt[~hit]).sum())
    return both + appeared - vanished


def spring_state(state: FrameState) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """(keys, |xi|^2, kt) of the particle contacts and of the wall contacts, each sorted by key.

    Particle contacts: unordered pair keys and the dumped shear history; wall contacts: key
    4 id + wall and |xi| = Ft / kt.
    """
    c, mat = state.c, state.material
    xi2 = c.shear_x * c.shear_x + c.shear_y * c.shear_y + c.shear_z * c.shear_z
    kt = mat.kt(state.r_star, c.delta) if len(c) else np.empty(0)
    order = state.key_order  # shared with the events: one sort per frame
    pc = (state.sorted_keys, xi2[order], kt[order])
    w = state.wall
    ktw = mat.kt(state.p.radius[w.row], w.delta)
    with np.errstate(divide="ignore", invalid="ignore"):
        xiw = np.where(ktw > 0.0, w.ft / ktw, 0.0)
    wc = _sorted(state.p.id[w.row].astype(np.int64) * 4 + w.wall, xiw * xiw, ktw)
    return pc, wc


_EK = ("ek_trans", "ek_rot", "ek")


class Energies(AnalysisBase):
    """Energies per crown and the whole-sample energy budget."""

    name = "energies"
    columns = {
        "crowns": (
            column("ek_trans", "J", "translational kinetic energy of the crown's grains"),
            column("ek_rot", "J", "rotational kinetic energy (I = 2/5 m r^2)"),
            column("ek", "J", "kinetic energy ek_trans + ek_rot"),
            column("es_normal", "J", "normal strain energy (2/5) Fn delta of grain-grain and wall "
                                     "contacts whose contact point is in the crown"),
            column("es_tangential", "J", "tangential strain energy Ft^2/(2 kt) of the same contacts"),
            column("es", "J", "es_normal + es_tangential"),
            column("es_projectile", "J", "strain energy of projectile-grain contacts with contact "
                                         "point in the crown (not in es)"),
            column("es_grain", "J", "part of es in grain-grain contacts"),
            column("es_wall", "J", "part of es in grain-wall contacts"),
            column("es_all", "J", "the paper's Es(D): every contact whose contact point is in the "
                                  "crown, es_grain + es_wall + es_projectile"),
        ),
        "sample": (
            column("ek_material", "J", "kinetic energy of all grains"),
            column("ek_projectile", "J", "kinetic energy of the projectile"),
            column("es", "J", "strain energy of all contacts: grain-grain, projectile-grain and walls"),
            column("es_wall", "J", "part of es in particle-wall contacts"),
            column("es_projectile", "J", "part of es in projectile-grain contacts"),
            column("ep_gravity", "J", "gravitational potential energy change since release "
                                      "(all particles)"),
            column("e_total", "J", "ek_material + ek_projectile + es + ep_gravity"),
            column("e_input", "J", "e_total at release: projectile energy + energy stored in the "
                                   "deposit"),
            column("e_projectile_release", "J", "projectile kinetic energy at release "
                                                "(1/2 m V^2 + spin)"),
            column("e_spring_source", "J", "cumulative energy injected by the tangential spring's "
                                           "stiffness change, sum 1/2 |xi|^2 dkt between dump "
                                           "frames (trapezoid)"),
            column("w_friction", "J", "e_input + e_spring_source - e_total: energy dissipated by "
                                      "friction"),
            column("w_friction_drop", "J", "largest decrease of w_friction between consecutive "
                                           "analysed frames (every step in a live run) since the "
                                           "previous row; 0: it never decreased"),
            column("ke_liggghts", "J", "LIGGGHTS ke_trans + ke_rot of all particles "
                                       "(projectile.txt); NaN where absent"),
        ),
    }

    def _prepare(self, context) -> None:
        rel = context.release
        self._steps: list[int] = []
        self._spring_prev: tuple | None = None  # spring_state of the previous frame
        self._spring_source = 0.0
        self._w_prev: float | None = None  # friction work at the previous frame fed
        self._drop = 0.0
        if rel is None:
            raise ValueError("energies: no release frame")
        self._ids0 = rel.p.id
        self._my0 = rel.p.mass * rel.p.y
        self._my0_sum = self._my0.sum()
        tr, rot = rel.ek_parts
        proj = rel.p.is_projectile
        self._e_proj_release = float(tr[proj].sum() + rot[proj].sum())
        self._e_input = kinetic_energy_total(rel) + strain_energy_total(rel)
        if rel.step != 0:
            # a missing step-0 frame is tolerated, but the budget then starts later
            log.warning("no step-0 frame: energy input taken at step %d", rel.step)

    def _ep(self, s: FrameState) -> float:
        """Gravitational energy change since release of the particles present then, J."""
        if s.p.id.size == self._ids0.size and np.array_equal(s.p.id, self._ids0):
            # same particles as at release (the usual case): no id matching needed
            return self.context.g * float((s.p.mass * s.p.y).sum() - self._my0_sum)
        idx = np.searchsorted(self._ids0, s.p.id)
        idx = np.minimum(idx, self._ids0.size - 1)
        known = self._ids0[idx] == s.p.id
        return self.context.g * float((s.p.mass[known] * s.p.y[known]).sum()
                                      - self._my0[idx[known]].sum())

    def _single_frame(self, s: FrameState):
        spring = self._spring(s)  # every frame fed: S is a quadrature between frames
        if not s.snapshot:
            # between table rows, the budget only: its friction work must never decrease
            e_total = kinetic_energy_total(s) + strain_energy_total(s) + self._ep(s)
            self._track_friction(self._e_input + spring - e_total)
            return
        self._steps.append(s.step)
        n = s.crowns.n
        tr, rot = s.ek_parts
        pc = s.particle_crown
        en, et = s.contact_energy
        gg = s.is_grain_grain
        cc = s.contact_crown
        w = s.wall
        wc = s.wall_crown
        es_grain = crown_sum(cc[gg], en[gg] + et[gg], n)
        es_wall_c = crown_sum(wc, w.es_normal + w.es_tangential, n)
        es_n = crown_sum(cc[gg], en[gg], n) + crown_sum(wc, w.es_normal, n)
        es_t = crown_sum(cc[gg], et[gg], n) + crown_sum(wc, w.es_tangential, n)
        crowns = {
            "ek_trans": crown_sum(pc, tr, n),
            "ek_rot": crown_sum(pc, rot, n),
            "es_normal": es_n,
            "es_tangential": es_t,
            "es_projectile": crown_sum(cc[~gg], en[~gg] + et[~gg], n),
        }
        crowns["ek"] = crowns["ek_trans"] + crowns["ek_rot"]
        crowns["es"] = es_n + es_t
        crowns["es_grain"] = es_grain
        crowns["es_wall"] = es_wall_c
        crowns["es_all"] = es_grain + es_wall_c + crowns["es_projectile"]

        proj = s.p.is_projectile
        ek = tr + rot
        es_wall = float(w.es_normal.sum() + w.es_tangential.sum())
        es_proj = float(en[~gg].sum() + et[~gg].sum())
        es = float(en[gg].sum() + et[gg].sum()) + es_proj + es_wall
        ep = self._ep(s)
        sample = {
            "ek_material": float(ek[~proj].sum()),
            "ek_projectile": float(ek[proj].sum()),
            "es": es,
            "es_wall": es_wall,
            "es_projectile": es_proj,
            "ep_gravity": ep,
        }
        sample["e_total"] = sample["ek_material"] + sample["ek_projectile"] + es + ep
        sample["e_input"] = self._e_input
        sample["e_projectile_release"] = self._e_proj_release
        sample["e_spring_source"] = spring
        sample["w_friction"] = self._e_input + sample["e_spring_source"] - sample["e_total"]
        self._track_friction(sample["w_friction"])
        sample["w_friction_drop"] = self._drop
        self._drop = 0.0  # the next row reports the frames after this one
        self.record(crowns, sample)

    def _track_friction(self, w_friction: float) -> None:
        """Largest decrease of the friction work between consecutive frames fed since the last
        row (0 if it never decreased): friction only dissipates, so any decrease is error."""
        if self._w_prev is not None:
            self._drop = max(self._drop, self._w_prev - w_friction)
        self._w_prev = w_friction

    def _spring(self, s: FrameState) -> float:
        """Cumulative tangential-spring source S up to this frame, J (0 at the first frame)."""
        pc, wc = spring_state(s)
        prev = self._spring_prev
        if prev is not None:
            if s.has_contacts:  # a frame without contact dump leaves the particle term open
                self._spring_source += spring_source_step(*prev[0], *pc)
            self._spring_source += spring_source_step(*prev[1], *wc)
        if s.has_contacts or prev is None:
            self._spring_prev = (pc, wc)
        else:
            self._spring_prev = (prev[0], wc)
        return self._spring_source

    def _conclude(self, results: Results) -> None:
        steps = np.asarray(self._steps, dtype=np.int64)
        ke = np.full(steps.size, np.nan)
        log_df = self.context.projectile_log
        if log_df is not None and len(log_df):
            lsteps = log_df["step"].to_numpy(np.int64)
            total = (log_df["ke_trans"] + log_df["ke_rot"]).to_numpy(float)
            idx = np.minimum(np.searchsorted(lsteps, steps), lsteps.size - 1)
            hit = lsteps[idx] == steps
            ke[hit] = total[idx[hit]]
        results.sample["ke_liggghts"] = ke
