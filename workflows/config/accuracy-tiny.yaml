# The accuracy study in a few minutes (CI): demo sample, 0.05 s, two values per family.
#   .venv/bin/snakemake --cores 2 accuracy --configfile workflows/config/accuracy-tiny.yaml
accuracy:
  scene: demo
  out: results/accuracy-tiny
  t_end: 0.05
  dt_hertz_fraction: 0.2
  defaults: {dt_fraction: 0.1, dump_every: 100, g_scale: 1, size_rm: [40, 20]}
  families:
    dt_fraction: [0.05, 0.1]
    dump_every: [50, 100]
    g_scale: [1, 0.1]
    size_rm: [[40, 20], [30, 15]]
  min_crown_grains: 10
  min_count: 20
  tolerance: 0.02
  live_dump_family: true
  realisations: 2        # two sample seeds: the paired test runs (N = 2 is its smallest)
  docs: false
