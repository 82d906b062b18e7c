# Plant-only parameters of the heavy reference SUV (config/vehicles/suv.yaml holds the shared
# physical quantities).  Same keys as sim/plant.yaml; SI units; every key is required.
# Values not commented otherwise are those of sim/plant.yaml (same integration, tire family,
# actuator and sensor types); "saloon rule" means scaled from sim/plant.yaml as stated.

integration:
  step: 0.001                # s, fixed RK4 step (as sim/plant.yaml).
  sample_rate: 100.0         # Hz, sensor and truth sample rate (dbc/vehicle.dbc: 10 ms cycles).

tire:                        # Magic Formula 5.2 as sim/plant.yaml, 275/45 R21 class tire: the same
                             # shape, friction and combined-slip coefficients (one tire family).
  fz0:                       # N, nominal load: the static wheel load of config/vehicles/suv.yaml
    front: 5980.0            # (2600 kg, l_F 1.62, l_R 1.43: 5979 N front, 6774 N rear).
    rear: 6770.0
  pcx1: 1.65
  pdx1: 1.0
  pdx2: -0.07
  pex1: 0.1
  pex2: 0.0
  pkx1:                      # -, K_x / F_z at nominal load.  17.23 * 5980 = 103.0 kN and
    front: 17.23             # 17.49 * 6770 = 118.4 kN: 2.5 % above C_sigma of the vehicle file
    rear: 17.49              # (100.5 / 115.5 kN), close but not equal, as the saloon.
  pkx2: 0.0
  pkx3: -0.2
  pcy1: 1.3
  pdy1: 0.97
  pdy2: -0.07
  pey1: -0.8
  pey2: 0.0
  pky1:                      # -, K_y = pky1 F_z0 sin(2 atan(F_z / (pky2 F_z0))).  At F_z0:
    front: 17.56             # 0.8 * 17.56 * 5980 = 84.0 kN (3.1 % above C_alpha 81.5 kN) and
    rear: 24.46              # 0.8 * 24.46 * 6770 = 132.5 kN (3.1 % above 128.5 kN), as the saloon.
  pky2: 2.0
  rbx1: 16.0
  rbx2: 10.0
  rcx1: 1.0
  rby1: 14.0
  rby2: 8.0
  rcy1: 1.0
  relaxation_long: 0.15      # m, larger tire (passenger tire 0.1-0.2).
  relaxation_lat: 0.50       # m, larger tire: longer lateral relaxation (passenger tire 0.3-0.7).
  relaxation_min: 0.005
  relaxation_rate: 1500.0    # 1/s (RK4 at 1 ms: < 2.78/dt).
  low_speed: 3.0
  damping_long: 21300.0      # N s/m, contact damping at standstill.  Saloon rule ~ m (the tire
                             # springs scale with load): 15000 * 2600/1830; wheel mode
                             # c R^2 / J_w = 1330 1/s, inside RK4 at 1 ms.
  damping_lat: 5700.0        # N s/m, saloon rule ~ m: 4000 * 2600/1830.
  rolling_resistance: 0.010
  rolling_speed: 0.5

suspension:
  roll_stiffness_front: 0.50 # -, front share of the roll stiffness and damping (rear-biased car:
                             # less front bias than the saloon's 0.55).
  pitch_stiffness: 375000.0  # N m/rad.  Saloon rule K ~ m_s L^2 f^2 at the saloon's ride
                             # frequency: 200000 * (2300/1610) * (3.05/2.66)^2 = 375600.
  pitch_arm: 0.50            # m, sprung-mass CoG height above the pitch axis (taller body);
                             # pitch gradient m_s h_p g / K = 1.72 deg/g as the vehicle file.
  load_lag: 0.02             # s, as the saloon.
  ackermann: 0.5

motor:                       # in-wheel motors of a 300 kW SUV.
  max_torque: 1250.0         # N m at the wheel: 4 * 1250 / (0.37 * 2600) = 5.2 m/s^2, the
                             # saloon's figure.
  max_power: 75000.0         # W per wheel (300 kW total).
  lag: 0.012                 # s, as the saloon.
  scale_error: 0.02
  noise: 2.5                 # N m, 0.2 % of peak torque as the saloon (1.5 of 750).

brake:                       # friction brakes; torque capacity = brake_gain (vehicle file) * pressure.
  lag: 0.05
  stiffness: 39000.0         # N m/rad, pad-disc stiction spring.  Saloon rule ~ m R^2, which keeps
                             # the stopped car's fore-aft mode on these springs at 3 Hz:
                             # 20000 * 1.96 = 39200 (wheel mode 133 rad/s).
  damping: 1180.0            # N m s/rad, same rule: 600 * 1.96 (wheel rate 536 1/s).
  pressure_noise: 20000.0

sensors:                     # the same sensor types as the saloon.
  accel_noise: 0.05
  accel_bias: 0.03
  gyro_noise: 0.002
  gyro_bias: 0.001
  wheel_speed_noise: 0.05
  steering_noise: 0.002
