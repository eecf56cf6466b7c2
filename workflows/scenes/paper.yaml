# paper: Bourrier, Nicot & Darve (2010), sec. 2.1 -- 100 Rm x 50 Rm sample, normal impact at 20 m/s.
# Every value is the paper's, as in _base.yaml.
description: "Bourrier et al. (2010): 100 Rm x 50 Rm quasi-2D sample, Rp = Rm, 20 m/s normal impact, 3 s"
# every analysis of the base, and dumps every 100 steps for the pictures (postproc render)
analyses: [energies, coordination, networks, events, ejecta, ke_peaks, projectile, render]
