description: >
  The paper's slalom (Zhao and Liu 2014, Fig. 9-12): low-friction road (mu 0.45), steering wheel
  sine of 30 deg amplitude at 0.33 Hz at about 20 m/s (speed held by the driver through the four
  motor torques), on a road whose grade and bank vary by a few degrees like the paper's Fig. 10.
duration: 22.0               # s
initial_speed: 20.0          # m/s
road:
  grade_deg: [[0, 0.0], [80, -2.0], [160, -3.0], [240, 0.5], [320, 3.0], [400, 2.5], [440, 0.0]]
  bank_deg: [[0, 0.0], [50, 2.0], [130, 3.5], [210, 0.0], [290, -3.0], [370, -2.0], [440, 0.0]]
  mu: 0.45
inputs:
  steering_wheel_deg: {sine: {amplitude: 30.0, period: 3.0, start: 2.0, stop: 20.0}}
  speed_control:
    target: 20.0             # m/s
    gain: 0.8                # 1/s
