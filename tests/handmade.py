"""Shared helpers and fixtures of the post-processor tests (tests/test_pp_*.py).

* :func:`write_dump` writes hand-built ``dump custom`` / ``dump local`` frames.
* :func:`two_sphere_run` runs a tiny two-sphere LIGGGHTS deck (written into a folder).
* ``small_impact`` (session fixture) runs a very small deposit (12 x 8 Rm, ~1 s) and two short
  impacts of it (frictional and frictionless), each followed by ``postproc provenance``.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import pytest

from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS

REPO = Path(__file__).resolve().parents[1]
LIGGGHTS = shutil.which("liggghts")
needs_liggghts = pytest.mark.skipif(LIGGGHTS is None, reason="liggghts binary not found")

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


TWO_SPHERE_DECK = """\
units           si
atom_style      granular
atom_modify     map array
boundary        f f f
newton          off
communicate     single vel yes
hard_particles  yes
region          domain block -0.1 0.1 -0.1 0.1 -0.05 0.05 units box
create_box      1 domain
neighbor        0.002 bin
neigh_modify    delay 0
fix m1 all property/global youngsModulus peratomtype {youngs}
fix m2 all property/global poissonsRatio peratomtype {nu}
fix m3 all property/global coefficientRestitution peratomtypepair 1 1.0
fix m4 all property/global coefficientFriction peratomtypepair 1 0.5
pair_style gran model hertz tangential history tangential_damping off
pair_coeff * *
timestep        {dt}
create_atoms    1 single -0.0092 0.0 0.0 units box
create_atoms    1 single 0.0092 0.0 0.0 units box
set atom 1 diameter 0.02 density 2650 vx 2.0 vy 0.0
set atom 2 diameter 0.016 density 2650 vx -2.0 vy 0.0
fix integ all nve/sphere
fix slab all setforce NULL NULL 0.0
variable fwall_x atom 0.0
variable fwall_y atom 0.0
compute contacts all pair/gran/local id force history delta
dump dc all local {every} contacts.dump c_contacts[1] c_contacts[2] c_contacts[4] &
     c_contacts[5] c_contacts[6] c_contacts[7] c_contacts[8] c_contacts[9] c_contacts[10]
dump_modify dc format "%.0f %.0f %.16g %.16g %.16g %.16g %.16g %.16g %.16g"
dump dp all custom {every} particles.dump id type radius mass x y vx vy omegaz v_fwall_x v_fwall_y
dump_modify dp format "%d %d %.16g %.16g %.16g %.16g %.16g %.16g %.16g %.16g %.16g"
run {steps}
"""


def two_sphere_run(folder: Path, dt: float, t_end: float = 1.2e-4, every: int = 5,
                   youngs: float = 1e11, nu: float = 0.25) -> Path:
    """Head-on collision of two spheres (r = 10 and 8 mm, 2 m/s each), no gravity, no walls.

    Dumps are written with 16 significant digits so that dump rounding is far below the
    integration error being tested.
    """
    folder.mkdir(parents=True, exist_ok=True)
    deck = folder / "two.lig"
    deck.write_text(TWO_SPHERE_DECK.format(youngs=youngs, nu=nu, dt=dt, every=every,
                                           steps=int(round(t_end / dt))))
    subprocess.run([LIGGGHTS, "-in", deck.name, "-echo", "none", "-log", "none"], cwd=folder,
                   check=True, capture_output=True, timeout=60)
    return folder


def _liggghts(args: list[str], timeout: float = 120) -> None:
    subprocess.run([LIGGGHTS, *args, "-echo", "none"], cwd=REPO, check=True,
                   capture_output=True, timeout=timeout)


def _provenance(run_dir: Path) -> None:
    subprocess.run([sys.executable, "-m", "postproc", "provenance", str(run_dir)], cwd=REPO,
                   check=True, capture_output=True, timeout=60)


@pytest.fixture(scope="session")
def small_impact(tmp_path_factory) -> dict[str, Path]:
    """A 12 x 8 Rm deposit and two 0.03 s impacts on it (``friction``, ``frictionless``)."""
    if LIGGGHTS is None:
        pytest.skip("liggghts binary not found")
    base = tmp_path_factory.mktemp("pp_small")
    dep = base / "deposit"
    _liggghts(["-in", "decks/deposit.lig", "-var", "L_RM", "12", "-var", "D_RM", "8",
               "-var", "T_MAX", "3", "-var", "OUT", str(dep)])
    runs = {}
    for name, extra in (("friction", []), ("frictionless", ["-var", "FRICTION", "0"])):
        out = base / name
        _liggghts(["-in", "decks/impact.lig", "-var", "DEPOSIT", str(dep / "deposit.restart"),
                   "-var", "L_RM", "12", "-var", "D_RM", "8", "-var", "OUT", str(out),
                   "-var", "T_END", "0.03", "-var", "DUMP_EVERY", "20", *extra])
        _provenance(out)
        runs[name] = out
    return runs
