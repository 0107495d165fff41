# The UARM rig of Nogueira et al. (Sensors 2013), as the default of every command.
# SI units throughout; a key ending in _deg is in degrees, _hz in hertz.
name: UARM
seed: 0

timing:
  rate_hz: 1000.0           # control rate (Section 7 does not give it; 1 kHz is the design target)
  deadline_fraction: 0.8
  lockstep_timeout_s: 0.5
  configure_timeout_s: 2.0
  heartbeat_period_s: 0.1
  spin_s: 0.0002

bus:
  kind: can                 # can | serial
  can:
    interface: virtual      # socketcan, pcan, kvaser, slcan, socketcand, virtual, ...
    channel: uarm
    bitrate: 1000000
  serial:
    url: "loop://"
    baudrate: 2000000
  load_ceiling: 0.8

arm:                        # Table 2
  links:
    - {mass: 0.850, inertia: 0.0075, length: 0.203, com: 0.096}
    - {mass: 0.850, inertia: 0.0075, length: 0.203, com: 0.096}
    - {mass: 1.700, inertia: 0.0900, length: 0.240, com: 0.177}
  gravity: [0.0, 0.0]       # horizontal plane (docs/design.md: a vertical one contradicts Fig. 10)

joints:
  - name: joint1
    node_id: 1
    encoder: {counts_per_rev: 4096, gear_ratio: 24.0, sign: 1, zero_offset_deg: 0.0}
    motor: {torque_limit: 2.0, watchdog_s: 0.02}
    position_limits_deg: [-150.0, 150.0]
    velocity_limit: 3.0
  - name: joint2
    node_id: 2
    encoder: {counts_per_rev: 4096, gear_ratio: 24.0, sign: 1, zero_offset_deg: 0.0}
    motor: {torque_limit: 2.0, watchdog_s: 0.02}
    position_limits_deg: [-150.0, 150.0]
    velocity_limit: 3.0
  - name: joint3
    node_id: 3
    encoder: {counts_per_rev: 4096, gear_ratio: 24.0, sign: 1, zero_offset_deg: 0.0}
    motor: {torque_limit: 2.0, watchdog_s: 0.02}
    position_limits_deg: [-150.0, 150.0]
    velocity_limit: 3.0

sensor:                     # Section 6, Table 1
  node_id: 4
  d1: 0.04
  d2: 0.04
  cell_range: 14.7          # N (1.5 kgf)
  cell_sensitivity: 1.36e-4 # V/N: 2 mV full scale at 14.7 N
  ina_gain: 4000.0          # 14.7 N -> 8.0 V at the ADC
  adc_bits: 16
  adc_range_v: 10.0
  zero_offsets: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  calibration: null

task:                       # Section 7.1
  constraint:
    beta: null              # null: the line through trajectory.start and .end (see README)
    b: null
    alpha_deg: 90.0
    on_line_tolerance: 1.0e-4
  trajectory:
    start: [0.46, 0.38]
    end: [0.53, 0.13]
    duration: 4.0
    elbow: positive
  disturbance:
    enabled: true
    amplitudes: [0.1, -0.1, 0.1]       # N·m (printed "0,01"; the text's 64 % and Fig. 9 say 0.1)
    frequencies_hz: [1.8, 1.35, 0.9]   # sin(3.6 pi t), sin(2.7 pi t), sin(1.8 pi t)
    centre: 2.0
    width: 0.3333333333
    onset: 1.0
  force_reference: [0.0, 0.0]          # lambda_d = [Fx, Mz]_d

control:                    # eqs. (13)-(14), Table 3
  controller: fs1
  p: 2.5
  k0: 0.35
  k_lambda: [2.0, 2.0]
  rho: [0.75, 0.75, 0.75]
  k_vsc: 0.003              # N·m, k(xe) of eq. (14): not in the paper; applied as -k sgn(L x2) (stable sign)
  boundary_layer: 0.0       # rad/s; 0 keeps sgn(), > 0 uses sat(L x2 / width)
  m_theta: 5.0              # bound on ||Theta|| (eq. 13): not in the paper; never reached in the experiment

