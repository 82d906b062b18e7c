"""The DBC lint (estimator/canbus/lint.py) on one small DBC per finding (tests/dbc/lint/): the
yaw rate of the reference config mapped onto that file's signal, the finding the user gets
(file, message.signal, service.yaml key, problem, fix), and the override the fix names
clearing it, with no edit of the DBC file.  Errors stop the config with FILE: KEY: PROBLEM."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from canbus_frames import ROOT, service_dict, write_config

from estimator.errors import ConfigError
from estimator.service_config import load_service_config, run_bus_settings

LINT = Path(__file__).resolve().parent / "dbc" / "lint"
KEY = "inputs.signals.yaw_rate"


def config(tmp_path, dbc: str, fd: bool = False, **entry) -> Path:
    d = service_dict()
    d["inputs"]["dbc"].append({"path": str(LINT / dbc)})
    d["inputs"]["signals"]["yaw_rate"] = {"message": "YAW_MSG", "signal": "Yaw",
                                          "unit": "deg/s", "timeout": 0.05} | entry
    d["bus"]["fd"] = fd
    return write_config(tmp_path, d)


WARNINGS = {
    "signed_range.dbc": (
        {}, "range", f"{KEY}.range",
        "the DBC's range [0|255] deg/s excludes every negative value of this signed 16-bit "
        "field: those frames are rejected as range",
        "range: [-327.68, 327.67] (what the field encodes) or range: ignore (no range check)",
        {"range": [-327.68, 327.67]}),
    "unreachable_range.dbc": (
        {}, "range", f"{KEY}.range",
        "the DBC's range [-204.8|65535] deg/s cannot be reached: the 13-bit field at scale "
        "0.05, offset 0 encodes [-204.8|204.75] (a raw range written as physical?)",
        "check the quantity's real range; range: [-204.8, 204.75] (what the field encodes)",
        {"range": [-204.8, 204.75]}),
    "no_value_in_range.dbc": (
        {}, "range", f"{KEY}.range",
        "the DBC's range [300|400] deg/s contains no value the 8-bit field encodes "
        "([0|255]): every frame is rejected",
        "range: [0, 255] (what the field encodes) or range: ignore (no range check)",
        {"range": "ignore", "offset": -128}),
    "clipping_range.dbc": (
        {}, "range", f"{KEY}.range",
        "the DBC's range [-20|20] deg/s clips normal driving values (about "
        "[-40.107|40.107] deg/s): frames beyond it are rejected as range",
        "range: [-40.107, 40.107] or range: ignore (no range check)",
        {"range": [-40.107, 40.107]}),
    "no_cycle_time.dbc": (
        {}, "cycle", f"{KEY}.timeout",
        "the DBC gives no cycle time (GenMsgCycleTime): the timeout check was skipped",
        "measure the message's period on the bus (candump -td) and set the timeout of "
        "yaw_rate to 3-5 periods", None),
    "unknown_unit.dbc": (
        {}, "unit", f"{KEY}.unit",
        "the DBC's unit 'grad/s' is not a spelling the estimator knows; the mapping's unit "
        "'deg/s' is used", "check that Yaw is in deg/s; nothing to change if so", None),
    "other_unit.dbc": (
        {}, "unit", f"{KEY}.unit",
        "the mapping says unit 'deg/s', the DBC writes 'rad/s'; the mapping's unit is used",
        "unit: rad/s if the DBC is right", {"unit": "rad/s"}),
}


@pytest.mark.parametrize("dbc", list(WARNINGS))
def test_each_warning_names_file_signal_key_and_the_override_that_fixes_it(tmp_path, dbc):
    entry, kind, key, problem, fix, override = WARNINGS[dbc]
    found = load_service_config(config(tmp_path, dbc, **entry)).findings
    assert len(found) == 1, [str(f) for f in found]
    f = found[0]
    where = "YAW_MSG" if kind == "cycle" else "YAW_MSG.Yaw"
    assert (f.level, f.kind, f.file, f.where, f.key) == (
        "warning", kind, str(LINT / dbc), where, key)
    assert (f.problem, f.fix) == (problem, fix)
    assert str(f) == f"{LINT / dbc}: {where}: {problem}; fix: {fix} [{key}]"
    if override is not None:
        assert load_service_config(config(tmp_path, dbc, **entry | override)).findings == ()


def test_a_message_longer_than_8_bytes_is_fd_and_a_classic_bus_is_an_error(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_service_config(config(tmp_path, "fd_by_length.dbc", fd=False))
    assert e.value.key == "bus.fd"
    assert e.value.problem == (
        f"YAW_MSG ({LINT / 'fd_by_length.dbc'}): input message YAW_MSG is CAN FD (it is 16 "
        "bytes (more than 8: CAN FD)) and the bus is classic; fix: bus.fd: true")
    cfg = load_service_config(config(tmp_path, "fd_by_length.dbc", fd=True))
    assert cfg.inputs.messages["YAW_MSG"].is_fd and cfg.findings == ()
    d = service_dict()                               # bus.fd not given: a warning
    d["inputs"]["dbc"].append({"path": str(LINT / "fd_by_length.dbc")})
    d["inputs"]["signals"]["yaw_rate"] = {"message": "YAW_MSG", "signal": "Yaw",
                                          "unit": "deg/s", "timeout": 0.05}
    del d["bus"]["fd"]
    cfg = load_service_config(write_config(tmp_path, d))
    assert [(f.kind, f.key, f.where) for f in cfg.findings] == [("fd", "bus.fd", "YAW_MSG")]
    assert cfg.findings[0].problem == ("is 16 bytes but the DBC gives no CAN FD frame format "
                                       "(VFrameFormat): taken as CAN FD")
    assert cfg.findings[0].fix.startswith("open the bus with bus.fd: true")


def test_an_fd_attribute_on_a_classic_bus_is_an_error(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_service_config(config(tmp_path, "fd_attribute.dbc", fd=False))
    assert e.value.key == "bus.fd" and "its DBC frame format is FD" in e.value.problem
    cfg = load_service_config(config(tmp_path, "fd_attribute.dbc", fd=True))
    assert cfg.findings == ()


def test_an_fd_input_on_a_bus_without_fd_setting_is_an_error_where_run_opens_it(tmp_path):
    d = service_dict()
    d["inputs"]["dbc"].append({"path": str(LINT / "fd_by_length.dbc")})
    d["inputs"]["signals"]["yaw_rate"] = {"message": "YAW_MSG", "signal": "Yaw",
                                          "unit": "deg/s", "timeout": 0.05}
    del d["bus"]["fd"]                               # not said: python-can opens it classic
    cfg = load_service_config(write_config(tmp_path, d))
    with pytest.raises(ConfigError) as e:
        run_bus_settings(cfg)
    assert e.value.key == "bus.fd" and "YAW_MSG is CAN FD" in e.value.problem


def test_an_input_message_on_an_output_id_is_an_error(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_service_config(config(tmp_path, "output_id.dbc"))
    assert (e.value.file, e.value.key) == (str(tmp_path / "service.yaml"), f"{KEY}.message")
    assert "frame ID 0x300 is also the ID of output message EST_VELOCITY" in e.value.problem


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "estimator", *args], capture_output=True,
                          text=True, timeout=120, cwd=ROOT)


def test_check_config_prints_the_findings_and_run_logs_them(tmp_path):
    path = config(tmp_path, "signed_range.dbc")
    r = run_cli("check-config", str(path))
    assert r.returncode == 0, r.stderr
    assert "warnings (1, DBC lint):\n" in r.stdout
    assert (f"  {LINT / 'signed_range.dbc'}: YAW_MSG.Yaw: the DBC's range [0|255] deg/s "
            "excludes every negative value") in r.stdout
    # run logs them at start (then stops here on an interface python-can does not know)
    r = run_cli("run", "--config", str(path), "--interface", "nosuchbus")
    assert r.returncode == 2
    assert (f"WARNING estimator.run: DBC lint: {LINT / 'signed_range.dbc'}: YAW_MSG.Yaw: the "
            "DBC's range [0|255] deg/s excludes") in r.stderr


@pytest.mark.parametrize("command", ["check-config", "run"])
def test_check_config_refuses_the_bus_interface_run_refuses(tmp_path, command):
    d = service_dict()
    d["bus"]["interface"] = "nosuchbus"
    path = write_config(tmp_path, d)
    args = ("check-config", str(path)) if command == "check-config" else (
        "run", "--config", str(path))
    r = run_cli(*args)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert f"ERROR estimator: {path}: bus.interface: Unknown interface type" in r.stderr
    assert r.stdout == ""


def test_check_config_takes_runs_interface_and_channel_flags():
    from canbus_frames import SERVICE_YAML

    r = run_cli("check-config", str(SERVICE_YAML), "--interface", "nosuchbus")
    assert r.returncode == 2
    assert f"{SERVICE_YAML}: bus.interface: Unknown interface type" in r.stderr
    r = run_cli("check-config", str(SERVICE_YAML), "--interface", "virtual", "--channel",
                "bring-up")
    assert r.returncode == 0, r.stderr
    assert "warnings" not in r.stdout
