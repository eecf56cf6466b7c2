#!/usr/bin/env bash
# Idempotent set-up of what the SLURM test (tests/integration/test_slurm.py) needs: Debian's
# slurm-wlm (slurmctld, slurmd, sbatch, squeue, srun), munge, and libpmix-dev: SLURM's mpi/pmix
# plugin opens libpmix.so by that name (only the -dev package has it), without which srun cannot
# start Open MPI ranks. Safe to run any number of times; it does nothing when all is installed
# (about 10 s the first time, most of it apt-get update). Needs root (or sudo) and apt-get.
# `make test` runs it; where it cannot install (not root, no password-less sudo, no apt-get) it
# says so, exits 1, and the SLURM test is skipped with the reason. It starts no daemon and writes
# no SLURM configuration: the test starts its own one-node cluster (munged, slurmctld, slurmd)
# from a temporary folder; the packages' own services, where the system starts them, are unused.
set -euo pipefail

if command -v slurmctld >/dev/null 2>&1 && command -v slurmd >/dev/null 2>&1 \
        && command -v sbatch >/dev/null 2>&1 && command -v munged >/dev/null 2>&1 \
        && /sbin/ldconfig -p 2>/dev/null | grep -q 'libpmix\.so '; then
    exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
        SUDO="sudo -n"
    else
        echo "slurm_setup: not root and no password-less sudo: SLURM not installed (its test is skipped)" >&2
        exit 1
    fi
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "slurm_setup: no apt-get: SLURM not installed (its test is skipped)" >&2
    exit 1
fi
echo "slurm_setup: installing slurm-wlm, munge and libpmix-dev from Debian (without recommends)"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends slurm-wlm munge libpmix-dev