estimation:                 # q-dot from the encoder angles (bench/velocity.py chose the default)
  method: observer          # backward | butterworth | savgol | tracking | levant | observer
  rest_window_s: 0.05       # a count unchanged this long reads exactly 0 rad/s (0: never)
  rest_tolerance_counts: 0.5
  max_gap_periods: 20.0     # a longer sample interval is an error: reset after a stall
  butterworth: {order: 2, cutoff_hz: 150.0}
  savgol: {window_s: 0.030, polyorder: 2}
  tracking: {order: 3, bandwidth_hz: 30.0}
  levant: {lipschitz: 20.0, lambda0: 1.1, lambda1: 1.5}
  observer: {bandwidth_hz: 20.0}   # eq. (6) under the held torque + a disturbance state (docs/estimation.md)

plant:                      # the simulated plant's departure from the nominal model
  mass_factors: [1.10, 1.10, 1.15]
  inertia_factors: [1.15, 1.15, 1.20]
  viscous_friction: [0.010, 0.010, 0.005]
  coulomb_friction: [0.004, 0.004, 0.002]
  coulomb_velocity: 0.001
  torque_constant_error: [0.05, -0.03, 0.04]
  substeps: 1               # RK4 steps per period: 1 is within 2e-7 rad of 32 (bench/plant.py)
  contact:                  # the rule: rigid (phi = 0), or a spring and damper on phi (docs/model.md)
    kind: rigid             # rigid | compliant
    stiffness: 100000.0     # N/m normal to the rule (compliant only)
    damping: 190.0          # N·s/m: 0.3 of critical for 1 kg at the tip (bench/contact.py)
    rotational_stiffness: 50.0  # N·m/rad about z
    rotational_damping: 1.34    # N·m·s/rad: 0.3 of critical for 0.1 kg·m²
  sensor:                   # the simulated DAQ's 12 load cells (rig/config/sim.py)
    preload: 7.35           # N per cell at zero load: half of cell_range, so |F_i| up to 14.7 N fits
    noise_std: 0.005        # N, white per cell per sample (~9 ADC counts)
    offset_std: 0.02        # N, each cell's fixed offset, drawn once from the seed
    truth:                  # the sensor as it really is: channels read T inv(N) W (sim_backend/sensor_truth.py)
      gain_errors: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # fraction per channel F1..F6; 0: the nominal sensor
      crosstalk:                                     # row i, col j: fraction of F_j that channel i reads
        - [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        - [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        - [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        - [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        - [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        - [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

safety:                     # the supervisor's limits (rig/config/safety.py); joint limits are under joints
  torque_limits: [1.0, 1.0, 1.0]      # N·m, commands clamped here; Fig. 10 peaks near 0.2, drives at 2.0
  force_fraction: 0.9                 # of each axis's range (Table 1): Fx 39.7 N ... Mz 0.53 N·m
  force_limits: null                  # or [Fx, Fy, Fz, Mx, My, Mz] in N and N·m, each within the range
  constraint_force_limits: [20.0, 0.4]  # |Fx| N, |Mz| N·m
  tracking_error_limit_deg: 5.0
  missing_cycles: 5                   # consecutive cycles a state frame may be missing or stale
  state_not_finite_cycles: 5          # consecutive cycles q, q-dot or the wrench may be NaN (no reading yet)
  heartbeat_timeout_s: 0.35           # 3.5 heartbeat periods
  overrun_cycles: 3                   # consecutive late cycles (wall clock only)
  overrun_window: [10, 100]           # M late cycles among the last N: a loop late every other cycle
  frozen_cycles: 50                   # one DAQ code 50 fresh cycles running: stuck (noise is ~12 counts)

run:                        # what a run writes beside its record samples.bin (rig/config/run.py)
  outputs: [csv, mat, trace]        # of csv, mat, trace (bus.log), figures; [] for the record alone
