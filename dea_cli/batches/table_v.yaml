# dea reproduce: Table V of the paper (Section IV-C): the 2-DOF DEA, each axis tracking eq. (34) while the
# other holds 1 mm; e_m / e_rms and the cross-coupling errors C_m / C_rms of eq. (36).
name: table_v
title: "Table V: tracking and cross-coupling errors of the 2-DOF DEA"
tables: [III, V]
figures: [10]
cases: [2dof]
quick:  # --quick: two coupled axes, tuned in turn, need more trials than one (in 24, the lab profile's X axis,
  tune_trials: 48  # holding 1 mm while Y tracks, keeps more than half its open-loop cross-coupling)
control:
  tune: true
  tune_trials: 60
  tune_ensemble: 6
  variants: [eerlsmc_adaptive, eerlsmc_coupl, eerlsmc_dob]  # beyond the paper, reported beside its EERLSMC
