# The restitution family (issue #13, item 3): the projectile's rebound on the paper sample over
# incidence speed x incidence angle (from the inward normal, + = moving to +x), 10 realisations
# each (workflows/scenes/rebound-ensemble.yaml): 4 x 3 x 10 = 120 short projectile-only runs on
# 10 deposits. Tables and figures: results/rebound-ensemble/sweep/restitution*.
#   snakemake --cores 2 --configfile workflows/config/restitution.yaml
# Spin is an option: add e.g. `impact.spin: [0.0, 50.0]` (rad/s) to the sweep.
scenes: [rebound-ensemble]
sweeps:
  rebound-ensemble:
    impact.speed: [5.0, 10.0, 20.0, 40.0]
    impact.angle_deg: [0.0, 30.0, 60.0]
ranks: 1
