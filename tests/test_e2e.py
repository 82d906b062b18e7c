"""End-to-end protection: every CRC of the catalogue against its published check value, the
AUTOSAR E2E profiles against an independent implementation (the ``autosar-e2e`` package, and
cantools' profile 2 and 5 helpers), fields at any position and byte order, third-party
algorithms through an entry point, and alive counters."""

import importlib.metadata
import random
import sys

import cantools
import crccheck.crc
import e2e as ref  # autosar-e2e: the independent implementation of the profiles
import e2e.p01
import e2e.p02
import e2e.p05
import e2e.p11
import pytest
from cantools.autosar import compute_profile2_crc, compute_profile5_crc
from hypothesis import given
from hypothesis import strategies as st

from estimator.canbus import e2e as E
from estimator.canbus.crc import Crc, crc_params
from estimator.canbus.e2e import CHECKSUMS, crc8_j1850_id, crc8_sae_j1850, xor8
from estimator.canbus.protection import Field, Layout, counter_ok
from estimator.errors import ConfigError
from estimator.yamlfile import Section

CHECK = b"123456789"


def opts(**kw) -> Section:
    return Section(kw, "car.yaml", "inputs.messages.M.algorithm")


def frames(n: int, length: int, seed: int):
    rng = random.Random(seed)
    return [bytearray(rng.randbytes(length)) for _ in range(n)]


# ---------------------------------------------------------------------------- CRC catalogue

def test_every_catalogue_crc_up_to_64_bits_gives_its_check_value():
    checked = 0
    for cls in crccheck.crc.ALLCRCCLASSES:
        if cls._width > 64:
            continue
        p = crc_params(cls._names[0])
        assert Crc(p)(CHECK) == cls._check_result, p
        # and the catalogue library's own computation over other data
        data = random.Random(cls._width).randbytes(37)
        assert Crc(p)(data) == cls().calc(data), p
        checked += 1
    assert checked > 100


def test_catalogue_names_any_case_aliases_and_unknown():
    assert crc_params("crc-16/autosar") == crc_params("CRC-16/CCITT-FALSE")
    assert crc_params("CRC-8/SAE-J1850").check == 0x4B
    with pytest.raises(KeyError, match="did you mean"):
        crc_params("CRC-16/ARK")


def test_crc8_sae_j1850_check_value():
    assert crc8_sae_j1850(CHECK) == 0x4B
    assert crc8_sae_j1850(b"") == 0x00


def test_explicit_crc_parameters_equal_the_catalogue_entry():
    layout = Layout.of(8, Field(0, 16))
    explicit = E.protection("crc", opts(crc={"width": 16, "poly": 0x8005, "init": 0,
                                             "reflect_in": True, "reflect_out": True,
                                             "xorout": 0}), layout)
    named = E.protection("crc", opts(crc="CRC-16/ARC"), layout)
    arc = crccheck.crc.Crc16Arc()
    for d in frames(50, 8, 1):
        assert explicit.checksum(0, d, layout) == named.checksum(0, d, layout) == arc.calc(d[2:])


# ---------------------------------------------------------------------------- fields, layout

def test_fields_at_any_position_and_byte_order_match_cantools():
    db = cantools.database.load_string("""VERSION ""
BO_ 256 M: 8 X
 SG_ A : 12|12@1+ (1,0) [0|4095] "" X
 SG_ B : 39|16@0+ (1,0) [0|65535] "" X
 SG_ C : 61|5@0+ (1,0) [0|31] "" X
""", "dbc")
    msg = db.get_message_by_name("M")
    rng = random.Random(3)
    for _ in range(200):
        values = {"A": rng.randrange(4096), "B": rng.randrange(65536), "C": rng.randrange(32)}
        data = bytearray(msg.encode(values))
        for sig in msg.signals:
            f = Field.of(sig)
            assert f.get(data) == values[sig.name]
            other = rng.randrange(1 << sig.length)
            copy = bytearray(data)
            f.put(copy, other)
            assert msg.decode(bytes(copy)) == {**values, sig.name: other}


def test_layout_skips_the_checksum_bytes_and_zeroes_shared_bits():
    layout = Layout.of(8, Field(8, 16), first=0, last=5)
    assert [i for i, _ in layout.covered] == [0, 3, 4, 5]
    nibble = Layout.of(4, Field(4, 4))          # a 4-bit checksum in byte 0's high nibble
    assert nibble.covered == ((0, 0x0F), (1, 0xFF), (2, 0xFF), (3, 0xFF))
    assert nibble.data(b"\xab\x01\x02\x03") == b"\x0b\x01\x02\x03"
    with pytest.raises(ValueError, match="not inside"):
        Layout.of(8, Field(0, 8), first=2, last=8)


# ---------------------------------------------------------------------------- reference car

