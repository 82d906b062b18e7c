"""Checksums and counters configured in a service config, through the real mapping and decoder:
AUTOSAR profiles 1 and 5 on frames protected by an independent implementation (autosar-e2e),
a 16-bit Motorola CRC over a byte range, ``algorithm: none`` on a 16-bit checksum, a
third-party algorithm from an entry point, and the counter window on a lossy bus."""

from __future__ import annotations

import copy
import sys

import can
import cantools
import crccheck.crc
import e2e.p01
import e2e.p05
import pytest
from canbus_frames import estimator, service_dict, write_config

from estimator.canbus.decoder import InputDecoder
from estimator.canbus.mapping import load_input_mapping
from estimator.cli import main
from estimator.errors import ConfigError
from estimator.yamlfile import read_yaml

CAR_DBC = """VERSION ""

BS_:

BU_: ESC IMU EST

BO_ 256 YAW_FD: 16 IMU
 SG_ YAW_CRC : 0|16@1+ (1,0) [0|65535] "" EST
 SG_ YAW_Alive : 16|8@1+ (1,0) [0|255] "" EST
 SG_ YawRateFD : 24|16@1- (0.01,0) [-300|300] "deg/s" EST

BO_ 288 ROLL_P01: 8 IMU
 SG_ ROLL_CRC : 0|8@1+ (1,0) [0|255] "" EST
 SG_ ROLL_Alive : 8|4@1+ (1,0) [0|15] "" EST
 SG_ RollRateP1 : 16|16@1- (0.01,0) [-300|300] "deg/s" EST

BO_ 289 STEER_BE: 8 ESC
 SG_ SteerAngleBE : 7|16@0- (0.1,0) [-800|800] "deg" EST
 SG_ STEER_Alive : 23|8@0+ (1,0) [0|255] "" EST
 SG_ STEER_CRC16 : 55|16@0+ (1,0) [0|65535] "" EST

BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved",\
"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved",\
"reserved","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_ "VFrameFormat" BO_ 256 14;
"""
YAW_ID = 0x100
P01_ID, P05_ID = 0x0120, 0x4321


def car_inputs(tmp_path, **messages) -> dict:
    """The reference inputs plus the car DBC: yaw_rate, roll_rate and steering_wheel_angle
    from it, with the given message checks."""
    dbc = tmp_path / "car.dbc"
    dbc.write_text(CAR_DBC)
    inputs = copy.deepcopy(service_dict()["inputs"])
    inputs["dbc"].append({"path": str(dbc), "strict": True})
    for name in ("IMU_RATES", "STEERING"):
        del inputs["messages"][name]
    sig = inputs["signals"]
    sig["yaw_rate"] = {"message": "YAW_FD", "signal": "YawRateFD", "unit": "deg/s",
                       "timeout": 0.05}
    sig["roll_rate"] = {"message": "ROLL_P01", "signal": "RollRateP1", "unit": "deg/s",
                        "timeout": 0.05}
    sig["steering_wheel_angle"] = {"message": "STEER_BE", "signal": "SteerAngleBE",
                                   "unit": "deg", "timeout": 0.05}
    inputs["messages"].update(messages)
    return inputs


PROFILES = {
    "YAW_FD": {"counter": "YAW_Alive", "checksum": "YAW_CRC", "max_delta": 3,
               "algorithm": {"name": "e2e_p05", "data_id": P05_ID}},
    "ROLL_P01": {"counter": "ROLL_Alive", "counter_modulo": 15, "checksum": "ROLL_CRC",
                 "algorithm": {"name": "e2e_p01", "data_id": P01_ID}},
    "STEER_BE": {"counter": "STEER_Alive", "checksum": "STEER_CRC16",
                 "algorithm": {"name": "crc", "crc": "CRC-16/IBM-3740", "bytes": [0, 5],
                               "data_id": "frame_id", "data_id_order": "big"}},
}


