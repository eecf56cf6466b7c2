# Example Snakemake profile for a SLURM cluster (not used on a workstation):
#   pip install snakemake-executor-plugin-slurm
#   snakemake --profile workflows/profiles/slurm --configfile workflows/config/sweep-speed.yaml
executor: slurm
jobs: 50
rerun-incomplete: true
default-resources:
  runtime: 120        # [min]
  mem_mb: 4000
set-threads:
  impact: 4           # MPI ranks per impact run (the rule passes threads to mpirun)