def test_crc_with_data_id_equals_plain_crc_over_id_then_payload_less_checksum_byte():
    payload = bytes([0xAA, 1, 2, 3, 4, 5, 6, 7])
    expect = crc8_sae_j1850(bytes([0xB0, 0x00, 1, 2, 3, 4, 5, 6, 7]))
    assert crc8_j1850_id(0x0B0, payload, 0) == expect
    assert crc8_j1850_id(0x0B1, payload, 0) != expect     # the same payload under another ID


@given(st.integers(0, 0x7FF), st.binary(min_size=2, max_size=64), st.data())
def test_configured_algorithms_equal_their_one_byte_forms_and_catch_bit_flips(fid, payload,
                                                                             data):
    cs = data.draw(st.integers(0, len(payload) - 1))
    layout = Layout.of(len(payload), Field(cs * 8, 8))
    for name in ("crc8_j1850_id", "xor8"):
        p = E.protection(name, opts(), layout)
        assert p.checksum(fid, payload, layout) == CHECKSUMS[name](fid, payload, cs)
        other = bytearray(payload)
        p.apply(fid, other)
        assert p.ok(fid, other) and other[cs] == CHECKSUMS[name](fid, payload, cs)
    i = data.draw(st.integers(0, len(payload) - 1).filter(lambda k: k != cs))
    flipped = bytearray(payload)
    flipped[i] ^= 1 << data.draw(st.integers(0, 7))
    assert crc8_j1850_id(fid, payload, cs) != crc8_j1850_id(fid, bytes(flipped), cs)
    assert xor8(fid, payload, cs) != xor8(fid, bytes(flipped), cs)


def test_generic_crc_with_frame_id_is_the_reference_algorithm():
    layout = Layout.of(8, Field(0, 8))
    generic = E.protection("crc", opts(crc="CRC-8/SAE-J1850", data_id="frame_id"), layout)
    for d in frames(100, 8, 2):
        assert generic.checksum(0x123, d, layout) == crc8_j1850_id(0x123, d, 0)


def test_sixteen_bit_checksum_motorola_with_data_id_at_the_end():
    # a big-endian CRC-16/XMODEM in bytes 6-7 over bytes 0..5 and a one-byte data ID after them
    layout = Layout.of(8, Field(55, 16, "big_endian"), first=0, last=5)
    p = E.protection("crc", opts(crc="CRC-16/XMODEM", data_id=0x5A, data_id_bytes=1,
                                 data_id_position="end"), layout)
    xmodem = crccheck.crc.Crc16Xmodem()
    for d in frames(50, 8, 4):
        p.apply(0, d)
        assert int.from_bytes(d[6:8], "big") == xmodem.calc(bytes(d[:6]) + b"\x5a")
        assert p.ok(0, d)
        d[2] ^= 4
        assert not p.ok(0, d)


def test_none_accepts_any_checksum_width():
    assert E.protection("none", opts(), Layout.of(8, Field(0, 16))) is None


def test_wrong_width_and_bad_options_name_the_key():
    layout = Layout.of(8, Field(0, 16))
    with pytest.raises(ConfigError) as e:
        E.protection("crc", opts(crc="CRC-8/SAE-J1850"), layout)
    assert e.value.key == "inputs.messages.M.algorithm.crc"
    assert e.value.problem == "CRC-8/SAE-J1850 is 8 bits; the checksum signal is 16 bits"
    with pytest.raises(ConfigError) as e:
        E.protection("crc", opts(crc="CRC-16/ARK"), layout)
    assert "did you mean CRC-16/ARC" in e.value.problem
    with pytest.raises(ConfigError) as e:
        E.protection("e2e_p01", opts(data_id=1), layout)
    assert "8 bits; the checksum signal is 16 bits" in e.value.problem
    with pytest.raises(ConfigError) as e:
        E.protection("crc", opts(crc="CRC-16/ARC", data_id="frame"), layout)
    assert e.value.key.endswith("algorithm.data_id") and "frame_id" in e.value.problem


# ---------------------------------------------------------------------------- AUTOSAR profiles

P01_MODES = {"both": ref.p01.E2E_P01_DATAID_BOTH, "low": ref.p01.E2E_P01_DATAID_LOW,
             "alt": ref.p01.E2E_P01_DATAID_ALT, "nibble": ref.p01.E2E_P01_DATAID_NIBBLE}


@pytest.mark.parametrize("mode", list(P01_MODES))
def test_profile1_frames_of_the_reference_implementation_pass_and_ours_equal_them(mode):
    data_id = 0x0ABC if mode == "nibble" else 0x1234
    layout = Layout.of(8, Field(0, 8), Field(8, 4))
    ours = E.protection("e2e_p01", opts(data_id=data_id, data_id_mode=mode), layout)
    for d in frames(100, 8, 5):
        d[1] = (d[1] & 0xF0) | (d[1] % 15)
        ref.p01.e2e_p01_protect(d, data_id, data_id_mode=P01_MODES[mode])
        assert ours.ok(0, d)
        mine = bytearray(d)
        mine[0] ^= 0x5A
        ours.apply(0, mine)
        assert mine == d
        assert not ours.ok(0, d[:7] + bytes([d[7] ^ 1]))
    if mode == "nibble":      # another data ID's nibble fails
        d = frames(1, 8, 6)[0]
        ref.p01.e2e_p01_protect(d, 0x0BBC, data_id_mode=P01_MODES[mode])
        assert not ours.ok(0, d)


