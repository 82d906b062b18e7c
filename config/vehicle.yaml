# Vehicle parameters of the reference 4WID electric car (a mid-size battery-electric saloon with
# four in-wheel motors).  SI units throughout.  Every key is required.
#
# Source: the CarSim passenger-car set of Chin. J. Mech. Eng. (2021), article s10033-021-00666-0,
# table 4 (m 1610 kg, m_s 1430 kg, I_z 2059.2, I_x 700.7, l_F 1.05, l_R 1.61, track 1.565,
# roll stiffness 145330 N m/rad, damping 4500 N m s/rad; that source, like the paper, swaps the
# stiffness/damping labels), scaled to a battery-electric car: +220 kg of battery in the floor
# (lower CoG, weight moved rearward of the original front-engine layout), in-wheel motors
# (heavier unsprung mass and wheel inertia).  Ratios are kept physically consistent as noted.

mass: 1830.0                 # kg, total, driver + half load.  1610 kg + 220 kg battery.
sprung_mass: 1610.0          # kg.  Unsprung 4 x 55 kg: wheel, tire, upright, in-wheel motor.
yaw_inertia: 2650.0          # kg m^2, about z at the CoG.  Dynamic index I_z/(m l_F l_R) = 0.82.
roll_inertia: 790.0          # kg m^2, sprung mass about its own x axis.  700.7 * 1610/1430.
l_front: 1.25                # m, CoG to front axle.  Wheelbase 2.66 m as the source; the battery
l_rear: 1.41                 # m, CoG to rear axle.   moves the CoG back to 53 % front load.
track_front: 1.565           # m, source value.
track_rear: 1.565            # m, source value.
cog_height: 0.52             # m, whole-vehicle CoG above ground (floor battery: lower than 0.55+).
roll_centre_height: 0.10     # m, roll axis above ground under the sprung-mass CoG.
sprung_cog_height: 0.56      # m, sprung-mass CoG above ground; roll arm h_roll = 0.46 m.
roll_stiffness: 140000.0     # N m/rad, K_roll of eq. (1) (source 145330, softened for comfort):
                             # roll gradient m_s g h_roll/(K - m_s g h_roll) = 3.2 deg/g.
roll_damping: 9000.0         # N m s/rad, C_roll of eq. (1): damping ratio 0.37 about the roll axis.
wheel_inertia: 1.25          # kg m^2 per wheel: 18-inch wheel and tire 0.95 + motor rotor 0.30.
effective_radius: 0.315      # m, 235/45 R18 rolling radius under nominal load.
long_stiffness:              # N per unit slip, C_sigma of eq. (4), per tire, ~17 x nominal load.
  front: 80000.0
  rear: 72000.0
cornering_stiffness:         # N/rad, C_alpha of eq. (4), per tire (the source's 67862 / 45714 read
  front: 65000.0             # per axle would be implausibly soft for this mass); front/rear chosen
  rear: 80000.0              # for an understeer gradient of about 1.2 deg/g.
tire_load:                   # load dependence of both stiffnesses (estimator/model/tire_stiffness.py):
                             # C(F_z) = C u (2p - u)/(2p - 1), u = F_z / static load, C the value above.
  long_peak_load: 3.0        # -, p of C_sigma: near-proportional to load (C/F_z -10 % at 1.5 loads).
  cornering_peak_load: 2.0   # -, p of C_alpha: a passenger tire's cornering stiffness peaks near
                             # twice its nominal load (Pacejka 2006, sec. 4.3).
drag_coefficient: 0.39       # N s^2/m^2, C_x = rho c_d A / 2 = 1.2 * 0.28 * 2.3 / 2.
steering_ratio: 15.0         # steering-wheel angle / road-wheel angle, rack ratio at centre.
pitch_gradient: 0.00322      # rad of quasi-static body pitch (nose up) per m/s^2 of longitudinal
                             # specific force (1.81 deg/g): m_s h_p / K_pitch with the pitch arm
                             # h_p = 0.40 m and K_pitch = 200 kN m/rad; the accelerometer, pitched
                             # with the body, reads g sin(pitch) more (fused mode compensates it).
brake_gain:                  # N m/Pa, friction-brake torque per unit caliper pressure, per wheel
  front: 2.5e-4              # (25 N m/bar front, 14 N m/bar rear).
  rear: 1.4e-4
