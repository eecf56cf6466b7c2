# The paper scene twice on one deposit: live (every step analysed) and in the files mode
# (dumps every 100 steps, analysed afterwards), the same trajectory sampled two ways:
#   snakemake --cores 2 results/paper/sweep/mode=files/tables/summary.json --configfile workflows/config/paper-files.yaml
# scripts/live_vs_files.py compares them (docs/live_vs_files.md, quoted in the README).
scenes: [paper]
sweeps:
  paper:
    numerics.mode: [files]
