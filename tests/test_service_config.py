"""The service config: the reference config loads; every bad config or DBC is a ConfigError that
names file, key and problem, and `estimator check-config` exits 2 with that message."""

from __future__ import annotations

import copy
import subprocess
import sys

import pytest
from canbus_frames import ROOT, SERVICE_YAML, VEHICLE_DBC, service_dict, write_config

from estimator.canbus.mapping import INPUTS
from estimator.errors import ConfigError
from estimator.service_config import load_service_config

OVERLAPPING_DBC = """VERSION ""

NS_ :

BS_:

BU_: A

BO_ 1280 LEGACY_SPEED: 8 A
 SG_ Speed : 0|16@1+ (0.01,0) [0|655.35] "km/h" Vector__XXX
 SG_ SpeedHigh : 8|16@1+ (1,0) [0|65535] "" Vector__XXX
"""


def bad(tmp_path, change) -> ConfigError:
    d = service_dict()
    change(d)
    path = write_config(tmp_path, d)
    with pytest.raises(ConfigError) as err:
        load_service_config(path)
    assert err.value.file and err.value.problem
    return err.value


def test_missing_keys(tmp_path):
    e = bad(tmp_path, lambda d: d["inputs"]["signals"].pop("ax"))
    assert (e.key, e.problem[:25]) == ("inputs.signals.ax", "required key is missing (")
    assert e.file == str(tmp_path / "service.yaml")
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["yaw_rate"].pop("timeout"))
    assert e.key == "inputs.signals.yaw_rate.timeout"
    e = bad(tmp_path, lambda d: d.pop("outputs"))
    assert e.key == "outputs" and "missing" in e.problem


def test_brake_pressures_are_optional(tmp_path):
    d = service_dict()
    for w in ("fl", "fr", "rl", "rr"):
        del d["inputs"]["signals"][f"brake_pressure_{w}"]
    e = bad(tmp_path, lambda d2: d2.update(d))            # now BRAKE_PRESSURE checks are unused
    assert e.key == "inputs.messages.BRAKE_PRESSURE" and "no mapped input" in e.problem
    del d["inputs"]["messages"]["BRAKE_PRESSURE"]
    cfg = load_service_config(write_config(tmp_path, d))
    assert "brake_pressure_fl" not in cfg.inputs.signals


def test_unknown_names(tmp_path):
    e = bad(tmp_path, lambda d: d["inputs"]["signals"].__setitem__(
        "wheel_sped_fl", d["inputs"]["signals"]["wheel_speed_fl"]))
    assert e.key == "inputs.signals.wheel_sped_fl" and "'wheel_speed_fl'" in e.problem
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["wheel_speed_fl"].update(
        signal="WheelSpeed_FX"))
    assert e.key == "inputs.signals.wheel_speed_fl.signal"
    assert "no signal 'WheelSpeed_FX' in message WHEEL_SPEED_FRONT" in e.problem
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["ax"].update(message="IMU_ACEL"))
    assert e.key == "inputs.signals.ax.message" and "did you mean 'IMU_ACCEL'" in e.problem
    e = bad(tmp_path, lambda d: d["inputs"]["messages"]["IMU_RATES"].update(counter="Nope"))
    assert e.key == "inputs.messages.IMU_RATES.counter"
    e = bad(tmp_path, lambda d: d.update(rate=100))
    assert (e.key, e.problem) == ("rate", "unknown key")
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["ax"].update(sgnal="AccelX"))
    assert (e.key, e.problem) == ("inputs.signals.ax.sgnal", "unknown key")


def test_units_that_do_not_convert(tmp_path):
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["ax"].update(unit="deg"))
    assert e.key == "inputs.signals.ax.unit"
    assert "does not convert to acceleration" in e.problem and "m/s^2, g" in e.problem
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["yaw_rate"].update(unit="km/h"))
    assert "does not convert to angular speed" in e.problem   # only wheel speeds use R_eff
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["roll_rate"].update(unit="furlong"))
    assert "unknown unit 'furlong'" in e.problem


