"""Real cars' DBC files (the ``opendbc`` package, a test dependency) at the CAN edge.

Eight files of eight manufacturers are loaded, mapped onto the estimator inputs they carry
(wheel speeds, yaw rate, steering-wheel angle, accelerations; the rest from dbc/vehicle.dbc),
linted, and read back: frames encoded by cantools from the car's own DBC (an encoder
independent of the decoder's shifts and masks) go through the decoder and come out as SI
values worked out by hand.  The mappings use the spellings of the files (``Kph``,
``Unit_KiloMeterPerHour``, ``degs``, ``Deg``, ``m/s2``, ``mph``), and the overrides the files
need (direction bits, qualifier bits, a range that excludes every negative value, CAN FD by
length), with no edit of any DBC file.  Where a file gives no unit, the unit in the mapping is
this test's assumption (it checks the conversion, not the car).
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import can
import cantools
import opendbc
import pytest
from canbus_frames import estimator, service_dict, write_config

from estimator.canbus.decoder import InputDecoder, format_rejections
from estimator.conventions import G
from estimator.errors import ConfigError
from estimator.service_config import load_service_config

OPENDBC = Path(opendbc.__file__).resolve().parent / "dbc"
DEG = math.pi / 180
KPH = 1 / 3.6
MPH = 0.44704
R = 0.315                         # effective rolling radius of config/vehicle.yaml, m
WHEELS = ("fl", "fr", "rl", "rr")


def step(value: float, scale: float, offset: float = 0.0) -> float:
    """``value`` on the field's grid: what a frame can carry (the encoder rounds)."""
    return round((value - offset) / scale) * scale + offset


def entry(message, signal, unit, **more):
    return {"message": message, "signal": signal, "unit": unit, "timeout": 0.05, **more}


