"""``estimator sim``: log and truth files from the command line; bad manoeuvre -> exit 2."""

import subprocess
import sys

import can
import numpy as np

from sim.frames import DEFAULT_DBC
from sim.plant_params import DEFAULT_PLANT
from sim.truth import read_truth

SHORT = """description: short straight run
duration: 1.0
initial_speed: 10.0
road: {mu: 0.9, grade_deg: 2.0}
inputs: {drive_torque: 100.0}
"""


def _sim(*args):
    return subprocess.run([sys.executable, "-m", "estimator", "sim", *args],
                          capture_output=True, text=True, timeout=300)


def test_cli_writes_log_and_truth(tmp_path):
    man = tmp_path / "short.yaml"
    man.write_text(SHORT)
    log, truth = tmp_path / "run.asc", tmp_path / "truth.npz"
    out = _sim("--maneuver", str(man), "--seed", "2", "--log", str(log), "--truth", str(truth))
    assert out.returncode == 0, out.stderr
    assert "x real time" in out.stdout
    frames = list(can.LogReader(str(log)))
    assert len(frames) == 10 * 101
    t = read_truth(truth)
    assert t["t"][-1] == 1.0 and np.allclose(t["grade"], np.radians(2.0))


def test_cli_sends_on_a_bus(tmp_path):
    man = tmp_path / "short.yaml"
    man.write_text(SHORT)
    out = _sim("--maneuver", str(man), "--interface", "virtual", "--channel", "sim-cli")
    assert out.returncode == 0, out.stderr
    assert "sent 1010 frames" in out.stdout


def test_cli_bad_manoeuvre_exits_2(tmp_path):
    out = _sim("--maneuver", "no_such_manoeuvre")
    assert out.returncode == 2
    assert "no_such_manoeuvre" in out.stderr and "paper_slalom" in out.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text(SHORT.replace("mu: 0.9", "mu: -"))
    out = _sim("--maneuver", str(bad))
    assert out.returncode == 2 and "road.mu" in out.stderr


def test_cli_bad_dbc_or_parameters_exit_2(tmp_path):
    man = tmp_path / "short.yaml"
    man.write_text(SHORT)
    dbc = tmp_path / "vehicle.dbc"
    dbc.write_text(DEFAULT_DBC.read_text().replace("BO_ 337 IMU_RATES", "BO_ 337 IMU_RATEZ"))
    out = _sim("--maneuver", str(man), "--dbc", str(dbc))
    assert out.returncode == 2 and "IMU_RATES" in out.stderr and str(dbc) in out.stderr
    dbc.write_text("this is not a DBC")
    out = _sim("--maneuver", str(man), "--dbc", str(dbc))
    assert out.returncode == 2 and str(dbc) in out.stderr
    plant = tmp_path / "plant.yaml"
    plant.write_text(DEFAULT_PLANT.read_text().replace("  lag: 0.05", "  lag: -0.05"))
    out = _sim("--maneuver", str(man), "--plant", str(plant))
    assert out.returncode == 2 and "brake.lag" in out.stderr
