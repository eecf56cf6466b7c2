# A velocity sweep on one deposition of the demo sample:
#   snakemake --cores 2 --configfile workflows/config/sweep-speed.yaml
scenes: [demo]
sweeps:
  demo:
    impact.speed: [10.0, 20.0, 40.0]
ranks: 1
