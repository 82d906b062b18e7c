# Observer configuration: the mode to run, the fixed step, and every variant's gains.
# Read by estimator/observer_config.py (load_observer_config); every gain set here is checked at dt
# (discrete-time bounds of notes item 8, eqs. (10), (25) where parameters suffice).
# `auto` (or a key left out): the gain follows from the vehicle file and dt by the rule of
# estimator/gain_rules.py (docs/tuning.md; `estimator gains` prints them with their margins).
# A number instead is an override, checked the same way.  Units SI.  See docs/estimator.md for
# what each gain does; the comments give the saloon's (config/vehicle.yaml) values at 100 Hz.

mode: fused          # estimator/variants/<mode>.py: paper, ekf, wheel, fused (docs/accuracy.md)
dt: 0.01             # s, fixed step (100 Hz, the sensor frames' cycle).  1 kHz works too.
warmup: 0.5          # s, outputs flagged invalid after a start or reset while the observers
                     # converge (roll poles -8/-10 1/s: error e^(-8t) is 1.8 % at 0.5 s)

paper:
  slip:
    v_min: 0.3       # m/s, low-speed guard of slips, sideslips and beta (notes item 6)
  wheel_force:       # eqs. (9)-(11) per wheel; omega_hat' = T/J - (l e + rho e/(|e|+eta))
    l: auto          # 1/s, Luenberger gain: 10 (less only where 1.9/dt caps the loop)
    rho: auto        # rad/s^2, sliding gain 1.327 R_eff m g / (2 J_R) (eq. (10)): 3000
    eta: auto        # rad/s, boundary layer: 40, or rho/(1.9/dt - l) where larger;
                     #   K_w = l + rho/eta = 85 1/s, (l + rho/eta) dt = 0.85
    filter_time: auto  # s, low-pass on the equivalent control (F_x read-out), 0.85/K_w: 0.01
    brake_sign_speed: 1.0  # rad/s, smoothing of sign(omega) in the brake torque
  lateral_force:     # eq. (12) with the small-slip rule
    sigma_min: 0.02  # -, eq. (12) trusted for |sigma| > this (else the Dugoff factor is held)
    v_trust: 2.0     # m/s, ... and for a wheel-centre speed above this
    relax_time: 2.0  # s, a held Dugoff factor relaxes to 1 (linear tire) with this time constant
    load_dependent: false  # C_sigma, C_alpha at each wheel's eq. (6) load (vehicle file tire_load;
                     #   the paper: constant), also in fused's friction bound and wheel speeds
  roll:              # eq. (14) corrected (notes item 2)
    poles: auto      # 1/s, error poles [-8, -10] (|p| dt <= 1.9); k_phi, k_varphi by pole
                     # placement from the vehicle's K_roll, J_x
  velocity:          # eqs. (16)-(19); e_x, e_y in m/s^2, e_r in rad/s
    l_x: 1.0
    rho_x: 0.05      # m/s^2
    eta_x: 0.1       # m/s^2
    l_y: auto        # -, half of K_y = l_y + rho_y/eta_y = 0.1: 0.05
    rho_y: auto      # m/s^2, the other half times eta_y: 0.005
    eta_y: 0.1       # m/s^2
    l_r: auto        # 1/s, k_r - rho_r/eta_r, k_r = 10.83 (C_F l_F^2 + C_R l_R^2)/(J_z 30 m/s):
                     # 70, (l_r + rho_r/eta_r) dt = 0.71: M_z_hat bias vs gyro noise (docs)
    rho_r: 0.02      # rad/s^2
    eta_r: 0.02      # rad/s
  road_angles:
    filter_time: 2.0 # s, low-pass on the sliding terms before asin(-u/g)

