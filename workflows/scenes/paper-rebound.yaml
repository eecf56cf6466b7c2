# paper-rebound: only the projectile's rebound on the paper sample. No particle or contact dump is
# written (the trajectory comes from projectile.txt) and the run ends once the projectile has
# rebounded and left contact. Same sample, impact and contact law as paper.yaml.
description: "projectile only: rebound of a 20 m/s normal impact on the paper sample"
sample:
  rm: 0.3
  mass_ratio: 10
  length_rm: 100
  depth_rm: 50
  seed: 1
  material:
    density: 2650
    shear_modulus: 4.0e10
    poisson_ratio: 0.25
deposition:
  friction_deg: 0
  restitution: 0.5
  fill: 1.15
  ke_stop: 1.0e-3
  t_min: 1.0
  t_max: 20.0
impact:
  projectile_radius_rm: 1.0
  speed: 20.0
  angle_deg: 0.0
  spin: 0.0
  x_offset_rm: 0.0
effects:
  gravity: true
  friction: true
  friction_deg: 30.0
  damping: false
  restitution: 1.0
  rolling: false
  rolling_coefficient: 0.0
  walls:
    bottom: true
    sides: true
numerics:
  dt_fraction: 0.1
  dt_hertz_fraction: 0.05
  dump_every: 100
  t_end: 0.5              # [s] upper bound; the rebound ends it earlier
  ke_end: 0.0
  end_on_rebound: true
  checkpoint_dt: 0.5
analyses: [projectile]