def test_bad_values(tmp_path):
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["ax"].update(invert=-1))
    assert e.key == "inputs.signals.ax.invert"
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["ax"].update(sign=-1))
    assert e.key == "inputs.signals.ax.sign" and "write invert: true" in e.problem
    e = bad(tmp_path, lambda d: d["inputs"]["signals"]["ax"].update(timeout=0))
    assert e.key == "inputs.signals.ax.timeout"
    e = bad(tmp_path, lambda d: d["inputs"]["messages"]["IMU_RATES"].update(algorithm="crc16"))
    assert e.key == "inputs.messages.IMU_RATES.algorithm" and "crc8_j1850_id" in e.problem
    e = bad(tmp_path, lambda d: d["inputs"]["messages"]["IMU_RATES"].update(
        checksum="IMR_Counter"))
    assert e.key == "inputs.messages.IMU_RATES.algorithm"
    assert e.problem == "CRC-8/SAE-J1850 is 8 bits; the checksum signal is 4 bits"
    e = bad(tmp_path, lambda d: d["inputs"]["messages"]["IMU_RATES"].update(counter="YawRate"))
    assert "unsigned integer signal" in e.problem
    e = bad(tmp_path, lambda d: d["bus"].update(channel=["can0"]))
    assert e.key == "bus.channel"
    e = bad(tmp_path, lambda d: d["outputs"].update(fd=True))     # bus: fd: false
    assert (e.key, e.problem) == ("bus.fd", "must be true: outputs.fd is true")


def test_dbc_that_does_not_load(tmp_path):
    garbage = tmp_path / "garbage.dbc"
    garbage.write_text("BO_ this is not a DBC\n")
    e = bad(tmp_path, lambda d: d["inputs"]["dbc"].append({"path": str(garbage)}))
    assert e.file == str(garbage) and e.key == "inputs.dbc[1].path"
    assert "does not load in cantools" in e.problem
    e = bad(tmp_path, lambda d: d["inputs"]["dbc"].__setitem__(0, {"path": "nowhere.dbc"}))
    assert e.file == str(tmp_path / "nowhere.dbc") and e.problem == "DBC file not found"
    e = bad(tmp_path, lambda d: d["outputs"].update(dbc=str(garbage)))
    assert e.file == str(garbage) and e.key == "outputs.dbc"
    e = bad(tmp_path, lambda d: d["inputs"]["dbc"].append({"path": str(VEHICLE_DBC)}))
    assert "is in more than one DBC" in e.problem


def test_non_strict_dbc_option(tmp_path):
    legacy = tmp_path / "legacy.dbc"
    legacy.write_text(OVERLAPPING_DBC)

    def use_legacy(d, strict):
        d["inputs"]["dbc"].append({"path": str(legacy), "strict": strict})
        d["inputs"]["signals"]["wheel_speed_rr"] = {"message": "LEGACY_SPEED", "signal": "Speed",
                                                   "unit": "km/h", "timeout": 0.1}
    e = bad(tmp_path, lambda d: use_legacy(d, True))
    assert e.file == str(legacy) and "loads with strict: false" in e.problem
    d = service_dict()
    use_legacy(d, False)
    cfg = load_service_config(write_config(tmp_path, d))
    s = cfg.inputs.signals["wheel_speed_rr"]
    assert s.message == "LEGACY_SPEED" and s.gain == pytest.approx(1 / 3.6 / 0.315)


def test_reference_config_loads():
    cfg = load_service_config(SERVICE_YAML)
    assert cfg.rate_hz == pytest.approx(1.0 / cfg.observer.dt)
    assert list(cfg.inputs.signals) == list(INPUTS)               # every input, mapping order
    assert all(0.03 <= s.timeout <= 0.05 for s in cfg.inputs.signals.values())  # 3-5 cycles
    assert all(m.counter and m.checksum for m in cfg.inputs.messages.values())
    assert cfg.bus == {"interface": "socketcan", "channel": "can0", "fd": False}
    assert len(cfg.outputs.messages) == 11 and not cfg.outputs.fd
    assert [m.every for m in cfg.outputs.messages] == [1] * 9 + [10, 10]   # calibration: 100 ms


def test_rate_must_match_the_observer_step(tmp_path):
    e = bad(tmp_path, lambda d: d.update(rate_hz=250))
    assert e.key == "rate_hz" and "does not match the observer's dt" in e.problem
    d = service_dict()
    del d["rate_hz"]
    cfg = load_service_config(write_config(tmp_path, d))
    assert cfg.rate_hz == pytest.approx(1.0 / cfg.observer.dt)


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "estimator", "check-config", *args],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)


def _garbage_dbc(d, tmp_path):
    (tmp_path / "garbage.dbc").write_text("BO_ this is not a DBC\n")
    d["inputs"]["dbc"].append({"path": str(tmp_path / "garbage.dbc")})


def _legacy_dbc(d, tmp_path):
    (tmp_path / "legacy.dbc").write_text(OVERLAPPING_DBC)
    d["inputs"]["dbc"].append({"path": str(tmp_path / "legacy.dbc"), "strict": True})


