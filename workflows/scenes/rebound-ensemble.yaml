# rebound-ensemble: the projectile's rebound on the paper sample (paper-rebound.yaml: projectile
# analysis only, no particle or contact dump, the run ends once the projectile has rebounded and
# left contact) over 10 realisations, each on its own sample (seeds 1-10) and at its own impact
# point (within 10 Rm of the middle). Swept over incidence speed and angle by
# workflows/config/restitution.yaml; restitution tables and figures by rule restitution
# (results/rebound-ensemble/sweep/restitution.csv). A few seconds of LIGGGHTS per run.
base: paper-rebound
description: "restitution family: projectile rebound on the paper sample, 10 realisations (seed and impact point)"
numerics:
  t_end: 0.25             # [s] upper bound; a run still in contact then counts as a burial
  dump_every: 10          # [steps] projectile.txt rows (no dump is written): 0.17 ms between rows
ensemble:
  realisations: 10        # [-]
  vary: both              # a new deposit (seed k) and another impact point each
  x_span_rm: 20.0         # [Rm] impact points over -10 .. +10 Rm: 40 Rm from the side walls at least