def mapping_of(tmp_path, **messages):
    path = write_config(tmp_path, {"inputs": car_inputs(tmp_path, **messages)})
    return load_input_mapping(read_yaml(path).section("inputs"), 0.315), path


DB = cantools.database.load_string(CAR_DBC, "dbc")


def yaw_frame(value: float, counter: int, t: float) -> can.Message:
    msg = DB.get_message_by_name("YAW_FD")
    data = bytearray(msg.encode({"YAW_CRC": 0, "YAW_Alive": counter, "YawRateFD": value}))
    e2e.p05.e2e_p05_protect(data, P05_ID, increment_counter=False)
    return can.Message(timestamp=t, arbitration_id=YAW_ID, is_extended_id=False, is_fd=True,
                       data=data)


def roll_frame(value: float, counter: int, t: float) -> can.Message:
    msg = DB.get_message_by_name("ROLL_P01")
    data = bytearray(msg.encode({"ROLL_CRC": 0, "ROLL_Alive": counter, "RollRateP1": value}))
    e2e.p01.e2e_p01_protect(data, P01_ID, increment_counter=False)
    return can.Message(timestamp=t, arbitration_id=0x120, is_extended_id=False, data=data)


def steer_frame(value: float, counter: int, t: float) -> can.Message:
    msg = DB.get_message_by_name("STEER_BE")
    data = bytearray(msg.encode({"SteerAngleBE": value, "STEER_Alive": counter,
                                 "STEER_CRC16": 0}))
    crc = crccheck.crc.Crc16Ibm3740().calc(bytes([0x01, 0x21]) + bytes(data[:6]))
    data[6:8] = crc.to_bytes(2, "big")
    return can.Message(timestamp=t, arbitration_id=0x121, is_extended_id=False, data=data)


def test_profiles_and_a_motorola_crc16_decode_frames_of_independent_encoders(tmp_path):
    mapping, _ = mapping_of(tmp_path, **PROFILES)
    inputs = estimator().inputs
    dec = InputDecoder(mapping, inputs)
    for k in range(20):
        t = 0.01 * k
        dec.feed(yaw_frame(12.5, k % 256, t))
        dec.feed(roll_frame(-3.25, k % 15, t))
        dec.feed(steer_frame(-45.5, k, t))
    assert dec.stats.accepted == 60 and dec.stats.rejected == 0
    dec.publish(0.19)
    assert inputs.yaw_rate[0] == pytest.approx(12.5 * 3.141592653589793 / 180)
    assert inputs.steering_wheel_angle[0] == pytest.approx(-45.5 * 3.141592653589793 / 180)
    # one flipped bit in each, and a frame of profile 1 with another data ID
    for f in (yaw_frame(1.0, 20, 0.2), roll_frame(1.0, 5, 0.2), steer_frame(1.0, 20, 0.2)):
        f.data[4] ^= 0x08
        dec.feed(f)
    other = bytearray(DB.get_message_by_name("ROLL_P01").encode(
        {"ROLL_CRC": 0, "ROLL_Alive": 5, "RollRateP1": 1.0}))
    e2e.p01.e2e_p01_protect(other, P01_ID + 1, increment_counter=False)
    dec.feed(can.Message(timestamp=0.2, arbitration_id=0x120, is_extended_id=False, data=other))
    assert dec.stats.checksum == 4 and dec.stats.accepted == 60
    dec.publish(0.2)
    assert inputs.yaw_rate[0] == pytest.approx(12.5 * 3.141592653589793 / 180)   # unchanged


def test_profile1_counter_modulo_15_wraps_14_to_0_and_rejects_15(tmp_path):
    mapping, _ = mapping_of(tmp_path, **PROFILES)
    dec = InputDecoder(mapping, estimator().inputs)
    verdicts = []
    for k, c in enumerate((13, 14, 15, 0, 1)):    # 15 is no value: 14 stays the reference
        before = dec.stats.accepted
        dec.feed(roll_frame(0.0, c, 0.01 * k))
        verdicts.append(dec.stats.accepted > before)
    assert verdicts == [True, True, False, True, True] and dec.stats.counter == 1


