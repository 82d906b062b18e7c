"""``--mode`` on run, replay, demo and check-config: the mode that runs is the one asked for, and
only its gains are read (issue 13 item 2).  Real CLI, real config files, real simulator."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from estimator.cli import main
from estimator.service.estimates import read_csv


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "estimator", *args], capture_output=True,
                          text=True, timeout=600)


def test_check_config_checks_the_mode_asked_for(config_dir):
    observer = config_dir / "observer.yaml"
    text = observer.read_text()
    assert text.count("    rho: auto ") == 1                   # paper's wheel-force switch gain
    observer.write_text(text.replace("    rho: auto ", "    rho: lots ", 1))
    service = str(config_dir / "service.yaml")
    ok = _cli("check-config", service)                          # fused: paper's section not read
    assert ok.returncode == 0, ok.stderr
    assert "observer mode fused" in ok.stdout
    bad = _cli("check-config", service, "--mode", "paper")
    assert bad.returncode == 2
    assert "paper.wheel_force.rho: must be a number" in bad.stderr
    wheel = _cli("check-config", service, "--mode", "wheel")
    assert wheel.returncode == 0 and "observer mode wheel" in wheel.stdout


def test_an_unknown_mode_is_refused_by_every_command():
    for cmd in (["run", "--config", "x.yaml"], ["replay", "x.log", "--out", "x.csv"], ["demo"],
                ["check-config"]):
        r = _cli(*cmd, "--mode", "kalman")
        assert r.returncode == 2 and "invalid choice: 'kalman'" in r.stderr, cmd


def test_demo_and_replay_run_the_mode_asked_for(tmp_path, capsys):
    log = tmp_path / "drive.log"
    assert main(["demo", "--maneuver", "standstill_banked", "--mode", "paper",
                 "--save-input", str(log)]) == 0
    assert "observer mode paper" in capsys.readouterr().out
    rows = {}
    for mode in ("fused", "wheel"):
        out = tmp_path / f"{mode}.csv"
        assert main(["replay", str(log), "--out", str(out), "--no-progress", "--mode",
                     mode]) == 0
        rows[mode] = read_csv(out)
    assert len(rows["fused"]["t"]) == len(rows["wheel"]["t"]) > 100
    # two different estimators on the same frames: same times, different grade estimates
    np.testing.assert_array_equal(rows["fused"]["t"], rows["wheel"]["t"])
    assert not np.array_equal(rows["fused"]["grade"], rows["wheel"]["grade"])


@pytest.mark.parametrize("mode", ["paper", "ekf"])
def test_run_reads_only_the_mode_asked_for(config_dir, mode):
    """A broken fused section stops ``run`` at its key, but not ``run --mode paper|ekf``, which
    gets past the config and stops at the bus (an interface python-can does not know)."""
    observer = config_dir / "observer.yaml"
    text = observer.read_text()
    assert text.count("    slip_tol: 0.05 ") == 1
    observer.write_text(text.replace("    slip_tol: 0.05 ", "    slip_tol: -1.0 ", 1))
    service = str(config_dir / "service.yaml")
    default = _cli("run", "--config", service, "--interface", "nosuchbus")
    assert default.returncode == 2 and "fused.wheel_speed.slip_tol" in default.stderr
    r = _cli("run", "--config", service, "--mode", mode, "--interface", "nosuchbus")
    assert r.returncode == 2 and "bus.interface" in r.stderr
    assert "slip_tol" not in r.stderr
