"""Strong and weak force networks (Radjai et al.; Bourrier et al. 2010 sec. 2.3).

Per frame, mean_fn is the mean normal force over all grain-grain contacts of the whole sample
(projectile contacts excluded, counted in ``n_projectile_contacts``). A grain-grain contact is
strong if Fn exceeds the threshold of the scene key ``analysis.strong_threshold`` (default:
mean_fn; see :mod:`postproc.state`), weak otherwise; ``fn_threshold`` reports it (per crown;
for the sample, NaN with the ``crown`` threshold). Contacts belong to a crown by contact point.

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
        column("n_strong", "-", "of which strong (Fn > fn_threshold)", "int64"),
        column("n_weak", "-", "of which weak (Fn <= fn_threshold)", "int64"),
        column("ek_strong_particles", "J", "kinetic energy of the strongly loaded grains"),
        column("ek_weak_particles", "J", "kinetic energy of the weakly loaded grains"),
    )
    _threshold = column("fn_threshold", "N", "strong/weak threshold (analysis.strong_threshold: "
                                             "sample or release mean; crown: the crown's mean; "
                                             "sample table NaN for crown)")
    columns = {
        "crowns": (*_counts, _threshold),
        "sample": (
            column("mean_fn", "N", "mean normal force of the grain-grain contacts"),
            _threshold,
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
        mode = s.settings.strong_threshold
        level = {"sample": s.mean_fn, "crown": float("nan"),
                 "release": s.settings.release_mean_fn if s.settings.release_mean_fn is not None
                 else s.mean_fn}[mode]
        crowns["fn_threshold"] = (s.crown_mean_fn.copy() if mode == "crown"
                                  else np.full(n, level, dtype=float))
        sample = {
            "mean_fn": s.mean_fn,
            "fn_threshold": level,
            "n_contacts": float(gg.sum()),
            "n_strong": float(strong.sum()),
            "n_weak": float(weak.sum()),
            "n_projectile_contacts": float((~gg).sum()),
            "ek_strong_particles": float(ek[sp].sum()),
            "ek_weak_particles": float(ek[wp].sum()),
        }
        self.record(crowns, sample)
