description: >
  Acceleration on ice (mu 0.2) with far more drive torque than the road can take: 400 N m at each
  wheel from 1.5 s to 4 s (the road holds about 290 N m), so all four wheels spin up.  Straight ahead, flat road.
duration: 10.0               # s
initial_speed: 5.0           # m/s
road:
  grade_deg: 0.0
  bank_deg: 0.0
  mu: 0.2
inputs:
  steering_wheel_deg: 0.0
  drive_torque: [[0, 0], [1.0, 0], [1.5, 400], [4.0, 400], [4.5, 0]]
  brake_pressure_bar: 0.0
