description: >
  Constant-radius left turn (about 70 m) at 16 m/s on a road banked 5 deg towards the inside of
  the turn (right side up, bank -5 deg), speed held by the motors; entered from straight driving.
duration: 20.0               # s
initial_speed: 16.0          # m/s
road:
  grade_deg: 0.0
  bank_deg: [[0, 0.0], [20, 0.0], [50, -5.0]]
  mu: 0.9
inputs:
  steering_wheel_deg: [[0, 0], [1.0, 0], [3.0, 36]]
  speed_control:
    target: 16.0
    gain: 0.8
