# dea reproduce: Tables I and II of the paper (Section IV-B ii, IV-C).
# Record eq. (32) sinusoids on the rig (the simulated one by default), identify eq. (4) by Bayesian
# optimization of eq. (33), and report e_m / e_rms of eq. (35) beside the paper's values.
name: table_ii
title: "Tables I and II: identified parameters and model prediction errors"
tables: [I, II]
figures: [7, 8, 9]
cases: [planar, conical, mes, 2dof]
