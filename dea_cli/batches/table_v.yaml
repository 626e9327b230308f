# dea reproduce: Table V of the paper (Section IV-C): the 2-DOF DEA, each axis tracking eq. (34) while the
# other holds 1 mm; e_m / e_rms and the cross-coupling errors C_m / C_rms of eq. (36).
name: table_v
title: "Table V: tracking and cross-coupling errors of the 2-DOF DEA"
tables: [III, V]
figures: [10]
cases: [2dof]
control:
  tune: true
  tune_trials: 60
  tune_ensemble: 6
  variants: [eerlsmc_adaptive]  # beyond the paper, reported beside its EERLSMC
