"""The input decoder on real frames encoded through real DBC files (dbc/vehicle.dbc and a test
DBC with an extended-ID CAN FD message, a float signal and a multiplexed message)."""

from __future__ import annotations

import math

import can
import numpy as np
import pytest
from canbus_frames import (
    EXTRA_ID,
    SERVICE_YAML,
    VEHICLE_DBC,
    estimator,
    extra_mapping,
    frame,
    load_dbc,
    write_config,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from estimator.canbus.decoder import REASONS, InputDecoder, format_rejections
from estimator.canbus.e2e import crc8_j1850_id
from estimator.canbus.mapping import INPUT_BIT, load_input_mapping
from estimator.conventions import G
from estimator.yamlfile import read_yaml

R_EFF = 0.315
RPM = 2 * math.pi / 60
DEG = math.pi / 180
VEH = load_dbc(VEHICLE_DBC)


def reference_mapping():
    return load_input_mapping(read_yaml(SERVICE_YAML).section("inputs"), R_EFF)


@pytest.fixture(scope="module")
def extra(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("extra")
    path = write_config(tmp, {"inputs": extra_mapping(tmp)})
    mapping = load_input_mapping(read_yaml(path).section("inputs"), R_EFF)
    return mapping, load_dbc(tmp / "extra.dbc")


def test_reference_frames_decode_to_si_values():
    inputs = estimator().inputs
    dec = InputDecoder(reference_mapping(), inputs)
    frames = [
        frame(VEH, "WHEEL_SPEED_FRONT", {"WheelSpeed_FL": 600.0, "WheelSpeed_FR": -12.3}),
        frame(VEH, "WHEEL_SPEED_REAR", {"WheelSpeed_RL": 601.5, "WheelSpeed_RR": 0.0}),
        frame(VEH, "STEERING", {"SteeringWheelAngle": 90.0, "SteeringWheelSpeed": 0}),
        frame(VEH, "BRAKE_PRESSURE", {"BrakePressure_FL": 12.5, "BrakePressure_FR": 0,
                                      "BrakePressure_RL": 409.5, "BrakePressure_RR": 1}),
        frame(VEH, "IMU_ACCEL", {"AccelX": -9.5, "AccelY": 3.25, "AccelZ": 9.81}),
        frame(VEH, "IMU_RATES", {"YawRate": 20.0, "RollRate": -2.5, "PitchRate": 0}),
    ] + [frame(VEH, f"INVERTER_{w}_STATUS", {f"InvTorqueActual_{w}": 100.0 * (i + 1),
                                             f"InvMotorSpeed_{w}": 0, f"InvState_{w}": 2})
         for i, w in enumerate(("FL", "FR", "RL", "RR"))]
    for f in frames:
        dec.feed(f)
    assert dec.stats.accepted == len(frames) and dec.stats.rejected == 0
    dec.publish(0.01)
    np.testing.assert_allclose(inputs.wheel_speed[0], [600 * RPM, -12.3 * RPM, 601.5 * RPM, 0])
    np.testing.assert_allclose(inputs.motor_torque[0], [100, 200, 300, 400])
    np.testing.assert_allclose(inputs.brake_pressure[0], [12.5e5, 0, 409.5e5, 1e5])
    assert inputs.ax[0] == pytest.approx(-9.5) and inputs.ay[0] == pytest.approx(3.25)
    assert inputs.yaw_rate[0] == pytest.approx(20 * DEG)
    assert inputs.roll_rate[0] == pytest.approx(-2.5 * DEG)
    assert inputs.steering_wheel_angle[0] == pytest.approx(math.pi / 2)
    assert not any(dec.stale.values()) and dec.stale_mask == 0


def test_km_h_wheel_speed_uses_the_effective_radius(tmp_path):
    d = {"inputs": read_yaml(SERVICE_YAML).raw("inputs")}
    d["inputs"]["dbc"][0]["path"] = str(VEHICLE_DBC)
    d["inputs"]["signals"]["wheel_speed_fl"]["unit"] = "km/h"
    d["inputs"]["signals"]["wheel_speed_fr"].update(unit="m/s", factor=2.0)
    mapping = load_input_mapping(read_yaml(write_config(tmp_path, d)).section("inputs"), R_EFF)
    inputs = estimator().inputs
    dec = InputDecoder(mapping, inputs)
    dec.feed(frame(VEH, "WHEEL_SPEED_FRONT", {"WheelSpeed_FL": 72.0, "WheelSpeed_FR": 10.0}))
    dec.publish(0.0)
    assert inputs.wheel_speed[0, 0] == pytest.approx(20.0 / R_EFF)
    assert inputs.wheel_speed[0, 1] == pytest.approx(2.0 * 10.0 / R_EFF)


def test_extended_fd_float_and_multiplexed_inputs(extra):
    mapping, xdb = extra
    inputs = estimator().inputs
    inputs.brake_pressure[:] = math.nan
    dec = InputDecoder(mapping, inputs)
    f = frame(xdb, "INV_FD_STATUS", {"TorqueFloat": 123.5, "YawNarrow": 10.0}, algorithm="xor8")
    assert f.is_extended_id and f.is_fd and len(f.data) == 12 and f.arbitration_id == EXTRA_ID
    dec.feed(f)
    dec.feed(frame(xdb, "MUXED_ACCEL", {"AccelG": 0.5, "Volt": 12.0}, page=1))
    be = frame(xdb, "MOTOROLA_RATES", {"RollRateBE": -12.34}, counter=5)
    assert be.data[7] == crc8_j1850_id(be.arbitration_id, be.data, 7) and be.data[6] == 5
    assert mapping.messages["MOTOROLA_RATES"].checksum_byte == 7
    dec.feed(be)
    assert dec.stats.accepted == 3
    be.data[1] ^= 0x01
    dec.feed(be)
    assert dec.stats.checksum == 1
    dec.publish(0.0)
    assert inputs.roll_rate[0] == pytest.approx(-12.34 * DEG)
    assert inputs.motor_torque[0, 0] == pytest.approx(123.5)
    assert inputs.yaw_rate[0] == pytest.approx(-10.0 * DEG)        # invert: true
    assert inputs.ax[0] == pytest.approx(0.5 * G)
    np.testing.assert_array_equal(inputs.brake_pressure[0], 0.0)   # not mapped: 0 Pa
    # the same ID as a standard frame is another frame: not mapped
    dec.feed(can.Message(arbitration_id=0xB0, is_extended_id=True, data=f.data[:8]))
    assert dec.stats.unmapped == 1


def _rejects(dec, f, reason):
    before = dec.stats.as_dict()
    dec.feed(f)
    after = dec.stats.as_dict()
    changed = {k for k in before if before[k] != after[k]}
    assert changed == {"frames", reason, "rejected"}, (reason, before, after)


def test_every_rejection_reason_with_real_frames(extra):
    mapping, xdb = extra
    inputs = estimator().inputs
    dec = InputDecoder(mapping, inputs)

    def fd(counter, torque=50.0, yaw=5.0, t=0.0):
        return frame(xdb, "INV_FD_STATUS", {"TorqueFloat": torque, "YawNarrow": yaw},
                     counter=counter, timestamp=t, algorithm="xor8")

    dec.feed(fd(0, t=0.000))
    assert dec.stats.accepted == 1
    short = fd(1, t=0.001)
    short.data = short.data[:8]                      # classic length for a 12-byte FD message
    _rejects(dec, short, "length")
    long = frame(VEH, "WHEEL_SPEED_FRONT", {"WheelSpeed_FL": 1, "WheelSpeed_FR": 1})
    long.data = long.data + bytearray(4)
    long.is_fd = True
    _rejects(dec, long, "length")
    bad = fd(1, t=0.002)
    bad.data[3] ^= 0x10
    _rejects(dec, bad, "checksum")
    _rejects(dec, fd(0, t=0.003), "counter")         # a repeat
    _rejects(dec, fd(4, t=0.004), "counter")         # a jump of 4 > max_delta 2
    dec.feed(fd(6, t=0.005))                         # +2 after the jump: accepted
    assert dec.stats.accepted == 2
    _rejects(dec, fd(7, torque=math.nan, t=0.006), "nonfinite")
    _rejects(dec, fd(8, torque=math.inf, t=0.007), "nonfinite")
    _rejects(dec, fd(9, yaw=150.0, t=0.008), "range")
    _rejects(dec, fd(10, torque=3.0e38, t=0.0085), "range")     # a finite float out of range
    # a page this DBC does not know (a newer ECU's page 5), checksum correct: cantools fails
    page5 = frame(xdb, "MUXED_ACCEL", {"AccelG": 0.1, "Temp": 0}, page=0)
    page5.data[1] = (page5.data[1] & 0xF0) | 5
    page5.data[0] = crc8_j1850_id(page5.arbitration_id, page5.data, 0)
    _rejects(dec, page5, "decode")
    # none of the rejected frames changed the inputs: the last good one (torque 50) stands
    dec.publish(0.009)
    assert inputs.motor_torque[0, 0] == pytest.approx(50.0)
    assert dec.stats.frames == dec.stats.accepted + dec.stats.rejected + dec.stats.unmapped
    whole = [r for r in REASONS if r not in ("qualifier", "direction")]  # per input: see
    assert {r: getattr(dec.stats, r) > 0 for r in whole} == dict.fromkeys(whole, True)  # below
    # and by where they were found: the signal for range and nonfinite, else the message
    assert dec.stats.rejections_by_signal == {
        ("length", "INV_FD_STATUS"): 1, ("length", "WHEEL_SPEED_FRONT"): 1,
        ("checksum", "INV_FD_STATUS"): 1, ("counter", "INV_FD_STATUS"): 2,
        ("nonfinite", "INV_FD_STATUS.TorqueFloat"): 2, ("range", "INV_FD_STATUS.YawNarrow"): 1,
        ("range", "INV_FD_STATUS.TorqueFloat"): 1, ("decode", "MUXED_ACCEL"): 1}
    assert format_rejections(dec.stats, limit=3) == (
        "counter: INV_FD_STATUS 2, nonfinite: INV_FD_STATUS.TorqueFloat 2, "
        "checksum: INV_FD_STATUS 1, ... 5 more")


def test_feed_survives_objects_that_are_not_frames():
    dec = InputDecoder(reference_mapping(), estimator().inputs)
    f = frame(VEH, "IMU_RATES", {"YawRate": 1, "RollRate": 1, "PitchRate": 0})
    f.data = None
    dec.feed(f)
    f2 = frame(VEH, "IMU_RATES", {"YawRate": 1, "RollRate": 1, "PitchRate": 0})
    f2.timestamp = "soon"
    dec.feed(f2)
    f3 = frame(VEH, "IMU_RATES", {"YawRate": 1, "RollRate": 1, "PitchRate": 0})
    f3.timestamp = math.nan                          # would never age out
    dec.feed(f3)
    assert dec.stats.decode == 3 and dec.stats.frames == 3
    dec.feed(object())                               # no frame attributes at all
    assert dec.stats.decode == 4 and dec.stats.frames == 4
    assert dec.stats.rejections_by_signal[("decode", "frame")] == 1
    dec.publish(0.0)
    assert dec.stale["yaw_rate"]


def test_timeout_flags_stale_writes_nan_and_recovers():
    inputs = estimator().inputs
    dec = InputDecoder(reference_mapping(), inputs)
    dec.publish(0.0)                                  # nothing received yet
    assert all(dec.stale.values()) and np.isnan(inputs.ax[0])
    assert dec.stale_mask == sum(1 << b for b in INPUT_BIT.values())
    dec.feed(frame(VEH, "IMU_ACCEL", {"AccelX": 1.0, "AccelY": 2.0, "AccelZ": 9.8},
                   timestamp=1.0))
    dec.publish(1.049)                                # within the timeout: fresh
    assert inputs.ax[0] == pytest.approx(1.0) and not dec.stale["ax"]
    assert not dec.stale_mask & (1 << INPUT_BIT["ay"])
    dec.publish(1.0501)
    assert np.isnan(inputs.ax[0]) and np.isnan(inputs.ay[0]) and dec.stale["ax"]
    assert dec.stale_mask & (1 << INPUT_BIT["ax"])
    # after a gap longer than the timeout the counter resynchronises: any value is accepted
    dec.feed(frame(VEH, "IMU_ACCEL", {"AccelX": 3.0, "AccelY": 2.0, "AccelZ": 9.8},
                   counter=9, timestamp=2.0))
    dec.publish(2.0)
    assert inputs.ax[0] == pytest.approx(3.0) and dec.stats.counter == 0


def test_can_filters_pass_only_mapped_frames_on_a_real_bus(extra):
    mapping, xdb = extra
    dec = InputDecoder(mapping, estimator().inputs)
    ids = {(f["can_id"], f["extended"]) for f in dec.can_filters}
    assert (EXTRA_ID, True) in ids and (0xB0, False) in ids and len(ids) == len(mapping.messages)
    with can.Bus(interface="virtual", channel="edge-filters", fd=True) as rx, \
            can.Bus(interface="virtual", channel="edge-filters", fd=True) as tx:
        rx.set_filters(dec.can_filters)
        tx.send(can.Message(arbitration_id=0x123, data=bytes(8)))
        tx.send(can.Message(arbitration_id=0xB0, is_extended_id=True, data=bytes(8)))
        tx.send(frame(xdb, "INV_FD_STATUS", {"TorqueFloat": 1.0, "YawNarrow": 1.0},
                      algorithm="xor8"))
        tx.send(frame(VEH, "WHEEL_SPEED_FRONT", {"WheelSpeed_FL": 1, "WheelSpeed_FR": 2}))
        got = []
        while (m := rx.recv(timeout=0.2)) is not None:
            got.append((m.arbitration_id, m.is_extended_id))
    assert got == [(EXTRA_ID, True), (0xB0, False)]


def _all_frames(counter, t):
    frames = [frame(VEH, "WHEEL_SPEED_FRONT", {"WheelSpeed_FL": 500.0, "WheelSpeed_FR": 500.0}),
              frame(VEH, "WHEEL_SPEED_REAR", {"WheelSpeed_RL": 500.0, "WheelSpeed_RR": 500.0}),
              frame(VEH, "STEERING", {"SteeringWheelAngle": 0.0, "SteeringWheelSpeed": 0}),
              frame(VEH, "BRAKE_PRESSURE", {f"BrakePressure_{w}": 0.0
                                            for w in ("FL", "FR", "RL", "RR")}),
              frame(VEH, "IMU_ACCEL", {"AccelX": 0.0, "AccelY": 0.0, "AccelZ": 9.8}),
              frame(VEH, "IMU_RATES", {"YawRate": 0.0, "RollRate": 0.0, "PitchRate": 0})]
    frames += [frame(VEH, f"INVERTER_{w}_STATUS", {f"InvTorqueActual_{w}": 20.0,
                                                   f"InvMotorSpeed_{w}": 0, f"InvState_{w}": 2})
               for w in ("FL", "FR", "RL", "RR")]
    for f in frames:
        f.data[1] = (f.data[1] & 0xF0) | counter
        f.data[0] = crc8_j1850_id(f.arbitration_id, f.data, 0)
        f.timestamp = t
    return frames


def test_stale_input_marks_the_dependent_estimates_invalid_and_they_recover():
    """Through the real facade: IMU_RATES stops -> roll_rate, yaw_rate stale -> roll invalid;
    wheel forces (which do not read the IMU) stay valid; frames return -> valid again."""
    est = estimator()
    dec = InputDecoder(reference_mapping(), est.inputs)
    for k in range(300):
        t = k * 0.01
        for f in _all_frames(k % 16, t):
            if not (100 <= k < 150 and f.arbitration_id == 0x151):   # IMU_RATES lost 0.5 s
                dec.feed(f)
        dec.publish(t + 0.005)
        est.step()
        if k == 99:
            assert est.valid.roll[0] and est.valid.fx[0] and not dec.stale_mask
        if k == 149:
            assert dec.stale["roll_rate"] and dec.stale["yaw_rate"]
            assert not est.valid.roll[0] and not est.valid.vx[0] and est.valid.fx[0]
    assert dec.stats.rejected == 0 and not dec.stale_mask
    assert est.valid.roll[0] and est.valid.vx[0] and est.valid.fx[0]


# ---------------------------------------------------------------------------- fuzzing

FUZZ_MAPPING = reference_mapping()
MAPPED = [(s.frame_id, s.extended) for s in FUZZ_MAPPING.messages.values()] + [(EXTRA_ID, True),
                                                                             (300, False)]

_ids = st.one_of(st.sampled_from(MAPPED),                          # among the mapped IDs
                 st.tuples(st.integers(0, 0x7FF), st.just(False)),  # beside them, standard
                 st.tuples(st.integers(0, 0x1FFFFFFF), st.just(True)))  # and extended
_payloads = st.one_of(st.binary(max_size=8), st.binary(max_size=64),
                      st.sampled_from([8, 12, 64]).flatmap(lambda n: st.binary(min_size=n,
                                                                               max_size=n)))
_frames = st.tuples(_ids, st.booleans(), _payloads, st.floats(0, 10, allow_nan=False),
                    st.integers(1, 20))                          # repeat: a burst of the frame


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(["reference", "extra"]),
       frames=st.lists(_frames, min_size=1, max_size=30), now=st.floats(0, 12, allow_nan=False))
def test_fuzz_feed_never_raises_and_counters_add_up(extra, which, frames, now):
    mapping = FUZZ_MAPPING if which == "reference" else extra[0]
    inputs = estimator().inputs
    dec = InputDecoder(mapping, inputs)
    sent = 0
    for (fid, ext), fd, data, t, repeat in frames:
        msg = can.Message(timestamp=t, arbitration_id=fid, is_extended_id=ext, is_fd=fd,
                          data=data, check=False)
        for _ in range(repeat):
            dec.feed(msg)
            sent += 1
    dec.publish(now)
    s = dec.stats
    assert s.frames == sent == s.unmapped + s.accepted + s.rejected
    # a stale input reads NaN, a fresh one a finite SI value from an accepted frame
    for name, sig in mapping.signals.items():
        arr = getattr(inputs, sig.kind.attribute)
        v = arr[0] if sig.kind.wheel is None else arr[0, sig.kind.wheel]
        assert np.isnan(v) if dec.stale[name] else np.isfinite(v)
    if s.accepted == 0:
        assert all(dec.stale.values())


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["WHEEL_SPEED_FRONT", "IMU_RATES", "STEERING"]),
                          st.integers(0, 15), st.floats(-1, 1, allow_nan=False),
                          st.integers(0, 2)), min_size=1, max_size=40))
