"""Hand-made inputs of the unit tests (no LIGGGHTS).

* :func:`frame_text` / :func:`write_dump` write hand-built ``dump custom`` / ``dump local`` frames;
* :func:`particles` / :func:`contacts` build :class:`ParticleFrame` / :class:`ContactFrame`
  directly, :func:`run` runs analyses on them; :data:`FRAMES` and :data:`CROWNS` are five grains
  on the x axis in three frames, with hand-worked answers in the tests that use them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from postproc.analysis.base import Runner
from postproc.frames import ContactFrame, ParticleFrame
from postproc.geometry import Crowns, ImpactPoint
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.material import Material
from postproc.run import Run
from postproc.walls import Walls

PARTICLE_HEADER = " ".join(c.header for c in PARTICLE_COLUMNS)
CONTACT_HEADER = " ".join(c.header for c in CONTACT_COLUMNS)


def _fmt(row: Sequence[float]) -> str:
    return " ".join(repr(float(v)) if not float(v).is_integer() else str(int(v)) for v in row)


def frame_text(step: int, rows: Iterable[Sequence[float]], kind: str = "atoms",
               header: str | None = None, count: int | None = None) -> str:
    """Text of one dump frame (kind 'atoms' for dump custom, 'entries' for dump local)."""
    rows = list(rows)
    word, cols = ("ATOMS", PARTICLE_HEADER) if kind == "atoms" else ("ENTRIES", CONTACT_HEADER)
    lines = ["ITEM: TIMESTEP", str(step), f"ITEM: NUMBER OF {word}",
             str(len(rows) if count is None else count), "ITEM: BOX BOUNDS ff ff ff",
             "-10 10", "-10 10", "-1 1", f"ITEM: {word} {header or cols} "]
    lines += [_fmt(r) + " " for r in rows]
    return "\n".join(lines) + "\n"


def write_dump(path: Path, frames: Iterable[tuple[int, list]], kind: str = "atoms") -> Path:
    """Write frames ``(step, rows)`` to ``path``."""
    path.write_text("".join(frame_text(s, rows, kind) for s, rows in frames))
    return path


# ------------------------------------------------------------------ frames built directly
MAT = Material(youngs=1e11, poisson=0.25)


def particles(step, xs, ys=None, radius=0.5, mass=1.0, vx=None, omegaz=None, types=None,
              fwall=None):
    n = len(xs)
    ys = np.zeros(n) if ys is None else np.asarray(ys, float)
    z = np.zeros(n)
    fw = (z, z) if fwall is None else (np.asarray(fwall[0], float), np.asarray(fwall[1], float))
    return ParticleFrame(step, np.arange(1, n + 1, dtype=np.int64),
                         np.ones(n, np.int64) if types is None else np.asarray(types, np.int64),
                         np.full(n, radius), np.full(n, mass), np.asarray(xs, float), ys,
                         z.copy() if vx is None else np.asarray(vx, float), z.copy(),
                         z.copy() if omegaz is None else np.asarray(omegaz, float), *fw)


def contacts(step, rows):
    """rows: (id1, id2, fx, fy, delta)."""
    a = np.asarray(rows, float).reshape(-1, 5)
    z = np.zeros(len(a))
    return ContactFrame(step, a[:, 0].astype(np.int64), a[:, 1].astype(np.int64), a[:, 2],
                        a[:, 3], z, z, z, z, a[:, 4])


def run(frames, crowns, analyses, impact_step=0, g=0.0):
    """One Runner pass of ``analyses`` over hand-made frames (dt = 1 s)."""
    params = {"GRAVITY": 1, "G_ACC": g} if g else {}
    ctx = Run.from_frames(frames, params, 1.0, crowns=crowns, impact_step=impact_step,
                          material=MAT, walls=Walls.none())
    return Runner(analyses).run(ctx.frames(), ctx)


# Five grains on the x axis, r = 0.625, centres 0.5 .. 4.5 (+ shift), so delta = 0.25 and
# every contact point x1 + (r - delta/2) n is the midpoint: x = 1, 2, 3, 4 (+ shift), exactly on
# the crown edges k w (w = 1): a point at d = k w belongs to crown k, whatever the id order.
CROWNS = Crowns(ImpactPoint(0.0, 0.0, 0, "test"), 1.0, 6)
X = np.array([0.5, 1.5, 2.5, 3.5, 4.5])
# A: (1,2) Fn 10, (2,3) 2, (3,4) 3 -> mean 5, strong (1,2)
# B: (2,1) listed reversed Fn 1, (2,3) 9, (4,5) 2 -> mean 4, strong (2,3); (3,4) opened,
#    (4,5) created, (1,2) strong->weak, (2,3) weak->strong
# C (all grains shifted by +1): (1,2) 6, (4,5) 2 -> mean 4, strong (1,2): (2,3) opened,
#    (1,2) weak->strong (crown at C: contact point 2.0 -> crown 2)
FRAMES = [
    (particles(0, X, radius=0.625), contacts(0, [(1, 2, -10, 0, 0.25), (2, 3, 2, 0, 0.25), (3, 4, -3, 0, 0.25)])),
    (particles(1, X, radius=0.625), contacts(1, [(2, 1, 1, 0, 0.25), (2, 3, -9, 0, 0.25), (4, 5, 2, 0, 0.25)])),
    (particles(2, X + 1.0, radius=0.625), contacts(2, [(1, 2, 6, 0, 0.25), (4, 5, -2, 0, 0.25)])),
]


def bits(a: np.ndarray) -> np.ndarray:
    """The float64 values' bit patterns (int64): equal bits, equal numbers, NaN included."""
    return np.ascontiguousarray(a).view(np.int64)


def assert_parsers_agree(path: Path, columns) -> None:
    """The compiled and the pandas parsers give the same frames of ``path``, bit for bit."""
    from postproc.io.dump import DumpReader

    def frames(parser):
        reader = DumpReader(path, columns, parser=parser)
        return [reader.read(k) for k in range(len(reader))]

    fast, slow = frames("fast"), frames("pandas")
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow):
        assert a.step == b.step and a.data.shape == b.data.shape
        np.testing.assert_array_equal(bits(a.data), bits(b.data))
