# rebound-ensemble: the projectile's rebound on the paper sample (paper-rebound.yaml: projectile
# analysis only, no particle or contact dump) over 10 realisations, each on its own sample
# (seeds 1-10) and at its own impact point (within 10 Rm of the middle). Swept over incidence
# speed and angle by workflows/config/restitution.yaml; restitution tables and figures by rule
# restitution (results/rebound-ensemble/sweep/restitution*.csv). About 3 s of LIGGGHTS per run.
#
# Unlike paper-rebound, a run does not end at the decks' rebound test (free and moving up at a
# 10 ms check): a projectile free and moving up inside its own crater may land again (on seed 1
# at 20 m/s it is free and moving up at 62-70 ms, lands, and leaves the bed at 235 ms), so the
# outcome is judged on emergence from the bed (postproc/README.md, "Rebound statistics"), which
# needs the rows after that test.
base: paper-rebound
description: "restitution family: projectile rebound on the paper sample, 10 realisations (seed and impact point)"
numerics:
  t_end: 0.3              # [s] a projectile that has not left the bed by then counts as a burial
  end_on_rebound: false
  dump_every: 10          # [steps] projectile.txt rows (no dump is written): 0.17 ms apart
ensemble:
  realisations: 10        # [-]
  vary: both              # a new deposit (seed k) and another impact point each
  x_span_rm: 20.0         # [Rm] impact points over -10 .. +10 Rm: 40 Rm from the side walls at least
