"""Projectile trajectory, kinetic energy and contact force.

From the dumps (one row per particle-dump frame): centre ``x, y`` (m), ``vx, vy`` (m/s),
``omega`` (rad/s), ``ek`` = 1/2 m v^2 + 1/5 m r^2 w^2 (J), ``n_contacts`` (projectile-grain
contacts with delta > 0 plus wall contacts), ``fx, fy`` = total *contact* force on the
projectile (grains + walls, N; gravity excluded), ``y_low`` = y - r (lowest point, m).

Table ``first_contact`` (one row, none if the projectile never touches a grain): the first
grain the projectile touches, at the first frame fed with a projectile-grain contact (every
step in a live run; the largest Fn if several): its id, the offset of its centre from the
projectile's, ``dx = x_g - x_p``, ``dy = y_g - y_p``, and ``offset_deg`` = atan2(|dx|, -dy),
the angle between the line of centres and the downward vertical (0: the grain is right under
the projectile, a head-on normal impact).

A run without particle dump (projectile-only outputs) gets the same table from projectile.txt:
fx, fy there include gravity, so m g is added back to fy when GRAVITY == 1 to keep the
contact-force meaning; n_contacts is then unknown (-1).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import pandas as pd

from postproc.analysis.base import AnalysisBase, Results, column
from postproc.material import gravity_of, kinetic_energy
from postproc.state import FrameState


class Projectile(AnalysisBase):
    """Projectile table from the dumps (or from projectile.txt when no dump is written)."""

    name = "projectile"
    # without dumps, `postproc analyse` builds the same table from projectile.txt, which the
    # impact deck always writes: this analysis switches no dump on
    needs = frozenset()
    columns = {"projectile": (
        column("x", "m", "centre x"),
        column("y", "m", "centre y"),
        column("vx", "m/s", "velocity x"),
        column("vy", "m/s", "velocity y"),
        column("omega", "rad/s", "angular velocity about z"),
        column("ek", "J", "kinetic energy 1/2 m v^2 + 1/5 m r^2 omega^2"),
        column("n_contacts", "-", "contacts with grains and walls (-1: unknown, projectile.txt "
                                  "only)", "int64"),
        column("fx", "N", "total contact force x (gravity excluded)"),
        column("fy", "N", "total contact force y (gravity excluded)"),
        column("y_low", "m", "lowest point y - r"),
    ), "first_contact": (
        column("step", "-", "time step of the first projectile-grain contact", "int64"),
        column("time", "s", "its time"),
        column("grain_id", "-", "id of the first grain touched", "int64"),
        column("dx", "m", "x of that grain's centre - x of the projectile's"),
        column("dy", "m", "y of that grain's centre - y of the projectile's"),
        column("offset_deg", "deg", "angle of the line of centres from the downward vertical"),
    )}

    def _prepare(self, context) -> None:
        self._rows: list[tuple] = []
        self._first: tuple | None = None

    def _find_first(self, s: FrameState) -> None:
        p, c = s.p, s.c
        if not len(c):
            return
        i, j = s.rows
        proj = p.is_projectile
        pg = proj[i] ^ proj[j]
        if not pg.any():
            return
        k = np.flatnonzero(pg)[int(np.argmax(s.fn[pg]))]
        g, r = (j[k], i[k]) if proj[i[k]] else (i[k], j[k])
        dx, dy = float(p.x[g] - p.x[r]), float(p.y[g] - p.y[r])
        self._first = (int(s.step), int(p.id[g]), dx, dy,
                       float(np.degrees(np.arctan2(abs(dx), -dy))))

    def _single_frame(self, s: FrameState):
        if self._first is None:
            self._find_first(s)
        if not s.snapshot:
            return
        p = s.p
        rows = np.flatnonzero(p.is_projectile)
        if rows.size != 1:
            raise ValueError(f"step {s.step}: expected one projectile (type 2), found {rows.size}")
        r = int(rows[0])
        pid = p.id[r]
        c = s.c
        as1 = c.id1 == pid
        as2 = c.id2 == pid
        fx = float(c.fx[as1].sum() - c.fx[as2].sum() + p.fwall_x[r])
        fy = float(c.fy[as1].sum() - c.fy[as2].sum() + p.fwall_y[r])
        n_wall = int((s.wall.row == r).sum())
        tr, rot = kinetic_energy(p.mass[r], p.radius[r], p.vx[r], p.vy[r], p.omegaz[r])
        self._rows.append((s.step, p.x[r], p.y[r], p.vx[r], p.vy[r], p.omegaz[r],
                           float(tr + rot), int(as1.sum() + as2.sum()) + n_wall, fx, fy,
                           p.y[r] - p.radius[r]))

    def _conclude(self, results: Results) -> None:
        cols = ["step"] + [c.name for c in self.columns["projectile"]]
        df = pd.DataFrame(self._rows, columns=cols)
        df.insert(1, "time", df["step"].to_numpy(float) * self.context.dt)
        df["step"] = df["step"].astype(np.int64)
        df["n_contacts"] = df["n_contacts"].astype(np.int64)
        results.projectile = df
        first = [self._first] if self._first is not None else []
        fc = pd.DataFrame(first, columns=["step", "grain_id", "dx", "dy", "offset_deg"])
        fc.insert(1, "time", fc["step"].to_numpy(float) * self.context.dt)
        results.first_contact = fc.astype({"step": np.int64, "grain_id": np.int64,
                                           "time": float, "dx": float, "dy": float,
                                           "offset_deg": float})


def _with_release_row(log_df: pd.DataFrame, params: Mapping[str, Any], m: float, g: float
                      ) -> pd.DataFrame:
    """Prepend step 0, which fix print does not write, from the deck's recorded release state."""
    if "p_vy0" not in params or (len(log_df) and int(log_df["step"].iloc[0]) == 0):
        return log_df
    row = {"step": 0, "x": params["p_x0"], "y": params["p_y0"], "vx": params["p_vx0"],
           "vy": params["p_vy0"], "omega": params.get("SPIN", 0.0), "fx": 0.0, "fy": -m * g}
    return pd.concat([pd.DataFrame([row]), log_df], ignore_index=True)


def projectile_table_from_log(log_df: pd.DataFrame, params: Mapping[str, Any], dt: float
                              ) -> pd.DataFrame:
    """Projectile table from projectile.txt alone (no particle dump).

    Parameters
    ----------
    log_df : pandas.DataFrame
        projectile.txt columns (PROJECTILE_COLUMNS names).
    params : mapping
        run.json params (RHO, RM, RP_RM, GRAVITY, G_ACC).
    dt : float
        Time step, s.
    """
    r = float(params.get("RP_RM", 1.0)) * float(params["RM"])
    m = float(params["RHO"]) * 4.0 / 3.0 * np.pi * r ** 3
    g = gravity_of(params)
    log_df = _with_release_row(log_df, params, m, g)
    vx, vy, om = (log_df[k].to_numpy(float) for k in ("vx", "vy", "omega"))
    tr, rot = kinetic_energy(m, r, vx, vy, om)
    df = pd.DataFrame({
        "step": log_df["step"].to_numpy(np.int64),
        "time": log_df["step"].to_numpy(float) * dt,
        "x": log_df["x"].to_numpy(float), "y": log_df["y"].to_numpy(float),
        "vx": vx, "vy": vy, "omega": om, "ek": tr + rot,
        "n_contacts": np.full(len(log_df), -1, dtype=np.int64),
        "fx": log_df["fx"].to_numpy(float), "fy": log_df["fy"].to_numpy(float) + m * g,
    })
    df["y_low"] = df["y"] - r
    return df
