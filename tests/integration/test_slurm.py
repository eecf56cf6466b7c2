"""The SLURM profile (workflows/profiles/slurm) on a real one-node SLURM cluster started here.

The fixture :func:`slurm_cluster` starts ``munged``, ``slurmctld -D`` and ``slurmd -D`` as its
own child processes, with a minimal ``slurm.conf`` (no accounting database) and every key,
state, spool and log file in one temporary folder, and stops them at the end. A 2-realisation
ensemble of the projectile scene then goes through ``snakemake --profile`` (the workflow's
profile, fitted to the one node: :func:`_test_profile`); its tables must equal those of a local
run, each job must have been a SLURM job (the plugin's job logs, ``scontrol show job``), and
each impact must have run as two MPI ranks started by ``srun`` from the plugin's ``mpi``/``tasks``
resources. About a minute and a half on 2 cores, most of it the plugin's status polling.

Needs root and Debian's slurm-wlm, munge and libpmix-dev (scripts/slurm_setup.sh, called by
``make test`` where it can install); elsewhere skipped with the reason. Set REQUIRE_SLURM=1
(``make test`` does, once slurm_setup.sh succeeded) to make a cluster that does not start a
failure rather than a skip.
"""

from __future__ import annotations

import ctypes
import json
import os
import re
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest
import yaml

from conftest import copy_workflow, snakemake

pytestmark = pytest.mark.slow

DAEMONS = ("munged", "slurmctld", "slurmd", "slurmstepd")
CLIENTS = ("sbatch", "squeue", "sinfo", "srun", "scontrol", "scancel")
#: An ensemble of the projectile-only scene on a smaller sample (16 Rm x 8 Rm, as in
#: test_ensemble_workflow.py): two realisations (impact points 1 Rm apart) on one shared deposit,
#: two impacts (files mode: rule impact, then analyse; each ends at the rebound) and the
#: ensemble's statistics (a local rule). Each job takes seconds; a SLURM stage about 12-33 s,
#: the plugin's status polling (1 s, then 10 s more each time nothing has finished).
ENSEMBLE = """\
base: projectile
description: "two realisations of the projectile rebound on a small sample (tests/integration/test_slurm.py)"
sample: {length_rm: 16, depth_rm: 8}
deposition: {t_min: 0.3, t_max: 3.0}
ensemble: {realisations: 2, vary: impact_point, x_span_rm: 4.0}
"""
SCENE = "projectile-ens"
REALISATIONS = ("r=001", "r=002")
RANKS = 2  # the plugin wants tasks > 1 for an MPI job


def _why_no_slurm() -> str | None:
    """Why a SLURM cluster cannot be started here (root, but something missing), or None."""
    missing = [tool for tool in DAEMONS + CLIENTS if shutil.which(tool) is None]
    if missing:
        return f"{', '.join(missing)} not installed: run scripts/slurm_setup.sh (Debian: slurm-wlm, munge)"
    try:  # SLURM's mpi/pmix plugin opens libpmix.so by that name (Debian: libpmix-dev)
        ctypes.CDLL("libpmix.so")
    except OSError:
        return "libpmix.so not found: srun cannot start Open MPI ranks (scripts/slurm_setup.sh installs libpmix-dev)"
    if (os.cpu_count() or 1) < RANKS:
        return f"fewer than {RANKS} CPUs: an impact of {RANKS} MPI ranks cannot be scheduled"
    return None


def _not_started(reason: str) -> None:
    """A cluster that does not come up fails under REQUIRE_SLURM=1, else skips the test."""
    if os.environ.get("REQUIRE_SLURM") == "1":
        pytest.fail(f"SLURM required (REQUIRE_SLURM=1) but {reason}")
    pytest.skip(reason)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _node(hostname: str) -> tuple[str, int]:
    """This machine's CPUs and memory as slurmd sees them (``slurmd -C``), as a NodeName line,
    and its memory [MB]."""
    out = subprocess.run(["slurmd", "-C"], capture_output=True, text=True, timeout=30, check=True).stdout
    line = next(line for line in out.splitlines() if line.startswith("NodeName="))
    fields = dict(item.split("=", 1) for item in line.split())
    keep = ("CPUs", "Boards", "SocketsPerBoard", "CoresPerSocket", "ThreadsPerCore", "RealMemory")
    node = f"NodeName={hostname} NodeAddr=127.0.0.1 " + " ".join(f"{k}={fields[k]}" for k in keep if k in fields)
    return node, int(fields["RealMemory"])


