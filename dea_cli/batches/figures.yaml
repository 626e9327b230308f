# dea reproduce: the paper's figures that the tables do not already produce: the eq. (31) sweeps (Fig. 6,
# with the conical DEA's resonances of Fig. 6B), triangles and the changing sinusoid (Fig. 12), and the
# 2-DOF drawings (Fig. 13). Tracking uses the identified model, with the gains tuned on it when a table batch
# runs in the same reproduction (Table III otherwise).
name: figures
title: "Figures 6, 12 and 13: sweeps, complex trajectories and 2-DOF drawings"
figures: [6, 12, 13]
cases: [planar, conical, mes, 2dof]
sweep: true
track:
  planar: [triangle, chirp]
  conical: [triangle]
  mes: [triangle]
  2dof: [xsine-ytriangle, xstep-ysine, circle, butterfly, flower]