ekf:                 # estimator/variants/ekf.py: EKF, random-walk forces (ref. [6]); docs/accuracy.md
  q_accel: 0.1       # m/s^(3/2), process noise of v_x, v_y (accelerometer noise + model)
  q_yaw: 0.5         # rad/s^(3/2), process noise of r
  q_omega: 2.0       # rad/s^(3/2), process noise of the wheel speeds (eq. (7) model error)
  q_fx: auto         # N/sqrt(s), random walk of each F_x: 1.114 m g/4 (5000)
  q_fy: auto         # N/sqrt(s), random walk of each axle's F_y: 1.114 m g/2 (10000)
  q_road: 0.002      # rad/sqrt(s), random walk of grade and bank
  q_roll: 0.5        # rad/s^(3/2), process noise of the roll acceleration (eq. (13))
  r_omega: 0.05      # rad/s, wheel-speed noise (incl. DBC quantization)
  r_accel: 0.2       # m/s^2, accelerometer noise in the force balances
  r_yaw: 0.005       # rad/s, yaw-rate gyro noise
  r_roll_rate: 0.005 # rad/s, roll-rate gyro noise
  slip_std: 0.2      # m/s, slip pseudo-measurement base std
  slip_rel: 0.5      # -, relative error of the linear slip model
  lat_std: 0.05      # m/s, lateral pseudo-measurement base std
  lat_rel: 0.5       # -, relative error of the linear cornering model
  gate: 4.0          # -, innovation gate of the pseudo-measurements, in standard deviations
  util_max: 0.5      # -, pseudo-measurements skipped above this friction use |F|/(mu_max F_z)
  mu_max: 1.0        # -, friction coefficient of the friction use (dry asphalt)
  slip_max: 0.05     # -, slip pseudo-measurement skipped above this measured slip

wheel:               # estimator/variants/wheel.py: production-ESC baseline; docs/accuracy.md
  k_wheel: 5.0       # 1/s, wheel-speed correction of v_x (k dt <= 1)
  slip_speed: 0.3    # m/s, slip when |v_ref - v_x| > slip_speed + slip_ratio |v_x|
  slip_ratio: 0.03   # -
  slip_accel: 1.5    # m/s^2, slip when the reference's acceleration departs from a_x
  slip_hold: 0.3     # s, correction off this long after the slip ends
  torque_band: 50.0  # N m, |sum T| below this: mean of the middle two wheels
  tau_vy: 1.0        # s, leak of the lateral integration
  tau_roll: auto     # s, roll complementary filter (gyro vs eq. (13) steady state): 0.5
  tau_road: 1.0      # s, low-pass of grade and bank
  tau_force: auto    # s, low-pass of the wheel acceleration in F_x = (T - J domega/dt)/R,
                     #   9.53 J_R 30 m/s/(R^2 C_sigma): 0.05
  tau_deriv: 0.1     # s, low-pass of the reference acceleration

