# dea reproduce: Tables III and IV of the paper (Section IV-C): eq. (34) tracking of the one-DOF DEAs,
# open loop ("No controller") against EERLSMC built on the model identified in the previous step; beyond the
# paper, the critical slope of its triangles (Fig. 12A) per case, beside the slopes it restricted them to.
name: table_iv
title: "Tables III and IV: controller gains and tracking errors of the planar, conical and DEA-MES actuators"
tables: [III, IV]
figures: [10, 11]
cases: [planar, conical, mes]
slope: true               # the steepest triangle whose e_rms stays within the paper's Fig. 12A bound (dea analyze-slope)
control:
  tune: true              # Table III as the paper gives it, and gains tuned on the identified model (robust)
  tune_trials: 150         # gains and velocity estimate (in 60, the planar paper-profile set lost to the open loop)
  tune_ensemble: 6
  variants: [eerlsmc_adaptive]  # beyond the paper, reported beside its EERLSMC
