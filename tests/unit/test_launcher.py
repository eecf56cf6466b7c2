"""The LIGGGHTS launcher (postproc/liggghts.py): mpirun for more than one rank, or the cluster's
own launcher (``mpi``: the SLURM executor plugin's resource) for any number of ranks."""

from __future__ import annotations

import pytest

from postproc.liggghts import liggghts_argv, prefix_shell


def test_serial_and_mpirun_launchers_are_unchanged() -> None:
    assert prefix_shell(1) == "stdbuf -o0 -e0 liggghts -echo none -log none"
    assert prefix_shell(3) == "stdbuf -o0 -e0 mpirun --allow-run-as-root -np 3 liggghts -echo none -log none"


@pytest.mark.parametrize(("mpi", "ranks", "launcher"), [
    ("srun", 4, "srun -n 4"),
    ("srun", 1, "srun -n 1"),
    ("srun --mpi=pmix", 2, "srun --mpi=pmix -n 2"),
])
def test_a_cluster_launcher_replaces_mpirun(mpi: str, ranks: int, launcher: str) -> None:
    assert prefix_shell(ranks, mpi=mpi) == f"stdbuf -o0 -e0 {launcher} liggghts -echo none -log none"
    argv = liggghts_argv("decks/impact.lig", {"V": 20}, out="run", ranks=ranks, mpi=mpi, stdbuf=False)
    assert argv == launcher.split() + ["liggghts", "-echo", "none", "-log", "none", "-in", "decks/impact.lig",
                                       "-var", "OUT", "run", "-var", "V", "20"]


@pytest.mark.parametrize("mpi", ["", "  "])
def test_an_empty_launcher_is_refused(mpi: str) -> None:
    with pytest.raises(ValueError, match="mpi must name a launcher"):
        prefix_shell(2, mpi=mpi)
