"""The shared-memory ring of a two-process live run: raw steps from the LIGGGHTS process to the
analysis process."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from postproc.live.library import LiveError
from postproc.live.source import _C_NCOL, RawStep

#: Virtual size of the shared ring of the two-process live run; only the slots used are
#: touched (and so take memory).
RING_BYTES = 1 << 30
RING_SLOTS = 16
_HEADER = 8  # int64 per slot: step, n, m, final, has constants, has wall forces


class Ring:
    """Raw steps passed from the LIGGGHTS process to the analysis process in shared memory.

    ``slots`` slots, each a header and float64 blocks for ids, x, v, omega, wall forces, the
    per-atom constants (sent only after a re-ordering) and up to ``m_cap`` contact rows. The
    writer waits for a free slot, the reader for a filled one; a slot is given back when the
    reader asks for the next step, once the frame built on it has been analysed. Either side
    gives up when ``abort`` is set (the other process failed).
    """

    def __init__(self, buf: Any, n: int, m_cap: int, slots: int, free: Any, filled: Any,
                 abort: Any) -> None:
        self.n, self.m_cap, self.slots = n, m_cap, slots
        self.free, self.filled, self.abort = free, filled, abort
        floats = 16 * n + _C_NCOL * m_cap
        self.slot_bytes = 8 * (_HEADER + floats)
        self._slots = []
        for k in range(slots):
            base = k * self.slot_bytes
            head = np.frombuffer(buf, np.int64, _HEADER, base)
            data = np.frombuffer(buf, np.float64, floats, base + 8 * _HEADER)
            parts, at = {}, 0
            for name, size in (("ids", n), ("x", 3 * n), ("v", 3 * n), ("omega", 3 * n),
                               ("fwall", 3 * n), ("type", n), ("radius", n), ("mass", n),
                               ("contacts", _C_NCOL * m_cap)):
                parts[name] = data[at:at + size]
                at += size
            self._slots.append((head, parts))
        self.written = self.read = 0

    @staticmethod
    def slots_for(n: int, m_cap: int) -> int:
        slot = 8 * (_HEADER + 16 * n + _C_NCOL * m_cap)
        return max(2, min(RING_SLOTS, RING_BYTES // slot))

    def _wait(self, sem: Any) -> None:
        while not sem.acquire(timeout=1.0):
            if self.abort.value:
                raise LiveError("the other process of the live run stopped")

    def put(self, raw: RawStep) -> None:
        n, m = raw.ids.size, raw.contacts.shape[0]
        if n != self.n:
            raise LiveError(f"step {raw.step}: {n} atoms, the run started with {self.n} (lost atoms?)")
        if m > self.m_cap:
            raise LiveError(f"step {raw.step}: {m} contact rows, more than the ring's {self.m_cap}")
        self._wait(self.free)
        head, parts = self._slots[self.written % self.slots]
        head[:6] = (raw.step, n, m, raw.final, raw.constants is not None, raw.fwall is not None)
        parts["ids"][:] = raw.ids
        parts["x"][:] = raw.x.reshape(-1)
        parts["v"][:] = raw.v.reshape(-1)
        parts["omega"][:] = raw.omega.reshape(-1)
        if raw.fwall is not None:
            parts["fwall"][:] = raw.fwall.reshape(-1)
        if raw.constants is not None:
            for name, values in zip(("type", "radius", "mass"), raw.constants):
                parts[name][:] = values
        parts["contacts"][:_C_NCOL * m] = raw.contacts.reshape(-1)
        self.filled.release()
        self.written += 1

    def steps(self) -> Iterator[RawStep]:
        """The steps written, in order; each slot is free again once the next one is asked for."""
        while True:
            self._wait(self.filled)
            head, parts = self._slots[self.read % self.slots]
            step, n, m, final, has_constants, has_fwall = (int(v) for v in head[:6])
            constants = ((parts["type"].astype(np.int32), parts["radius"], parts["mass"])
                         if has_constants else None)
            raw = RawStep(step, parts["ids"].astype(np.int32), parts["x"].reshape(n, 3),
                          parts["v"].reshape(n, 3), parts["omega"].reshape(n, 3),
                          parts["fwall"].reshape(n, 3) if has_fwall else None,
                          parts["contacts"][:_C_NCOL * m].reshape(m, _C_NCOL), constants,
                          bool(final))
            yield raw
            self.free.release()
            self.read += 1
            if raw.final:
                return