SLURM_CONF = """\
# one-node test cluster of tests/integration/test_slurm.py; everything below {root}
ClusterName=granular-test
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={d_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={root}/run/munge.socket
StateSaveLocation={root}/state
SlurmdSpoolDir={root}/spool
SlurmctldPidFile={root}/run/slurmctld.pid
SlurmdPidFile={root}/run/slurmd.pid
SlurmctldLogFile={root}/log/slurmctld.log
SlurmdLogFile={root}/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# no cgroups, no accounting database (sacct has nothing to read: the plugin polls squeue)
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
# srun starts Open MPI ranks through PMIx
MpiDefault=pmix
ReturnToService=2
# finished jobs stay visible to squeue/scontrol for 5 minutes (the plugin's squeue needs >= 3x
# its first status interval)
MinJobAge=300
{node}
PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""


#: A client that finds this cluster's slurm.conf. The SLURM_CONF of the environment does not
#: reach the commands inside a job: the jobstep plugin removes every SLURM_* variable but the
#: job's identity before its `srun` (snakemake-executor-plugin-slurm issue #164), so the job's
#: `srun` would look for /etc/slurm/slurm.conf, where a real cluster keeps it. These wrappers,
#: first on PATH, keep the whole cluster in the temporary folder instead.
CLIENT_WRAPPER = """#!/bin/sh
SLURM_CONF={conf} exec {tool} "$@"
"""


class Cluster:
    """A running one-node cluster: its folder, environment (SLURM_CONF, PATH) and daemons."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.conf = root / "slurm.conf"
        self.bin = root / "bin"
        self.env = {**os.environ, "SLURM_CONF": str(self.conf), "PATH": f"{self.bin}:{os.environ['PATH']}"}
        self.procs: dict[str, subprocess.Popen] = {}
        self.memory_mb = 0  # the node's RealMemory

    def write_clients(self) -> None:
        """The :data:`CLIENT_WRAPPER` of each SLURM command, in ``bin/``."""
        self.bin.mkdir(mode=0o755)
        for tool in CLIENTS + ("sacct", "sacctmgr", "sshare"):
            if shutil.which(tool):
                wrapper = self.bin / tool
                wrapper.write_text(CLIENT_WRAPPER.format(conf=self.conf, tool=shutil.which(tool)))
                wrapper.chmod(0o755)

    def run(self, *argv: str, timeout: float = 30) -> subprocess.CompletedProcess:
        return subprocess.run(argv, env=self.env, capture_output=True, text=True, timeout=timeout)

    def start(self, name: str, *argv: str) -> None:
        out = open(self.root / "log" / f"{name}.out", "w")
        self.procs[name] = subprocess.Popen(argv, env=self.env, stdout=out, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL)
        out.close()

    def logs(self) -> str:
        parts = []
        for path in sorted((self.root / "log").glob("*")):
            parts.append(f"--- {path.name}\n" + "\n".join(path.read_text(errors="replace").splitlines()[-20:]))
        return "\n".join(parts)

    def dead(self) -> str | None:
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                return f"{name} exited with {proc.returncode}"
        return None

    def wait_until_idle(self, timeout: float = 60) -> str | None:
        """None once the node is idle, else why not."""
        deadline = time.monotonic() + timeout
        state = ""
        while time.monotonic() < deadline:
            if self.dead():
                return self.dead()
            proc = self.run("sinfo", "-h", "-o", "%T", timeout=10)
            state = proc.stdout.strip()
            if proc.returncode == 0 and state == "idle":
                return None
            time.sleep(0.5)
        return f"the node is not idle after {timeout:.0f} s (state {state!r})"

    def stop(self) -> None:
        """Cancel any job left, then stop the daemons (SIGTERM, then SIGKILL)."""
        if "slurmctld" in self.procs and self.procs["slurmctld"].poll() is None:
            self.run("scancel", "--full", "--user", "root", timeout=10)
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline and self.run("squeue", "-h", "-t", "R,CG,PD", timeout=10).stdout.strip():
                time.sleep(0.5)
        for name in ("slurmd", "slurmctld", "munged"):
            proc = self.procs.get(name)
            if proc is None or proc.poll() is not None:
                continue
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=15)


