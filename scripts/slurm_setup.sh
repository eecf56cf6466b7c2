#!/usr/bin/env bash
# Idempotent set-up of what the SLURM test (tests/integration/test_slurm.py) needs: Debian's
# slurm-wlm (slurmctld, slurmd, sbatch, squeue, srun) and munge. Safe to run any number of times;
# it does nothing when the daemons are already installed. Needs root (or sudo) and apt-get.
# `make test` calls it only when it can install (root or sudo without a password, apt-get
# present); elsewhere the SLURM test is skipped with the reason. No daemon is started here and no
# system configuration is written: the test starts its own one-node cluster in a temporary folder.
set -euo pipefail

if command -v slurmctld >/dev/null 2>&1 && command -v slurmd >/dev/null 2>&1 \
        && command -v sbatch >/dev/null 2>&1 && command -v munged >/dev/null 2>&1; then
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
echo "slurm_setup: installing slurm-wlm and munge from Debian (without recommends)"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends slurm-wlm munge
