"""CAN edge of the plant: sensor values -> frames of ``dbc/vehicle.dbc`` (cantools), with alive
counters and checksums (:mod:`estimator.canbus.e2e`,
:mod:`estimator.canbus.protection`).  Unit conversions happen here only.

Every message is sent once per sensor sample (10 ms), at the sample time plus a fixed per-sender
offset (the ECUs are not in phase); values outside a signal's DBC range saturate at the range.
"""

from __future__ import annotations

from pathlib import Path

import can
import cantools
import numpy as np

from estimator.canbus import e2e
from estimator.canbus.protection import Field, Layout
from estimator.errors import ConfigError
from estimator.resources import DBC_DIR
from estimator.yamlfile import Section

DEFAULT_DBC = DBC_DIR / "vehicle.dbc"
CHECKSUM = "crc8_j1850_id"
"""Algorithm named in the DBC comments (byte 0 of every message)."""

RPM = 60.0 / (2.0 * np.pi)        # rpm per rad/s
DEG = 180.0 / np.pi               # deg per rad
BAR = 1.0e-5                      # bar per Pa

# message -> (offset in s after the sample, {signal: (source, wheel index or None, factor)})
FRAME_SIGNALS: dict[str, tuple[float, dict[str, tuple[str, int | None, float]]]] = {
    "WHEEL_SPEED_FRONT": (0.0002, {"WheelSpeed_FL": ("wheel_speed", 0, RPM),
                                   "WheelSpeed_FR": ("wheel_speed", 1, RPM)}),
    "WHEEL_SPEED_REAR": (0.0004, {"WheelSpeed_RL": ("wheel_speed", 2, RPM),
                                  "WheelSpeed_RR": ("wheel_speed", 3, RPM)}),
    "STEERING": (0.0011, {"SteeringWheelAngle": ("steering_wheel_angle", None, DEG),
                          "SteeringWheelSpeed": ("steering_wheel_speed", None, DEG)}),
    "BRAKE_PRESSURE": (0.0017, {f"BrakePressure_{w}": ("brake_pressure", i, BAR)
                                for i, w in enumerate(("FL", "FR", "RL", "RR"))}),
    "IMU_ACCEL": (0.0023, {"AccelX": ("ax", None, 1.0), "AccelY": ("ay", None, 1.0),
                           "AccelZ": ("az", None, 1.0)}),
    "IMU_RATES": (0.0025, {"YawRate": ("yaw_rate", None, DEG),
                           "RollRate": ("roll_rate", None, DEG),
                           "PitchRate": ("pitch_rate", None, DEG)}),
}
for _i, _w in enumerate(("FL", "FR", "RL", "RR")):
    FRAME_SIGNALS[f"INVERTER_{_w}_STATUS"] = (0.0031 + 0.0003 * _i, {
        f"InvTorqueActual_{_w}": ("motor_torque", _i, 1.0),
        f"InvMotorSpeed_{_w}": ("motor_speed", _i, RPM)})
INVERTER_STATE_TORQUE_CONTROL = 2


def load_dbc(path: str | Path = DEFAULT_DBC) -> cantools.database.can.Database:
    """The vehicle DBC, strictly checked, with every message and signal the plant sends;
    ConfigError(file, message or signal, problem) otherwise."""
    try:
        db = cantools.database.load_file(str(path), strict=True)
    except (OSError, cantools.errors.Error, ValueError) as exc:
        raise ConfigError(str(path), "", f"not a usable DBC file ({exc})") from None
    for name, (_, mapping) in FRAME_SIGNALS.items():
        try:
            msg = db.get_message_by_name(name)
        except KeyError:
            raise ConfigError(str(path), name, "message missing (the plant sends it)") from None
        names = {sig.name for sig in msg.signals}
        for sig in mapping:
            if sig not in names:
                raise ConfigError(str(path), f"{name}.{sig}", "signal missing") from None
        if not any(n.endswith("_Counter") for n in names) or not any(
                n.endswith("_Checksum") for n in names):
            raise ConfigError(str(path), name, "needs a *_Counter and a *_Checksum signal")
    return db


def _physical(sig, source: dict[str, np.ndarray], spec) -> np.ndarray:
    name, wheel, factor = spec
    arr = source[name] if wheel is None else source[name][:, wheel]
    lo = sig.minimum if sig.minimum is not None else -np.inf
    hi = sig.maximum if sig.maximum is not None else np.inf
    return np.clip(np.asarray(arr, dtype=float) * factor, lo, hi)


def encode_frames(t: np.ndarray, sensors: dict[str, np.ndarray], extra: dict[str, np.ndarray],
                  dbc: str | Path = DEFAULT_DBC) -> list[can.Message]:
    """Frames for every sample time ``t`` (samples,) s, sorted by timestamp."""
    db = load_dbc(dbc)
    source = {**sensors, **extra}
    per_message = []
    for name, (offset, mapping) in FRAME_SIGNALS.items():
        msg = db.get_message_by_name(name)
        sigs = {s.name: s for s in msg.signals}
        values = {sig: _physical(sigs[sig], source, spec) for sig, spec in mapping.items()}
        counter = next(s for s in sigs if s.endswith("_Counter"))
        checksum = next(s for s in sigs if s.endswith("_Checksum"))
        state = next((s for s in sigs if s.startswith("InvState")), None)
        layout = Layout.of(msg.length, Field.of(sigs[checksum]),
                               Field.of(sigs[counter]))
        protect = e2e.protection(CHECKSUM, Section({}, str(dbc), f"{name}.{checksum}"), layout)
        per_message.append((offset, msg, values, counter, checksum, state, protect))
    frames: list[can.Message] = []
    for j, tj in enumerate(np.asarray(t, dtype=float)):
        for offset, msg, values, counter, checksum, state, protect in per_message:
            data = {sig: float(v[j]) for sig, v in values.items()}
            data[counter] = j % 16
            data[checksum] = 0
            if state is not None:
                data[state] = INVERTER_STATE_TORQUE_CONTROL
            payload = bytearray(msg.encode(data, scaling=True, strict=True))
            protect.apply(msg.frame_id, payload)
            frames.append(can.Message(timestamp=round(float(tj) + offset, 6),
                                      arbitration_id=msg.frame_id, is_extended_id=False,
                                      data=payload, dlc=len(payload)))
    frames.sort(key=lambda m: m.timestamp)
    return frames