CLI_CASES = {
    "missing key": (lambda d, tmp: d["inputs"]["signals"].pop("ay"),
                    "{cfg}: inputs.signals.ay: required key is missing"),
    "unknown signal": (lambda d, tmp: d["inputs"]["signals"]["ax"].update(signal="AccelQ"),
                       "{cfg}: inputs.signals.ax.signal: no signal 'AccelQ' in message IMU_ACCEL"),
    "unknown message": (lambda d, tmp: d["inputs"]["signals"]["ax"].update(message="IMU"),
                        "{cfg}: inputs.signals.ax.message: no message 'IMU' in"),
    "unit": (lambda d, tmp: d["inputs"]["signals"]["ax"].update(unit="deg"),
             "{cfg}: inputs.signals.ax.unit: unit 'deg' (angle) does not convert to acceleration"),
    "dbc does not load": (_garbage_dbc, "{tmp}/garbage.dbc: inputs.dbc[1].path: does not load"),
    "strict dbc": (_legacy_dbc, "{tmp}/legacy.dbc: inputs.dbc[1].path: does not load in cantools"),
}


@pytest.mark.parametrize("case", list(CLI_CASES))
def test_check_config_exits_2_with_file_key_problem(tmp_path, case):
    change, expect = CLI_CASES[case]
    d = service_dict()
    change(d, tmp_path)
    path = write_config(tmp_path, d)
    r = run_cli(str(path))
    assert r.returncode == 2 and r.stdout == ""
    assert expect.format(cfg=path, tmp=tmp_path) in r.stderr, r.stderr
    assert r.stderr.startswith("ERROR ") and "Traceback" not in r.stderr
    if case == "strict dbc":
        assert "it loads with strict: false" in r.stderr


def test_check_config_prints_the_mapping():
    r = run_cli(str(SERVICE_YAML))
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "wheel_speed_fl        <- WHEEL_SPEED_FRONT.WheelSpeed_FL [rpm]" in out
    assert "0x0B0 std, classic, 8 B" in out
    assert "IMU_RATES" in out and "crc8_j1850_id" in out
    assert "0x305 EST_STATUS 8 B:" in out and "warnings:" not in out


def test_every_required_input_is_in_the_reference_config():
    d = copy.deepcopy(service_dict())
    assert set(d["inputs"]["signals"]) == set(INPUTS)


def test_check_config_warns_where_the_unit_differs_from_the_dbc(tmp_path):
    from estimator.cli.check_config import describe

    d = service_dict()
    d["inputs"]["signals"]["wheel_speed_fl"]["unit"] = "rad/s"      # the DBC says rpm
    d["inputs"]["signals"]["ax"]["timeout"] = 0.012                # 1.2 cycles of 10 ms
    cfg = load_service_config(write_config(tmp_path, d))
    text = describe(cfg)
    assert "warnings (2, DBC lint):\n" in text
    assert (f"  {VEHICLE_DBC}: WHEEL_SPEED_FRONT.WheelSpeed_FL: the mapping says unit 'rad/s', "
            "the DBC writes 'rpm'; the mapping's unit is used; fix: unit: rpm if the DBC is "
            "right [inputs.signals.wheel_speed_fl.unit]\n") in text
    assert (f"  {VEHICLE_DBC}: IMU_ACCEL.AccelX: timeout 12 ms is not 2-10 cycles of IMU_ACCEL "
            "(10 ms); fix: timeout: 0.03 .. 0.05 (3-5 cycles is usual) "
            "[inputs.signals.ax.timeout]\n") in text
    assert [f.kind for f in cfg.findings] == ["unit", "cycle"]


def test_fd_outputs_with_an_fd_bus(tmp_path):
    d = service_dict()
    d["bus"]["fd"] = True
    d["outputs"]["fd"] = True
    cfg = load_service_config(write_config(tmp_path, d))
    assert [m.dbc.name for m in cfg.outputs.messages] == ["EST_ALL_FD"] and cfg.outputs.fd


@pytest.mark.parametrize("key", ["vehicle", "observer"])
def test_a_missing_vehicle_or_observer_file_names_the_key_that_named_it(tmp_path, key):
    d = service_dict()
    d[key] = "no-such-file.yaml"
    path = write_config(tmp_path, d)
    with pytest.raises(ConfigError) as e:
        load_service_config(path)
    assert (e.value.file, e.value.key) == (str(path), key)
    assert e.value.problem == f"file not found: {tmp_path / 'no-such-file.yaml'}"
    d[key] = str(tmp_path)                            # a directory
    with pytest.raises(ConfigError) as e:
        load_service_config(write_config(tmp_path, d))
    assert e.value.key == key and e.value.problem.startswith("not a regular file: ")