def test_fuzz_valid_and_corrupted_frames_of_mapped_messages(items):
    """Well-formed frames with random counters and values, some corrupted: every frame is
    counted once, and an accepted value is always the one of an accepted frame."""
    inputs = estimator().inputs
    dec = InputDecoder(FUZZ_MAPPING, inputs)
    for k, (name, counter, value, corrupt) in enumerate(items):  # value: share of max
        msg = VEH.get_message_by_name(name)
        values = {s.name: value * s.maximum for s in msg.signals
                  if not s.name.endswith(("_Counter", "_Checksum"))}
        f = frame(VEH, name, values, counter=counter, timestamp=k * 0.01)
        if corrupt == 1:
            f.data[5] ^= 0x01
        elif corrupt == 2:
            f.data = f.data[:corrupt + 3]
        dec.feed(f)
    s = dec.stats
    assert s.frames == len(items) == s.accepted + s.rejected
    dec.publish((len(items) - 1) * 0.01)
    got = inputs.wheel_speed[0, 0]
    intact = [v * 3276.7 * RPM for n, _, v, c in items
              if n == "WHEEL_SPEED_FRONT" and c == 0]
    if np.isfinite(got):      # fresh: it is the value of an intact frame, never a corrupted one
        assert min(abs(got - v) for v in intact) < 0.051 * RPM   # within one step


