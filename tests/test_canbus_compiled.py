"""The compiled CAN edge against cantools and the Python reference, bit for bit: the decode
kernel's field values for every plain signal, the encode kernel's packing of every integer
signal (Intel and Motorola, signed and unsigned) of dbc/vehicle.dbc, dbc/estimator.dbc, the
tests' extra and odd DBCs, tests/dbc/car_faults.dbc and the real cars' messages of
tests/test_canbus_opendbc.py; every built-in checksum algorithm's compiled value against its
Python checksum (:mod:`estimator.canbus.crc_checksum`); the encoder's wire structs against
python-can's own ``build_can_frame``; which layouts stay on cantools."""

from __future__ import annotations

import random
import struct

import cantools
import numpy as np
import pytest
from can.interfaces.socketcan.socketcan import build_can_frame
from canbus_frames import ESTIMATOR_DBC, SERVICE_YAML, estimator, frame
from hypothesis import given, settings
from hypothesis import strategies as st
from test_canbus_rawdecode import DBS, MESSAGES

from estimator.canbus.checksum_config import protection
from estimator.canbus.checksum_plan import checksum_plan
from estimator.canbus.decode_kernels import decode_fields
from estimator.canbus.decode_plan import FIELD, field_rows
from estimator.canbus.decoder import InputDecoder
from estimator.canbus.encode_kernels import pack_fields
from estimator.canbus.encode_plan import FIELD as PACK_FIELD
from estimator.canbus.encode_plan import compilable
from estimator.canbus.encoder import OutputEncoder, ServiceStatus
from estimator.canbus.output_spec import load_output_spec
from estimator.canbus.payload_kernels import checksum_values, field_of
from estimator.canbus.protection import Field
from estimator.canbus.rawdecode import plan, plan_signal
from estimator.service_config import load_service_config
from estimator.yamlfile import Section

CONFIG = load_service_config(SERVICE_YAML)


def _plain(msg) -> list[str]:
    return [s.name for s in msg.signals if plan_signal(msg, s.name, msg.length) is not None]


def _compiled_fields(msg):
    names = _plain(msg)
    p = plan(msg, names) if names and not msg.is_multiplexed() else None
    rows = None if p is None else field_rows(p)
    return names, rows


def test_only_float_and_multiplexed_messages_stay_on_cantools():
    """Every message whose signals are all plain integers compiles; what stays on cantools is
    a message with a float signal or a multiplexer (decoding), and the same for packing."""
    for _, msg in MESSAGES:
        plain = len(_plain(msg)) == len(msg.signals)
        names, rows = _compiled_fields(msg)
        if not msg.is_multiplexed() and names:
            assert rows is not None, msg.name
        assert compilable(msg) == (plain and not msg.is_multiplexed()), msg.name
    extra = DBS["extra"]
    assert not compilable(extra.get_message_by_name("INV_FD_STATUS"))      # float
    assert not compilable(extra.get_message_by_name("MUXED_ACCEL"))        # multiplexed
    assert compilable(extra.get_message_by_name("MOTOROLA_RATES"))


def _bits(v: float) -> bytes:
    return struct.pack("<d", float(v))


@settings(max_examples=300, deadline=None)
@given(which=st.sampled_from(range(len(MESSAGES))), payload=st.binary(min_size=64, max_size=64))
def test_decode_kernel_equals_cantools_bit_for_bit(which, payload):
    _, msg = MESSAGES[which]
    names, rows = _compiled_fields(msg)
    if rows is None:
        return
    data = np.frombuffer(payload, np.uint8).copy()
    out = np.zeros(len(names))
    decode_fields(rows, 0, len(names), data, msg.length, out)
    ref = msg.decode(payload[:msg.length], decode_choices=False, scaling=True)
    for name, v in zip(names, out, strict=True):
        assert _bits(v) == _bits(ref[name]), (msg.name, name, payload[:msg.length].hex())


def test_decode_kernel_at_the_extremes_of_every_plain_signal():
    for _, msg in MESSAGES:
        names, rows = _compiled_fields(msg)
        if rows is None:
            continue
        for byte in (0x00, 0xFF, 0x55, 0xAA, 0x80, 0x01):
            data = np.full(64, byte, np.uint8)
            out = np.zeros(len(names))
            decode_fields(rows, 0, len(names), data, msg.length, out)
            ref = msg.decode(bytes(data[:msg.length]), decode_choices=False, scaling=True)
            assert [_bits(v) for v in out] == [_bits(ref[n]) for n in names], msg.name


def _pack_rows(msg) -> np.ndarray:
    return np.array([(k, *field_of(s.byte_order, s.start, s.length, msg.length))
                     for k, s in enumerate(msg.signals)], PACK_FIELD)


