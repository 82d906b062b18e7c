description: >
  Coast-down on a flat, dry road: from 30 m/s with no drive or brake torque, the car slows under
  aerodynamic drag and rolling resistance only (steering straight ahead).
duration: 20.0               # s
initial_speed: 30.0          # m/s
road:
  grade_deg: 0.0
  bank_deg: 0.0
  mu: 0.9
inputs:
  steering_wheel_deg: 0.0
  drive_torque: 0.0          # N m at each wheel
  brake_pressure_bar: 0.0
