"""Sensor models: IMU (specific force and body rates), wheel-speed sensors, steering-wheel angle,
inverter torque report and brake pressure, each with white noise and a per-run bias / scale
error drawn from the run's seed.  Applied after the run to the truth sampled at the sensor rate,
vectorised over time.  Quantisation happens at the CAN edge (:mod:`sim.frames`).

IMU: mounted on the sprung body at the vehicle CoG, so it reads the specific force of the whole
vehicle (non-gravitational force / mass, road-plane components plus the road-normal reaction
g cos(theta_r) cos(phi_r)) rotated into the body, which is pitched by theta_p (nose up) and
rolled by phi relative to the road (estimator/conventions.py):

    f_body = R_x(phi)^T R_y(-theta_p)^T [f_x, f_y, f_z]_road
    -> a_x ~ dv_x/dt - r v_y + g sin(theta_r + theta_p),  a_y ~ dv_y/dt + r v_x + g sin(phi_r + phi)

The translation of the IMU with the body roll is neglected.  The gyros read the body rates: the
road frame turns at (d phi_r/dt, -d theta_r/dt, 0) along the road plus its heading's turn, which
is about the world vertical (roads curve horizontally): with yaw rate r about the road normal
that vertical rate is r / (cos theta_r cos phi_r) and adds r tan(theta_r)/cos(phi_r) about the
road's x (the world vertical leans forward in a nose-up road frame) and r tan(phi_r) about its
y.  The body adds (phi', -theta_p', 0) and the sum is rotated into the body the same way; so the
roll-rate gyro also sees the bank changing under the car, and a turn on a grade, as a real one
would.
"""

from __future__ import annotations

import numpy as np

from sim.plant_params import PlantParams

SENSOR_KEYS = ("wheel_speed", "motor_torque", "brake_pressure", "ax", "ay", "yaw_rate",
               "roll_rate", "steering_wheel_angle")
"""Keys of ``SimResult.sensors`` (docs/architecture.md)."""

BIAS_OVERRIDES = ("imu_bias_ax", "imu_bias_ay", "imu_bias_az", "imu_bias_roll_rate",
                  "imu_bias_pitch_rate", "imu_bias_yaw_rate")
"""Batch override names that replace the bias drawn from the seed (m/s^2, rad/s)."""
TORQUE_SCALE_OVERRIDE = "torque_scale_error"
"""Batch override: scale error of all four inverter torque reports (-), replacing the drawn one."""

_N_NOISE = 3 + 3 + 4 + 4 + 4 + 1


def body_rotation(vec: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Road-frame vectors (..., 3) into the body pitched by ``pitch`` (nose up) and rolled by
    ``roll`` (left side up), both (...,) rad."""
    cp, sp, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    x, y, z = vec[..., 0], vec[..., 1], vec[..., 2]
    u1 = cp * x + sp * z
    u3 = -sp * x + cp * z
    return np.stack([u1, cr * y + sr * u3, -sr * y + cr * u3], axis=-1)


def imu_truth(truth: dict[str, np.ndarray], spec_force_road: np.ndarray) -> dict[str, np.ndarray]:
    """Noise-free IMU readings (..., samples): specific force ax, ay, az and body rates."""
    t = truth["t"]
    t = t.reshape(-1, t.shape[-1])[0]
    f = body_rotation(spec_force_road, truth["pitch"], truth["roll"])
    dgrade = np.gradient(truth["grade"], t, axis=-1)
    dbank = np.gradient(truth["bank"], t, axis=-1)
    dpitch = np.gradient(truth["pitch"], t, axis=-1)
    # the road turns about the world vertical: its yaw r about the road normal comes with
    # r tan(theta_r)/cos(phi_r) about the road's x and r tan(phi_r) about its y (module doc)
    grade, bank, r = truth["grade"], truth["bank"], truth["yaw_rate"]
    w_road = np.stack([dbank + truth["roll_rate"] + r * np.tan(grade) / np.cos(bank),
                       -(dgrade + dpitch) + r * np.tan(bank), r], axis=-1)
    w = body_rotation(w_road, truth["pitch"], truth["roll"])
    return {"ax": f[..., 0], "ay": f[..., 1], "az": f[..., 2],
            "roll_rate": w[..., 0], "pitch_rate": w[..., 1], "yaw_rate": w[..., 2]}


def measure(truth: dict[str, np.ndarray], imu: dict[str, np.ndarray], plant: PlantParams,
            seed: int, noise_scale: float, bias_scale: float,
            overrides: dict[str, float] | None = None) -> tuple[dict, dict]:
    """Sensor values of one vehicle (arrays over samples) from its truth and noise-free IMU.

    Returns (sensors with :data:`SENSOR_KEYS`, extra signals the frames carry: az, pitch_rate,
    steering_wheel_speed, motor_speed).  The draws from ``seed`` are in a fixed order (biases,
    torque scale errors, then all noise), so a seed gives bit-identical values.
    """
    ov = overrides or {}
    rng = np.random.default_rng(seed)
    nsamp = truth["t"].shape[-1]
    b_acc = rng.standard_normal(3) * plant.accel_bias * bias_scale
    b_gyr = rng.standard_normal(3) * plant.gyro_bias * bias_scale
    scale = rng.standard_normal(4) * plant.torque_scale_error * bias_scale
    noise = rng.standard_normal((nsamp, _N_NOISE)) * noise_scale
    bias = dict(zip(BIAS_OVERRIDES, np.concatenate([b_acc, b_gyr]), strict=True))
    for name in BIAS_OVERRIDES:
        if name in ov:
            bias[name] = float(ov[name])
    if TORQUE_SCALE_OVERRIDE in ov:
        scale = np.full(4, float(ov[TORQUE_SCALE_OVERRIDE]))
    an, gn = plant.accel_noise, plant.gyro_noise
    sensors = {
        "wheel_speed": truth["wheel_speed"] + plant.wheel_speed_noise * noise[:, 6:10],
        "motor_torque": (truth["motor_torque"] * (1.0 + scale)
                         + plant.torque_noise * noise[:, 10:14]),
        "brake_pressure": np.maximum(truth["brake_pressure"]
                                     + plant.pressure_noise * noise[:, 14:18], 0.0),
        "ax": imu["ax"] + bias["imu_bias_ax"] + an * noise[:, 0],
        "ay": imu["ay"] + bias["imu_bias_ay"] + an * noise[:, 1],
        "yaw_rate": imu["yaw_rate"] + bias["imu_bias_yaw_rate"] + gn * noise[:, 5],
        "roll_rate": imu["roll_rate"] + bias["imu_bias_roll_rate"] + gn * noise[:, 3],
        "steering_wheel_angle": truth["steering_wheel_angle"] + plant.steering_noise * noise[:, 18],
    }
    swa = sensors["steering_wheel_angle"]
    extra = {
        "az": imu["az"] + bias["imu_bias_az"] + an * noise[:, 2],
        "pitch_rate": imu["pitch_rate"] + bias["imu_bias_pitch_rate"] + gn * noise[:, 4],
        "steering_wheel_speed": np.gradient(swa, truth["t"]) if nsamp > 1 else 0.0 * swa,
        "motor_speed": truth["wheel_speed"].copy(),
    }
    return sensors, extra