def test_a_signal_without_dbc_range_is_not_range_checked(tmp_path):
    legacy = tmp_path / "legacy.dbc"
    legacy.write_text('VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: A\n\nBO_ 1280 LEGACY: 8 A\n'
                      ' SG_ Speed : 0|16@1+ (0.01,0) [0|0] "km/h" Vector__XXX\n')
    d = {"inputs": read_yaml(SERVICE_YAML).raw("inputs")}
    d["inputs"]["dbc"] = [{"path": str(VEHICLE_DBC)}, {"path": str(legacy)}]
    d["inputs"]["signals"]["wheel_speed_rr"] = {"message": "LEGACY", "signal": "Speed",
                                                "unit": "km/h", "timeout": 0.1}
    mapping = load_input_mapping(read_yaml(write_config(tmp_path, d)).section("inputs"), R_EFF)
    assert mapping.signals["wheel_speed_rr"].minimum is None        # DBC [0|0]: no range
    inputs = estimator().inputs
    dec = InputDecoder(mapping, inputs)
    dec.feed(frame(load_dbc(legacy), "LEGACY", {"Speed": 600.0}, algorithm="none"))
    dec.publish(0.0)
    assert dec.stats.accepted == 1 and inputs.wheel_speed[0, 3] == pytest.approx(600 / 3.6 / R_EFF)


