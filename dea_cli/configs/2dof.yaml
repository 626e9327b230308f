# dea case config: 2-DOF DEA (Case IV, acrylic elastomer), axes X and Y
# Units: SI with voltages in kV (x in m, force in N, mass in kg, time in s, frequency in Hz).
# `dea schema` prints the JSON Schema of this file. Parameters under `model` are the paper's
# identified values (Table I), used as the simulated actuator and as the default model.
name: 2dof
description: 2-DOF DEA (Case IV, acrylic elastomer), axes X and Y
rig:                        # the rig as built (Section IV-B)
  Ts: 0.001                 # sampling time, s (dSPACE MicroLabBox, 1 kHz)
  dac: {bits: 16, range_v: [-10.0, 10.0]}
  adc: {bits: 16, range_v: [-10.0, 10.0]}
  amplifier: {gain: 1000.0, output_limit_kv: 10.0}     # Trek 10/10B-HS
  sensor: {range_m: [-0.02, 0.02], analog_range_v: [-10.0, 10.0]}   # Keyence LK-H085
axes:
  - name: x
    voltage_limit_kv: 4.0      # breakdown-safe limit (Section IV-B)
    model:                 # Table I of the paper (2dof_x), eq. (4); SI units, U in kV
      m: 0.026
      eta0: 2.48
      p: 112.65
      q: 5.87
      a: 0.31
      b: 0.3
      c: 0.017
      k: [325.8, 66.83, 35.19, 0.011]       # N/m, rheological units 1-4
      eta: [7.18, 36.39, 342.76, 2097.28]   # N s/m
    coupling:              # the model's cross-coupling onto x (eq. 36); the paper's eq. (4) has none: identified
      y: {fraction: 0.03001, ci95: [0.0300029, 0.0300118], source: "dea identify configs/2dof.yaml (twin)"}
  - name: y
    voltage_limit_kv: 4.0      # breakdown-safe limit (Section IV-B)
    model:                 # Table I of the paper (2dof_y), eq. (4); SI units, U in kV
      m: 0.026
      eta0: 2.43
      p: 101.0
      q: 5.39
      a: 3.07
      b: 0.29
      c: 0.015
      k: [296.34, 62.44, 31.85, 0.011]       # N/m, rheological units 1-4
      eta: [6.4, 35.48, 325.32, 1961.49]   # N s/m
    coupling:              # the model's cross-coupling onto y (eq. 36)
      x: {fraction: 0.02999, ci95: [0.029989, 0.029996], source: "dea identify configs/2dof.yaml (twin)"}
experiments:                # Section IV-B defaults
  sweep: {A1: 2.0, A2: 2.0, f1: 0.1, f2: 15.0, T: 150.0}    # eq. (31), kV; f_inst runs 0.05..14.95 Hz
  sinusoid:                 # eq. (32), kV
    B1: 1.5
    B2: 2.5
    frequencies_hz: [0.1, 1.0, 5.0, 10.0]    # Table II
    cycles: 3
    min_duration_s: 10.0
