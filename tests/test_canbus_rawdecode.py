"""The decoder's fast path (estimator/canbus/rawdecode.py) against cantools' own decode: the
same value, bit for bit and of the same type, on random payloads, for every plain signal of
dbc/vehicle.dbc, dbc/estimator.dbc, the tests' extra DBC (extended-ID CAN FD, float,
multiplexed, Motorola), a DBC of odd layouts, tests/dbc/car_faults.dbc and the messages of
eight real cars' files that tests/test_canbus_opendbc.py maps; the signals it must leave to
cantools get no plan; and a decoder on the fast path publishes what one on cantools alone
publishes."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import cantools
import pytest
from canbus_frames import (
    ESTIMATOR_DBC,
    EXTRA_DBC,
    SERVICE_YAML,
    VEHICLE_DBC,
    estimator,
    frame,
    load_dbc,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from estimator.canbus.decoder import InputDecoder
from estimator.canbus.rawdecode import extract, plan, plan_signal
from estimator.service_config import load_service_config

ODD_DBC = """VERSION ""

NS_ :

BS_:

BU_: A

BO_ 2566914049 ODD_FD64: 64 A
 SG_ BE_Signed12 : 3|12@0- (0.25,-3) [0|0] "" A
 SG_ BE_Across3 : 23|20@0+ (1,0) [0|0] "" A
 SG_ OneBit : 32|1@1+ (1,0) [0|1] "" A
 SG_ OneBitSigned : 33|1@1- (1,0) [0|0] "" A
 SG_ IntScale : 40|16@1- (3,-7) [0|0] "" A
 SG_ NegScale : 56|10@1+ (-0.5,12.5) [0|0] "" A
 SG_ Choices : 66|3@1+ (1,0) [0|7] "" A
 SG_ ChoicesScaled : 69|7@1- (0.1,2) [0|0] "" A
 SG_ LE_Odd13 : 83|13@1- (0.01,0) [0|0] "" A
 SG_ BE_Wide64 : 263|64@0+ (1,0) [0|0] "" A
 SG_ BE_Last : 439|8@0- (0.001,0) [0|0] "" A
 SG_ LE_Wide64 : 448|64@1- (1,0) [0|0] "" A

BO_ 100 ODD_SHORT: 3 A
 SG_ Be3 : 2|3@0+ (2,0) [0|0] "" A
 SG_ Le17 : 3|17@1- (0.01,1) [0|0] "" A
 SG_ Be4 : 23|4@0- (1,0.5) [0|0] "" A

VAL_ 2566914049 Choices 0 "off" 1 "on" 7 "error" ;
VAL_ 2566914049 ChoicesScaled 0 "zero" ;

BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved",\
"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved",\
"reserved","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_ "VFrameFormat" BO_ 2566914049 15;
"""


OVERLAPPING = """VERSION ""

NS_ :

BS_:

BU_: A

BO_ 1280 OVERLAP: 8 A
 SG_ Speed : 0|16@1+ (0.01,0) [0|655.35] "km/h" Vector__XXX
 SG_ SpeedHigh : 8|16@1+ (1,0) [0|65535] "" Vector__XXX