def _raw_range(s) -> tuple[int, int]:
    return (-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.is_signed else (
        0, (1 << s.length) - 1)


@settings(max_examples=300, deadline=None)
@given(which=st.sampled_from(range(len(MESSAGES))), seed=st.integers(0, 2**32))
def test_pack_kernel_equals_cantools_encode_bit_for_bit(which, seed):
    _, msg = MESSAGES[which]
    if not compilable(msg):
        return
    rng = random.Random(seed)
    raw = {s.name: rng.randint(*_raw_range(s)) for s in msg.signals}
    ref = msg.encode(raw, scaling=False, padding=False, strict=False)
    vals = np.array([v - (1 << 64) if v >= 1 << 63 else v       # a 64-bit unsigned value:
                     for v in (raw[s.name] for s in msg.signals)], np.int64)  # its bits
    data = np.full(64, 0xA5, np.uint8)          # packing clears what was there
    pack_fields(_pack_rows(msg), 0, len(msg.signals), vals, data, msg.length)
    assert bytes(data[:msg.length]) == ref, (msg.name, raw)


def _algorithms():
    """(name, options, checksum signal, counter signal, length) of every built-in algorithm
    and mode, on 8-byte and 64-byte payloads, Intel and Motorola checksum fields."""
    db = cantools.database.load_string('''VERSION ""
BS_:
BU_: A
BO_ 291 M8: 8 A
 SG_ CS : 0|8@1+ (1,0) [0|255] "" A
 SG_ CT : 8|4@1+ (1,0) [0|15] "" A
 SG_ CS16 : 0|16@1+ (1,0) [0|65535] "" A
 SG_ CS16BE : 7|16@0+ (1,0) [0|65535] "" A
 SG_ CT8 : 16|8@1+ (1,0) [0|255] "" A
 SG_ CS5 : 4|5@1+ (1,0) [0|31] "" A
BO_ 2147484452 M64: 64 A
 SG_ CS : 0|8@1+ (1,0) [0|255] "" A
 SG_ CT : 8|4@1+ (1,0) [0|15] "" A
 SG_ CS32 : 479|32@0+ (1,0) [0|4294967295] "" A
''', "dbc", strict=False)
    m8, m64 = db.get_message_by_name("M8"), db.get_message_by_name("M64")
    ids = list(range(16))
    cases = [
        ("crc8_j1850_id", {}, m8, "CS", "CT"), ("xor8", {}, m8, "CS", "CT"),
        ("xor8", {"bytes": [2, 6]}, m8, "CS", None),
        ("crc", {"crc": "CRC-8/SAE-J1850"}, m8, "CS", None),
        ("crc", {"crc": "CRC-16/ARC", "data_id": "frame_id", "data_id_position": "end"},
         m8, "CS16", None),
        ("crc", {"crc": "CRC-16/IBM-3740", "data_id": 0x1234, "data_id_order": "big"},
         m8, "CS16BE", "CT8"),
        ("crc", {"crc": "CRC-5/USB", "data_id": 7, "data_id_bytes": 1}, m8, "CS5", None),
        ("crc", {"crc": {"width": 8, "poly": 0x07, "init": 0, "reflect_in": True,
                         "reflect_out": False, "xorout": 0x55}}, m8, "CS", None),
        ("crc", {"crc": "CRC-32/ISO-HDLC", "data_id": "frame_id", "data_id_bytes": 4},
         m64, "CS32", "CT"),
        ("crc", {"crc": "CRC-8/AUTOSAR", "data_id": ids}, m8, "CS", "CT"),
        ("e2e_p01", {"data_id": 0x0ABC}, m8, "CS", "CT"),
        ("e2e_p01", {"data_id": 0x0ABC, "data_id_mode": "low"}, m8, "CS", "CT"),
        ("e2e_p01", {"data_id": 0x0ABC, "data_id_mode": "alt"}, m8, "CS", "CT"),
        ("e2e_p01", {"data_id": 0x0ABC, "data_id_mode": "nibble"}, m8, "CS", "CT"),
        ("e2e_p11", {"data_id": 0x0ABC}, m64, "CS", "CT"),
        ("e2e_p02", {"data_id_list": ids}, m8, "CS", "CT"),
        ("e2e_p05", {"data_id": 0x4321}, m8, "CS16", "CT8"),
    ]
    out = []
    for name, options, msg, cs, ct in cases:
        counter = None if ct is None else Field.of(msg.get_signal_by_name(ct))
        prot = protection(name, Section(dict(options), "car.yaml", "algorithm"),
                          msg.get_signal_by_name(cs), msg.length, counter, "checksum")
        out.append((f"{name} {options}", prot, msg.frame_id, msg.length))
    return out


ALGORITHMS = _algorithms()


def test_every_built_in_algorithm_compiles_and_equals_its_python_checksum():
    plan_ = checksum_plan([p for _, p, _, _ in ALGORITHMS], [f for _, _, f, _ in ALGORITHMS])
    assert not plan_.python.any()
    rng = random.Random(1)
    out = np.zeros(len(ALGORITHMS), np.uint64)
    for length in (8, 64):
        rows = [i for i, (*_, n) in enumerate(ALGORITHMS) if n == length]
        for _ in range(300):
            payload = bytearray(rng.randbytes(length))
            checksum_values(plan_.rows, np.frombuffer(bytes(payload), np.uint8).copy(), length, out)
            for i in rows:
                what, prot, fid, _ = ALGORITHMS[i]
                assert int(out[i]) == prot.checksum(fid, payload, prot.layout), what


def test_a_third_party_checksum_is_left_to_python():
    _, prot, fid, _ = ALGORITHMS[0]
    third = type(prot)(prot.layout, lambda frame_id, data, layout: 0)
    plan_ = checksum_plan([prot, None, third], [fid, fid, fid])
    assert plan_.python.tolist() == [False, False, True]
    assert plan_.rows["kind"].tolist() == [1, 0, 0]


def _outputs_spec(fd: bool):
    return load_output_spec(Section({"dbc": str(ESTIMATOR_DBC), "fd": fd}, str(ESTIMATOR_DBC),
                                    "outputs"))


@pytest.mark.parametrize("fd", [False, True])
def test_wire_structs_are_python_cans_frames_of_the_encoded_messages(fd):
    est = estimator()
    est.valid.block[:] = True
    est.outputs.block[0, :] = np.linspace(-3.0, 40.0, est.outputs.block.shape[1])
    enc = OutputEncoder(_outputs_spec(fd), est.outputs, est.valid)
    status = ServiceStatus(cycle_time_s=0.0012, overruns=3, stale_inputs=0b101)
    for cycle in range(20):
        state, phase = enc._state.copy(), enc._cycle
        wire = [bytes(w) for w in enc.encode_wire(0.0, status)]
        for key in ("alive", "cycle"):      # encode this cycle again: the same counters
            enc._state[key] = state[key]
        enc._cycle = phase
        msgs = enc.encode(0.01 * cycle, status)
        assert wire == [build_can_frame(m) for m in msgs]
        assert len(wire) == (1 if fd else 11 if cycle % 10 == 0 else 9)


def test_field_rows_leave_inexact_conversions_to_python():
    """An integer conversion whose values do not fit in int64 arithmetic exactly gets no row
    (the message is decoded by Python's rawdecode, which the kernel then checks)."""
    ok = (False, 0, 0xFFFF, 0, 1 << 16, 3, -7)
    huge = (False, 0, (1 << 62) - 1, 0, 1 << 62, 1 << 20, 0)
    assert field_rows((True, False, (ok,))) is not None
    assert field_rows((True, False, (ok, huge))) is None
    assert field_rows((True, False, (ok,))).dtype == FIELD


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["WHEEL_SPEED_FRONT", "IMU_RATES", "STEERING",
                                           "INVERTER_RR_STATUS"]),
                          st.floats(0, 1), st.integers(0, 15), st.integers(-1, 63)),
                min_size=1, max_size=30))
def test_decoder_with_compiled_checksums_counts_as_with_python_checksums(items):
    """Real frames, some with a flipped bit (-1: none), some repeating a counter: the decoder whose
    checksums run in the kernel counts and publishes what the one checking in Python does."""
    cfg = CONFIG
    a, b = estimator().inputs, estimator().inputs
    compiled, python = InputDecoder(cfg.inputs, a), InputDecoder(cfg.inputs, b)
    for h in python._handlers.values():
        h.python_checksum = h.protection is not None
    db = DBS["vehicle"]
    for k, (name, frac, counter, flip) in enumerate(items):
        msg = db.get_message_by_name(name)
        values = {s.name: s.minimum + frac * (s.maximum - s.minimum) for s in msg.signals
                  if not s.name.endswith(("_Counter", "_Checksum"))}
        f = frame(db, name, values, counter=counter, timestamp=0.001 * k)
        if flip >= 0:
            f.data[flip // 8] ^= 1 << (flip % 8)
        compiled.feed(f)
        python.feed(f)
    assert compiled.stats == python.stats
    compiled.publish(0.001 * len(items))
    python.publish(0.001 * len(items))
    assert a.rows.tobytes() == b.rows.tobytes()
    assert compiled.stale == python.stale
