# paper-ensemble: the paper's impact (paper.yaml) over 20 realisations, each on its own sample
# (seeds 1-20) and at its own impact point (within 10 Rm of the middle), so that every number is
# reported with its spread: results/paper-ensemble/ensemble/.
# The first 1.0 s of each impact, not the paper's 3 s: the KE front, the projectile's outcome, the
# coordination drop and the weak-network losses are over by 0.1 s, and 1 s keeps 20 realisations to
# about 25 min of the live mode on 2 cores (plus ~1 min per deposit); the 3 s statements (openings
# stopping after 2 s) are tried on the single full run (scene paper, docs/reproduction.md).
base: paper
description: "Bourrier et al. (2010) impact over 20 realisations (seed and impact point), first 1.0 s"
ensemble:
  realisations: 20        # [-]
  vary: both              # a new deposit (seed k) and another impact point each
  x_span_rm: 20.0         # [Rm] impact points over -10 .. +10 Rm: crowns up to 40 Rm stay off the side walls
numerics:
  t_end: 1.0              # [s] after release
analyses: [energies, coordination, networks, events, ejecta, ke_peaks, projectile]