"""


def _databases():
    return {
        "vehicle": load_dbc(VEHICLE_DBC),
        "estimator": load_dbc(ESTIMATOR_DBC),
        "extra": cantools.database.load_string(EXTRA_DBC, "dbc", strict=True),
        "odd": cantools.database.load_string(ODD_DBC, "dbc", strict=True),
        "car_faults": load_dbc(Path(__file__).parent / "dbc" / "car_faults.dbc"),
        **_opendbc(),
    }


def _opendbc():
    """The messages test_canbus_opendbc maps, from real cars' files (Intel and Motorola, a
    negative scale, 4- and 64-byte messages)."""
    from test_canbus_opendbc import CARS, car_db

    out = {}
    for car, (_, _, _, signals, *_rest) in CARS.items():
        db = car_db(car)
        names = {e["message"] for e in signals.values()} - {"INVERTER_FR_STATUS"}
        out[car] = cantools.database.can.Database(
            messages=[db.get_message_by_name(n) for n in sorted(names)])
    return out


DBS = _databases()
CONFIG = load_service_config(SERVICE_YAML)
INPUTS = (estimator().inputs, estimator().inputs)     # rewritten whole by every publish
MESSAGES = [(db, m) for db, d in DBS.items() for m in d.messages]


def _plain(msg) -> list[str]:
    """Signals the fast path takes (checked below to be all but float and multiplexed ones)."""
    return [s.name for s in msg.signals if plan_signal(msg, s.name, msg.length) is not None]


def _bits(v):
    return (type(v), struct.pack("<d", v) if isinstance(v, float) else v)


def test_only_float_and_multiplexed_signals_are_left_to_cantools():
    for _, msg in MESSAGES:
        for s in msg.signals:
            fast = plan_signal(msg, s.name, msg.length) is not None
            assert fast == (not s.is_float and not s.is_multiplexer and not s.multiplexer_ids), \
                (msg.name, s.name)
        assert (plan(msg, _plain(msg)) is None) == msg.is_multiplexed(), msg.name
    assert plan(DBS["extra"].get_message_by_name("INV_FD_STATUS"),
                ["FD_Counter", "TorqueFloat"]) is None          # one float signal: cantools
    assert len(_plain(DBS["odd"].get_message_by_name("ODD_FD64"))) == 12


def test_a_message_cantools_cannot_decode_stays_on_cantools():
    """Overlapping signals (a DBC loaded non-strictly): cantools rejects every frame, so the
    fast path must not accept them."""
    db = cantools.database.load_string(OVERLAPPING, "dbc", strict=False)
    msg = db.get_message_by_name("OVERLAP")
    with pytest.raises(cantools.database.DecodeError):
        msg.decode(bytes(8), decode_choices=False, scaling=True)
    assert plan_signal(msg, "Speed", 8) is not None     # each signal alone is plain ...
    assert plan(msg, ["Speed"]) is None                 # ... but the message is not decodable


@settings(max_examples=300, deadline=None)
@given(which=st.sampled_from(range(len(MESSAGES))), payload=st.binary(min_size=64, max_size=64))
def test_fast_path_equals_cantools_bit_for_bit(which, payload):
    _, msg = MESSAGES[which]
    data = payload[:msg.length]
    names = _plain(msg)
    if msg.is_multiplexed() or not names:
        return
    p = plan(msg, names)
    out = [None] * len(names)
    extract(p, bytearray(data), out)            # python-can frames carry a bytearray
    ref = msg.decode(data, decode_choices=False, scaling=True)
    for name, v in zip(names, out, strict=True):
        assert _bits(v) == _bits(ref[name]), (msg.name, name, data.hex())


def test_extremes_of_every_plain_signal():
    """All-zero, all-one and alternating payloads: sign bits, masks and shifts at the edges."""
    for _, msg in MESSAGES:
        names = _plain(msg)
        if msg.is_multiplexed() or not names:
            continue
        p = plan(msg, names)
        for byte in (0x00, 0xFF, 0x55, 0xAA, 0x80, 0x01):
            data = bytes([byte]) * msg.length
            out = [None] * len(names)
            extract(p, data, out)
            ref = msg.decode(data, decode_choices=False, scaling=True)
            assert [_bits(v) for v in out] == [_bits(ref[n]) for n in names], msg.name


def test_every_mapped_message_of_the_reference_config_takes_the_fast_path():
    dec = InputDecoder(CONFIG.inputs, estimator().inputs)
    assert dec._handlers and all(h.fast is not None for h in dec._handlers.values())


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["WHEEL_SPEED_FRONT", "IMU_RATES", "STEERING",
                                           "BRAKE_PRESSURE", "INVERTER_RR_STATUS"]),
                          st.floats(0, 1), st.integers(0, 15)),
                min_size=1, max_size=30))
def test_decoder_publishes_the_same_inputs_as_on_cantools(items):
    cfg = CONFIG
    a, b = INPUTS
    fast, slow = InputDecoder(cfg.inputs, a), InputDecoder(cfg.inputs, b)
    for h in slow._handlers.values():
        h.fast = None
    db = DBS["vehicle"]
    for k, (name, frac, counter) in enumerate(items):
        msg = db.get_message_by_name(name)
        values = {s.name: s.minimum + frac * (s.maximum - s.minimum) for s in msg.signals
                  if not s.name.endswith(("_Counter", "_Checksum"))}
        f = frame(db, name, values, counter=counter, timestamp=0.001 * k)
        fast.feed(f)
        slow.feed(f)
    assert fast.stats.as_dict() == slow.stats.as_dict()
    fast.publish(0.001 * len(items))
    slow.publish(0.001 * len(items))
    for attr in ("wheel_speed", "motor_torque", "brake_pressure", "ax", "ay", "yaw_rate",
                 "roll_rate", "steering_wheel_angle"):
        va, vb = getattr(a, attr), getattr(b, attr)
        assert va.tobytes() == vb.tobytes(), attr
    assert fast.stale == slow.stale


@pytest.mark.parametrize("payload", [[1, 2, 3, 4, 5, 6, 7, 300], "abcdefgh"])
def test_a_payload_that_is_no_bytes_is_rejected_as_decode_on_both_paths(payload):
    cfg = CONFIG
    for fast in (True, False):
        dec = InputDecoder(cfg.inputs, estimator().inputs)
        if not fast:
            for h in dec._handlers.values():
                h.fast = None
        h = dec._handlers[0xC0]
        h.protection = None                     # reach the decoding step
        good = frame(DBS["vehicle"], "STEERING",
                     {"SteeringWheelAngle": 1.0, "SteeringWheelSpeed": 0})
        good.data = payload
        dec.feed(good)
        assert dec.stats.decode == 1 and dec.stats.accepted == 0, fast
        assert math.isnan(dec._value[dec.names.index("steering_wheel_angle")])
