"""Kinetic, strain and gravitational energies, and the energy budget.

Per crown (particles by centre, contacts by contact point):

* ``ek_trans`` = sum 1/2 m v^2, ``ek_rot`` = sum 1/2 I w^2 with I = 2/5 m r^2, ``ek`` = sum (J).
* ``es_normal`` = sum (2/5) Fn delta (exact integral of the Hertz force),
  ``es_tangential`` = sum Ft^2 / (2 kt), kt = 8 G* sqrt(R* delta), over grain-grain and
  grain-wall contacts (see :mod:`postproc.material`, :mod:`postproc.walls`); ``es`` = sum.
* ``es_projectile``: strain energy of the projectile-grain contacts whose contact point is in
  the crown (kept apart because the projectile is in no crown).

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
* ``w_friction`` = e_input - e_total: the energy dissipated by friction (the only dissipation
  of the impact decks). It is >= 0 up to integration error; a frictionless run gives an
  independent closure check (``w_friction`` ~ 0), see :mod:`postproc.summary`.
* ``ke_liggghts``: ke_trans + ke_rot of projectile.txt at the same step (LIGGGHTS's own total
  over all particles; NaN where absent, e.g. step 0), a cross-check of
  ek_material + ek_projectile.
"""

from __future__ import annotations

import numpy as np

from postproc.analysis.base import AnalysisBase, Results, RunContext
from postproc.geometry import crown_sum
from postproc.state import FrameState


def strain_energy_total(state: FrameState) -> float:
    """All contact strain energy of a frame (particle contacts + walls), J."""
    en, et = state.contact_energy
    return float(en.sum() + et.sum() + state.wall.es_normal.sum() + state.wall.es_tangential.sum())


def kinetic_energy_total(state: FrameState) -> float:
    """Kinetic energy of all particles of a frame, J."""
    tr, rot = state.ek_parts
    return float(tr.sum() + rot.sum())


class Energies(AnalysisBase):
    """Energies per crown and the whole-sample energy budget."""

    name = "energies"

    def _prepare(self, context: RunContext) -> None:
        rel = context.release
        self._steps: list[int] = []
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
            import logging
            logging.getLogger(__name__).warning("no step-0 frame: energy input taken at step %d",
                                                rel.step)

    def _single_frame(self, s: FrameState):
        self._steps.append(s.step)
        n = s.crowns.n
        tr, rot = s.ek_parts
        pc = s.particle_crown
        en, et = s.contact_energy
        gg = s.is_grain_grain
        cc = s.contact_crown
        w = s.wall
        wc = s.wall_crown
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

        proj = s.p.is_projectile
        ek = tr + rot
        es_wall = float(w.es_normal.sum() + w.es_tangential.sum())
        es_proj = float(en[~gg].sum() + et[~gg].sum())
        es = float(en[gg].sum() + et[gg].sum()) + es_proj + es_wall
        if s.p.id.size == self._ids0.size and np.array_equal(s.p.id, self._ids0):
            # same particles as at release (the usual case): no id matching needed
            ep = self.context.g * float((s.p.mass * s.p.y).sum() - self._my0_sum)
        else:
            idx = np.searchsorted(self._ids0, s.p.id)
            idx = np.minimum(idx, self._ids0.size - 1)
            known = self._ids0[idx] == s.p.id
            ep = self.context.g * float((s.p.mass[known] * s.p.y[known]).sum()
                                        - self._my0[idx[known]].sum())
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
        sample["w_friction"] = self._e_input - sample["e_total"]
        return crowns, sample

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
