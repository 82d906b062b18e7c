# Vehicle parameters of the heavy reference SUV: a large battery-electric SUV with four in-wheel
# motors, long wheelbase, rear-biased weight and a tall body.  SI units throughout.  Every key is
# required (same keys as config/vehicle.yaml).
#
# Source: class values of large battery-electric SUVs (curb mass 2450-2600 kg, wheelbase
# 3.0-3.1 m, track 1.65-1.70 m, 275/45 R21 tires, about 47/53 front/rear load); what no class
# figure gives is scaled from the saloon of config/vehicle.yaml by the rule stated on its line.
# "Saloon rule" below means: the same ratio to mass, track or load as the saloon's value.

mass: 2600.0                 # kg, total, driver + half load.
sprung_mass: 2300.0          # kg.  Unsprung 4 x 75 kg: 21-inch wheel, tire, upright, larger motor.
yaw_inertia: 4940.0          # kg m^2, about z at the CoG.  Dynamic index I_z/(m l_F l_R) = 0.82 as
                             # the saloon (radius of gyration 1.38 m, 0.28 of a 4.95 m body).
roll_inertia: 1270.0         # kg m^2, sprung mass about its own x axis.  Saloon rule I_x ~ m_s b^2:
                             # 790 * (2300/1610) * (1.66/1.565)^2 = 1270.
l_front: 1.62                # m, CoG to front axle.  Wheelbase 3.05 m; 47 % front load (rear-
l_rear: 1.43                 # m, CoG to rear axle.   biased: battery and larger rear motors).
track_front: 1.66            # m, class value.
track_rear: 1.66             # m.
cog_height: 0.68             # m, whole-vehicle CoG above ground: high body and ride height.
roll_centre_height: 0.12     # m, roll axis above ground under the sprung-mass CoG (ride height).
sprung_cog_height: 0.72      # m, sprung-mass CoG: (2600 * 0.68 - 300 * 0.37) / 2300 = 0.720;
                             # roll arm h_roll = 0.60 m.
roll_stiffness: 225000.0     # N m/rad, K_roll of eq. (1).  Saloon rule K ~ m_s b^2 f^2 at the
                             # saloon's ride frequency: 140000 * (2300/1610) * (1.66/1.565)^2 =
                             # 225000.  Roll gradient m_s g h_roll/(K - m_s g h_roll) = 3.7 deg/g.
roll_damping: 15600.0        # N m s/rad, C_roll of eq. (1): damping ratio 0.37 about the roll axis
                             # (as the saloon): 0.37 * 2 sqrt((K - m_s g h) (J_x + m_s h^2)).
wheel_inertia: 2.2           # kg m^2 per wheel: 21-inch wheel and tire 1.7 (the saloon's 0.95
                             # scaled by wheel mass 32/25 kg and radius squared) + rotor 0.5 (the
                             # saloon's 0.30 scaled by peak torque 1250/750).
effective_radius: 0.37       # m, 275/45 R21 rolling radius: 0.94 of the 391 mm unloaded radius, the
                             # saloon's ratio (0.315 of 334 mm).
long_stiffness:              # N per unit slip, C_sigma of eq. (4), per tire.  Saloon rule: the same
  front: 100500.0            # stiffness per unit static load (16.8 front, 17.1 rear); static loads
  rear: 115500.0             # 5979 N front, 6774 N rear per wheel.
cornering_stiffness:         # N/rad, C_alpha of eq. (4), per tire.  Saloon rule: the same stiffness
  front: 81500.0             # per unit static load (13.7 front, 19.0 rear per rad), which keeps
  rear: 128500.0             # the saloon's understeer gradient of about 1.2 deg/g.
tire_load:                   # load dependence of both stiffnesses (estimator/model/tire_stiffness.py):
                             # C(F_z) = C u (2p - u)/(2p - 1), u = F_z / static load, C the value above.
  long_peak_load: 3.0        # -, p of C_sigma: near-proportional to load (C/F_z -10 % at 1.5 loads).
  cornering_peak_load: 2.0   # -, p of C_alpha: a passenger tire's cornering stiffness peaks near
                             # twice its nominal load (Pacejka 2006, sec. 4.3).
drag_coefficient: 0.47       # N s^2/m^2, C_x = rho c_d A / 2 = 1.2 * 0.28 * 2.8 / 2.
steering_ratio: 16.0         # steering-wheel angle / road-wheel angle (large-SUV racks 15.5-17).
pitch_gradient: 0.00307      # rad of quasi-static body pitch (nose up) per m/s^2 of longitudinal
                             # specific force (1.72 deg/g): m_s h_p / K_pitch with the pitch arm
                             # h_p = 0.50 m and K_pitch = 375 kN m/rad (sim/plants/suv.yaml).
brake_gain:                  # N m/Pa, friction-brake torque per unit caliper pressure, per wheel
  front: 3.9e-4              # (39 N m/bar front, 26 N m/bar rear).  Saloon rule: the same
  rear: 2.6e-4               # deceleration per bar (sum of gains ~ m R), split like the dynamic
                             # axle loads at 0.57 g, where the saloon's 64/36 split is ideal:
                             # front share l_R/L + 0.57 h/L = 0.60.
