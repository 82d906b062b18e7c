# Vehicle parameters of the light reference compact: a B-segment battery-electric hatchback with
# four in-wheel motors, a tall body (high CoG) and soft suspension.  SI units throughout.  Every
# key is required (same keys as config/vehicle.yaml).
#
# Source: class values of B-segment hatchbacks (curb mass 1150-1250 kg, wheelbase 2.45-2.55 m,
# track 1.45 m, 195/55 R16 tires); what no class figure gives is scaled from the saloon of
# config/vehicle.yaml by the rule stated on its line, so the two cars are consistent.  "Saloon
# rule" below means: the same ratio to mass, track or load as the saloon's value.

mass: 1250.0                 # kg, total, driver + half load (curb ~1170 kg + 80 kg).
sprung_mass: 1070.0          # kg.  Unsprung 4 x 45 kg: 16-inch wheel, tire, upright, smaller motor.
yaw_inertia: 1570.0          # kg m^2, about z at the CoG.  Dynamic index I_z/(m l_F l_R) = 0.82 as
                             # the saloon (radius of gyration 1.12 m, 0.28 of a 4.05 m body).
roll_inertia: 450.0          # kg m^2, sprung mass about its own x axis.  Saloon rule I_x ~ m_s b^2:
                             # 790 * (1070/1610) * (1.45/1.565)^2 = 451.
l_front: 1.08                # m, CoG to front axle.  Wheelbase 2.50 m; 57 % front load
l_rear: 1.42                 # m, CoG to rear axle.   (front-heavy small car with a floor battery).
track_front: 1.45            # m, B-segment class value.
track_rear: 1.45             # m.
cog_height: 0.60             # m, whole-vehicle CoG above ground: tall hatch body, seats high.
roll_centre_height: 0.10     # m, roll axis above ground under the sprung-mass CoG (as the saloon).
sprung_cog_height: 0.65      # m, sprung-mass CoG: (1250 * 0.60 - 180 * 0.295) / 1070 = 0.651;
                             # roll arm h_roll = 0.55 m.
roll_stiffness: 65000.0      # N m/rad, K_roll of eq. (1).  Saloon rule K ~ m_s b^2 f^2 with a ride
                             # frequency f 10 % lower (soft suspension): 140000 * (1070/1610) *
                             # (1.45/1.565)^2 * 0.81 = 64700.  Roll gradient
                             # m_s g h_roll/(K - m_s g h_roll) = 5.6 deg/g (saloon 3.2 deg/g).
roll_damping: 5000.0         # N m s/rad, C_roll of eq. (1): damping ratio 0.37 about the roll axis
                             # (as the saloon): 0.37 * 2 sqrt((K - m_s g h) (J_x + m_s h^2)).
wheel_inertia: 0.80          # kg m^2 per wheel: 16-inch wheel and tire 0.63 (the saloon's 0.95
                             # scaled by wheel mass 19/25 kg and radius squared) + rotor 0.18 (the
                             # saloon's 0.30 scaled by peak torque 450/750).
effective_radius: 0.295      # m, 195/55 R16 rolling radius: 0.94 of the 311 mm unloaded radius, the
                             # saloon's ratio (0.315 of 334 mm).
long_stiffness:              # N per unit slip, C_sigma of eq. (4), per tire.  Saloon rule: the same
  front: 58500.0             # stiffness per unit static load (16.8 front, 17.1 rear); static loads
  rear: 45000.0              # 3483 N front, 2649 N rear per wheel.
cornering_stiffness:         # N/rad, C_alpha of eq. (4), per tire.  Saloon rule: the same stiffness
  front: 47500.0             # per unit static load (13.7 front, 19.0 rear per rad), which keeps
  rear: 50000.0              # the saloon's understeer gradient of about 1.2 deg/g.
tire_load:                   # load dependence of both stiffnesses (estimator/model/tire_stiffness.py):
                             # C(F_z) = C u (2p - u)/(2p - 1), u = F_z / static load, C the value above.
  long_peak_load: 3.0        # -, p of C_sigma: near-proportional to load (C/F_z -10 % at 1.5 loads).
  cornering_peak_load: 2.0   # -, p of C_alpha: a passenger tire's cornering stiffness peaks near
                             # twice its nominal load (Pacejka 2006, sec. 4.3).
drag_coefficient: 0.41       # N s^2/m^2, C_x = rho c_d A / 2 = 1.2 * 0.32 * 2.15 / 2 (tall hatch).
steering_ratio: 15.5         # steering-wheel angle / road-wheel angle (B-segment EPS racks 14.5-16.5).
pitch_gradient: 0.00507      # rad of quasi-static body pitch (nose up) per m/s^2 of longitudinal
                             # specific force (2.85 deg/g): m_s h_p / K_pitch with the pitch arm
                             # h_p = 0.45 m and K_pitch = 95 kN m/rad (sim/plants/compact.yaml).
brake_gain:                  # N m/Pa, friction-brake torque per unit caliper pressure, per wheel
  front: 1.75e-4             # (17.5 N m/bar front, 7.4 N m/bar rear).  Saloon rule: the same
  rear: 0.74e-4              # deceleration per bar (sum of gains ~ m R), split like the dynamic
                             # axle loads at 0.57 g, where the saloon's 64/36 split is ideal:
                             # front share l_R/L + 0.57 h/L = 0.70 (h/L 0.24: more front).