# car: (file, strict, bus fd, mapping entries, frames {message: values},
#       expected SI {input: value}, lint findings {(kind, where): count})
CARS = {
    "volkswagen": (
        "vw_mlb.dbc", True, False,
        {**{f"wheel_speed_{w}": entry(
            "ESP_03", f"ESP_{v}_Radgeschw", "Unit_KiloMeterPerHour",
            direction={"signal": f"ESP_{v}_FR", "forward": ["Vorwaerts"],
                       "backward": ["Rueckwaerts"]})
            for w, v in zip(WHEELS, ("VL", "VR", "HL", "HR"), strict=True)},
         "yaw_rate": entry("ESP_02", "ESP_Gierrate", "deg/s",
                           direction={"signal": "ESP_VZ_Gierrate", "forward": ["positiv"],
                                      "backward": ["negativ"]},
                           valid_when={"signal": "ESP_QBit_Gierrate",
                                       "values": ["gueltiger_Wert"]}),
         "ay": entry("ESP_02", "ESP_Querbeschleunigung", "Unit_ForceOfGravi",
                     valid_when={"signal": "ESP_QBit_Querb", "values": [0]}),
         "ax": entry("ESP_02", "ESP_Laengsbeschl", "Unit_MeterPerSeconSquar",
                     valid_when={"signal": "ESP_QBit_Laengsbeschl", "values": [0]}),
         "steering_wheel_angle": entry("LWI_01", "LWI_Lenkradwinkel", "Unit_DegreOfArc",
                                       direction={"signal": "LWI_VZ_Lenkradwinkel",
                                                  "forward": [0], "backward": [1]},
                                       valid_when={"signal": "LWI_QBit_Lenkradwinkel",
                                                   "values": [0]})},
        {"ESP_03": {"ESP_VL_Radgeschw": 36.0, "ESP_VL_FR": 0, "ESP_VR_Radgeschw": 36.0,
                    "ESP_VR_FR": 1, "ESP_HL_Radgeschw": 18.0, "ESP_HR_Radgeschw": 409.2},
         "ESP_02": {"ESP_Gierrate": 20.0, "ESP_VZ_Gierrate": 1,
                    "ESP_Querbeschleunigung": 0.5, "ESP_Laengsbeschl": -2.0},
         "LWI_01": {"LWI_Lenkradwinkel": 90.0, "LWI_VZ_Lenkradwinkel": 0}},
        {"wheel_speed_fl": 10 / R, "wheel_speed_fr": -10 / R, "wheel_speed_rl": 5 / R,
         "wheel_speed_rr": 409.2 * KPH / R, "yaw_rate": -20 * DEG, "ay": 0.5 * G,
         "ax": -2.0, "steering_wheel_angle": 90 * DEG},
        {("cycle", "ESP_03"): 1, ("cycle", "ESP_02"): 1, ("cycle", "LWI_01"): 1}),
    "tesla": (
        "tesla_model3_party.dbc", True, False,
        {**{f"wheel_speed_{w}": entry("ESP_wheelSpeeds", f"ESP_wheelSpeed{v}", "km/h")
            for w, v in zip(WHEELS, ("FrL", "FrR", "ReL", "ReR"), strict=True)},
         "steering_wheel_angle": entry("SCCM_steeringAngleSensor", "SCCM_steeringAngle",
                                       "deg", valid_when={
                                           "signal": "SCCM_steeringAngleValidity",
                                           "values": ["VALID"]})},
        {"ESP_wheelSpeeds": {"ESP_wheelSpeedFrL": 72.0, "ESP_wheelSpeedFrR": 72.04,
                             "ESP_wheelSpeedReL": 0.0, "ESP_wheelSpeedReR": 327.64},
         "SCCM_steeringAngleSensor": {"SCCM_steeringAngle": -123.4,
                                      "SCCM_steeringAngleValidity": 1}},
        {"wheel_speed_fl": 20 / R, "wheel_speed_fr": 72.04 * KPH / R, "wheel_speed_rl": 0.0,
         "wheel_speed_rr": 327.64 * KPH / R, "steering_wheel_angle": -123.4 * DEG},
        {("cycle", "ESP_wheelSpeeds"): 1, ("cycle", "SCCM_steeringAngleSensor"): 1}),
    "hyundai": (
        "hyundai_2015_ccan.dbc", True, False,
        {**{f"wheel_speed_{w}": entry("WHL_SPD11", f"WHL_SPD_{w.upper()}", "km/h")
            for w in WHEELS},
         "ax": entry("ESP12", "LONG_ACCEL", "m/s^2"),
         "ay": entry("ESP12", "LAT_ACCEL", "m/s^2"),
         "yaw_rate": entry("ESP12", "YAW_RATE", "deg/s"),          # no unit in the DBC
         "steering_wheel_angle": entry("SAS11", "SAS_Angle", "deg")},
        {"WHL_SPD11": {"WHL_SPD_FL": 36.0, "WHL_SPD_FR": 36.03125, "WHL_SPD_RL": 0.0,
                       "WHL_SPD_RR": 511.96875},
         "ESP12": {"LONG_ACCEL": -1.25, "LAT_ACCEL": 3.5, "YAW_RATE": -12.5},
         "SAS11": {"SAS_Angle": -450.5}},
        {"wheel_speed_fl": 10 / R, "wheel_speed_fr": 36.03125 * KPH / R, "wheel_speed_rl": 0,
         "wheel_speed_rr": 511.96875 * KPH / R, "ax": -1.25, "ay": 3.5,
         "yaw_rate": -12.5 * DEG, "steering_wheel_angle": -450.5 * DEG},
        {("cycle", "WHL_SPD11"): 1, ("cycle", "ESP12"): 1, ("cycle", "SAS11"): 1}),
    "mercedes": (
        "mercedes_benz_e350_2010.dbc", True, False,
        {**{f"wheel_speed_{w}": entry("WHEEL_SPEEDS", f"WHEEL_SPEED_{w.upper()}", "mph")
            for w in WHEELS},
         "steering_wheel_angle": entry("STEER_SENSOR", "STEER_ANGLE", "degrees")},
        {"WHEEL_SPEEDS": {"WHEEL_SPEED_FL": 30.0, "WHEEL_SPEED_FR": 30.0375,
                          "WHEEL_SPEED_RL": 0.0, "WHEEL_SPEED_RR": 76.7625},
         "STEER_SENSOR": {"STEER_ANGLE": 90.0}},            # a DBC scale of -0.5
        {"wheel_speed_fl": 30 * MPH / R, "wheel_speed_fr": 30.0375 * MPH / R,
         "wheel_speed_rl": 0.0, "wheel_speed_rr": 76.7625 * MPH / R,
         "steering_wheel_angle": 90 * DEG},
        # [0|255] mph on 11 bits of 0.0375 mph (0..76.76): unreachable, and less than 180 km/h
        {**{("range", f"WHEEL_SPEEDS.WHEEL_SPEED_{w.upper()}"): 2 for w in WHEELS},
         ("cycle", "WHEEL_SPEEDS"): 1, ("cycle", "STEER_SENSOR"): 1}),
    "toyota": (
        "toyota_prius_2010_pt.dbc", True, False,
        {**{f"wheel_speed_{w}": entry("WHEEL_SPEEDS", f"WHEEL_SPEED_{w.upper()}", "mph")
            for w in WHEELS},
         "steering_wheel_angle": entry("STEER_ANGLE_SENSOR", "STEER_ANGLE", "deg")},
        {"WHEEL_SPEEDS": {"WHEEL_SPEED_FL": 20.0, "WHEEL_SPEED_FR": 0.0,
                          "WHEEL_SPEED_RL": 249.9, "WHEEL_SPEED_RR": 100.0},
         "STEER_ANGLE_SENSOR": {"STEER_ANGLE": -45.0}},
        {"wheel_speed_fl": step(20, 0.0062, -67.67) * MPH / R,
         "wheel_speed_rl": step(249.9, 0.0062, -67.67) * MPH / R,
         "wheel_speed_rr": step(100, 0.0062, -67.67) * MPH / R,
         "steering_wheel_angle": -45 * DEG},
        {("cycle", "WHEEL_SPEEDS"): 1, ("cycle", "STEER_ANGLE_SENSOR"): 1}),
    "bmw": (
        "bmw_e9x_e8x.dbc", True, False,
        {"yaw_rate": entry("Speed", "YawRate", "deg/s", range="ignore"),  # no unit in the DBC
         "motor_torque_fl": entry("INVERTER_FR_STATUS", "InvTorqueActual_FR", "N*m")},
        {"Speed": {"YawRate": -5.0}},
        {"yaw_rate": -5 * DEG},
        {("cycle", "Speed"): 1}),
    "gwm": (
        "gwm_haval_h6_phev_2024.dbc", False, True,
        {**{f"wheel_speed_{w}": entry("WHEEL_SPEEDS", f"{v}_WHEEL_SPEED", "Kph")
            for w, v in zip(WHEELS, ("FRONT_LEFT", "FRONT_RIGHT", "REAR_LEFT", "REAR_RIGHT"),
                            strict=True)},
         "steering_wheel_angle": entry("STEER_AND_AP_STALK", "STEERING_ANGLE", "degs",
                                       direction={"signal": "STEERING_DIRECTION",
                                                  "forward": [0], "backward": [1]})},
        {"WHEEL_SPEEDS": {"FRONT_LEFT_WHEEL_SPEED": 36.0, "FRONT_RIGHT_WHEEL_SPEED": 0.0,
                          "REAR_LEFT_WHEEL_SPEED": 100.0, "REAR_RIGHT_WHEEL_SPEED": 485.0},
         "STEER_AND_AP_STALK": {"STEERING_ANGLE": 30.0, "STEERING_DIRECTION": 1}},
        {"wheel_speed_fl": step(36.0, 0.05924739) * KPH / R,
         "wheel_speed_rl": step(100.0, 0.05924739) * KPH / R,
         "wheel_speed_rr": step(485.0, 0.05924739) * KPH / R,
         "steering_wheel_angle": -30 * DEG},
        # 64 bytes and no VFrameFormat: FD by length (bus.fd: true, so no warning); [0|8191]
        # Kph and [0|65535] degs are raw ranges (unreachable); 13 bits of 0.05 deg reach
        # 409.55 deg, less than 450
        {**{("range", f"WHEEL_SPEEDS.{v}_WHEEL_SPEED"): 1
            for v in ("FRONT_LEFT", "FRONT_RIGHT", "REAR_LEFT", "REAR_RIGHT")},
         ("range", "STEER_AND_AP_STALK.STEERING_ANGLE"): 2,
         ("cycle", "WHEEL_SPEEDS"): 1, ("cycle", "STEER_AND_AP_STALK"): 1}),
    "gm": (
        "cadillac_ct6_powertrain.dbc", True, False,
        {"wheel_speed_fl": entry("EBCMWheelSpdFront", "FLWheelSpd", "km/h"),
         "wheel_speed_fr": entry("EBCMWheelSpdFront", "FRWheelSpd", "km/h"),
         "wheel_speed_rl": entry("EBCMWheelSpdRear", "RLWheelSpd", "km/h"),
         "wheel_speed_rr": entry("EBCMWheelSpdRear", "RRWheelSpd", "km/h"),
         "ay": entry("EBCMVehicleDynamic", "LateralAcceleration", "m/s^2"),
         "yaw_rate": entry("EBCMVehicleDynamic", "YawRate", "deg/s"),
         "steering_wheel_angle": entry("PSCMSteeringAngle", "SteeringWheelAngle", "deg")},
        {"EBCMWheelSpdFront": {"FLWheelSpd": 36.0, "FRWheelSpd": 0.0},
         "EBCMWheelSpdRear": {"RLWheelSpd": 100.0, "RRWheelSpd": 254.0},
         "EBCMVehicleDynamic": {"LateralAcceleration": -4.83, "YawRate": 15.0},
         "PSCMSteeringAngle": {"SteeringWheelAngle": -720.0}},
        {"wheel_speed_fl": step(36.0, 0.0311) * KPH / R,
         "wheel_speed_rl": step(100.0, 0.0311) * KPH / R,
         "wheel_speed_rr": step(254.0, 0.0311) * KPH / R,
         "ay": -4.83, "yaw_rate": 15 * DEG, "steering_wheel_angle": -720 * DEG},
        # 'grad/s' (degrees or gon?) and [-2047|2047] on 12 bits of 0.0625 / 0.0161
        {("unit", "EBCMVehicleDynamic.YawRate"): 1,
         ("range", "EBCMVehicleDynamic.YawRate"): 1,
         ("range", "EBCMVehicleDynamic.LateralAcceleration"): 1,
         **{("cycle", m): 1 for m in ("EBCMWheelSpdFront", "EBCMWheelSpdRear",
                                      "EBCMVehicleDynamic", "PSCMSteeringAngle")}}),
}


