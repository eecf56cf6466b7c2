"""The one builder of LIGGGHTS command lines: rules, tests, benchmarks and scripts all use it.

A deck is run from the project root (its ``include`` lines are relative to it) as::

    stdbuf -o0 -e0 [mpirun --allow-run-as-root -np N] liggghts -echo none -log none \
        -in DECK -var OUT DIR -var NAME VALUE ...

or, with an MPI launcher of the cluster (``mpi="srun"``: the SLURM executor plugin's ``mpi``
resource, workflows/profiles/slurm), ``stdbuf -o0 -e0 srun -n N liggghts ...``.

``stdbuf`` keeps LIGGGHTS's error text when MPI aborts (Open MPI kills the process before its
buffers are flushed); ``-log none`` stops LIGGGHTS from writing ``log.liggghts`` into the
current folder before the deck's own ``log ${OUT}/log.liggghts`` line takes over.
"""

from __future__ import annotations

import shlex
import shutil
from pathlib import Path
from typing import Any, Mapping

#: Executable names, looked up on PATH.
LIGGGHTS = "liggghts"
MPIRUN = "mpirun"


def format_value(value: Any) -> str:
    """A ``-var`` value as LIGGGHTS formulas read it.

    Booleans become 0/1; floats use 12 significant digits without a ``+`` in the exponent (in a
    LIGGGHTS formula ``1e+10`` would be read as ``1e`` plus 10).
    """
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return f"{value:.12g}".replace("e+", "e")
    return str(value)


def var_argv(variables: Mapping[str, Any]) -> list[str]:
    """``-var NAME VALUE`` arguments, in the mapping's order."""
    argv: list[str] = []
    for name, value in variables.items():
        argv += ["-var", str(name), format_value(value)]
    return argv


def var_args(variables: Mapping[str, Any]) -> str:
    """The same arguments as one shell-quoted string (for Snakemake ``params``)."""
    return shlex.join(var_argv(variables))


def liggghts_argv(deck: str | Path, variables: Mapping[str, Any] | None = None, *,
                  out: str | Path | None = None, ranks: int = 1, stdbuf: bool = True,
                  echo: str = "none", mpi: str | None = None) -> list[str]:
    """Argument vector of one LIGGGHTS run.

    Parameters
    ----------
    deck : str or Path
        Input deck, relative to the project root (the working directory of the run).
    variables : mapping, optional
        Deck variables (``-var``); ``OUT`` may be given here or as ``out``.
    out : str or Path, optional
        Output folder of the run (``-var OUT``), put first.
    ranks : int
        MPI ranks; ``mpirun`` is used only for more than one (unless ``mpi`` is given).
    stdbuf : bool
        Unbuffered stdout/stderr (``stdbuf -o0 -e0``), so an MPI abort keeps the error text.
    echo : str
        LIGGGHTS ``-echo`` mode.
    mpi : str, optional
        A launcher command of the cluster instead of ``mpirun`` (``srun``, ``srun --mpi=pmix``):
        always used, as ``MPI -n RANKS``, for any number of ranks.
    """
    if int(ranks) < 1:
        raise ValueError(f"ranks must be >= 1, got {ranks}")
    argv: list[str] = ["stdbuf", "-o0", "-e0"] if stdbuf else []
    if mpi is not None and not shlex.split(mpi):
        raise ValueError("mpi must name a launcher (such as srun), got an empty string")
    if mpi is not None:
        argv += shlex.split(mpi) + ["-n", str(int(ranks))]
    elif int(ranks) > 1:
        argv += [MPIRUN, "--allow-run-as-root", "-np", str(int(ranks))]
    argv += [LIGGGHTS, "-echo", echo, "-log", "none", "-in", str(deck)]
    if out is not None:
        argv += ["-var", "OUT", str(out)]
    argv += var_argv(variables or {})
    return argv


def prefix_shell(ranks: int = 1, mpi: str | None = None) -> str:
    """The launcher part alone (``stdbuf ... [mpirun ...|MPI -n RANKS] liggghts -echo none -log none``)."""
    return shlex.join(liggghts_argv("X", ranks=ranks, mpi=mpi)[:-2])


def missing_tools(ranks: int = 1) -> list[str]:
    """Executables a run needs that are not on PATH."""
    needed = ["stdbuf", LIGGGHTS] + ([MPIRUN] if int(ranks) > 1 else [])
    return [tool for tool in needed if shutil.which(tool) is None]


def deck_files(deck_dir: str | Path) -> list[Path]:
    """Every ``.lig`` file below a deck folder, sorted (what a run may include)."""
    return sorted(Path(deck_dir).rglob("*.lig"))
