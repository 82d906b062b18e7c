"""The facade's input and output buffers as records a compiled kernel takes whole.

Wheel-major views (no copies): per-wheel quantities (4, n), per-vehicle (n,), in the units of
:data:`estimator.facade.INPUTS` / the output buffer (SI).  A variant builds them once in its
constructor and passes them to its step kernel, so that the kernel reads and writes the
facade's buffers by name.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class SensorInputs(NamedTuple):
    """The inputs a variant's kernel reads."""

    omega: np.ndarray       # (4, n) rad/s, wheel speeds
    motor: np.ndarray       # (4, n) N m, motor torques
    brake: np.ndarray       # (4, n) Pa, brake pressures
    ax: np.ndarray          # (n,) m/s^2, longitudinal specific force
    ay: np.ndarray          # (n,) m/s^2, lateral specific force
    yaw_rate: np.ndarray    # (n,) rad/s
    roll_rate: np.ndarray   # (n,) rad/s
    swa: np.ndarray         # (n,) rad, steering-wheel angle


class Estimates(NamedTuple):
    """The outputs a variant's kernel writes."""

    vx: np.ndarray          # (n,) m/s
    vy: np.ndarray          # (n,) m/s
    beta: np.ndarray        # (n,) rad
    yaw_rate: np.ndarray    # (n,) rad/s
    roll: np.ndarray        # (n,) rad
    grade: np.ndarray       # (n,) rad
    bank: np.ndarray        # (n,) rad
    fx: np.ndarray          # (4, n) N, longitudinal tire forces in the wheel frames
    fy: np.ndarray          # (4, n) N, lateral tire forces in the wheel frames


def sensor_inputs(inputs) -> SensorInputs:
    """:class:`SensorInputs` viewing the facade's input buffer ``inputs``."""
    return SensorInputs(inputs.wheel_speed.T, inputs.motor_torque.T, inputs.brake_pressure.T,
                        inputs.ax, inputs.ay, inputs.yaw_rate, inputs.roll_rate,
                        inputs.steering_wheel_angle)


def estimates(outputs) -> Estimates:
    """:class:`Estimates` viewing the facade's output buffer ``outputs``."""
    return Estimates(outputs.vx, outputs.vy, outputs.beta, outputs.yaw_rate, outputs.roll,
                     outputs.grade, outputs.bank, outputs.fx.T, outputs.fy.T)
