# _base: every key of a scene, at the values of Bourrier, Nicot & Darve (2010), sec. 2.1.
# Every scene of this folder is an overlay: it names only what it changes, and is merged over
# this file (or over the scene named by its `base:` key). Not a scene itself (name starts with _).
description: "Bourrier et al. (2010): 100 Rm x 50 Rm quasi-2D sample, Rp = Rm, 20 m/s normal impact, 3 s"
sample:
  rm: 0.3                 # [m] mean particle radius
  mass_ratio: 10          # [-] mass of largest / smallest particle
  length_rm: 100          # [Rm] sample length after trimming
  depth_rm: 50            # [Rm] sample depth after trimming
  seed: 1                 # [-] seed index (mapped to a distinct prime > 10000)
  material:
    density: 2650         # [kg/m3]
    shear_modulus: 4.0e10 # [Pa]
    poisson_ratio: 0.25   # [-]
deposition:
  friction_deg: 0         # [deg] frictionless deposition: dense sample
  restitution: 0.5        # [-] normal damping while depositing
  fill: 1.15              # [-] particles created / particles needed for depth_rm
  ke_stop: 1.0e-3         # [J] mean KE per particle that ends the deposition
  t_min: 1.0              # [s]
  t_max: 20.0             # [s]
impact:
  projectile_radius_rm: 1.0  # [Rm]
  speed: 20.0             # [m/s]
  angle_deg: 0.0          # [deg] from the inward normal
  spin: 0.0               # [rad/s]
  x_offset_rm: 0.0        # [Rm] from the sample middle
effects:
  gravity: true
  friction: true
  friction_deg: 30.0      # [deg] after deposition
  damping: false          # no viscous damping: friction is the only dissipation
  restitution: 1.0        # [-] used only when damping is true
  rolling: false          # rolling resistance (epsd2)
  rolling_coefficient: 0.0  # [-] used only when rolling is true
  walls:
    bottom: true
    sides: true
numerics:
  dt_fraction: 0.1        # [-] of the Rayleigh time of the smallest particle
  dt_hertz_fraction: 0.05 # [-] of the Hertz time at the impact speed (upper bound on dt)
  mode: live              # live: every step analysed in-process (postproc live); files: dumps, then analyse
  table_every: 100        # [steps] table rows (events, spring source, KE peaks: every analysed step)
  dump_every: 100         # [steps] dumps (files mode: the analysed frames; live: only for VTK)
  t_end: 3.0              # [s] after release
  ke_end: 0.0             # [J] end once the grains' KE falls below this (0: off)
  end_on_rebound: false   # end once the projectile has rebounded and left contact
  checkpoint_dt: 0.5      # [s]
crowns:
  width_rm: 6.0           # [Rm] thickness of the concentric crowns (paper: 6 Rm)
ensemble:                 # realisations (postproc/realisations.py): results/SCENE/realisations/r=NNN
  realisations: 1         # [-] runs of this scene; 1: one run, no ensemble
  vary: seed              # seed (a new deposit each) | impact_point (one deposit) | both
  x_span_rm: 20.0         # [Rm] impact points over impact.x_offset_rm +- x_span_rm / 2
analysis:                 # choices of definition (postproc/settings.py, postproc/README.md)
  crowns: bed             # bed: ejected grains in no crown; distance: by centre only (the old rule)
  strong_threshold: sample  # sample | crown | release: the mean Fn separating strong from weak
  opening_gap_rm: 0.01    # [Rm] an opening is real once the pair's gap exceeds this
  onset_fraction: 0.1     # [-] KE onset of a crown: first time its KE reaches this share of its peak
  front_min_grains: 10    # [-] front-speed fit: crowns >= 1 with at least this many grains
analyses: [energies, coordination, networks, events, ejecta, ke_peaks, projectile]
