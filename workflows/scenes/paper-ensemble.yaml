# paper-ensemble: the paper's impact (paper.yaml) over 20 realisations, each on its own sample
# (seeds 1-20) and at its own impact point (within 10 Rm of the middle), so that every number is
# reported with its spread: results/paper-ensemble/ensemble/. About 3 min per realisation on 2 cores.
base: paper
description: "Bourrier et al. (2010) impact over 20 realisations (seed and impact point)"
ensemble:
  realisations: 20        # [-]
  vary: both              # a new deposit (seed k) and another impact point each
  x_span_rm: 20.0         # [Rm] impact points over -10 .. +10 Rm: crowns up to 40 Rm stay off the side walls
analyses: [energies, coordination, networks, events, ejecta, ke_peaks, projectile]