def test_a_finite_value_that_overflows_in_si_is_nonfinite(tmp_path):
    dbc = tmp_path / "double.dbc"
    dbc.write_text('VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: A\n\nBO_ 1281 BRK_DOUBLE: 8 A\n'
                   ' SG_ Pressure : 0|64@1- (1,0) [0|0] "bar" Vector__XXX\n\n'
                   'SIG_VALTYPE_ 1281 Pressure : 2;\n')
    d = {"inputs": read_yaml(SERVICE_YAML).raw("inputs")}
    d["inputs"]["dbc"] = [{"path": str(VEHICLE_DBC)}, {"path": str(dbc)}]
    d["inputs"]["signals"]["brake_pressure_rr"] = {"message": "BRK_DOUBLE", "signal": "Pressure",
                                                   "unit": "bar", "timeout": 0.1}
    mapping = load_input_mapping(read_yaml(write_config(tmp_path, d)).section("inputs"), R_EFF)
    dec = InputDecoder(mapping, estimator().inputs)
    db = load_dbc(dbc)
    dec.feed(frame(db, "BRK_DOUBLE", {"Pressure": 2.5}, algorithm="none"))
    _rejects(dec, frame(db, "BRK_DOUBLE", {"Pressure": 1e305}, algorithm="none"), "nonfinite")
    assert dec.stats.accepted == 1


