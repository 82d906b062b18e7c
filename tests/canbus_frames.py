"""Helpers of the CAN edge tests: real frames encoded through real DBC files, a test DBC with
what dbc/vehicle.dbc lacks (an extended-ID CAN FD message, a float signal, a narrow range, a
multiplexed message), service configs written to a temporary directory, and the real facade
whose input/output buffers the decoder and encoder bind to."""

from __future__ import annotations

import copy
from pathlib import Path

import can
import cantools
import yaml

from estimator.canbus.e2e import CHECKSUMS

ROOT = Path(__file__).resolve().parent.parent
VEHICLE_DBC = ROOT / "dbc" / "vehicle.dbc"
ESTIMATOR_DBC = ROOT / "dbc" / "estimator.dbc"
SERVICE_YAML = ROOT / "config" / "service.yaml"

EXTRA_ID = 0x18FF0115  # extended, CAN FD, 12 bytes
EXTRA_DBC = f"""VERSION ""

NS_ :

BS_:

BU_: INV EST

BO_ {EXTRA_ID | 0x80000000} INV_FD_STATUS: 12 INV
 SG_ FD_Checksum : 0|8@1+ (1,0) [0|255] "" EST
 SG_ FD_Counter : 8|4@1+ (1,0) [0|15] "" EST
 SG_ TorqueFloat : 16|32@1- (1,0) [-3000|3000] "N*m" EST
 SG_ YawNarrow : 48|16@1- (0.01,0) [-100|100] "deg/s" EST

BO_ 300 MUXED_ACCEL: 8 A
 SG_ MX_Checksum : 0|8@1+ (1,0) [0|255] "" EST
 SG_ Page M : 8|4@1+ (1,0) [0|15] "" EST
 SG_ AccelG : 16|16@1- (0.0001,0) [-3|3] "g" EST
 SG_ Temp m0 : 32|16@1- (0.1,0) [-50|200] "degC" EST
 SG_ Volt m1 : 32|16@1+ (0.01,0) [0|600] "V" EST

BO_ 512 MOTOROLA_RATES: 8 IMU
 SG_ RollRateBE : 7|16@0- (0.01,0) [-300|300] "deg/s" EST
 SG_ MR_Counter : 51|4@0+ (1,0) [0|15] "" EST
 SG_ MR_Checksum : 63|8@0+ (1,0) [0|255] "" EST

BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved",\
"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved",\
"reserved","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_ "VFrameFormat" BO_ {EXTRA_ID | 0x80000000} 15;

SIG_VALTYPE_ {EXTRA_ID | 0x80000000} TorqueFloat : 1;
"""


def frame(db, message: str, values: dict, counter: int = 0, timestamp: float = 0.0,
          algorithm: str = "crc8_j1850_id", page: int | None = None) -> can.Message:
    """A frame of ``message`` with ``values`` (physical), its counter and checksum.

    Values outside the DBC range are encoded anyway (strict=False), as a faulty ECU would.
    """
    msg = db.get_message_by_name(message)
    full = dict(values)
    for s in msg.signals:
        if s.name.endswith("_Counter"):
            full[s.name] = counter
        elif s.name.endswith("_Checksum"):
            full[s.name] = 0
        elif s.is_multiplexer:
            full[s.name] = 0 if page is None else page
    data = bytearray(msg.encode(full, strict=False))
    fn = CHECKSUMS[algorithm]
    if fn is not None:
        cs = next(s for s in msg.signals if s.name.endswith("_Checksum"))
        byte = cs.start // 8          # Intel: start bit 8k; Motorola: MSB bit 8k+7
        data[byte] = fn(msg.frame_id, data, byte)
    return can.Message(timestamp=timestamp, arbitration_id=msg.frame_id,
                       is_extended_id=msg.is_extended_frame, is_fd=bool(msg.is_fd),
                       data=data, check=False)


def service_dict() -> dict:
    """The reference config/service.yaml as a dict with absolute paths."""
    d = yaml.safe_load(SERVICE_YAML.read_text())
    base = SERVICE_YAML.parent
    d["vehicle"] = str(base / d["vehicle"])
    d["observer"] = str(base / d["observer"])
    for item in d["inputs"]["dbc"]:
        item["path"] = str((base / item["path"]).resolve())
    d["outputs"]["dbc"] = str(ESTIMATOR_DBC)
    return d


def write_config(tmp_path: Path, d: dict, name: str = "service.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


def extra_mapping(tmp_path: Path) -> dict:
    """The reference inputs section plus the test DBC: motor_torque_fl from a float FD signal,
    yaw_rate from a narrow-range FD signal, ax (in g) from a multiplexed message, roll_rate
    from a Motorola (big-endian) message with its checksum in byte 7; no brakes."""
    extra = tmp_path / "extra.dbc"
    extra.write_text(EXTRA_DBC)
    inputs = copy.deepcopy(service_dict()["inputs"])
    inputs["dbc"].append({"path": str(extra), "strict": True})
    sig = inputs["signals"]
    for k in [k for k in sig if k.startswith("brake_pressure")]:
        del sig[k]
    del inputs["messages"]["BRAKE_PRESSURE"]
    del inputs["messages"]["INVERTER_FL_STATUS"]        # its one input is remapped
    del inputs["messages"]["IMU_RATES"]                 # both its inputs are remapped
    sig["motor_torque_fl"] = {"message": "INV_FD_STATUS", "signal": "TorqueFloat",
                              "unit": "N*m", "timeout": 0.05}
    sig["yaw_rate"] = {"message": "INV_FD_STATUS", "signal": "YawNarrow", "unit": "deg/s",
                       "timeout": 0.05, "invert": True}
    sig["ax"] = {"message": "MUXED_ACCEL", "signal": "AccelG", "unit": "g", "timeout": 0.05}
    inputs["messages"]["INV_FD_STATUS"] = {"counter": "FD_Counter", "checksum": "FD_Checksum",
                                           "algorithm": "xor8", "max_delta": 2}
    inputs["messages"]["MUXED_ACCEL"] = {"checksum": "MX_Checksum", "algorithm": "crc8_j1850_id"}
    sig["roll_rate"] = {"message": "MOTOROLA_RATES", "signal": "RollRateBE", "unit": "deg/s",
                        "timeout": 0.05}
    inputs["messages"]["MOTOROLA_RATES"] = {"counter": "MR_Counter", "checksum": "MR_Checksum",
                                            "algorithm": "crc8_j1850_id"}
    return inputs


def load_dbc(path) -> cantools.database.can.Database:
    return cantools.database.load_file(str(path))


def estimator(n: int = 1):
    """The real facade (estimator.facade.Estimator) of the reference car, n vehicles."""
    from estimator.facade import Estimator
    from estimator.observer_config import load_observer_config
    from estimator.vehicle_config import load_vehicle

    vehicle = load_vehicle()
    return Estimator(vehicle, load_observer_config(vehicle=vehicle), n=n)
