"""systemd/estimator@.service passes `systemd-analyze verify` and scores <= 0.8 on security.

The unit is checked as shipped.  `verify` also checks that ExecStart's program exists, so it
runs with ``--root`` on a scratch tree holding the system's own unit files, the unit, and an
executable at the unit's ExecStart path.  The networkd example's keys are checked against
systemd-networkd's own table of keys.
"""

import configparser
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
UNIT = ROOT / "systemd" / "estimator@.service"
NETWORK = ROOT / "systemd" / "80-can.network"
LINK = ROOT / "systemd" / "80-can.link"

ANALYZE = shutil.which("systemd-analyze")
needs_analyze = pytest.mark.skipif(ANALYZE is None, reason="systemd-analyze is not installed")


def _unit() -> configparser.ConfigParser:
    cp = configparser.ConfigParser(strict=False, interpolation=None)
    cp.optionxform = str
    cp.read(UNIT)
    return cp


def _system_units() -> Path | None:
    for d in (Path("/usr/lib/systemd/system"), Path("/lib/systemd/system")):
        if (d / "sysinit.target").exists():
            return d
    return None


@needs_analyze
def test_unit_verifies_without_a_warning(tmp_path):
    units = _system_units()
    if units is None:
        pytest.skip("the system's unit files are not installed (no sysinit.target)")
    root = tmp_path / "root"
    shutil.copytree(units, root / "usr/lib/systemd/system", symlinks=True)
    (root / "etc/systemd/system").mkdir(parents=True)
    shutil.copy(UNIT, root / "etc/systemd/system" / UNIT.name)
    for key in ("ExecStart", "ExecReload"):     # the commands, as executables in the root
        exe = _unit()["Service"][key].split()[0]
        assert exe.startswith("/")
        (root / exe.lstrip("/")).parent.mkdir(parents=True, exist_ok=True)
        (root / exe.lstrip("/")).write_text("#!/bin/sh\n")
        (root / exe.lstrip("/")).chmod(0o755)
    out = subprocess.run([ANALYZE, "verify", f"--root={root}", "estimator@can0.service"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "" and out.stderr.strip() == "", out.stdout + out.stderr


@needs_analyze
def test_a_misspelt_key_would_be_caught(tmp_path):
    # the verify check above can fail: a typo in the unit is reported on stderr
    bad = tmp_path / "estimator@.service"
    bad.write_text(UNIT.read_text().replace("WatchdogSec=", "WatchdogSecs="))
    out = subprocess.run([ANALYZE, "verify", str(bad)], capture_output=True, text=True,
                         timeout=60)
    assert "Unknown key 'WatchdogSecs'" in out.stderr


def test_no_writable_executable_memory_and_no_compile_cache():
    # the kernels are the AOT build's (tests/test_aot_kernels.py runs them under the same
    # restriction); numba's pickled cache directory is gone with the JIT
    service = _unit()["Service"]
    assert service["MemoryDenyWriteExecute"] == "yes"
    env = service.get("Environment", "")
    assert "ESTIMATOR_KERNELS=aot" in env.split() and "NUMBA_CACHE_DIR" not in env
    assert "CacheDirectory" not in service


def test_the_calibration_is_kept_per_interface_under_the_hardening():
    # systemd makes /var/lib/estimator/<interface> (/var/lib/private/... for the dynamic user)
    # writable through ProtectSystem=strict and names it in $STATE_DIRECTORY, which the
    # service config's calibration.state_dir: auto reads (estimator.calibration.settings)
    service = _unit()["Service"]
    assert service["StateDirectory"] == "estimator/%i"
    assert service["StateDirectoryMode"] == "0700"
    assert service["ProtectSystem"] == "strict" and "ReadWritePaths" not in service
    assert "SystemCallFilter=@system-service\n" in UNIT.read_text()   # fsync, rename, flock


@needs_analyze
def test_security_exposure_is_at_most_0_8():
    out = subprocess.run([ANALYZE, "security", "--offline=true", str(UNIT)],
                         capture_output=True, text=True, timeout=60)
    text = out.stdout + out.stderr
    m = re.search(r"Overall exposure level for \S+: ([0-9.]+)", text)
    assert m, text
    assert float(m.group(1)) <= 0.8, text


def test_unit_has_what_the_service_relies_on():
    s = _unit()
    unit, svc = s["Unit"], s["Service"]
    assert svc["Type"] == "notify"
    assert svc["Restart"] == "on-failure"
    assert svc["DynamicUser"] == "yes"
    assert float(svc["WatchdogSec"]) > 0
    assert unit["BindsTo"] == "sys-subsystem-net-devices-%i.device"
    assert s["Install"]["WantedBy"] == "sys-subsystem-net-devices-%i.device"  # starts with it
    assert "sys-subsystem-net-devices-%i.device" in unit["After"].split()
    assert "--channel %i" in svc["ExecStart"]
    assert "PrivateNetwork" not in svc          # it would hide the CAN interface
    families = svc["RestrictAddressFamilies"].split()
    assert "AF_CAN" in families and "AF_UNIX" in families
    assert "2" in svc["RestartPreventExitStatus"].split()  # a bad config is not retried
    assert svc["ExecReload"] == "/bin/kill -HUP $MAINPID"   # SIGHUP: check, then restart
    assert "75" not in svc.get("RestartPreventExitStatus", "").split()
    assert "75" not in svc.get("SuccessExitStatus", "").split()


def _networkd_keys() -> set[str]:
    for path in ("/lib/systemd/systemd-networkd", "/usr/lib/systemd/systemd-networkd"):
        if Path(path).exists():
            data = Path(path).read_bytes()
            return {m.decode() for m in re.findall(rb"\b([A-Z][A-Za-z]+\.[A-Z][A-Za-z0-9]+)\x00",
                                                  data)}
    return set()


def test_networkd_example_uses_only_keys_networkd_knows():
    keys = _networkd_keys()
    if not keys:
        pytest.skip("systemd-networkd is not installed: its key table is not available")
    cp = configparser.ConfigParser(interpolation=None)
    cp.optionxform = str
    cp.read(NETWORK)
    used = {f"{sec}.{key}" for sec in cp.sections() for key in cp[sec]}
    assert "CAN.BitRate" in used and cp["Match"]["Name"] == "can0"
    assert used <= keys, used - keys


def test_link_example_sets_a_transmit_queue():
    cp = configparser.ConfigParser(interpolation=None)
    cp.optionxform = str
    cp.read(LINK)
    assert cp["Match"]["OriginalName"] == "can0"
    assert int(cp["Link"]["TransmitQueueLength"]) >= 64