def test_a_frame_read_after_its_timeout_is_late_skipped_and_the_counter_resyncs():
    inputs = estimator().inputs
    dec = InputDecoder(reference_mapping(), inputs)

    def accel(ax, counter, t):
        return frame(VEH, "IMU_ACCEL", {"AccelX": ax, "AccelY": 0.0, "AccelZ": 9.8},
                     counter=counter, timestamp=t)

    timeout = reference_mapping().signals["ax"].timeout
    dec.feed(accel(1.0, 1, 10.0))
    dec.reading(10.0 + timeout + 0.03)              # a loop that fell behind reads a backlog
    dec.feed(accel(2.0, 2, 10.01))                  # older than the timeout: late
    bad = accel(2.5, 3, 10.02)
    bad.data[0] ^= 0xFF                             # late comes first: not even checked
    dec.feed(bad)
    dec.feed(accel(3.0, 5, 10.04))                  # fresh; counter 1 -> 5 is no jump: resync
    assert dec.stats.late == 2 and dec.stats.accepted == 2 and dec.stats.rejected == 0
    s = dec.stats
    assert s.frames == s.unmapped + s.accepted + s.rejected + s.late
    dec.publish(10.0 + timeout + 0.03)
    assert inputs.ax[0] == pytest.approx(3.0) and not dec.stale["ax"]
    dec.feed(accel(4.0, 7, 10.05))                  # the counter is checked again: a jump
    assert dec.stats.counter == 1
    # without reading() (frame time, replay) nothing is late
    dec2 = InputDecoder(reference_mapping(), estimator().inputs)
    dec2.feed(accel(1.0, 1, 10.0))
    dec2.feed(accel(1.0, 2, -1e9))
    assert dec2.stats.late == 0


