# demo-ensemble: the demo impact over 4 realisations (a new sample and another impact point each),
# the statistics in results/demo-ensemble/ensemble/ (postproc/ensemble.py). A few minutes.
base: demo
description: "demo ensemble: 4 realisations (seed and impact point) of the demo impact"
ensemble:
  realisations: 4         # [-]
  vary: both              # a new deposit and another impact point each
  x_span_rm: 8.0          # [Rm] impact points over -4 .. +4 Rm around the middle
analyses: [energies, coordination, networks, events, ejecta, ke_peaks, projectile]