def test_counter_window_on_a_lossy_bus(tmp_path):
    """max_delta 3: up to two lost frames in a row pass; a repeat, a step back or a jump of 4
    is rejected, and a jump becomes the next reference."""
    mapping, _ = mapping_of(tmp_path, **PROFILES)
    dec = InputDecoder(mapping, estimator().inputs)
    verdicts = []
    for k, c in enumerate((250, 251, 253, 0, 0, 255, 4, 5)):
        before = dec.stats.accepted
        dec.feed(yaw_frame(0.0, c, 0.01 * k))
        verdicts.append(dec.stats.accepted > before)
    #                 first  +1    +2    +3   repeat back  +4 (jump)  +1 after the jump
    assert verdicts == [True, True, True, True, False, False, False, True]
    assert dec.stats.counter == 3


def test_none_on_a_16_bit_checksum_and_bad_options(tmp_path):
    none = {"counter": "STEER_Alive", "checksum": "STEER_CRC16", "algorithm": "none"}
    mapping, _ = mapping_of(tmp_path, STEER_BE=none)
    assert mapping.messages["STEER_BE"].protection is None
    bad = copy.deepcopy(PROFILES)
    bad["STEER_BE"]["algorithm"]["bytes"] = [0, 8]
    with pytest.raises(ConfigError) as e:
        mapping_of(tmp_path, **bad)
    assert e.value.key == "inputs.messages.STEER_BE.algorithm.bytes"
    assert "not inside the 8-byte payload" in e.value.problem
    bad = copy.deepcopy(PROFILES)
    bad["STEER_BE"]["algorithm"]["poly"] = 0x1021
    with pytest.raises(ConfigError) as e:
        mapping_of(tmp_path, **bad)
    assert (e.value.key, e.value.problem) == ("inputs.messages.STEER_BE.algorithm.poly",
                                              "unknown key")
    bad = copy.deepcopy(PROFILES)
    bad["YAW_FD"]["algorithm"] = "e2e_p5"
    with pytest.raises(ConfigError) as e:
        mapping_of(tmp_path, **bad)
    assert "did you mean 'e2e_p05'" in e.value.problem


def test_check_config_of_a_car_with_profiles(tmp_path, capsys):
    d = service_dict()
    d["inputs"] = car_inputs(tmp_path, **PROFILES)
    d["bus"]["fd"] = True
    path = write_config(tmp_path, d)
    assert main(["check-config", str(path)]) == 0
    out = capsys.readouterr().out
    assert "e2e_p05" in out and "e2e_p01" in out


def test_a_third_party_algorithm_in_a_service_config(tmp_path, monkeypatch):
    (tmp_path / "acme_e2e.py").write_text(
        "def make(options, layout):\n"
        "    options.done()\n"
        "    return lambda frame_id, data, lay: (0x5A + sum(lay.data(data))) & 0xFFFF\n")
    info = tmp_path / "acme_e2e-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-e2e\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[vse4wid.checksums]\nacme_sum16 = acme_e2e:make\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "acme_e2e", raising=False)
    mapping, _ = mapping_of(tmp_path, STEER_BE={"checksum": "STEER_CRC16",
                                                "algorithm": "acme_sum16"})
    dec = InputDecoder(mapping, estimator().inputs)
    msg = DB.get_message_by_name("STEER_BE")
    data = bytearray(msg.encode({"SteerAngleBE": 10.0, "STEER_Alive": 0, "STEER_CRC16": 0}))
    data[6:8] = ((0x5A + sum(data[:6])) & 0xFFFF).to_bytes(2, "big")
    dec.feed(can.Message(timestamp=0.0, arbitration_id=0x121, is_extended_id=False, data=data))
    data[1] ^= 1
    dec.feed(can.Message(timestamp=0.01, arbitration_id=0x121, is_extended_id=False, data=data))
    assert (dec.stats.accepted, dec.stats.checksum) == (1, 1)
