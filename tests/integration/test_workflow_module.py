"""The workflow as a Snakemake module of a user's own tiny Snakefile, from another folder: a
table and a figure are named targets, the user's rule takes a table as input, and
``snakemake --report`` shows the figures, the summary and the workflow description. All in
tmp_path, with a temporary copy of the workflow (conftest ``copy_workflow``)."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import copy_workflow

pytestmark = pytest.mark.slow

USER_SNAKEFILE = '''\
module granular:
    snakefile:
        "{snakefile}"
    config:
        {{"scenes": ["demo"], "sweeps": {{}}}}


use rule * from granular as granular_*


rule ek_max:
    input:
        "results/demo/tables/crowns.parquet",
    output:
        "mine/ek_max.txt",
    run:
        import pandas as pd

        df = pd.read_parquet(input[0])
        with open(output[0], "w") as f:
            f.write(f"{{df['ek'].max()}} {{df.attrs['units']['ek']}}\\n")
'''


def _snakemake(cwd: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture
def user_dir(tmp_path: Path) -> Path:
    wf = copy_workflow(tmp_path / "granular")
    user = tmp_path / "user"
    user.mkdir()
    (user / "Snakefile").write_text(USER_SNAKEFILE.format(snakefile=wf / "Snakefile"))
    return user


def test_tables_figures_and_vtk_are_named_targets_from_any_folder(tmp_path: Path) -> None:
    wf = copy_workflow(tmp_path / "granular")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = _snakemake(elsewhere, "-s", str(wf / "Snakefile"), "-n", "--cores", "2",
                      "results/demo/tables/crowns.parquet", "results/demo/figures/fig2a.png",
                      "results/demo/vtk/particles.pvd", "results/demo/tables/summary.json")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    for rule in ("deposit", "live", "figures", "vtk"):
        assert f"rule {rule}:" in out, rule
    assert "MissingRuleException" not in out
    # the default target names every file (no folder outputs for tables, figures, VTK)
    proc = _snakemake(elsewhere, "-s", str(wf / "Snakefile"), "-n", "--cores", "2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    for target in ("results/demo/tables/crowns.parquet", "results/demo/figures/energy_budget.png",
                   "results/demo/vtk/contacts.pvd", "results/demo/tables/projectile.parquet"):
        assert target in out, target
    assert not (elsewhere / "results").exists()


def test_a_users_rule_takes_a_table_of_the_module_dry_run(user_dir: Path) -> None:
    proc = _snakemake(user_dir, "-n", "--cores", "2", "mine/ek_max.txt")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    assert "granular_deposit" in out and "granular_live" in out and "rule ek_max:" in out


@pytest.mark.liggghts
def test_module_real_run_and_report(user_dir: Path) -> None:
    proc = _snakemake(user_dir, "--cores", "2", "mine/ek_max.txt", "results/demo/figures/fig2a.png",
                      timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    value, unit = (user_dir / "mine" / "ek_max.txt").read_text().split()
    assert float(value) > 0 and unit == "J"
    report = user_dir / "report.zip"
    proc = _snakemake(user_dir, "--report", str(report), "mine/ek_max.txt",
                      "results/demo/figures/fig2a.png")
    assert proc.returncode == 0, proc.stderr[-3000:]
    with zipfile.ZipFile(report) as z:
        names = z.namelist()
        html = z.read(next(n for n in names if n.endswith("report.html"))).decode(errors="replace")
    assert any(n.endswith("/fig2a.png") for n in names)
    assert any(n.endswith("/energy_budget.png") for n in names)
    assert any(n.endswith("/summary.json") for n in names)
    assert "Granular impact workflow" in html  # workflows/report/workflow.rst


@pytest.mark.liggghts
def test_sweep_runs_in_hive_partitions_and_collects_units(tmp_path: Path) -> None:
    """A two-speed sweep of the projectile-only scene: one folder level per key, the rule
    `sweep_table` collects the runs (postproc collect RUN_DIR...) with a units sidecar."""
    import json

    import pandas as pd

    from conftest import snakemake

    wf = copy_workflow(tmp_path / "wf")
    config = tmp_path / "sweep.yaml"
    config.write_text("scenes: [projectile]\nsweeps:\n  projectile:\n    impact.speed: [10, 20]\n")
    proc = snakemake(wf, "--cores", "2", "--configfile", str(config), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for v in (10, 20):
        assert (wf / f"results/projectile/sweep/speed={v}/tables/summary.json").is_file()
    table = pd.read_csv(wf / "results/projectile/sweep/summary.csv")
    assert sorted(table["speed"]) == [10, 20]
    assert set(table["run"]) == {"projectile/sweep/speed=10", "projectile/sweep/speed=20"}
    units = json.loads((wf / "results/projectile/sweep/summary.units.json").read_text())
    assert units["speed"] == "m/s" and units["rebound_time"] == "s"
    info = json.loads((wf / "results/projectile/sweep/speed=10/impact/run.json").read_text())
    assert info["params"]["OUT"] == "." and not info["params"]["DEPOSIT"].startswith("/")
