# Plant-only parameters of the simulator (sim/).  The shared physical quantities (mass, inertias,
# geometry, roll stiffness and damping, wheel inertia and radius, drag, steering ratio, brake gain)
# come from config/vehicle.yaml through estimator.vehicle_config.load_vehicle; nothing here repeats them.
# SI units throughout; each value has its unit and the reason it was chosen.  Every key is required.

integration:
  step: 0.001                # s, fixed RK4 step (issue 3: 1 ms default).
  sample_rate: 100.0         # Hz, sensor and truth sample rate (dbc/vehicle.dbc: 10 ms cycles).

tire:                        # Magic Formula (Pacejka, Tire and Vehicle Dynamics, 2006, ch. 4, MF 5.2
                             # without shifts, camber or turn slip), 235/45 R18 class summer tire.
  fz0:                       # N, nominal load: the static wheel load of config/vehicle.yaml
    front: 4750.0            # (1830 kg, l_F 1.25, l_R 1.41: 4757 N front, 4217 N rear).
    rear: 4200.0
  pcx1: 1.65                 # -, longitudinal shape factor C_x (Pacejka's typical passenger value).
  pdx1: 1.0                  # -, peak longitudinal friction / road mu at nominal load.
  pdx2: -0.07                # -, its decrease per unit dfz (load sensitivity of friction).
  pex1: 0.1                  # -, longitudinal curvature E_x: peak at slip ~0.12 on mu 0.9.
  pex2: 0.0                  # -, its load dependence.
  pkx1:                      # -, K_x / F_z at nominal load.  K_x(F_z0) = 17.26 * 4750 = 82.0 kN and
    front: 17.26             # 17.62 * 4200 = 74.0 kN: 2.5 % and 2.8 % above C_sigma of vehicle.yaml
    rear: 17.62              # (80 / 72 kN), deliberately close but not equal.
  pkx2: 0.0                  # -, linear load dependence of K_x / F_z.
  pkx3: -0.2                 # -, exponential load dependence of K_x (stiffness grows less than load).
  pcy1: 1.3                  # -, lateral shape factor C_y.
  pdy1: 0.97                 # -, peak lateral friction / road mu at nominal load.
  pdy2: -0.07                # -, load sensitivity of lateral friction.
  pey1: -0.8                 # -, lateral curvature E_y: peak near 9 deg slip angle on mu 0.9.
  pey2: 0.0                  # -, its load dependence.
  pky1:                      # -, K_y = pky1 F_z0 sin(2 atan(F_z / (pky2 F_z0))).  At F_z0 this gives
    front: 17.63             # 0.8 * 17.63 * 4750 = 67.0 kN (3.1 % above C_alpha 65 kN) and
    rear: 24.55              # 0.8 * 24.55 * 4200 = 82.5 kN (3.1 % above 80 kN): close, not equal.
  pky2: 2.0                  # -, load (in F_z0) at which K_y peaks.
  rbx1: 16.0                 # -, combined slip: G_x,alpha = cos(rcx1 atan(B_x,alpha alpha)),
  rbx2: 10.0                 # -, B_x,alpha = rbx1 cos(atan(rbx2 kappa))  (Pacejka eq. 4.E54-57),
  rcx1: 1.0                  # -  r_B coefficients per unit road mu (divided by mu: see tire.py).
  rby1: 14.0                 # -, G_y,kappa = cos(rcy1 atan(B_y,kappa kappa)),
  rby2: 8.0                  # -, B_y,kappa = rby1 cos(atan(rby2 alpha))  (Pacejka eq. 4.E58-67).
  rcy1: 1.0                  # -  Chosen so that the resultant stays within mu F_z (friction
                             #    circle) at every combination of slips, on every mu.
  relaxation_long: 0.12      # m, longitudinal relaxation length sigma_kappa (passenger tire 0.1-0.2).
  relaxation_lat: 0.40       # m, lateral relaxation length sigma_alpha (passenger tire 0.3-0.7).
                             # Both are the linear-range values; they shrink with the secant
                             # F / (K s) as the tire slides (Pacejka 2006, sec. 7.2: the contact
                             # deflection is F / stiffness), down to:
  relaxation_min: 0.005      # m, floor of the relaxation lengths (a sliding tire's deflection),
  relaxation_rate: 1500.0    # 1/s, and |u| / sigma stays below this (RK4 at 1 ms: < 2.78/dt).
  low_speed: 3.0             # m/s, below this the slip states get contact damping, fading linearly
                             # to zero at this speed (MF-Tyre's low-speed treatment, simplified).
  damping_long: 15000.0      # N s/m, longitudinal contact damping at standstill (zeta ~0.45 of the
                             # car on its tire springs; wheel mode 1190 1/s, inside RK4 at 1 ms).
  damping_lat: 4000.0        # N s/m, lateral contact damping at standstill.
  rolling_resistance: 0.010  # -, rolling-resistance coefficient f_r (low-rolling-resistance EV tire).
  rolling_speed: 0.5         # m/s, rolling resistance ramps in as tanh(R omega / this) (no chatter).

suspension:
  roll_stiffness_front: 0.55 # -, front share of the roll stiffness and damping (understeer bias).
  pitch_stiffness: 200000.0  # N m/rad, quasi-static pitch: pitch gradient m_s h_p g / K = 1.8 deg/g.
  pitch_arm: 0.40            # m, sprung-mass CoG height above the pitch axis.
  load_lag: 0.02             # s, first-order lag of the specific forces that drive load transfer and
                             # pitch (suspension travel; also breaks the algebraic F_z <-> F_x loop).
  ackermann: 0.5             # -, fraction of full Ackermann geometry (0 parallel, 1 full).

motor:                       # in-wheel permanent-magnet motors with reduction gear, at the wheel.
  max_torque: 750.0          # N m, peak torque at the wheel.
  max_power: 55000.0         # W, peak power per wheel (torque limited to P / |omega| above base speed).
  lag: 0.012                 # s, first-order torque response of the current loop and inverter.
  scale_error: 0.02          # -, std of the per-inverter scale error of the reported torque.
  noise: 1.5                 # N m, std of the reported-torque noise.

brake:                       # friction brakes; torque capacity = brake_gain (vehicle.yaml) * pressure.
  lag: 0.05                  # s, first-order hydraulic lag from commanded to caliper pressure.
  stiffness: 20000.0         # N m/rad, pad-disc stiction spring (elasto-plastic friction: the brake
                             # holds a stopped wheel up to its capacity; natural mode 126 rad/s).
  damping: 600.0             # N m s/rad, stiction damping: a stopped car's 3 Hz fore-aft mode on
                             # the stiction and tire springs settles in 1 s (wheel rate 480 1/s).
  pressure_noise: 20000.0    # Pa, std of the ESC pressure estimate noise (0.2 bar).

sensors:
  accel_noise: 0.05          # m/s^2, std of accelerometer white noise per sample (automotive MEMS).
  accel_bias: 0.03           # m/s^2, std of the per-run constant accelerometer bias.
  gyro_noise: 0.002          # rad/s, std of gyro white noise per sample (0.11 deg/s).
  gyro_bias: 0.001           # rad/s, std of the per-run constant gyro bias (0.06 deg/s).
  wheel_speed_noise: 0.05    # rad/s, std of wheel-speed noise (tone-wheel jitter).
  steering_noise: 0.002      # rad, std of steering-wheel angle noise (0.11 deg).