@pytest.fixture
def slurm_cluster() -> Iterator[Cluster]:
    """A one-node SLURM cluster on this machine, torn down at the end (see the module doc)."""
    if os.geteuid() != 0:
        pytest.skip("not root: slurmd must be root to start jobs (run the suite as root, as CI does)")
    reason = _why_no_slurm()
    if reason:
        _not_started(reason)
    # munged wants every folder above its socket searchable by all: not pytest's tmp_path (0700)
    root = Path(tempfile.mkdtemp(prefix="granular-slurm-"))
    root.chmod(0o755)
    cluster = Cluster(root)
    try:
        cluster.write_clients()
        for sub, mode in (("run", 0o755), ("munge", 0o700), ("state", 0o700), ("spool", 0o755), ("log", 0o755)):
            (root / sub).mkdir(mode=mode)
            (root / sub).chmod(mode)
        key = root / "munge" / "munge.key"
        key.write_bytes(os.urandom(1024))
        key.chmod(0o600)
        host = socket.gethostname().split(".")[0]
        node, cluster.memory_mb = _node(host)
        cluster.conf.write_text(SLURM_CONF.format(root=root, host=host, ctld_port=_free_port(), d_port=_free_port(),
                                                  node=node))
        cluster.start("munged", "munged", "-F", f"--key-file={key}", f"--socket={root}/run/munge.socket",
                      f"--pid-file={root}/run/munged.pid", f"--log-file={root}/log/munged.log",
                      f"--seed-file={root}/munge/munged.seed")
        deadline = time.monotonic() + 20
        while not (root / "run" / "munge.socket").exists() and not cluster.dead() and time.monotonic() < deadline:
            time.sleep(0.2)
        cluster.start("slurmctld", "slurmctld", "-D", "-f", str(cluster.conf))
        cluster.start("slurmd", "slurmd", "-D", "-f", str(cluster.conf))
        problem = cluster.wait_until_idle()
        if problem:
            _not_started(f"the one-node SLURM cluster did not start: {problem}\n{cluster.logs()}")
        yield cluster
    finally:
        cluster.stop()
        shutil.rmtree(root, ignore_errors=True)