@pytest.mark.parametrize("mode", ["both", "nibble"])
def test_profile11_against_the_reference_implementation(mode):
    ref_mode = {"both": ref.p11.E2E_P11_DATAID_BOTH, "nibble": ref.p11.E2E_P11_DATAID_NIBBLE}
    layout = Layout.of(16, Field(0, 8), Field(8, 4))
    ours = E.protection("e2e_p11", opts(data_id=0x0321, data_id_mode=mode), layout)
    for d in frames(100, 16, 7):
        ref.p11.e2e_p11_protect(d, 0x0321, data_id_mode=ref_mode[mode])
        assert ours.ok(0, d)
        assert not ours.ok(0x10, d[:5] + bytes([d[5] ^ 0x80]) + d[6:])
    with pytest.raises(ConfigError, match="must be one of both, nibble"):
        E.protection("e2e_p11", opts(data_id=1, data_id_mode="alt"), layout)


def test_profile2_against_the_reference_implementation_and_cantools():
    ids = list(range(0x30, 0x40))
    layout = Layout.of(8, Field(0, 8), Field(8, 4))
    ours = E.protection("e2e_p02", opts(data_id_list=ids), layout)
    for d in frames(100, 8, 8):
        ref.p02.e2e_p02_protect(d, bytes(ids))
        assert ours.ok(0, d)
        assert compute_profile2_crc(bytes(d), ids[d[1] & 0x0F]) == d[0]
        d[1] = (d[1] & 0xF0) | ((d[1] + 1) & 0x0F)      # next counter: another data ID
        assert not ours.ok(0, d)


def test_profile5_against_the_reference_implementation_and_cantools():
    layout = Layout.of(16, Field(0, 16), Field(16, 8))
    ours = E.protection("e2e_p05", opts(data_id=0x4321), layout)
    for d in frames(100, 16, 9):
        ref.p05.e2e_p05_protect(d, 0x4321)
        assert ours.ok(0, d)
        assert compute_profile5_crc(bytes(d), 0x4321) == d[0] | d[1] << 8
        mine = bytearray(d)
        mine[0:2] = b"\0\0"
        ours.apply(0, mine)
        assert mine == d
    big = Layout.of(16, Field(7, 16, "big_endian"))
    with pytest.raises(ConfigError, match="little endian"):
        E.protection("e2e_p05", opts(data_id=1), big)


# ---------------------------------------------------------------------------- entry points

PLUGIN = '''
def make(options, layout):
    seed = options.integer("seed", 0)
    options.done()

    def sum8(frame_id, data, lay):
        return (seed + sum(lay.data(data))) & 0xFF
    return sum8
'''


def test_a_third_party_algorithm_from_an_entry_point(tmp_path, monkeypatch):
    (tmp_path / "acme_sum.py").write_text(PLUGIN)
    info = tmp_path / "acme_sum-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-sum\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        f"[{E.ENTRY_POINT_GROUP}]\nacme_sum8 = acme_sum:make\nbroken = acme_sum:nothing\n"
        "crc = acme_sum:make\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "acme_sum", raising=False)
    assert "acme-sum" in [d.metadata["Name"] for d in importlib.metadata.distributions()]
    known = E.algorithms()
    assert "acme_sum8" in known and known["crc"] is E.BUILTIN["crc"]   # no built-in replaced
    layout = Layout.of(8, Field(56, 8))
    p = E.protection("acme_sum8", opts(seed=3), layout)
    d = bytearray(b"\x01\x02\x03\x04\x05\x06\x07\x00")
    p.apply(0, d)
    assert d[7] == 3 + 28 and p.ok(0, d)
    with pytest.raises(AttributeError):
        E.factory("broken")


# ---------------------------------------------------------------------------- counters

def test_alive_counter_window():
    assert counter_ok(None, 7)
    assert counter_ok(14, 15) and counter_ok(15, 0)
    assert not counter_ok(3, 3)          # repeat
    assert not counter_ok(3, 5)          # one frame lost
    assert counter_ok(3, 5, max_delta=2)
    assert counter_ok(3, 6, max_delta=3) and not counter_ok(3, 7, max_delta=3)
    assert not counter_ok(3, 2, max_delta=3)          # backwards
    assert counter_ok(14, 0, modulo=15) and not counter_ok(14, 15, modulo=15)   # profile 1
    assert counter_ok(0xFFFF, 0, bits=16) and counter_ok(250, 3, bits=8, max_delta=9)
