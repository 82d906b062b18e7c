description: >
  A minute of ordinary driving on a dry road (mu 0.9): the car stands 4 s on the brakes, pulls
  away to 15 m/s, takes a gentle left curve, accelerates to 22 m/s and takes a gentle right
  curve, slows by the motors (regenerating) to a stop at a traffic light where it stands about
  3 s on the brakes, pulls away to 17 m/s through a left-right S bend and slows to 10 m/s.  The
  driver follows the speed profile through the four motor torques (|a_x| up to about
  2.5 m/s^2; the friction brakes only end the two stops and hold the car), the curves reach
  |a_y| of 3-3.5 m/s^2.  The road climbs and falls by up to 3.5 % and has a little crown and
  superelevation both ways (-1.5 to +2 deg of bank).
duration: 60.0               # s
initial_speed: 0.0           # m/s
road:                        # over distance, m (the car covers about 720 m)
  grade_deg: [[0, 0.0], [30, 0.0], [120, 1.7], [220, 1.2], [300, -1.1], [420, -2.0],
              [500, -0.6], [560, 0.6], [650, 2.0], [720, 1.0], [800, 0.0]]
  bank_deg: [[0, 1.0], [50, 1.0], [90, -1.5], [150, -1.5], [200, 1.0], [290, 2.0],
             [390, 2.0], [440, 1.0], [590, 1.0], [620, -1.0], [660, 1.0], [720, 0.5]]
  mu: 0.9
inputs:
  steering_wheel_deg: [[0, 0], [12.0, 0], [13.5, 36], [17.0, 36], [18.5, 0],
                       [24.5, 0], [26.0, -22], [29.5, -22], [31.0, 0],
                       [50.0, 0], [51.2, 29], [52.6, 29], [53.8, -29], [55.2, -29], [56.4, 0]]
  speed_control:
    target: [[0, 0], [4.0, 0], [11.0, 15.0], [19.0, 15.0], [24.0, 22.0], [31.0, 22.0],
             [39.0, 0.0], [43.0, 0.0], [50.0, 17.0], [55.0, 17.0], [60.0, 10.0]]   # m/s
    gain: 1.5                # 1/s
  brake_pressure_bar:        # holding at the start, ending the stop and holding at the light
    all: [[0, 15], [3.7, 15], [4.0, 0], [39.0, 0], [39.5, 10], [42.8, 10], [43.1, 0]]