identify:                   # dea identify (Section IV-B ii): the same generic bounds for every case
  fixed: [m]                # m, the measured moving mass, fixes the scale of the force coefficients
  bounds:                   # [low, high]; log scale when low > 0. Units by stiffness k (N/m) and tau = eta/k (s)
    eta0: [1.0e-4, 10.0]
    p: [1.0, 1.0e+4]
    q: [0.0, 500.0]
    a: [0.0, 10.0]
    b: [0.0, 1.0]
    c: [1.0e-4, 1.0]
    k: [[1.0, 1.0e+4], [1.0, 1.0e+4], [0.1, 1.0e+3], [1.0e-3, 100.0]]
    tau: [[1.0e-4, 0.05], [5.0e-3, 2.0], [0.05, 50.0], [10.0, 1.0e+6]]
  candidates:               # terms beyond eq. (4) that `--structure auto` tries beside the best number of units
    second_mode: {frequency_hz: [1.0, 50.0], damping_ratio: [0.005, 0.5], mass_ratio: [0.01, 1.0]}
    cubic: [0.0, 1.0e+9]    # N/m^3
    hysteresis: {stiffness: [1.0, 1.0e+4], yield_m: [1.0e-5, 1.0e-2]}   # N/m, m
    coupling_stiffness: [-100.0, 100.0]   # N/m: the cross-coupling through the other axis's displacement
  frequencies_hz: [0.1, 1.0, 5.0, 10.0]   # eq. (32) records fitted (Table II)
  validation: {sweep: true, frequencies_hz: [2.0]}   # held out: the eq. (31) sweep and 2 Hz
  trials: 300
  patience: 60              # stop the search once 60 trials have improved its best by less than 1%
  batch: 16
  sampler: tpe              # tpe | gp | cmaes (optuna)
  seed: 0
  refine_starts: 2
  refine_max_nfev: 600
control:                    # dea control / dea track (Section IV-B iii)
  frequencies_hz: [0.1, 0.5, 1.0, 2.0]   # eq. (34), Table V
  cycles: 3
  min_duration_s: 5.0
  span: 0.8                 # reference span: 80% of the 0.1 Hz open-loop stroke (checked per frequency)
  u_margin: 0.9             # a reference may need at most 90% of the voltage limit (model inverse)
  velocity: alpha_beta      # backward | alpha_beta (velocity estimate from the measured x)
  velocity_bandwidth_hz: 40.0
  hold_m: 0.001             # 2-DOF: the other axis holds 1 mm under control (Table V)
  triangle_slope_m_per_s: 0.001   # triangle slope limit (the paper's remark: 0.5 / 2.0 / 3.0 mm/s)
  track_period_s: 10.0
  eerlsmc:                  # Table III of the paper; form: see docs/guide/control.md (printed | delta_rate)
    x: {lam: 1.5, K1: 110, K2: 0.5, beta: 1.5, omega: 0.00045, xi: 0.1, gamma: 0.09, alpha: 0.5, form: delta_rate}
    y: {lam: 1.6, K1: 130, K2: 0.5, beta: 1.5, omega: 0.00065, xi: 0.1, gamma: 0.09, alpha: 0.5, form: delta_rate}
  gains: retuned            # the set `--controller eerlsmc` uses (table_iii | retuned); Table III cannot meet Table V on a 1 ms loop here (docs/guide/control.md): the retuned set is selected
  retuned:                  # lam, K1, K2, omega by `dea control --tune` on this Table I model (robust ensemble)
    x: {lam: 17.07, K1: 7.116, K2: 1.169, omega: 0.003278, source: "dea control configs/2dof.yaml --tune --tune-trials 150 (ensemble 6, spread 0.05)"}
    y: {lam: 16.9, K1: 152.3, K2: 0.07196, omega: 0.002238, source: "dea control configs/2dof.yaml --tune --tune-trials 150 (ensemble 6, spread 0.05)"}
  eerlsmc_xr:               # spring terms of eq. (9) on x_r: lam, K1, K2, omega by `dea control configs/2dof.yaml --controller eerlsmc_xr --tune --tune-trials 150` (150 trials, ensemble 6, spread 0.05)
    x: {lam: 19.02, K1: 101.1, K2: 5.798, omega: 0.06728, beta: 1.5, xi: 0.1, gamma: 0.09, alpha: 0.5, form: delta_rate}
    y: {lam: 16.71, K1: 158, K2: 0.006841, omega: 0.01411, beta: 1.5, xi: 0.1, gamma: 0.09, alpha: 0.5, form: delta_rate}
  pid:                      # baseline gains on U^2 (kV^2 per m, per m s): 0.5 and 5 times p/c
    x: {kp: 3313, ki: 3.313e+04, kd: 0.0}
    y: {kp: 3367, ki: 3.367e+04, kd: 0.0}