def car_config(tmp_path: Path, car: str, **bus) -> Path:
    file, strict, fd, signals, _, _, _ = CARS[car]
    d = service_dict()
    d["inputs"]["dbc"].append({"path": str(OPENDBC / file), "strict": strict})
    d["inputs"]["signals"].update(signals)
    d["bus"]["fd"] = fd
    d["bus"].update(bus)
    used = {e["message"] for e in d["inputs"]["signals"].values()}
    for m in [m for m in d["inputs"]["messages"] if m not in used]:
        del d["inputs"]["messages"][m]
    return write_config(tmp_path, d)


def car_db(car: str) -> cantools.database.can.Database:
    file, strict = CARS[car][:2]
    return cantools.database.load_file(str(OPENDBC / file), strict=strict)


def encode(db, message: str, values: dict, t: float) -> can.Message:
    """A frame of ``message`` by cantools' encoder: ``values``, every other signal raw 0."""
    msg = db.get_message_by_name(message)
    full = {s.name: s.offset for s in msg.signals} | values
    return can.Message(timestamp=t, arbitration_id=msg.frame_id,
                       is_extended_id=msg.is_extended_frame, is_fd=msg.length > 8,
                       data=msg.encode(full, strict=False, scaling=True))


def test_eight_manufacturers_files_are_used():
    assert len({v[0] for v in CARS.values()}) == len(CARS) == 8
    for file, *_ in CARS.values():
        assert (OPENDBC / file).is_file()


