"""The mapping's per-signal overrides (range, scale, offset, invert, direction, valid_when) on a
DBC with the faults of real cars' files (tests/dbc/car_faults.dbc: a signed steering angle
declared [0|255], wheel speeds as magnitudes with direction fields, a yaw rate positive
clockwise with a status field, a torque whose DBC scale is wrong), with frames encoded by
cantools from that DBC and read back through the decoder; and the DBC maximum of every signal
of dbc/vehicle.dbc accepted (issue 17: 32767 x 0.1 = 3276.7000000000003 > 3276.7)."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import can
import pytest
from canbus_frames import VEHICLE_DBC, estimator, frame, load_dbc, service_dict, write_config

from estimator.canbus.decoder import InputDecoder, format_rejections
from estimator.canbus.mapping import load_input_mapping
from estimator.errors import ConfigError
from estimator.service_config import load_service_config
from estimator.yamlfile import read_yaml

HERE = Path(__file__).resolve().parent
CAR = HERE / "dbc" / "car_faults.dbc"
CAR_DB = load_dbc(CAR)
DEG = math.pi / 180
R_EFF = 0.315


def car_config(tmp_path, **changes) -> dict:
    """The reference config with steering, wheel speeds, yaw rate, ax, ay and motor_torque_fl
    from car_faults.dbc; ``changes`` update single entries (None deletes a key)."""
    d = service_dict()
    inputs = d["inputs"]
    inputs["dbc"].append({"path": str(CAR)})
    for m in ("STEERING", "WHEEL_SPEED_FRONT", "WHEEL_SPEED_REAR", "IMU_ACCEL",
              "INVERTER_FL_STATUS"):
        del inputs["messages"][m]
    sig = inputs["signals"]
    sig["steering_wheel_angle"] = {"message": "STEER", "signal": "SteerAngle", "unit": "deg",
                                   "timeout": 0.05}
    for w in ("FL", "FR", "RL", "RR"):
        sig[f"wheel_speed_{w.lower()}"] = {
            "message": "WHEELS", "signal": f"Speed_{w}", "unit": "kph", "timeout": 0.05,
            "direction": {"signal": f"Dir_{w}", "forward": ["Forward", 0], "backward": [2]}}
    sig["yaw_rate"] = {"message": "IMU", "signal": "YawRateCW", "unit": "Deg/s",
                       "timeout": 0.05, "invert": True,
                       "valid_when": {"signal": "YawStatus", "values": ["OK"]}}
    sig["ay"] = {"message": "IMU", "signal": "LatAcc", "unit": "m/s2", "timeout": 0.05}
    sig["ax"] = {"message": "IMU", "signal": "LongAcc", "unit": "m/s2", "timeout": 0.05}
    sig["motor_torque_fl"] = {"message": "TORQUE_FL", "signal": "TorqueFL", "unit": "Nm",
                              "timeout": 0.05, "scale": 0.5, "offset": 0}
    for name, entry in changes.items():
        for k, v in entry.items():
            if v is None:
                sig[name].pop(k, None)
            else:
                sig[name][k] = v
    return d


def decoder(tmp_path, **changes):
    path = write_config(tmp_path, car_config(tmp_path, **changes))
    mapping = load_input_mapping(read_yaml(path).section("inputs"), R_EFF)
    inputs = estimator().inputs
    return InputDecoder(mapping, inputs), inputs


def car_frame(message: str, values: dict, t: float = 0.0) -> can.Message:
    msg = CAR_DB.get_message_by_name(message)
    full = {s.name: 0 for s in msg.signals} | values
    return can.Message(timestamp=t, arbitration_id=msg.frame_id, is_extended_id=False,
                       data=msg.encode(full, strict=False))


def test_a_signed_angle_declared_0_255_loses_every_left_turn_until_the_range_is_overridden(
        tmp_path):
    dec, inputs = decoder(tmp_path)
    for i, angle in enumerate((-90.0, -0.1, 12.5)):
        dec.feed(car_frame("STEER", {"SteerAngle": angle}, t=0.001 * i))
    assert (dec.stats.range, dec.stats.accepted) == (2, 1)
    assert format_rejections(dec.stats) == "range: STEER.SteerAngle 2"
    for override in ("ignore", [-3276.8, 3276.7]):
        dec, inputs = decoder(tmp_path, steering_wheel_angle={"range": override})
        dec.feed(car_frame("STEER", {"SteerAngle": -90.0}))
        dec.feed(car_frame("STEER", {"SteerAngle": -3276.8}, t=0.001))  # the raw minimum
        assert dec.stats.accepted == 2, override
        dec.publish(0.002)
        assert inputs.steering_wheel_angle[0] == pytest.approx(-3276.8 * DEG)


def test_direction_signals_sign_the_wheel_speed_magnitudes(tmp_path):
    dec, inputs = decoder(tmp_path)
    dec.feed(car_frame("WHEELS", {"Speed_FL": 36.0, "Speed_FR": 36.0, "Speed_RL": 18.0,
                                  "Speed_RR": 0.0, "Dir_FL": 1, "Dir_FR": 2, "Dir_RL": 2,
                                  "Dir_RR": 0}))
    assert dec.stats.accepted == 1
    dec.publish(0.0)
    w = inputs.wheel_speed[0]
    assert list(w) == pytest.approx([10 / R_EFF, -10 / R_EFF, -5 / R_EFF, 0.0])
    # an invalid direction (3) drops that wheel alone, at once; the frame counts once
    dec.feed(car_frame("WHEELS", {"Speed_FL": 36.0, "Speed_FR": 36.0, "Speed_RL": 36.0,
                                  "Speed_RR": 36.0, "Dir_FL": 1, "Dir_FR": 3, "Dir_RL": 1,
                                  "Dir_RR": 1}, t=0.01))
    assert (dec.stats.direction, dec.stats.accepted) == (1, 1)
    assert dec.stats.rejections_by_signal == {("direction", "WHEELS.Speed_FR"): 1}
    dec.publish(0.01)
    assert dec.stale["wheel_speed_fr"] and math.isnan(inputs.wheel_speed[0, 1])
    assert not dec.stale["wheel_speed_fl"] and not dec.stale["wheel_speed_rr"]
    assert inputs.wheel_speed[0, 3] == pytest.approx(10 / R_EFF)


def test_valid_when_makes_the_input_stale_and_keeps_the_frames_other_inputs(tmp_path):
    dec, inputs = decoder(tmp_path)
    dec.feed(car_frame("IMU", {"YawRateCW": 20.0, "YawStatus": 0, "LatAcc": 1.5,
                               "LongAcc": -2.0}))
    dec.publish(0.0)
    assert inputs.yaw_rate[0] == pytest.approx(-20.0 * DEG)       # invert: clockwise positive
    assert (inputs.ay[0], inputs.ax[0]) == pytest.approx((1.5, -2.0))
    dec.feed(car_frame("IMU", {"YawRateCW": 25.0, "YawStatus": 2, "LatAcc": 2.5,
                               "LongAcc": -1.0}, t=0.01))
    assert (dec.stats.qualifier, dec.stats.accepted, dec.stats.rejected) == (1, 1, 1)
    assert format_rejections(dec.stats) == "qualifier: IMU.YawRateCW 1"
    dec.publish(0.011)                       # 11 ms after a good frame: stale by the qualifier
    assert dec.stale["yaw_rate"] and math.isnan(inputs.yaw_rate[0])
    assert (inputs.ay[0], inputs.ax[0]) == pytest.approx((2.5, -1.0))
    dec.feed(car_frame("IMU", {"YawRateCW": 5.0, "YawStatus": 0}, t=0.02))
    dec.publish(0.02)
    assert not dec.stale["yaw_rate"] and inputs.yaw_rate[0] == pytest.approx(-5.0 * DEG)


def test_a_frame_stamped_earlier_does_not_age_a_qualified_input_back(tmp_path):
    """The per-input path (a message with valid_when) ages its inputs as the plain one does:
    by the newest frame, so an out-of-order frame does not make them stale sooner."""
    dec, inputs = decoder(tmp_path)
    timeout = 0.05                             # the mapping's, car_config above
    dec.feed(car_frame("IMU", {"YawRateCW": 20.0, "YawStatus": 0}, t=1.0))
    dec.feed(car_frame("IMU", {"YawRateCW": 21.0, "YawStatus": 0}, t=1.0 - 0.9 * timeout))
    assert dec.stats.accepted == 2, format_rejections(dec.stats)
    dec.publish(1.0 + 0.5 * timeout)           # fresh by the newer frame, not the older one
    assert not dec.stale["yaw_rate"] and not dec.stale["ay"]
    assert inputs.yaw_rate[0] == pytest.approx(-21.0 * DEG)   # the value is the last taken


def test_scale_and_offset_replace_the_dbcs(tmp_path):
    dec, inputs = decoder(tmp_path)
    dec.feed(car_frame("TORQUE_FL", {"TorqueFL": 1000}))        # raw 1000: really 500 N*m
    dec.publish(0.0)
    assert inputs.motor_torque[0, 0] == pytest.approx(500.0)
    dec, inputs = decoder(tmp_path, motor_torque_fl={"scale": 0.5, "offset": -100.0})
    dec.feed(car_frame("TORQUE_FL", {"TorqueFL": -32768}))      # raw minimum
    dec.feed(car_frame("TORQUE_FL", {"TorqueFL": 32767}, t=0.001))  # raw maximum
    assert dec.stats.accepted == 2            # the DBC range, through the new scale and offset
    dec.publish(0.001)
    assert inputs.motor_torque[0, 0] == pytest.approx(32767 * 0.5 - 100.0)


@pytest.mark.parametrize(("entry", "key", "problem"), [
    ({"range": [5, 1]}, "range", "must be [min, max]"),
    ({"range": "off"}, "range", "or ignore"),
    ({"scale": 0}, "scale", "must not be 0"),
    ({"invert": "yes"}, "invert", "must be true or false"),
    ({"direction": {"signal": "Dir_FL", "forward": [1], "backward": [1]}},
     "direction.backward", "also forward"),
    ({"direction": {"signal": "Dir_FL", "forward": ["Onward"], "backward": [2]}},
     "direction.forward", "'Onward' is not a value name of Dir_FL"),
    ({"direction": {"signal": "Dir_XX", "forward": [1], "backward": [2]}},
     "direction.signal", "no signal 'Dir_XX' in message WHEELS"),
    ({"valid_when": {"signal": "Dir_FL"}}, "valid_when.values", "required key is missing"),
    ({"valid_when": {"signal": "Dir_FL", "values": [1], "extra": 1}}, "valid_when.extra",
     "unknown key"),
])
def test_bad_overrides_name_their_key(tmp_path, entry, key, problem):
    d = car_config(tmp_path, wheel_speed_fl=entry)
    with pytest.raises(ConfigError) as e:
        load_service_config(write_config(tmp_path, d))
    assert e.value.key == f"inputs.signals.wheel_speed_fl.{key}"
    assert problem in e.value.problem


def test_the_lint_names_each_fault_of_the_car_and_the_overrides_clear_them(tmp_path):
    d = car_config(tmp_path)
    found = load_service_config(write_config(tmp_path, d)).findings
    assert [(f.kind, f.where, f.key) for f in found] == [
        ("range", "STEER.SteerAngle", "inputs.signals.steering_wheel_angle.range")]
    assert "excludes every negative value of this signed 16-bit field" in found[0].problem
    assert found[0].fix == ("range: [-3276.8, 3276.7] (what the field encodes) or range: "
                            "ignore (no range check)")
    assert found[0].file == str(CAR)
    d["inputs"]["signals"]["steering_wheel_angle"]["range"] = [-3276.8, 3276.7]
    assert load_service_config(write_config(tmp_path, d)).findings == ()


# -------------------------------------------------------------- dbc/vehicle.dbc min and max

def _vehicle_signals():
    db = load_dbc(VEHICLE_DBC)
    units = {"rpm": ("wheel_speed_fl", "rpm"), "N*m": ("motor_torque_fl", "N*m"),
             "bar": ("brake_pressure_fl", "bar"), "m/s^2": ("ax", "m/s^2"),
             "deg/s": ("yaw_rate", "deg/s"), "deg": ("steering_wheel_angle", "deg"),
             "": ("motor_torque_fl", "N*m")}
    for m in db.messages:
        for s in m.signals:
            if not s.name.endswith(("_Counter", "_Checksum")):
                yield m.name, s.name, *units[s.unit or ""]


@pytest.mark.parametrize(("message", "signal", "inp", "unit"), list(_vehicle_signals()))
def test_every_vehicle_dbc_signal_is_accepted_at_its_minimum_and_maximum(
        tmp_path, message, signal, inp, unit):
    d = service_dict()
    sig = d["inputs"]["signals"]
    old = sig[inp]["message"]
    sig[inp] = {"message": message, "signal": signal, "unit": unit, "timeout": 0.05}
    msgs = d["inputs"]["messages"]
    if old != message and not any(e["message"] == old for e in sig.values()):
        del msgs[old]
    path = write_config(tmp_path, d)
    mapping = load_input_mapping(read_yaml(path).section("inputs"), R_EFF)
    inputs = estimator().inputs
    dec = InputDecoder(mapping, inputs)
    veh = load_dbc(VEHICLE_DBC)
    dbc_sig = veh.get_message_by_name(message).get_signal_by_name(signal)
    for k, value in enumerate((dbc_sig.minimum, dbc_sig.maximum)):
        f = frame(veh, message, _others(veh, message, signal, value), counter=k,
                  timestamp=0.001 * k)
        dec.feed(f)
        assert dec.stats.accepted == k + 1, (signal, value, format_rejections(dec.stats))
        dec.publish(0.001 * k)
        got = getattr(inputs, mapping.signals[inp].kind.attribute)
        got = got[0] if mapping.signals[inp].kind.wheel is None else got[0, 0]
        assert got == pytest.approx(mapping.signals[inp].gain * value, rel=1e-12)


def _others(db, message: str, signal: str, value: float) -> dict:
    msg = db.get_message_by_name(message)
    out = {s.name: 0 for s in msg.signals if not s.name.endswith(("_Counter", "_Checksum"))}
    out[signal] = value
    return out


def test_half_a_resolution_beyond_the_range_is_still_rejected(tmp_path):
    d = copy.deepcopy(service_dict())
    d["inputs"]["signals"]["yaw_rate"]["range"] = [-100.0, 100.0]
    mapping = load_input_mapping(read_yaml(write_config(tmp_path, d)).section("inputs"), R_EFF)
    dec = InputDecoder(mapping, estimator().inputs)
    veh = load_dbc(VEHICLE_DBC)
    for k, yaw in enumerate((100.0, -100.0, 100.005, -100.005)):   # resolution 0.005 deg/s
        dec.feed(frame(veh, "IMU_RATES", {"YawRate": yaw, "RollRate": 0, "PitchRate": 0},
                       counter=k, timestamp=0.001 * k))
    assert (dec.stats.accepted, dec.stats.range) == (2, 2)