plant:                      # the simulated rig (backend `sim`); hardware backends ignore it
  profile: twin             # twin: eq. (4) exactly plus the rig; lab, paper: also the effects under `lab`, `paper`
  seed: 0
  amplifier: {bandwidth_hz: 2000.0, slew_rate_kv_per_s: 500.0}
  sensor: {noise_std: 5.0e-7}       # m (0.5 um)
  coupling: [[0.0, 0.03], [0.03, 0.0]]   # fraction of the other axis's actuation force (cross-coupling, Table V)
  lab:                      # unmodeled effects switched on by `--profile lab` (docs/guide/profiles.md)
    x:
      extra_units:
        - {k: 11.27, eta: 0.02253}
        - {k: 5.633, eta: 169}
      cubic: 1.56e+06
      second_mode: {frequency_hz: 25.0, damping_ratio: 0.05, mass_ratio: 0.1}
      sensor_lag_s: 0.0005
    y:
      extra_units:
        - {k: 10.1, eta: 0.0202}
        - {k: 5.05, eta: 151.5}
      cubic: 1.4e+06
      second_mode: {frequency_hz: 25.0, damping_ratio: 0.05, mass_ratio: 0.1}
      sensor_lag_s: 0.0005
  # paper profile: begin (written by bench/calibrate_paper.py: optuna TPE, 30 trials, seed 0, proxy loss 0.823)
  # effects eq. (4) lacks, sized so this actuator is as far from eq. (4) as the paper's real one (Tables II,
  # IV/V, Fig. 6B); switched on by `--profile paper`; docs/guide/profiles.md: 'The paper profile'
  # searched within (relative to p, the stroke and m as bench/calibrate_paper.py's effects() says):
  #   hk 0.05-3: hysteresis stiffness / p: a loop's initial slope up to a few times the linear spring
  #   hy 0.003-0.3: hysteresis yield / stroke: loops from a few um to a third of the stroke wide
  #   ck 0.02-1: creep unit k / p: up to the linear spring itself (VHB creeps by tens of %)
  #   tau 3-100: creep time constant, s: seconds to minutes (VHB creep, Wissler & Mazza 2007)
  #   cubic 0-1: cubic stiffening at full stroke / p: up to doubling the spring (Gent stiffening)
  #   lag 0-0.001: sensor lag, s: the LK-H085 averaging over at most one 1 kHz loop sample (half its window, 0.5 ms), plus the analog output's and the DAQ's filters
  #   drift 0-0.3: actuation force drift with use: up to 30 % as a film warms (Plante & Dubowsky 2006)
  #   drift_tau 30-600: drift time constant, s: a film warming over minutes
  #   f2 1.5-40: second mode, Hz: the frame's or membrane's (conical: 2.5-3.5, Fig. 6B)
  #   z2 0.02-0.3: second mode damping ratio: lightly to well damped elastomer modes
  #   m2 0.02-0.5: second mode mass / m: up to half the end effector moving apart
  paper:
    x:
      hysteresis: {stiffness: 100.3, yield_m: 0.0004465}
      extra_units:
      - {k: 4.395, eta: 76.9}
      cubic: 1468000.0
      sensor_lag_s: 0.0001185
      drift: {gain: 0.2163, time_constant_s: 100.6, voltage_kv: 4.0}
      second_mode: {frequency_hz: 4.787, damping_ratio: 0.02007, mass_ratio: 0.09102}
    y:
      hysteresis: {stiffness: 89.89, yield_m: 0.0004414}
      extra_units:
      - {k: 3.941, eta: 68.95}
      cubic: 1346000.0
      sensor_lag_s: 0.0001185
      drift: {gain: 0.2163, time_constant_s: 100.6, voltage_kv: 4.0}
      second_mode: {frequency_hz: 4.787, damping_ratio: 0.02007, mass_ratio: 0.09102}
  # paper profile: end