@pytest.mark.parametrize("car", list(CARS))
def test_real_dbc_frames_read_back_as_si_values(tmp_path, car):
    _, _, _, _, frames, expect, _ = CARS[car]
    cfg = load_service_config(car_config(tmp_path, car))
    inputs = estimator().inputs
    dec = InputDecoder(cfg.inputs, inputs)
    db = car_db(car)
    for k, (message, values) in enumerate(frames.items()):
        dec.feed(encode(db, message, values, 0.001 * k))
    assert dec.stats.accepted == len(frames), format_rejections(dec.stats)
    dec.publish(0.001 * len(frames))
    for name, si in expect.items():
        kind = cfg.inputs.signals[name].kind
        arr = getattr(inputs, kind.attribute)
        got = arr[0] if kind.wheel is None else arr[0, kind.wheel]
        assert got == pytest.approx(si, rel=1e-9, abs=1e-12), name
        assert not dec.stale[name]


@pytest.mark.parametrize("car", list(CARS))
def test_the_lint_names_what_each_real_dbc_gets_wrong(tmp_path, car):
    found = load_service_config(car_config(tmp_path, car)).findings
    assert Counter((f.kind, f.where) for f in found) == Counter(CARS[car][6]), \
        "\n".join(map(str, found))
    for f in found:
        assert f.file == str(OPENDBC / CARS[car][0])
        assert f.key.startswith(("inputs.signals.", "bus.fd")) and f.fix


