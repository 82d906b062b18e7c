description: >
  The weave of the service's virtual-bus end-to-end test (tests/test_service_loop.py, weave()):
  coast_down's flat dry road, 6 s from 20 m/s, a 1 Hz steering-wheel sine of 40 deg from 1 s to
  5 s, no drive or brake torque.  The HIL lane drives the daemon with it (seed 3, as that test)
  so that the test's error bounds (tests/hil/bounds.py) apply unchanged.
duration: 6.0                # s
initial_speed: 20.0          # m/s
road:
  grade_deg: 0.0
  bank_deg: 0.0
  mu: 0.9
inputs:
  steering_wheel_deg: {sine: {amplitude: 40.0, period: 1.0, start: 1.0, stop: 5.0}}
  drive_torque: 0.0          # N m at each wheel
  brake_pressure_bar: 0.0
