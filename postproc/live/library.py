"""ctypes binding of LIGGGHTS's C library interface (``libliggghts.so.3``, LAMMPS style).

Only what the live mode needs: open, run input lines and files, read the current step, the
per-atom vectors and arrays, fix per-atom arrays, global scalars of computes, a compute's local
array and equal-style variables, all as numpy views of LIGGGHTS's memory where possible.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any, Sequence

import numpy as np

LIBRARY = "libliggghts.so.3"


class LiveError(RuntimeError):
    """LIGGGHTS failed inside a live run (the message carries its ERROR line)."""


class Liggghts:
    """A LIGGGHTS instance in this process (ctypes binding of its C library interface).

    Parameters
    ----------
    args : sequence of str
        Command-line arguments (``-echo none -log none -screen none -var NAME VALUE ...``).
    library : str
        Shared library to load.
    """

    def __init__(self, args: Sequence[str], library: str = LIBRARY) -> None:
        lib = ctypes.CDLL(library)
        vp, cp = ctypes.c_void_p, ctypes.c_char_p
        lib.lammps_open_no_mpi.argtypes = [ctypes.c_int, ctypes.POINTER(cp), ctypes.POINTER(vp)]
        lib.lammps_close.argtypes = [vp]
        lib.lammps_file.argtypes = [vp, cp]
        lib.lammps_command.argtypes = [vp, cp]
        lib.lammps_command.restype = cp
        for name in ("lammps_extract_global", "lammps_extract_atom"):
            getattr(lib, name).argtypes = [vp, cp]
            getattr(lib, name).restype = vp
        lib.lammps_extract_compute.argtypes = [vp, cp, ctypes.c_int, ctypes.c_int]
        lib.lammps_extract_compute.restype = vp
        lib.lammps_extract_fix.argtypes = [vp, cp, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int]
        lib.lammps_extract_fix.restype = vp
        lib.lammps_extract_variable.argtypes = [vp, cp, cp]
        lib.lammps_extract_variable.restype = vp
        lib.lammps_get_natoms.argtypes = [vp]
        self._lib = lib
        self._libc = ctypes.CDLL(None)
        self._views: dict[tuple, np.ndarray] = {}  # (kind, address, shape) -> numpy view
        argv = [b"liggghts", *(str(a).encode() for a in args)]
        self._argv = (cp * len(argv))(*argv)  # kept alive: LIGGGHTS keeps pointers into it
        self._ptr = vp()
        lib.lammps_open_no_mpi(len(argv), self._argv, ctypes.byref(self._ptr))

    # ------------------------------------------------------------ input
    def file(self, path: str | Path) -> None:
        """Run an input file (``include`` paths are relative to the working directory)."""
        self._lib.lammps_file(self._ptr, str(path).encode())

    def command(self, line: str) -> None:
        """Run one input line."""
        self._lib.lammps_command(self._ptr, line.encode())

    def close(self) -> None:
        if self._ptr:
            self._lib.lammps_close(self._ptr)
            self._ptr = ctypes.c_void_p()

    # ------------------------------------------------------------ extraction
    def _global(self, name: str, ctype: type) -> Any:
        return ctypes.cast(self._lib.lammps_extract_global(self._ptr, name.encode()),
                           ctypes.POINTER(ctype))[0]

    @property
    def step(self) -> int:
        """Current time step (bigint: int64)."""
        return int(self._global("ntimestep", ctypes.c_int64))

    @property
    def nlocal(self) -> int:
        return int(self._global("nlocal", ctypes.c_int))

    @property
    def dt(self) -> float:
        return float(self._global("dt", ctypes.c_double))

    def _view(self, address: int, shape: tuple[int, ...], dtype: type) -> np.ndarray:
        """A numpy view of LIGGGHTS memory, made once per (address, shape): LIGGGHTS moves an
        array only when it grows it, and building a view costs more than reading it."""
        key = (address, shape, dtype)
        view = self._views.get(key)
        if view is None:
            count = int(np.prod(shape))
            buf = (ctypes.c_char * (count * np.dtype(dtype).itemsize)).from_address(address)
            view = np.frombuffer(buf, dtype=dtype, count=count).reshape(shape)
            if len(self._views) > 256:
                self._views.clear()
            self._views[key] = view
        return view

    def atom_vector(self, name: str, n: int, dtype: type = np.float64) -> np.ndarray:
        """Per-atom vector (``id``, ``type``: int32; ``radius``, ``rmass``: float64), a view, shape (n,)."""
        ptr = self._lib.lammps_extract_atom(self._ptr, name.encode())
        if not ptr:
            raise LiveError(f"LIGGGHTS has no per-atom vector '{name}'")
        return self._view(ptr, (n,), dtype)

    def _rows_view(self, ptr: int, n: int, cols: int) -> np.ndarray:
        first = ctypes.c_void_p.from_address(ptr).value  # double** -> its contiguous block
        return self._view(first, (n, cols), np.float64)

    def atom_array(self, name: str, n: int, cols: int = 3) -> np.ndarray:
        """Per-atom array (``x``, ``v``, ``omega``), a view of its contiguous block, shape (n, cols)."""
        ptr = self._lib.lammps_extract_atom(self._ptr, name.encode())
        if not ptr:
            raise LiveError(f"LIGGGHTS has no per-atom array '{name}'")
        return self._rows_view(ptr, n, cols)

    def fix_atom_array(self, fix: str, n: int, cols: int = 3) -> np.ndarray | None:
        """Per-atom array of a fix, a view (None if the fix does not exist)."""
        ptr = self._lib.lammps_extract_fix(self._ptr, fix.encode(), 1, 2, 0, 0)
        if not ptr or n == 0:
            return None
        return self._rows_view(ptr, n, cols)

    def compute_scalar(self, name: str) -> float:
        ptr = self._lib.lammps_extract_compute(self._ptr, name.encode(), 0, 0)
        if not ptr:
            raise LiveError(f"LIGGGHTS has no global compute '{name}'")
        return float(ctypes.cast(ptr, ctypes.POINTER(ctypes.c_double))[0])

    def compute_local_array(self, name: str, rows: int, cols: int) -> np.ndarray:
        """Local array of a compute (made current by the library), a view, shape (rows, cols)."""
        ptr = self._lib.lammps_extract_compute(self._ptr, name.encode(), 2, 2)
        if rows == 0:
            return np.empty((0, cols))
        if not ptr:
            raise LiveError(f"LIGGGHTS has no local compute '{name}'")
        return self._rows_view(ptr, rows, cols)

    def variable(self, name: str) -> float:
        """Value of an equal-style variable."""
        ptr = self._lib.lammps_extract_variable(self._ptr, name.encode(), None)
        if not ptr:
            raise LiveError(f"LIGGGHTS has no equal-style variable '{name}'")
        value = float(ctypes.cast(ptr, ctypes.POINTER(ctypes.c_double))[0])
        self._libc.free(ctypes.c_void_p(ptr))  # library.cpp mallocs the value
        return value


