description: >
  Standing still on a slope graded 5 deg (nose up) and banked 4 deg (left side up), held by the
  brakes (30 bar at every wheel), motors off.
duration: 10.0               # s
initial_speed: 0.0           # m/s
road:
  grade_deg: 5.0
  bank_deg: 4.0
  mu: 0.9
inputs:
  steering_wheel_deg: 0.0
  drive_torque: 0.0
  brake_pressure_bar: 30.0
