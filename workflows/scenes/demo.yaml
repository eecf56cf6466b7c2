# demo: a small sample (40 Rm x 20 Rm, 0.5 s) so the whole default job takes a few minutes.
# The paper's physics (_base.yaml) on a smaller sample, with VTK for ParaView.
description: "demo: 40 Rm x 20 Rm quasi-2D sample, 20 m/s normal impact, 0.5 s"
sample:
  length_rm: 40           # [Rm]
  depth_rm: 20            # [Rm]
numerics:
  t_end: 0.5              # [s]
  checkpoint_dt: 0.25     # [s]
analyses: [energies, coordination, networks, events, ejecta, ke_peaks, projectile, vtk]