# ------------------------------------------------------------------ helpers
def _test_profile(workdir: Path, dest: Path, memory_mb: int) -> Path:
    """The workflow's own SLURM profile, fitted to the one-node cluster: impacts of RANKS tasks
    (two CPUs), no job asking for more than a quarter of the node's memory, squeue for the job
    states (no accounting database for sacct), a first status check after one second, and the
    plugin's logs of successful jobs kept (checked by the test). Everything else as shipped
    (executor, per-rule resources, the mpi launcher). On the command line, --set-resources or
    --default-resources would replace the profile's whole lists instead."""
    profile = yaml.safe_load((workdir / "workflows" / "profiles" / "slurm" / "config.yaml").read_text())
    assert profile["executor"] == "slurm" and profile["set-resources"]["impact"]["mpi"] == "srun"
    profile["set-resources"]["impact"]["tasks"] = RANKS
    for resources in [profile["default-resources"], *profile["set-resources"].values()]:
        if "mem_mb" in resources:
            resources["mem_mb"] = min(resources["mem_mb"], memory_mb // 4)
    profile.update({"slurm-status-command": "squeue", "slurm-init-seconds-before-status-checks": 1,
                    "slurm-keep-successful-logs": True})
    dest.mkdir(parents=True)
    (dest / "config.yaml").write_text(yaml.safe_dump(profile, sort_keys=False))
    return dest


#: The one number of the tables that is a measurement of this machine, not of the run: the
#: impact's wall time (ensemble statistics list it per realisation).
TIMINGS = ("wall_time_s",)


def _normalised(value, root: Path):
    """``value`` (JSON-like) with the run's own folder written as ``<root>``, :data:`TIMINGS` left out."""
    if isinstance(value, dict):
        return {k: _normalised(v, root) for k, v in value.items() if k not in TIMINGS}
    if isinstance(value, list):
        return [_normalised(v, root) for v in value]
    if isinstance(value, str):
        return value.replace(str(root), "<root>")
    return value


def _tables(workdir: Path) -> dict[str, object]:
    """Every table of the ensemble: each realisation's (summary.json, Parquet tables and their
    attrs) and the ensemble's statistics (summary.json, realisations.csv, any Parquet table)."""
    found: dict[str, object] = {}
    results = workdir / "results" / SCENE
    paths = sorted(results.glob("realisations/*/tables/*")) + sorted((results / "ensemble").glob("*"))
    for path in paths:
        key = str(path.relative_to(workdir))
        if path.suffix == ".json":
            found[key] = _normalised(json.loads(path.read_text()), workdir)
        elif path.suffix == ".csv":
            frame = pd.read_csv(path)
            assert not frame.empty, path
            found[key] = frame.drop(columns=[c for c in TIMINGS if c in frame])
        elif path.suffix == ".parquet":
            frame = pd.read_parquet(path)
            found[key] = frame
            found[f"{key} attrs"] = _normalised(frame.attrs, workdir)
    return found


def _assert_same_tables(local: dict, slurm: dict) -> None:
    assert sorted(local) == sorted(slurm)
    for realisation in REALISATIONS:
        for table in ("projectile.parquet", "summary.json"):
            assert f"results/{SCENE}/realisations/{realisation}/tables/{table}" in local, sorted(local)
    assert f"results/{SCENE}/ensemble/summary.json" in local and f"results/{SCENE}/ensemble/realisations.csv" in local
    for key, want in local.items():
        got = slurm[key]
        if isinstance(want, pd.DataFrame):
            pd.testing.assert_frame_equal(got, want, check_exact=True, obj=key)
        else:
            assert got == want, key


def _slurm_logs(workdir: Path) -> dict[str, list[Path]]:
    """The plugin's job logs (.snakemake/slurm_logs/rule_RULE/.../JOBID.log) by rule."""
    logs: dict[str, list[Path]] = {}
    for path in sorted((workdir / ".snakemake" / "slurm_logs").rglob("*.log")):
        rule = next(p for p in path.relative_to(workdir / ".snakemake" / "slurm_logs").parts if p.startswith("rule_"))
        logs.setdefault(rule.removeprefix("rule_"), []).append(path)
    return logs


def _job_logs(workdir: Path) -> str:
    """The tails of the plugin's job logs (for a failure message)."""
    return "\n".join(f"--- {path}\n" + "\n".join(path.read_text(errors="replace").splitlines()[-30:])
                     for paths in _slurm_logs(workdir).values() for path in paths)


def _job_record(cluster: Cluster, job_id: str) -> dict[str, str]:
    proc = cluster.run("scontrol", "show", "job", "-o", job_id)
    assert proc.returncode == 0, f"no SLURM record of job {job_id}: {proc.stderr}"
    return dict(re.findall(r"(\w+)=(\S*)", proc.stdout))


# ------------------------------------------------------------------ tests
def _ensemble_copy(dest: Path) -> Path:
    """A copy of the workflow with the scene :data:`ENSEMBLE` (as ``SCENE``)."""
    wf = copy_workflow(dest)
    (wf / "workflows" / "scenes" / f"{SCENE}.yaml").write_text(ENSEMBLE)
    return wf


def test_profile_gives_impact_srun_ranks_and_local_runs_keep_mpirun(tmp_path: Path) -> None:
    """Dry runs (no cluster needed): under the profile each impact is ``srun -n <tasks>`` in a
    job of that many tasks and the deposit stays serial; without it nothing changed (mpirun
    for ranks > 1, plain liggghts for 1)."""
    wf = _ensemble_copy(tmp_path / "wf")
    proc = snakemake(wf, "--profile", "workflows/profiles/slurm", "-n", "-p", "--config", f"scenes={SCENE}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    assert out.count("stdbuf -o0 -e0 srun -n 4 liggghts -echo none -log none -in decks/impact.lig") == 2, out[-3000:]
    assert out.count("stdbuf -o0 -e0 liggghts -echo none -log none -in decks/deposit.lig") == 1
    assert "mpirun --allow" not in out
    assert re.search(r"resources: .*runtime=720, mpi=srun, tasks=4", out), out[-3000:]
    proc = snakemake(wf, "-n", "-p", "--cores", "2", "--config", f"scenes={SCENE}", "ranks=2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    mpirun = "stdbuf -o0 -e0 mpirun --allow-run-as-root -np 2 liggghts -echo none -log none -in decks/impact.lig"
    assert out.count(mpirun) == 2, out[-3000:]
    assert "srun -n" not in out


def test_an_ensemble_through_slurm_gives_the_tables_of_a_local_run(slurm_cluster: Cluster, tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    local = _ensemble_copy(tmp_path / "local")
    proc = snakemake(local, "--cores", "2", "--config", f"scenes={SCENE}")
    assert proc.returncode == 0, proc.stderr[-3000:]

    wf = _ensemble_copy(tmp_path / "slurm")
    for name in ("SLURM_CONF", "PATH"):  # this cluster's clients (SLURM_CONF, CLIENT_WRAPPER)
        monkeypatch.setenv(name, slurm_cluster.env[name])
    profile = _test_profile(wf, tmp_path / "profile", slurm_cluster.memory_mb)
    start = time.monotonic()
    proc = snakemake(wf, "--profile", str(profile), "--config", f"scenes={SCENE}", timeout=900)
    elapsed = time.monotonic() - start
    assert proc.returncode == 0, f"{proc.stderr[-4000:]}\n{_job_logs(wf)}\n{slurm_cluster.logs()}"
    print(f"snakemake through SLURM: {elapsed:.0f} s")

    # the same tables, exactly (LIGGGHTS gives the same trajectory on 1 and 2 ranks here)
    _assert_same_tables(_tables(local), _tables(wf))

    # every job but the local rules was a SLURM job, completed, with the plugin's log
    logs = _slurm_logs(wf)
    assert {rule: len(paths) for rule, paths in logs.items()} == {"deposit": 1, "impact": 2, "analyse": 2}, logs
    assert (wf / "results" / SCENE / "ensemble" / "summary.json").is_file()  # rule ensemble: local
    for rule, paths in logs.items():
        for path in paths:
            record = _job_record(slurm_cluster, path.stem)
            assert record["JobState"] == "COMPLETED", (rule, record)
            assert record["Partition"] == "debug"
            # the impact: one job of RANKS tasks (sbatch --ntasks), not one task running mpirun
            assert int(record["NumTasks"]) == (RANKS if rule == "impact" else 1), (rule, record)
    # ... whose LIGGGHTS ran as RANKS MPI ranks started by srun, not mpirun
    for realisation in REALISATIONS:
        log = (wf / f"results/{SCENE}/realisations/{realisation}/impact/liggghts.log").read_text()
        assert f"{RANKS} by 1 by 1 MPI processor grid" in log, log[-2000:]
        local_log = (local / f"results/{SCENE}/realisations/{realisation}/impact/liggghts.log").read_text()
        assert "1 by 1 by 1 MPI processor grid" in local_log
