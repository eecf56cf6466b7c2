"""The accuracy-cost study through Snakemake, in a temporary copy of the workflow: the planned
jobs, a bad study config, and the real tiny study end to end."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from conftest import snakemake
from postproc.scene import read_yaml

pytestmark = pytest.mark.slow

#: the tiny study's config, relative to the workflow copy (the working directory)
TINY = "workflows/config/accuracy-tiny.yaml"


def test_dry_run_lists_the_tiny_study_jobs(workflow_copy: Path) -> None:
    proc = snakemake(workflow_copy, "-n", "--forceall", "--cores", "2", "accuracy", "--configfile", TINY)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    table = out[out.index("Job stats"):]
    counts = {line.split()[0]: int(line.split()[1]) for line in table.splitlines()[2:14]
              if len(line.split()) == 2 and line.split()[1].isdigit()}
    # 4 settings in the files mode on 2 seeds (seed 1 timed by accuracy_impact/_analyse, seed 2
    # once by the *_once rules), a deposit per G and seed; the dump family runs live (two runs of
    # its own), on seed 1 only; the others share the defaults' runs
    assert counts == {"accuracy_deposit": 4, "accuracy_impact": 4, "accuracy_analyse": 4,
                      "accuracy_impact_once": 4, "accuracy_analyse_once": 4,
                      "accuracy_live": 2, "accuracy_manifest": 1, "accuracy_report": 1,
                      "accuracy": 1, "total": 25}
    for key in ("dt0.05_dump200_g1_40x20", "dt0.1_dump32_g0.1_40x20", "dt0.1_dump100_g1_30x15",
                "dt0.1_dump100_g1_40x20"):
        for seed in ("r=001", "r=002"):
            assert f"results/accuracy-tiny/runs/{key}/{seed}/tables/summary.json" in out
    for key in ("dt0.1_dump50_g1_40x20_live", "dt0.1_dump100_g1_40x20_live"):
        assert f"results/accuracy-tiny/runs/{key}/r=001/tables/summary.json" in out
        assert f"results/accuracy-tiny/runs/{key}/r=002" not in out
    for dep in ("g1/r=001", "g1/r=002", "g0.1/r=001", "g0.1/r=002"):
        assert f"results/accuracy-tiny/deposits/{dep}/deposit.restart" in out


def test_bad_study_config_stops_the_workflow_with_one_line(tmp_path: Path, workflow_copy: Path) -> None:
    cfg = tmp_path / "bad.yaml"
    config = read_yaml(workflow_copy / TINY)
    config["accuracy"]["families"]["dt_fraction"] = [0.1, 0.9]
    cfg.write_text(json.dumps(config))
    proc = snakemake(workflow_copy, "-n", "--cores", "1", "accuracy", "--configfile", str(cfg))
    assert proc.returncode != 0
    lines = [line for line in proc.stderr.splitlines() if line.startswith("Error in the workflow input")]
    assert lines and "accuracy.families.dt_fraction.1 = 0.9: must be <= 0.5" in lines[0], proc.stderr[-2000:]


@pytest.mark.liggghts
def test_tiny_study_end_to_end(workflow_copy: Path) -> None:
    """The real tiny target on 2 seeds (about 3 min on 2 cores): every row has errors and costs,
    every tested setting a paired verdict on every metric."""
    proc = snakemake(workflow_copy, "--cores", "2", "accuracy", "--configfile", TINY)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = workflow_copy / "results" / "accuracy-tiny"
    table = pd.read_csv(out / "accuracy.csv")
    assert len(table) == 8 and table["is_reference"].sum() == 4
    assert (table[table["is_reference"]]["err_ke_peak"] == 0).all()
    assert (table["liggghts_s"] > 0).all() and (table["dump_bytes"] > 0).all()
    # live, the table interval changes nothing that is counted: one trajectory, every step
    live = table[table["family"] == "dump_every"]
    assert len(live) == 2
    for metric in ("openings", "weak_to_strong", "strong_to_weak", "ke_peak_time", "ke_peak"):
        assert (live[f"err_{metric}"] == 0).all(), metric
    assert (out / "pareto.png").stat().st_size > 1000
    # against the spread: the 3 non-reference settings of the families run on both seeds
    ens = pd.read_csv(out / "accuracy_ensemble.csv", dtype={"variant": str})
    assert sorted(set(ens["family"])) == ["dt_fraction", "g_scale", "size_rm"]
    assert len(ens) == 3 * 9 and (ens["seeds"] == 2).all()
    assert set(ens["verdict"]) <= {"indistinguishable", "different", "undecided"}
    decided = ens[ens["verdict"] != "undecided"]
    assert (decided["n"] == 2).all() and (decided["n_ref"] == 2).all()
    assert (decided["ci_low"] <= decided["mean_diff"]).all() and (decided["mean_diff"] <= decided["ci_high"]).all()
    # the two seeds are two samples: the reference's numbers do differ between them
    assert (ens[ens["metric"] == "front_speed"]["ref_std"] > 0).all()
    verdicts = pd.read_csv(out / "accuracy_verdicts.csv")
    assert len(verdicts) == 3 and "paired seeds" in (out / "accuracy.md").read_text()
