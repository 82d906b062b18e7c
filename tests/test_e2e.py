"""Checksums and alive counters of the CAN edge, against published check values."""

from hypothesis import given
from hypothesis import strategies as st

from estimator.canbus.e2e import CHECKSUMS, counter_ok, crc8_j1850_id, crc8_sae_j1850, xor8


def test_crc8_sae_j1850_check_value():
    # The catalogue check value of CRC-8/SAE-J1850 over ASCII "123456789".
    assert crc8_sae_j1850(b"123456789") == 0x4B
    assert crc8_sae_j1850(b"") == 0x00


def test_crc_with_data_id_equals_plain_crc_over_id_then_payload_less_checksum_byte():
    payload = bytes([0xAA, 1, 2, 3, 4, 5, 6, 7])
    expect = crc8_sae_j1850(bytes([0xB0, 0x00, 1, 2, 3, 4, 5, 6, 7]))
    assert crc8_j1850_id(0x0B0, payload, 0) == expect
    # the same payload under another ID fails
    assert crc8_j1850_id(0x0B1, payload, 0) != expect


@given(st.integers(0, 0x7FF), st.binary(min_size=2, max_size=64), st.data())
def test_checksum_ignores_its_own_byte_and_catches_single_bit_flips(fid, payload, data):
    cs = data.draw(st.integers(0, len(payload) - 1))
    other = bytearray(payload)
    other[cs] ^= 0xFF
    for fn in (crc8_j1850_id, xor8):
        assert fn(fid, payload, cs) == fn(fid, bytes(other), cs)
    i = data.draw(st.integers(0, len(payload) - 1).filter(lambda k: k != cs))
    bit = data.draw(st.integers(0, 7))
    flipped = bytearray(payload)
    flipped[i] ^= 1 << bit
    assert crc8_j1850_id(fid, payload, cs) != crc8_j1850_id(fid, bytes(flipped), cs)


def test_named_algorithms():
    assert set(CHECKSUMS) == {"crc8_j1850_id", "xor8", "none"}
    assert CHECKSUMS["none"] is None


def test_alive_counter():
    assert counter_ok(None, 7)
    assert counter_ok(14, 15) and counter_ok(15, 0)
    assert not counter_ok(3, 3)          # repeat
    assert not counter_ok(3, 5)          # one frame lost
    assert counter_ok(3, 5, max_delta=2)
    assert not counter_ok(3, 2)          # backwards
