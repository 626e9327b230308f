# THE PAPER'S VALUES (Zou et al., Tables I-V and figures quoted in the text), copied verbatim from
# shared/paper_tables.yaml. They are references to compare against, never results: dea computes its own.
# Configs take Table I as the simulated actuator's parameters (configs/*.yaml say so).
# Tables I-V of the paper in ../shared/paper.md, typed in as data.
# Units: SI with displacement x in metres, voltage U in kV, force in N, mass in kg.
# (Checked: with U in kV and x in m, the static gain p*x = c*U^2 gives mm-scale strokes.)
# Error tables are percentages; cross-coupling errors C_m / C_rms are micrometres.
# Axis keys: planar, conical, mes (DEA with minimum energy structure), 2dof_x, 2dof_y.

table_I_model_parameters:
  columns: [planar, conical, mes, 2dof_x, 2dof_y]
  m:    [0.0164, 0.30, 0.023, 0.026, 0.026]
  a:    [2.93, 0.0, 1.43, 0.31, 3.07]
  b:    [0.0018, 0.001, 0.0016, 0.30, 0.29]
  c:    [0.0106, 0.032, 0.031, 0.017, 0.015]
  p:    [431.27, 325.64, 81.86, 112.65, 101.00]
  q:    [184.51, 0.055, 26.76, 5.87, 5.39]
  eta0: [0.0038, 0.041, 0.021, 2.48, 2.43]
  k1:   [93.22, 129.67, 2579.35, 325.80, 296.34]
  k2:   [29.75, 238.15, 103.54, 66.83, 62.44]
  k3:   [68.81, 15.42, 32.22, 35.19, 31.85]
  k4:   [0.115, 0.63, 0.011, 0.011, 0.011]
  eta1: [0.684, 0.46, 2.12, 7.18, 6.40]
  eta2: [5.68, 7.24, 5.05, 36.39, 35.48]
  eta3: [12.81, 13.41, 58.44, 342.76, 325.32]
  eta4: [702.60, 148.27, 378.20, 2097.28, 1961.49]

# Model prediction errors of the identified model against measured data, sinusoidal voltage eq. (32).
table_II_prediction_errors:
  frequencies_hz: [0.1, 1.0, 5.0, 10.0]
  planar:  {e_m: [6.05, 10.72, 10.71, 17.75], e_rms: [2.98, 2.98, 4.13, 5.97]}
  conical: {e_m: [7.98, 9.08, 6.34, 14.78],   e_rms: [3.32, 3.67, 2.96, 7.60]}
  mes:     {e_m: [14.88, 11.54, 12.10, 15.81], e_rms: [6.07, 4.17, 5.66, 9.42]}
  2dof_x:  {e_m: [7.60, 9.73, 6.79, 5.49],    e_rms: [4.27, 5.33, 2.40, 3.07]}
  2dof_y:  {e_m: [8.34, 11.67, 6.81, 5.10],   e_rms: [4.23, 6.35, 2.34, 2.63]}

table_III_controller_parameters:
  columns: [lambda, K1, K2, beta, omega, xi, gamma, alpha]
  planar:  [1.8, 1, 0.35, 20, 0.00115, 1, 0.01, 1.85]
  conical: [2, 0.1, 0.5, 1.5, 0.0004, 0.05, 0.05, 0.25]
  mes:     [12, 2, 0.34, 20, 0.0045, 1, 0.01, 2]
  2dof_x:  [1.5, 110, 0.5, 1.5, 0.00045, 0.1, 0.09, 0.5]
  2dof_y:  [1.6, 130, 0.5, 1.5, 0.00065, 0.1, 0.09, 0.5]

# Sinusoidal trajectory tracking eq. (34); "open_loop" is the paper's "No controller" column,
# computed on normalized data (displacement normalized by the 0.1 Hz min/max, voltage by its min/max).
table_IV_tracking_errors:
  planar:
    frequencies_hz: [0.1, 1.0, 3.0, 5.0]
    open_loop: {e_m: [20.36, 27.82, 26.78, 29.36], e_rms: [10.03, 14.95, 14.49, 14.75]}
    eerlsmc:   {e_m: [8.84, 10.00, 17.92, 25.69],  e_rms: [3.44, 4.03, 6.67, 9.16]}
  conical:
    frequencies_hz: [0.1, 1.0, 3.0, 4.0]
    open_loop: {e_m: [26.99, 32.99, 52.82, 36.06], e_rms: [14.44, 16.90, 24.42, 24.56]}
    eerlsmc:   {e_m: [2.59, 3.82, 6.95, 8.67],     e_rms: [0.84, 1.44, 2.82, 3.87]}
  mes:
    frequencies_hz: [0.1, 0.5, 1.0, 2.0]
    open_loop: {e_m: [33.11, 45.76, 49.36, 57.17], e_rms: [14.65, 23.89, 26.44, 31.87]}
    eerlsmc:   {e_m: [4.41, 4.83, 5.29, 22.78],    e_rms: [2.51, 2.37, 2.86, 8.75]}

# 2DOF-DEA: one axis tracks eq. (34) while the other is held at its reference
# (0 mm open loop, 1 mm under control); C_m / C_rms in micrometres, eq. (36).
table_V_2dof_errors:
  frequencies_hz: [0.1, 0.5, 1.0, 2.0]
  2dof_x:
    open_loop: {e_m: [29.69, 40.57, 48.19, 54.69], e_rms: [13.74, 21.91, 27.59, 30.93], C_m: [80, 53, 50, 45], C_rms: [37, 25, 24, 24]}
    eerlsmc:   {e_m: [8.53, 9.18, 10.77, 12.14],   e_rms: [3.29, 4.29, 5.24, 6.78],     C_m: [26, 22, 22, 24], C_rms: [10, 10, 9, 9]}
  2dof_y:
    open_loop: {e_m: [31.14, 42.31, 50.16, 56.05], e_rms: [14.54, 23.11, 29.15, 32.00], C_m: [64, 33, 39, 24], C_rms: [28, 15, 17, 10]}
    eerlsmc:   {e_m: [9.82, 9.66, 11.72, 14.67],   e_rms: [3.37, 4.38, 5.49, 7.30],     C_m: [39, 28, 23, 19], C_rms: [15, 10, 9, 9]}

# Other figures stated in the text.
text_figures:
  sampling_time_s: 0.001
  amplifier_gain_v_per_v: 1000          # Trek 10/10B-HS
  sensor_range_mm: [-20, 20]            # Keyence LK-H085, analog out -10..10 V
  adc_dac_bits: 16                      # dSPACE MicroLabBox 1202
  voltage_limit_kv: {planar: 5, conical: 5, mes: 5, 2dof_x: 4, 2dof_y: 4}
  sweep_eq31_kv: {A1: {planar: 2, conical: 2, mes: 2, 2dof: 2}, A2: {planar: 3, conical: 3, mes: 3, 2dof: 2}}
  sinusoid_eq32_kv: {B1: {planar: 2, conical: 2, mes: 2, 2dof: 1.5}, B2: {planar: 3, conical: 3, mes: 3, 2dof: 2.5}}
  conical_resonances_hz: [3.0, 6.0]     # Fig. 6B
  conical_end_effector_mass_kg: 0.100
  rheological_units: 4
  triangle_max_slope_mm_per_s: {planar: 0.5, conical: 2.0, mes: 3.0}
  triangle_tracking_bound_pct: {e_m: 9.88, e_rms: 3.81}   # Fig. 12A, planar/conical/mes
  crosscoupling_reduction_min_pct: 50   # Table V: C_m and C_rms drop by more than half
