# Service config of the reference car: its vehicle CAN (dbc/vehicle.dbc) mapped onto the
# estimator's inputs, and the output DBC.  Every key is explained in docs/integration.md.
# Paths are relative to this file.  All vehicle.dbc messages are sent every 10 ms; the input
# timeouts are 5 cycles (50 ms), so that up to 4 lost frames in a row only hold the value.

vehicle: vehicle.yaml
observer: observer.yaml
rate_hz: 100                 # estimator steps per second; must equal 1 / observer dt

calibration:                 # fused's self-calibration across restarts (docs/service.md)
  state_dir: auto            # auto: $STATE_DIRECTORY (the unit's StateDirectory=), else not
                             #   kept; a directory (relative to this file); none: not kept
  save_every: 60             # s between saves while the learnt values change

bus:                         # python-can arguments; CLI flags and python-can's own config
  interface: socketcan       # (~/can.ini, CAN_INTERFACE / CAN_CHANNEL) override or fill them
  channel: can0
  fd: false

inputs:
  dbc:
    - path: ../dbc/vehicle.dbc
      strict: true
  messages:                  # every vehicle.dbc message: checksum byte 0, 4-bit alive counter
    WHEEL_SPEED_FRONT:  {counter: WSF_Counter,   checksum: WSF_Checksum,   algorithm: crc8_j1850_id}
    WHEEL_SPEED_REAR:   {counter: WSR_Counter,   checksum: WSR_Checksum,   algorithm: crc8_j1850_id}
    STEERING:           {counter: STR_Counter,   checksum: STR_Checksum,   algorithm: crc8_j1850_id}
    BRAKE_PRESSURE:     {counter: BRK_Counter,   checksum: BRK_Checksum,   algorithm: crc8_j1850_id}
    IMU_ACCEL:          {counter: IMA_Counter,   checksum: IMA_Checksum,   algorithm: crc8_j1850_id}
    IMU_RATES:          {counter: IMR_Counter,   checksum: IMR_Checksum,   algorithm: crc8_j1850_id}
    INVERTER_FL_STATUS: {counter: INVFL_Counter, checksum: INVFL_Checksum, algorithm: crc8_j1850_id}
    INVERTER_FR_STATUS: {counter: INVFR_Counter, checksum: INVFR_Checksum, algorithm: crc8_j1850_id}
    INVERTER_RL_STATUS: {counter: INVRL_Counter, checksum: INVRL_Checksum, algorithm: crc8_j1850_id}
    INVERTER_RR_STATUS: {counter: INVRR_Counter, checksum: INVRR_Checksum, algorithm: crc8_j1850_id}
  signals:
    wheel_speed_fl: {message: WHEEL_SPEED_FRONT, signal: WheelSpeed_FL, unit: rpm, timeout: 0.05}
    wheel_speed_fr: {message: WHEEL_SPEED_FRONT, signal: WheelSpeed_FR, unit: rpm, timeout: 0.05}
    wheel_speed_rl: {message: WHEEL_SPEED_REAR,  signal: WheelSpeed_RL, unit: rpm, timeout: 0.05}
    wheel_speed_rr: {message: WHEEL_SPEED_REAR,  signal: WheelSpeed_RR, unit: rpm, timeout: 0.05}
    motor_torque_fl: {message: INVERTER_FL_STATUS, signal: InvTorqueActual_FL, unit: N*m, timeout: 0.05}
    motor_torque_fr: {message: INVERTER_FR_STATUS, signal: InvTorqueActual_FR, unit: N*m, timeout: 0.05}
    motor_torque_rl: {message: INVERTER_RL_STATUS, signal: InvTorqueActual_RL, unit: N*m, timeout: 0.05}
    motor_torque_rr: {message: INVERTER_RR_STATUS, signal: InvTorqueActual_RR, unit: N*m, timeout: 0.05}
    brake_pressure_fl: {message: BRAKE_PRESSURE, signal: BrakePressure_FL, unit: bar, timeout: 0.05}
    brake_pressure_fr: {message: BRAKE_PRESSURE, signal: BrakePressure_FR, unit: bar, timeout: 0.05}
    brake_pressure_rl: {message: BRAKE_PRESSURE, signal: BrakePressure_RL, unit: bar, timeout: 0.05}
    brake_pressure_rr: {message: BRAKE_PRESSURE, signal: BrakePressure_RR, unit: bar, timeout: 0.05}
    ax: {message: IMU_ACCEL, signal: AccelX, unit: m/s^2, timeout: 0.05}
    ay: {message: IMU_ACCEL, signal: AccelY, unit: m/s^2, timeout: 0.05}
    yaw_rate: {message: IMU_RATES, signal: YawRate, unit: deg/s, timeout: 0.05}
    roll_rate: {message: IMU_RATES, signal: RollRate, unit: deg/s, timeout: 0.05}
    steering_wheel_angle: {message: STEERING, signal: SteeringWheelAngle, unit: deg, timeout: 0.05}

outputs:
  dbc: ../dbc/estimator.dbc
  fd: false                  # true: the one CAN FD frame EST_ALL_FD instead of 0x300-0x306
