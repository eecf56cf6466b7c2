"""Strong and weak force networks (Radjai et al.; Bourrier et al. 2010 sec. 2.3).

Per frame, mean_fn is the mean normal force over all grain-grain contacts of the whole sample
(projectile contacts excluded, counted in ``n_projectile_contacts``). A grain-grain contact is
strong if Fn > mean_fn, weak otherwise. Contacts belong to a crown by contact point.

Columns per crown: ``n_contacts``, ``n_strong``, ``n_weak`` (grain-grain), and the kinetic
energy of the strongly / weakly loaded grains (by centre) ``ek_strong_particles``,
``ek_weak_particles`` (J). Whole sample: the same plus ``mean_fn`` (N) and
``n_projectile_contacts``.
"""

from __future__ import annotations

import numpy as np

from postproc.analysis.base import AnalysisBase, column
from postproc.geometry import crown_sum
from postproc.state import FrameState


class Networks(AnalysisBase):
    """Contact counts of the strong and weak networks, KE of strongly/weakly loaded grains."""

    name = "networks"
    _counts = (
        column("n_contacts", "-", "grain-grain contacts (delta > 0), by contact point", "int64"),
        column("n_strong", "-", "of which strong (Fn > mean_fn of the whole sample)", "int64"),
        column("n_weak", "-", "of which weak (Fn <= mean_fn)", "int64"),
        column("ek_strong_particles", "J", "kinetic energy of the strongly loaded grains"),
        column("ek_weak_particles", "J", "kinetic energy of the weakly loaded grains"),
    )
    columns = {
        "crowns": _counts,
        "sample": (
            column("mean_fn", "N", "mean normal force of the grain-grain contacts"),
            *_counts,
            column("n_projectile_contacts", "-", "projectile-grain contacts", "int64"),
        ),
    }

    def _single_frame(self, s: FrameState):
        if not s.snapshot:
            return
        n = s.crowns.n
        gg = s.is_grain_grain
        strong = s.is_strong
        weak = gg & ~strong
        cc = s.contact_crown
        pc = s.particle_crown
        tr, rot = s.ek_parts
        ek = tr + rot
        sp = s.strongly_loaded
        wp = s.is_grain & ~sp
        crowns = {
            "n_contacts": crown_sum(cc[gg], None, n),
            "n_strong": crown_sum(cc[strong], None, n),
            "n_weak": crown_sum(cc[weak], None, n),
            "ek_strong_particles": crown_sum(pc[sp], ek[sp], n),
            "ek_weak_particles": crown_sum(pc[wp], ek[wp], n),
        }
        sample = {
            "mean_fn": s.mean_fn,
            "n_contacts": float(gg.sum()),
            "n_strong": float(strong.sum()),
            "n_weak": float(weak.sum()),
            "n_projectile_contacts": float((~gg).sum()),
            "ek_strong_particles": float(ek[sp].sum()),
            "ek_weak_particles": float(ek[wp].sum()),
        }
        self.record(crowns, sample)
