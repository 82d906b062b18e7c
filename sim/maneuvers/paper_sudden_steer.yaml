description: >
  The paper's sudden steer (Zhao and Liu 2014, Fig. 5-8): dry road (mu 0.9); the car accelerates
  to 22 m/s, the steering wheel goes from 0 to 90 deg in 1 s and is held for 2 s (the car runs
  into the friction limit and understeers), returns to 0 in 1 s, then the car brakes hard and
  accelerates again.  Grade and bank vary with distance by a few degrees, like the paper's
  Fig. 6 (whose exact curve is not given).
duration: 16.0               # s
initial_speed: 16.0          # m/s
road:
  grade_deg: [[0, 0.0], [40, 2.0], [110, 3.5], [170, 1.0], [230, -2.5], [300, -3.0], [360, 0.0]]
  bank_deg: [[0, 0.0], [60, -1.5], [120, -3.0], [180, 1.0], [250, 3.5], [320, 2.0], [380, 0.0]]
  mu: 0.9
inputs:
  steering_wheel_deg: [[0, 0], [5.0, 0], [6.0, 90], [8.0, 90], [9.0, 0]]
  drive_torque: [[0, 0], [0.3, 280], [4.5, 280], [5.0, 90], [8.5, 90], [9.0, 0],
                 [12.5, 0], [13.0, 250], [16.0, 250]]          # N m at each wheel
  brake_pressure_bar:
    front: [[0, 0], [9.3, 0], [9.6, 28], [12.0, 28], [12.4, 0]]
    rear: [[0, 0], [9.3, 0], [9.6, 16], [12.0, 16], [12.4, 0]]
