"""Checksums and counters at the positions real cars' DBC files put them (opendbc), read back
through the mapping and the decoder, with the checksum computed by an independent library.

Which CRC a car runs over a message is the car maker's (VW's LWI_01 runs AUTOSAR profile 2 with
data IDs of its own): the CRCs here are this test's assumption, picked from the catalogue.  What
is tested is the machinery on a real layout: an 8-bit CRC in the last byte of a VW frame (Intel),
a 16-bit CRC in the middle of a Cadillac frame (Motorola), 4- and 2-bit rolling counters, the
covered byte range, frames made by cantools and protected by crccheck's own calculation (not the
estimator's table-driven engine), a corrupted byte and a repeated counter rejected by reason.
"""

from __future__ import annotations

from pathlib import Path

import can
import cantools
import opendbc
from canbus_frames import estimator, service_dict, write_config
from crccheck.crc import Crc8SaeJ1850, Crc16Ibm3740

from estimator.canbus.decoder import InputDecoder, format_rejections
from estimator.service_config import load_service_config

OPENDBC = Path(opendbc.__file__).resolve().parent / "dbc"


def _config(tmp_path: Path, file: str, strict: bool, message: str, signal: str, protection: dict):
    d = service_dict()
    d["inputs"]["dbc"].append({"path": str(OPENDBC / file), "strict": strict})
    d["inputs"]["signals"]["steering_wheel_angle"] = {
        "message": message, "signal": signal, "unit": "deg", "timeout": 0.05, "range": "ignore"}
    d["inputs"]["messages"].pop("STEERING", None)
    d["inputs"]["messages"][message] = protection
    return load_service_config(write_config(tmp_path, d))


def _frames(db, message: str, angle_signal: str, counter: str, checksum: str, crc, covered,
            counters, byteorder: str):
    """cantools-encoded frames, each protected with ``crc`` (crccheck) over ``covered`` bytes."""
    msg = db.get_message_by_name(message)
    out = []
    for k, c in enumerate(counters):
        values = {s.name: s.offset for s in msg.signals} | {angle_signal: 10.0 + k,
                                                            counter: c, checksum: 0}
        data = msg.encode(values, strict=False, scaling=True)
        values[checksum] = crc.calc(bytes(data[i] for i in covered))
        data = msg.encode(values, strict=False, scaling=True)
        out.append(can.Message(timestamp=0.01 * k, arbitration_id=msg.frame_id, data=data,
                               is_extended_id=False))
    assert byteorder in ("little_endian", "big_endian")
    assert msg.get_signal_by_name(checksum).byte_order == byteorder
    return out


def _decode(cfg, frames):
    dec = InputDecoder(cfg.inputs, estimator().inputs)
    for f in frames:
        dec.feed(f)
    return dec


def test_vw_lwi_01_crc8_in_its_last_byte_and_4_bit_counter(tmp_path):
    cfg = _config(tmp_path, "vw_mlb.dbc", True, "LWI_01", "LWI_Lenkradwinkel",
                  {"counter": "COUNTER", "checksum": "LWI_01_CRC",
                   "algorithm": {"name": "crc", "crc": "CRC-8/SAE-J1850", "bytes": [0, 6]}})
    db = cantools.database.load_file(str(OPENDBC / "vw_mlb.dbc"))
    frames = _frames(db, "LWI_01", "LWI_Lenkradwinkel", "COUNTER", "LWI_01_CRC", Crc8SaeJ1850,
                     range(7), [14, 15, 0, 1], "little_endian")
    dec = _decode(cfg, frames)
    assert dec.stats.accepted == 4, format_rejections(dec.stats)   # the counter wraps 15 -> 0
    bad = bytearray(frames[-1].data)
    bad[2] ^= 0x10                                                  # a covered byte corrupted
    repeat = frames[-1]                                             # counter 1 again
    dec.feed(can.Message(timestamp=0.05, arbitration_id=frames[0].arbitration_id, data=bad,
                         is_extended_id=False))
    dec.feed(can.Message(timestamp=0.06, arbitration_id=repeat.arbitration_id, data=repeat.data,
                         is_extended_id=False))
    assert format_rejections(dec.stats) == "checksum: LWI_01 1, counter: LWI_01 1"


def test_cadillac_crc16_motorola_mid_frame_and_2_bit_counter(tmp_path):
    cfg = _config(tmp_path, "cadillac_ct6_chassis.dbc", False, "PACMParkAssitCmd",
                  "SteeringWheelCmd",
                  {"counter": "RollingCounter", "checksum": "SteeringWheelChecksum",
                   "algorithm": {"name": "crc", "crc": "CRC-16/IBM-3740"}})
    spec = cfg.inputs.messages["PACMParkAssitCmd"]
    assert spec.length == 7
    db = cantools.database.load_file(str(OPENDBC / "cadillac_ct6_chassis.dbc"), strict=False)
    # the checksum's own bytes (5 and 6, Motorola from bit 47) are never covered
    frames = _frames(db, "PACMParkAssitCmd", "SteeringWheelCmd", "RollingCounter",
                     "SteeringWheelChecksum", Crc16Ibm3740, range(5),
                     [2, 3, 0], "big_endian")
    dec = _decode(cfg, frames)
    assert dec.stats.accepted == 3, format_rejections(dec.stats)
    dec.publish(0.03)
    assert not dec.stale["steering_wheel_angle"]
    bad = bytearray(frames[-1].data)
    bad[6] ^= 0x01                                                  # the CRC itself corrupted
    dec.feed(can.Message(timestamp=0.04, arbitration_id=frames[0].arbitration_id, data=bad,
                         is_extended_id=False))
    assert format_rejections(dec.stats) == "checksum: PACMParkAssitCmd 1"
