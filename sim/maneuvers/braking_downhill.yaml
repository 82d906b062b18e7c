description: >
  Hard braking on a 6 % downhill grade (-3.43 deg) on a dry road, no ABS: the caliper pressure
  rises to 110 bar front / 70 bar rear in 0.25 s, the wheels run at high slip and lock, the car
  stops and is then held on the slope by the brakes.
duration: 10.0               # s
initial_speed: 25.0          # m/s
road:
  grade_deg: -3.434          # 6 % downhill
  bank_deg: 0.0
  mu: 0.9
inputs:
  steering_wheel_deg: 0.0
  drive_torque: 0.0
  brake_pressure_bar:
    front: [[0, 0], [1.0, 0], [1.25, 110]]
    rear: [[0, 0], [1.0, 0], [1.25, 70]]
