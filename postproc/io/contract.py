"""The dump column contract: which column of each LIGGGHTS output is what.

This module is the single source of truth shared by the decks that write the files
(``decks/outputs/*.lig``) and the readers that parse them. ``tests/test_contract.py``
checks both the deck lines and the headers of real dumps against it.

All quantities are SI. The simulation is a quasi-2D slab (all centres at z = 0), so z, vz,
omega_x and omega_y are zero by construction and are not written.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Column:
    """One dump column.

    Attributes
    ----------
    header : str
        Name as LIGGGHTS writes it in the ``ITEM: ATOMS`` / ``ITEM: ENTRIES`` line.
    name : str
        Name used by the post-processor (frames and tables).
    unit : str
        SI unit.
    dtype : str
        ``"int64"`` or ``"float64"``.
    meaning : str
        One-line description.
    """

    header: str
    name: str
    unit: str
    dtype: str
    meaning: str


#: ``dump custom`` of outputs/particles.lig, one row per particle.
PARTICLE_COLUMNS: tuple[Column, ...] = (
    Column("id", "id", "-", "int64", "particle id"),
    Column("type", "type", "-", "int64", "atom type: 1 grain, 2 projectile"),
    Column("radius", "radius", "m", "float64", "radius"),
    Column("mass", "mass", "kg", "float64", "mass"),
    Column("x", "x", "m", "float64", "centre x"),
    Column("y", "y", "m", "float64", "centre y (up)"),
    Column("vx", "vx", "m/s", "float64", "velocity x"),
    Column("vy", "vy", "m/s", "float64", "velocity y"),
    Column("omegaz", "omegaz", "rad/s", "float64", "angular velocity about z"),
    Column("v_fwall_x", "fwall_x", "N", "float64", "sum of wall forces on the particle, x"),
    Column("v_fwall_y", "fwall_y", "N", "float64", "sum of wall forces on the particle, y"),
)

#: ``dump local`` of ``compute pair/gran/local id force history delta`` (outputs/contacts.lig),
#: one row per neighbour pair within the force cut-off; rows with delta <= 0 do not touch.
CONTACT_COLUMNS: tuple[Column, ...] = (
    Column("c_contacts[1]", "id1", "-", "int64", "id of the first particle"),
    Column("c_contacts[2]", "id2", "-", "int64", "id of the second particle"),
    Column("c_contacts[4]", "fx", "N", "float64", "contact force on the first particle, x"),
    Column("c_contacts[5]", "fy", "N", "float64", "contact force on the first particle, y"),
    Column("c_contacts[6]", "fz", "N", "float64", "contact force on the first particle, z"),
    Column("c_contacts[7]", "shear_x", "m", "float64", "tangential displacement history, x"),
    Column("c_contacts[8]", "shear_y", "m", "float64", "tangential displacement history, y"),
    Column("c_contacts[9]", "shear_z", "m", "float64", "tangential displacement history, z"),
    Column("c_contacts[10]", "delta", "m", "float64", "overlap r1 + r2 - |x1 - x2|"),
)

#: ``fix print`` of outputs/projectile.lig, one line per output step (from DUMP_EVERY on).
PROJECTILE_COLUMNS: tuple[Column, ...] = (
    Column("step", "step", "-", "int64", "time step (0 = release)"),
    Column("x", "x", "m", "float64", "projectile centre x"),
    Column("y", "y", "m", "float64", "projectile centre y"),
    Column("vx", "vx", "m/s", "float64", "projectile velocity x"),
    Column("vy", "vy", "m/s", "float64", "projectile velocity y"),
    Column("omega", "omega", "rad/s", "float64", "projectile angular velocity about z"),
    Column("fx", "fx", "N", "float64", "total force on the projectile, x (gravity included)"),
    Column("fy", "fy", "N", "float64", "total force on the projectile, y (gravity included)"),
    Column("ke_trans", "ke_trans", "J", "float64", "LIGGGHTS translational KE of all particles"),
    Column("ke_rot", "ke_rot", "J", "float64", "LIGGGHTS rotational KE of all particles"),
    Column("n_atoms", "n_atoms", "-", "int64", "number of particles"),
)

PARTICLE_TYPE_GRAIN = 1
PARTICLE_TYPE_PROJECTILE = 2


def headers(columns: tuple[Column, ...]) -> list[str]:
    """Return the header names, in dump order."""
    return [c.header for c in columns]


def names(columns: tuple[Column, ...]) -> list[str]:
    """Return the post-processor names, in dump order."""
    return [c.name for c in columns]
