description: >
  Braking on split mu: dry asphalt (mu 0.9) under the left wheels, ice (mu 0.15) under the right,
  25 bar front / 12 bar rear without ABS; the right wheels lock, the left ones do not, and the yaw
  moment of the unequal brake forces turns the car left while the driver holds the wheel straight.
duration: 10.0               # s
initial_speed: 22.0          # m/s
road:
  grade_deg: 0.0
  bank_deg: 0.0
  mu:
    left: 0.9
    right: 0.15
inputs:
  steering_wheel_deg: 0.0
  drive_torque: 0.0
  brake_pressure_bar:
    front: [[0, 0], [1.0, 0], [1.3, 25]]
    rear: [[0, 0], [1.0, 0], [1.3, 12]]