fused:               # estimator/variants/fused.py: the paper chain + additions; docs/accuracy.md
  base:              # the paper chain's gains, paper's keys and checks but road_angles
                     #   (grade and bank come from the observers below):
    slip:
      v_min: 1.0
    wheel_force:     # as paper's, but filter_time 1.7/K_w (0.02 s)
      l: auto
      rho: auto
      eta: auto
      filter_time: auto
      brake_sign_speed: 1.0
    lateral_force:
      sigma_min: 0.02
      v_trust: 2.0
      relax_time: 2.0
      load_dependent: false  # true: per-wheel F_y split by load (docs/accuracy.md); off while
                     #   it moves paper_sudden_steer v_y past the regression guard
    roll:
      poles: auto
    velocity:
      l_x: 0.0      # the a_x - F_x/m residual carries the rolling resistance the model lacks
      rho_x: 0.001  #   (docs/accuracy.md): v_x is corrected by the wheel speeds instead
      eta_x: 0.1
      l_y: auto     # K_y = l_y + rho_y/eta_y = min(1.2, 1.9 m v_min/(sum(C_alpha) dt)): a
      rho_y: auto   #   tighter lateral loop than paper (slalom v_y 0.24 -> 0.08 m/s): 1, 0.02
      eta_y: 0.1
      l_r: auto     # k_r = 15.4 (C_F l_F^2 + C_R l_R^2)/(J_z 30 m/s): 100, r_hat follows the
                    #   gyro (M_z_hat is poor in saturation)
      rho_r: 0.02
      eta_r: 0.02
  wheel_speed:       # observers.wheel_speed, grade_loop: slip-corrected wheel speeds -> v_x, grade
    grade_poles: [-2.0, -2.5, -1.0]   # 1/s: k_v = 5.5 1/s, k_grade = 9.5 1/s^2, k_rate = 5 1/s^3
    slip_tol: 0.05   # m/s, wheel used while the slip its linear correction may miss is below this
    mu_ref: 1.0      # -, friction coefficient of that estimate (Dugoff's f at |F|/(mu_ref F_z))
    gate_speed: 0.35 # m/s, residual gate
    gate_ratio: 0.02 # -
    gate_accel: 2.0  # m/s^2, |R domega/dt - a_x - r v_y|: spin or lock onset (covers 11 deg grade)
  road:              # observers.friction_bound, road_bank, standstill
    k_bank: 0.5      # 1/s, bank by integral action on u_y (its rate comes from the roll gyro)
    mu_max: 1.0      # -, friction bound on eq. (12)'s F_y: the Dugoff tire at mu_max, and
                     #   |F| <= mu_max F_z (dry asphalt; an upper bound, not the road's mu)
    rest_time: 0.5   # s, road angles relax to their static values at standstill
  limit:             # observers.friction_fade: v_y by the kinematics alone at the friction limit
    use_start: 0.7   # -, friction use max_i |F_i|/(mu_max F_z,i) that eq. (12) claims, at
    use_full: 1.1    #   which the lateral tire feedback starts to fade, and is gone
    bank_hold: 1.0   # s, the bank loop waits this long after the limit
  friction:          # observers.friction_estimate: friction use and peak mu per wheel
    ratio_lo: 0.25   # -, |F| / linear tire's force at which mu is read: around the peak of the
    ratio_hi: 0.5    #   slip-force curve (past its linear range, short of a sliding tire)
    use_min: 0.1     # -, |F| / F_z below this: no estimate (the force is noise)
    v_min: 5.0       # m/s, slips trusted from this speed (0.05 rad/s of wheel-speed noise
                     #   is 0.3 % of slip at 5 m/s: a noisy slip passes for a tire past its peak)
    filter_time: 0.02  # s, low-pass of the friction use before its peak is taken
    dwell_time: 0.08 # s, time with ratio_lo <= r <= ratio_hi before mu claims validity (a
                     #   faster pass is one the force observer's lag cannot follow)
    plateau_time: 0.05  # s, time without a new peak of the use before mu claims validity
    rise_tol: 0.01   # -, a new peak is one above mu + rise_tol
  calibration:       # observers.calibration*: online self-calibration (docs/calibration.md)
    enabled: true    # false: nominal values, nothing learnt, restored or saved
    radius_relative_time: 4.0   # s, relative wheel radii from straight driving (their mean
                                #   is not observable: observers.calibration_radius)
    mass_time: 5.0              # s, mass from the force balance (accelerating, regen braking)
    mass_window: 8.0            # s, window of that fit
    ax_bias_time: 20.0          # s, a_x bias from the force balance and the tires' f_r
    ay_bias_time: 300.0         # s, a_y bias: the bank held longer than this (a bias lasts
                                #   the sensor's life, a bank rarely 5 minutes)
    yaw_bias_time: 1.0          # s, yaw-gyro bias at rest
    cornering_time: 10.0        # s, cornering stiffness: the understeer part of the steering
    cornering_window: 30.0      #   angle against the axle forces of a_y, dr/dt; its window