def test_bmw_signed_yaw_rate_declared_0_255_needs_range_ignore(tmp_path):
    d = car_config(tmp_path, "bmw")
    text = d.read_text().replace("range: ignore", "")
    (tmp_path / "plain.yaml").write_text(text)
    cfg = load_service_config(tmp_path / "plain.yaml")
    assert [(f.kind, f.where) for f in cfg.findings][0] == ("range", "Speed.YawRate")
    assert "excludes every negative value of this signed 12-bit field" in \
        cfg.findings[0].problem
    assert "range: ignore" in cfg.findings[0].fix
    dec = InputDecoder(cfg.inputs, estimator().inputs)
    dec.feed(encode(car_db("bmw"), "Speed", {"YawRate": -5.0}, 0.0))
    assert format_rejections(dec.stats) == "range: Speed.YawRate 1"


def test_vw_error_values_and_qualifiers_are_rejected_by_their_reason(tmp_path):
    cfg = load_service_config(car_config(tmp_path, "volkswagen"))
    dec = InputDecoder(cfg.inputs, estimator().inputs)
    db = car_db("volkswagen")
    dec.feed(encode(db, "ESP_03", {"ESP_VL_Radgeschw": 409.5}, 0.0))     # raw 4095 'Fehler'
    dec.feed(encode(db, "ESP_02", {"ESP_Gierrate": 3.0, "ESP_QBit_Gierrate": 1}, 0.001))
    assert format_rejections(dec.stats) == ("qualifier: ESP_02.ESP_Gierrate 1, "
                                            "range: ESP_03.ESP_VL_Radgeschw 1")
    dec.publish(0.002)
    assert dec.stale["yaw_rate"] and not dec.stale["ay"] and not dec.stale["ax"]


def test_gwm_fd_by_length_needs_an_fd_bus(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_service_config(car_config(tmp_path, "gwm", fd=False))
    assert e.value.key == "bus.fd"
    assert "WHEEL_SPEEDS is CAN FD (it is 64 bytes (more than 8: CAN FD))" in e.value.problem
    assert load_service_config(car_config(tmp_path, "gwm")).inputs.messages[
        "WHEEL_SPEEDS"].is_fd
