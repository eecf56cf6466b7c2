# projectile: only the projectile's rebound on the demo sample. No particle or contact dump is
# written (the trajectory comes from projectile.txt) and the run ends once the projectile has
# rebounded and left contact. Same sample, impact and contact law as demo.yaml.
base: demo
description: "projectile only: rebound of a 20 m/s normal impact on the demo sample"
numerics:
  t_end: 0.5              # [s] upper bound; the rebound ends it earlier
  end_on_rebound: true
analyses: [projectile]