def test_a_frame_from_the_future_ages_from_the_read_time():
    """A frame stamped 1000 s ahead of the live loop's clock (a sender's clock ahead) is decoded,
    but its input goes stale one timeout after read time + timeout, not 1000 s later; in frame
    time (replay, no reading()) its own timestamp counts."""
    inputs = estimator().inputs
    dec = InputDecoder(reference_mapping(), inputs)
    timeout = reference_mapping().signals["ax"].timeout
    dec.reading(10.0)
    dec.feed(frame(VEH, "IMU_ACCEL", {"AccelX": 1.5, "AccelY": 0.0, "AccelZ": 9.8}, counter=1,
                   timestamp=1010.0))
    assert dec.stats.accepted == 1
    dec.publish(10.0 + 1.5 * timeout)
    assert inputs.ax[0] == pytest.approx(1.5) and not dec.stale["ax"]
    dec.publish(10.0 + 2.5 * timeout)          # no newer frame: stale
    assert np.isnan(inputs.ax[0]) and dec.stale["ax"]
    replay = InputDecoder(reference_mapping(), estimator().inputs)
    replay.feed(frame(VEH, "IMU_ACCEL", {"AccelX": 1.5, "AccelY": 0.0, "AccelZ": 9.8}, counter=1,
                      timestamp=1010.0))
    replay.publish(1010.0 + 0.5 * timeout)
    assert not replay.stale["ax"]
