# Snakemake 9 profile for a SLURM cluster (snakemake-executor-plugin-slurm, pinned in
# requirements.lock: `make setup` installs it into .venv). Not used on a workstation. From the
# login node, in a clone of this repository (a shared file system is assumed):
#   .venv/bin/snakemake --profile workflows/profiles/slurm --configfile workflows/config/sweep-speed.yaml
# Every job is one `sbatch`; Snakemake stays on the login node, submits and polls (squeue/sacct).
#
# Partition and account: add them to default-resources below, or on the command line
#   --default-resources slurm_partition=compute slurm_account=myproject
# (that replaces the whole default-resources list: repeat runtime and mem_mb there), or per rule
#   --set-resources impact:slurm_partition=parallel
# Without them the plugin takes the cluster's default partition and guesses the account (sacct).
# Other plugin settings are options (`snakemake --help`, section slurm), as keys here, such as
#   slurm-status-command: squeue     # where sacct has no accounting database behind it
#   slurm-keep-successful-logs: true # the job logs are in .snakemake/slurm_logs/rule_<RULE>/
# The cluster's slurm.conf must be found without SLURM_CONF (/etc/slurm, or configless): inside
# a job the jobstep plugin runs srun and the rule with every SLURM_* variable but the job's
# identity removed (as in snakemake-executor-plugin-slurm issue #164).
# A value given on the command line (--set-resources, --default-resources, --set-threads)
# replaces that key's whole list here, not one entry of it.
#
# Resources: runtime [min], mem_mb [MB] per job; CPUs per task are the rule's threads
# (set-threads; the plugin's cpus_per_task resource overrides them). They are generous for the
# paper scene (100 Rm x 50 Rm) and far above what the demo needs; raise runtime for longer
# t_end. Rules not listed take default-resources (the suffixed variants analyse_<tables> and
# live_<tables> too: their names depend on the scenes of the run).
#
# MPI: the impact (files mode) runs as one SLURM job of `tasks` MPI ranks with the plugin's own
# resources, `mpi` (the launcher) and `tasks` (sbatch --ntasks): the rule then runs
# `stdbuf -o0 -e0 srun -n <tasks> liggghts ...` (workflows/rules/common.smk liggghts_command)
# instead of an mpirun inside a one-task job; config `ranks` (threads) is not used under this
# profile. The plugin wants tasks > 1 for an MPI job: for serial impacts remove mpi and tasks
# of impact below. If your cluster's srun needs the PMI type, set mpi: "srun --mpi=pmix".
# The deposit stays serial (1 task), like on a workstation: the same deposit either way. The
# live mode (rule live: LIGGGHTS in-process beside the analyses) is one task of 2 CPUs.
#
# Cheap steps (all, figures, sweep_table, restitution, ensemble, reproduction,
# ensemble_reproduction, accuracy_manifest/report) run on the login node: `localrules:` in the Snakefile (a profile
# cannot declare them), so they are local under every cluster executor; they read tables and
# draw figures (seconds).
executor: slurm
jobs: 50
latency-wait: 60           # [s] the shared file system may show a job's outputs late
rerun-incomplete: true
default-resources:
  runtime: 30              # [min]
  mem_mb: 2000             # [MB]
set-threads:
  impact: 1                # CPUs per MPI rank (the ranks are tasks, below)
  live: 2                  # LIGGGHTS in-process beside the analysis workers
  accuracy_deposit: 1      # its 2 ranks are tasks (below)
set-resources:
  deposit:
    runtime: 240
    mem_mb: 4000
  impact:
    mpi: srun
    tasks: 4               # MPI ranks per impact run (the decks split the slab along x)
    runtime: 720
    mem_mb: 8000           # for the whole job (all ranks on one node by default)
  live:
    runtime: 720
    mem_mb: 8000
  analyse:
    runtime: 120
    mem_mb: 8000
  vtk:
    runtime: 120
    mem_mb: 4000
  render:
    runtime: 60
    mem_mb: 4000
  accuracy_deposit:
    mpi: srun
    tasks: 2               # as on a workstation (threads: 2): the same deposit
    runtime: 240
    mem_mb: 4000
  accuracy_impact:
    runtime: 240
    mem_mb: 4000
  accuracy_live:
    runtime: 240
    mem_mb: 4000
  accuracy_analyse:
    runtime: 60
    mem_mb: 4000
