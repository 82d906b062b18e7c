"""Installing off the checkout: the wheel carries the default configs, DBCs and manoeuvres, and
a fresh venv with it runs the CLI from another directory; ``estimator config export``; the
package list of pyproject.toml against the source tree."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import pytest
import yaml

from estimator.cli import main
from estimator.resources import CONFIG_DIR, DBC_DIR

ROOT = Path(__file__).resolve().parent.parent


def test_pyproject_lists_every_package_of_the_tree():
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {str(p.parent.relative_to(ROOT)).replace("/", ".")
             for top in ("estimator", "sim") for p in (ROOT / top).rglob("__init__.py")}
    listed = set(tool["packages"])
    assert found <= listed, f"add to pyproject.toml packages: {sorted(found - listed)}"
    data = listed - found           # directories of data files only
    assert data == {"sim.maneuvers", "sim.plants", "estimator._data.config",
                    "estimator._data.dbc"}
    dirs = {name: ROOT / tool["package-dir"].get(name, name.replace(".", "/")) for name in data}
    assert dirs["estimator._data.config"] == ROOT / "config"
    assert dirs["estimator._data.dbc"] == ROOT / "dbc"
    for name, path in dirs.items():
        assert not list(path.glob("*.py")) and tool["package-data"][name]


def test_the_defaults_are_the_checkout_directories():
    assert CONFIG_DIR == ROOT / "config" and DBC_DIR == ROOT / "dbc"


def test_config_export_then_edit_then_check(tmp_path, capsys, caplog):
    out = tmp_path / "my-car"
    assert main(["config", "export", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["estimator.dbc", "observer.yaml", "service.yaml", "vehicle.dbc",
                     "vehicle.yaml"]
    for name in names:
        shipped = (CONFIG_DIR if name.endswith(".yaml") else DBC_DIR) / name
        if name != "service.yaml":
            assert (out / name).read_bytes() == shipped.read_bytes()
    service = out / "service.yaml"
    # only the DBC paths differ, comments stay
    diff = [(a, b) for a, b in zip((CONFIG_DIR / "service.yaml").read_text().splitlines(),
                                   service.read_text().splitlines(), strict=True) if a != b]
    assert diff == [("    - path: ../dbc/vehicle.dbc", "    - path: vehicle.dbc"),
                    ("  dbc: ../dbc/estimator.dbc", "  dbc: estimator.dbc")]
    d = yaml.safe_load(service.read_text())
    d["inputs"]["signals"]["ax"]["timeout"] = 0.07
    d["inputs"]["messages"]["IMU_RATES"]["max_delta"] = 3
    service.write_text(yaml.safe_dump(d, sort_keys=False))
    capsys.readouterr()
    assert main(["check-config", str(service)]) == 0
    text = capsys.readouterr().out
    assert f"config   {service}" in text and str(out / "vehicle.yaml") in text
    assert str(out / "vehicle.dbc") in text and str(out / "estimator.dbc") in text
    assert "IMU_RATES" in text and "max step 3" in text
    # the export is the car's own: a broken edit is reported against it
    d["inputs"]["messages"]["IMU_RATES"]["max_delta"] = 0
    service.write_text(yaml.safe_dump(d, sort_keys=False))
    assert main(["check-config", str(service)]) == 2
    assert f"{service}: inputs.messages.IMU_RATES.max_delta: must be in" in caplog.text


def test_config_export_keeps_existing_files_unless_forced(tmp_path, caplog):
    out = tmp_path / "car"
    assert main(["config", "export", str(out)]) == 0
    mine = out / "vehicle.yaml"
    mine.write_text("# my car\n")
    assert main(["config", "export", str(out)]) == 2
    assert f"{out / 'observer.yaml'}: exists; --force overwrites (5 of the 5 files exist)" \
        in caplog.text
    assert mine.read_text() == "# my car\n"
    assert main(["config", "export", str(out), "--force"]) == 0
    assert mine.read_bytes() == (ROOT / "config" / "vehicle.yaml").read_bytes()


@pytest.mark.slow
def test_a_wheel_in_a_fresh_venv_runs_from_another_directory(tmp_path):
    """``python -m build -w``, the wheel installed into a new venv (its dependencies seen from
    this interpreter's site-packages, so nothing else is downloaded), then the CLI run in an
    unrelated directory: the packaged config checks, the manoeuvres list, the demo runs, and an
    export checks."""
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "build", "-w", "-o", str(dist), str(ROOT)],
                   check=True, capture_output=True, timeout=300)
    wheel = next(dist.glob("vse4wid-*.whl"))
    shipped = set(zipfile.ZipFile(wheel).namelist())
    for rel in ("config/service.yaml", "config/vehicle.yaml", "config/observer.yaml",
                "config/vehicles/compact.yaml", "config/vehicles/suv.yaml",
                "dbc/vehicle.dbc", "dbc/estimator.dbc"):
        assert f"estimator/_data/{rel}" in shipped
    assert "sim/maneuvers/paper_slalom.yaml" in shipped and "sim/plant.yaml" in shipped
    assert {"sim/plants/compact.yaml", "sim/plants/suv.yaml"} <= shipped
    assert not any(n.startswith(("config/", "dbc/", "tests/")) for n in shipped)

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=120)
    py = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                    "--no-deps", "--no-index", str(wheel)], check=True, timeout=120)
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; "
                                "print(sysconfig.get_paths()['purelib'])"], check=True,
                               capture_output=True, text=True).stdout.strip())
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "deps.pth").write_text("\n".join(sorted(deps)) + "\n")

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    cli = str(venv / "bin" / "estimator")

    def run(*args, **kw):
        return subprocess.run([cli, *args], cwd=elsewhere, capture_output=True, text=True,
                              timeout=240, env={**env, **kw})

    r = run("check-config")
    assert r.returncode == 0, r.stderr
    assert f"config   {site / 'estimator' / '_data' / 'config' / 'service.yaml'}" in r.stdout
    r = run("demo", "--list")
    assert r.returncode == 0 and "paper_slalom" in r.stdout, r.stderr
    # a real demo, its kernels in plain Python (a fresh install compiles them for a minute):
    # the estimator's and the plant's, so 1 s of a shipped manoeuvre from a file
    short = tmp_path / "standstill_1s.yaml"
    shipped_man = (ROOT / "sim" / "maneuvers" / "standstill_banked.yaml").read_text()
    short.write_text(re.sub(r"(?m)^duration: .*$", "duration: 1.0", shipped_man))
    r = run("demo", "--maneuver", str(short), "--skip", "0.5", NUMBA_DISABLE_JIT="1")
    assert r.returncode == 0, r.stderr
    assert "vx" in r.stdout and "fy_rr" in r.stdout
    r = run("config", "export", "car")
    assert r.returncode == 0, r.stderr
    r = run("check-config", "car/service.yaml")
    assert r.returncode == 0, r.stderr
    assert str(elsewhere / "car" / "vehicle.dbc") in r.stdout
