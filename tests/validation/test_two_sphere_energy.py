"""Two spheres in a tiny LIGGGHTS deck (written into tmp_path): the Hertz strain energy from the
dumped force equals the one from the dumped overlap, and velocity Verlet conserves energy to
second order in dt."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import run_deck
from postproc.geometry import Crowns, ImpactPoint
from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS
from postproc.io.dump import DumpReader
from postproc.material import Material
from postproc.run import DumpSource
from postproc.state import FrameState
from postproc.walls import Walls

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

MAT = Material(youngs=1e11, poisson=0.25)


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
dump dc all local {every} ${{OUT}}/contacts.dump c_contacts[1] c_contacts[2] c_contacts[4] &
     c_contacts[5] c_contacts[6] c_contacts[7] c_contacts[8] c_contacts[9] c_contacts[10]
dump_modify dc format "%.0f %.0f %.16g %.16g %.16g %.16g %.16g %.16g %.16g"
dump dp all custom {every} ${{OUT}}/particles.dump id type radius mass x y vx vy omegaz v_fwall_x v_fwall_y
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
    run_deck(deck, folder, timeout=60)
    return folder


def _two_sphere_energies(folder):
    pr = DumpReader(folder / "particles.dump", PARTICLE_COLUMNS)
    cr = DumpReader(folder / "contacts.dump", CONTACT_COLUMNS)
    crowns = Crowns(ImpactPoint(0.0, 0.0, None, "test"), 1.0, 1)
    total, es, hertz = [], [], []
    for p, c in DumpSource(pr, cr).pairs():
        s = FrameState(p, c, crowns, MAT, Walls.none())
        tr, rot = s.ek_parts
        en, et = s.contact_energy
        total.append(tr.sum() + rot.sum() + en.sum() + et.sum())
        if len(s.c):
            es.append(en.sum())
            hertz.append(MAT.hertz_energy(s.geometry["r_star"], s.c.delta).sum())
    return np.asarray(total), np.asarray(es), np.asarray(hertz)


def test_two_sphere_hertz_energy_and_conservation(tmp_path):
    # contact time t_c = 2.0e-5 s for these spheres; dt = 4e-8 s and 2e-8 s resolve it with
    # N = 500 and 1000 steps
    dev = {}
    for dt in (4e-8, 2e-8):
        total, es, hertz = _two_sphere_energies(two_sphere_run(tmp_path / f"dt{dt}", dt))
        assert es.size > 50  # the collision is resolved by many frames
        assert es.max() > 0.5 * total[0]  # half of the KE is stored at maximum overlap
        # (2/5) Fn delta from the dumped force equals (8/15) Y* sqrt(R*) delta^(5/2) from the
        # dumped overlap: dumps carry 16 digits, so only double rounding remains
        np.testing.assert_allclose(es, hertz, rtol=1e-12)
        dev[dt] = np.abs(total - total[0]).max() / total[0]
    # velocity Verlet: energy error O((dt/t_c)^2) with an O(1) constant: 1/N^2 = 4e-6, 1e-6
    assert dev[4e-8] < 4e-6 and dev[2e-8] < 1e-6
    # ... and second order: halving dt divides it by 4 (3.5-4.5 allows the O(dt^4) remainder)
    assert 3.5 < dev[4e-8] / dev[2e-8] < 4.5
