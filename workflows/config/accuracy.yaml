# Accuracy-cost study (issue 6): what each numerical choice costs in time and in error.
#   .venv/bin/snakemake --cores 2 accuracy --configfile workflows/config/accuracy.yaml
# Every variant is the paper impact (100 Rm x 50 Rm, ~1250 grains, 20 m/s) for t_end = 0.5 s
# (not the paper's 3 s, to keep the study ~30 min on 2 cores; the KE peaks and the front are
# over by 0.1 s, the event counts and their stop time are those of the first 0.5 s).
# One family is varied at a time, the others stay at `defaults`. The reference of a family is
# its finest member (smallest dt fraction, densest dumps, stiffest = real G, largest sample),
# the others at defaults: each family's error is then that family's alone.
accuracy:
  scene: paper
  out: results/accuracy
  t_end: 0.5
  # the Hertz bound (0.05 t_H) would cap dt at ~0.17 t_R and make dt_fraction 0.2 and 0.35
  # equal to it; lifted so that dt_fraction alone sets dt (each variant's dt is in the table)
  dt_hertz_fraction: 0.2
  # the dt and G families keep the defaults' dump interval in physical time (dump_every
  # x dt = 1.7 ms: 400 steps at dt 0.025 t_R, 10 at G/100), so that their errors are
  # integration errors, not a coarser or finer sampling of the same signal
  dump_fixed_time: true
  # the dump family in the live mode (issue 11): every step is analysed whatever the interval,
  # which then sets only the table rows; the family measures what is stored, not what is counted
  live_dump_family: true
  defaults: {dt_fraction: 0.1, dump_every: 100, g_scale: 1, size_rm: [100, 50]}
  families:
    dt_fraction: [0.025, 0.05, 0.1, 0.2, 0.35]
    dump_every: [10, 50, 100, 500, 2000]
    g_scale: [1, 0.1, 0.01]          # shear modulus x1, /10, /100 for deposit and impact
    size_rm: [[100, 50], [60, 30], [40, 20]]
  min_crown_grains: 20   # crowns with fewer grains are left out of the per-crown errors
  min_count: 100         # event counts: only crowns whose reference count is >= 100
  tolerance: 0.02
  timing_repeats: 1      # seed 1 timed once: the costs are CPU times (user + sys), stable on a shared machine
  # every member on 5 sample seeds (seed k = the scene's seed + k - 1, a deposit per G and seed),
  # paired with its reference on the same seed; verdicts: equivalence within the reference's
  # seed-to-seed spread (workflows/scripts/accuracy_stats.py). 5 seeds: a seed costs ~2 min of
  # deposits and ~2.5 min of impacts on 2 quiet cores (up to 8x that on a shared machine); with
  # 5 pairs the 95 % half-width is 1.24 std(d) (1.05 with 6, 0.84 with 8): the test is
  # conservative. The live dump family runs on seed 1 only (deterministic: its members are one
  # trajectory)
  realisations: 5
  docs: true
