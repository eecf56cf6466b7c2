"""A tiny ensemble through Snakemake: two realisations (another sample and another impact point),
realisation 1 identical to the scene run alone, the ensemble's statistics those of the two
realisations' own tables."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import snakemake
from postproc.ensemble_plots import ENSEMBLE_FIGURES

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
from reproduction import CHECKS  # noqa: E402

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

TINY = """\
base: demo
description: "tiny ensemble test"
sample: {length_rm: 16, depth_rm: 8}
deposition: {t_min: 0.3, t_max: 3.0}
numerics: {t_end: 0.03, checkpoint_dt: 0.03}
analyses: [energies, coordination, networks, events, ke_peaks, projectile]
"""


def test_two_realisations_and_their_statistics(workflow_copy: Path) -> None:
    scenes = workflow_copy / "workflows" / "scenes"
    (scenes / "tiny.yaml").write_text(TINY)
    (scenes / "tiny-ens.yaml").write_text(
        "base: tiny\nensemble: {realisations: 2, vary: both, x_span_rm: 4.0}\n")
    done = snakemake(workflow_copy, "--cores", "2", "--config", "scenes=tiny,tiny-ens", timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    results = workflow_copy / "results"
    ens = results / "tiny-ens" / "ensemble"
    summary = json.loads((ens / "summary.json").read_text())
    assert summary["n_realisations"] == 2
    described = {r["realisation"]: r for r in summary["realisations"]}
    # realisation 2: another sample (seed 2: its own deposit) and the impact 1 Rm left of the middle
    assert described[1]["x_offset_rm"] == 0.0 and described[2]["x_offset_rm"] == -1.0
    assert described[1]["deposit"] != described[2]["deposit"]
    assert described[1]["seed_prime"] != described[2]["seed_prime"]
    # realisation 1 is the scene itself: same deposit, same deck arguments, the same tables
    alone = pd.read_parquet(results / "tiny" / "tables" / "sample.parquet")
    first = pd.read_parquet(results / "tiny-ens" / "realisations" / "r=001" / "tables" / "sample.parquet")
    pd.testing.assert_frame_equal(alone, first)
    # the ensemble's whole-sample mean and spread: realisation 2 (its own dt: its smallest grain
    # differs) interpolated onto realisation 1's times, where it covers them
    second = pd.read_parquet(results / "tiny-ens" / "realisations" / "r=002" / "tables" / "sample.parquet")
    assert not np.array_equal(first["time"].to_numpy(), second["time"].to_numpy()[: len(first)])
    stats = pd.read_parquet(ens / "sample.parquet")
    w = stats[stats["quantity"] == "w_friction"].sort_values("time")
    covered = w["time"].to_numpy() <= second["time"].max()
    t1 = first["time"].to_numpy()
    assert np.array_equal(w["time"].to_numpy(), t1) and list(w["step_first"]) == list(first["step"])
    pairs = np.stack([first["w_friction"].to_numpy(), np.interp(t1, second["time"], second["w_friction"])])[:, covered]
    np.testing.assert_allclose(w["mean"].to_numpy()[covered], pairs.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(w["std"].to_numpy()[covered], pairs.std(axis=0, ddof=1), rtol=1e-12, atol=1e-9)
    assert set(w["n"].to_numpy()[covered]) == {2} and set(w["n"].to_numpy()[~covered]) <= {1}
    assert w["mean"].iloc[-1] > 0  # friction worked
    front = summary["numbers"]["crowns.c1.ke_peak_time"]
    rows = pd.read_csv(ens / "realisations.csv")
    assert front["n"] == 2 and front["mean"] == pytest.approx(rows["crowns.c1.ke_peak_time"].mean(), rel=1e-12)
    for name in ENSEMBLE_FIGURES:
        assert (ens / "figures" / f"{name}.png").stat().st_size > 0
    # the paper's statements tried on each realisation: every row counts over the 2 of them
    report = (ens / "reproduction.md").read_text()
    rows = [line for line in report.splitlines() if line.startswith("| ") and "“" in line]
    assert len(rows) == len(CHECKS)
    assert all(any(f"| {k} of {m} |" in row for k in range(3) for m in range(3)) for row in rows)
    depth = summary["numbers"]["projectile.penetration"]
    assert depth["n"] == 2 and f"| projectile penetration [mm] | {1e3 * depth['mean']:.4g} +- " in report
    # a second call has nothing to do
    again = snakemake(workflow_copy, "--cores", "2", "--config", "scenes=tiny,tiny-ens", "-n")
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr
