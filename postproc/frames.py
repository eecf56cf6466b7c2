"""Typed frames: one dump frame of particles or contacts as numpy arrays, and step pairing.

:class:`ParticleFrame` rows are sorted by id; :class:`ContactFrame` rows keep dump order and
carry unordered int64 pair keys ``min(id1, id2) << 32 | max(id1, id2)`` (ids < 2**31), so a
contact is the same key whichever particle LIGGGHTS lists first. Frames are paired by step in
one place: :class:`postproc.run.DumpSource`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from postproc.io.contract import CONTACT_COLUMNS, PARTICLE_COLUMNS, PARTICLE_TYPE_PROJECTILE
from postproc.io.dump import DumpError, RawFrame

_ID_LIMIT = 1 << 31


def pair_keys(id1: np.ndarray, id2: np.ndarray) -> np.ndarray:
    """Unordered pair keys.

    Parameters
    ----------
    id1, id2 : numpy.ndarray
        Shape ``(n,)``, int64 particle ids (0 <= id < 2**31).

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)``, int64, ``min << 32 | max``.
    """
    id1 = np.asarray(id1, dtype=np.int64)
    id2 = np.asarray(id2, dtype=np.int64)
    if id1.size and (max(id1.max(), id2.max()) >= _ID_LIMIT or min(id1.min(), id2.min()) < 0):
        raise ValueError("particle ids must lie in [0, 2**31) to form pair keys")
    return (np.minimum(id1, id2) << 32) | np.maximum(id1, id2)


@dataclass
class ParticleFrame:
    """Particles of one frame, sorted by id. Arrays have shape ``(n,)``.

    Attributes
    ----------
    step : int
    id, type : int64 arrays
    radius : float64 array, m
    mass : float64 array, kg
    x, y : float64 arrays, m
    vx, vy : float64 arrays, m/s
    omegaz : float64 array, rad/s
    fwall_x, fwall_y : float64 arrays, N (sum of the wall forces on each particle)
    """

    step: int
    id: np.ndarray
    type: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    omegaz: np.ndarray
    fwall_x: np.ndarray
    fwall_y: np.ndarray

    @classmethod
    def from_raw(cls, raw: RawFrame) -> ParticleFrame:
        """Build from a parsed ``dump custom`` frame (columns of ``PARTICLE_COLUMNS``)."""
        order = np.argsort(raw.data[:, 0], kind="stable")
        data = raw.data[order]
        fields = {}
        for i, c in enumerate(PARTICLE_COLUMNS):
            col = data[:, i]
            fields[c.name] = col.astype(np.int64) if c.dtype == "int64" else np.ascontiguousarray(col)
        frame = cls(step=raw.step, **fields)
        if frame.id.size > 1 and np.any(np.diff(frame.id) == 0):
            raise DumpError(f"step {raw.step}: duplicate particle ids")
        return frame

    def __len__(self) -> int:
        return int(self.id.size)

    def copy(self) -> ParticleFrame:
        """A frame owning its arrays (a live frame's arrays may be views of LIGGGHTS memory)."""
        return ParticleFrame(self.step, *(np.array(getattr(self, c.name)) for c in PARTICLE_COLUMNS))

    def index_of(self, ids: np.ndarray) -> np.ndarray:
        """Row index of each id.

        Parameters
        ----------
        ids : numpy.ndarray
            Shape ``(m,)``, int64.

        Returns
        -------
        numpy.ndarray
            Shape ``(m,)``, int64 row indices; raises ``KeyError`` for an unknown id.
        """
        idx = np.searchsorted(self.id, ids)
        idx_c = np.minimum(idx, max(len(self) - 1, 0))
        if len(self) == 0 or np.any(self.id[idx_c] != ids):
            bad = ids[(len(self) == 0) | (self.id[idx_c] != ids)] if len(self) else ids
            raise KeyError(f"step {self.step}: contact ids {bad[:5].tolist()} not in the particle dump")
        return idx_c

    @property
    def is_projectile(self) -> np.ndarray:
        """Shape ``(n,)`` bool: type 2."""
        return self.type == PARTICLE_TYPE_PROJECTILE


@dataclass
class ContactFrame:
    """Contact rows of one ``dump local`` frame. Arrays have shape ``(m,)``.

    Attributes
    ----------
    step : int
    id1, id2 : int64 arrays
    fx, fy, fz : float64 arrays, N (force on particle id1)
    shear_x, shear_y, shear_z : float64 arrays, m (tangential history)
    delta : float64 array, m (overlap; <= 0: not touching)
    """

    step: int
    id1: np.ndarray
    id2: np.ndarray
    fx: np.ndarray
    fy: np.ndarray
    fz: np.ndarray
    shear_x: np.ndarray
    shear_y: np.ndarray
    shear_z: np.ndarray
    delta: np.ndarray

    @classmethod
    def from_raw(cls, raw: RawFrame) -> ContactFrame:
        """Build from a parsed ``dump local`` frame (columns of ``CONTACT_COLUMNS``)."""
        fields = {}
        for i, c in enumerate(CONTACT_COLUMNS):
            col = raw.data[:, i]
            fields[c.name] = col.astype(np.int64) if c.dtype == "int64" else np.ascontiguousarray(col)
        return cls(step=raw.step, **fields)

    @classmethod
    def empty(cls, step: int) -> ContactFrame:
        """A frame without rows."""
        return cls.from_raw(RawFrame(step, np.empty((0, len(CONTACT_COLUMNS)))))

    def __len__(self) -> int:
        return int(self.id1.size)

    def copy(self) -> ContactFrame:
        """A frame owning its arrays."""
        return ContactFrame(self.step, *(np.array(getattr(self, c.name)) for c in CONTACT_COLUMNS))

    @property
    def keys(self) -> np.ndarray:
        """Shape ``(m,)`` int64 unordered pair keys."""
        return pair_keys(self.id1, self.id2)

    def touching(self) -> ContactFrame:
        """The rows with ``delta > 0`` (actual contacts)."""
        mask = self.delta > 0.0
        if mask.all():  # a live frame lists touching pairs only: nothing to drop
            return self
        return ContactFrame(self.step, *(getattr(self, c.name)[mask] for c in CONTACT_COLUMNS))
