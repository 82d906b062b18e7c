"""The kernels compiled ahead of time (estimator.aot): the same bits as the JIT, no JIT needed.

MemoryDenyWriteExecute is tested for real without systemd: Linux's prctl(PR_SET_MDWE,
PR_MDWE_REFUSE_EXEC_GAIN) (6.3 on) is the same restriction, inherited across exec; the child
processes below set it first and then exec the estimator.  With it numba cannot even be
imported (the JIT test shows the restriction holds), and the AOT build runs every variant.

The build is made for this module into a scratch directory (a minute or more), traced with
the shipped config and its CAN FD variant.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import numpy as np
import pytest

from estimator.aot import index, runtime
from sim.run import simulate

ROOT = Path(__file__).resolve().parents[1]
SERVICE_YAML = ROOT / "config" / "service.yaml"

# prctl(PR_SET_MDWE = 65, PR_MDWE_REFUSE_EXEC_GAIN = 1), checked with PR_GET_MDWE = 66, then
# exec the command: exit 3 when the kernel has no MDWE.
UNDER_MDWE = """
import ctypes, os, sys
libc = ctypes.CDLL(None, use_errno=True)
if libc.prctl(65, 1, 0, 0, 0) != 0 or libc.prctl(66, 0, 0, 0, 0) != 1:
    sys.exit(3)
os.execv(sys.argv[1], sys.argv[1:])
"""

# Every variant on each log's frames through the service's frame-time path (the CAN edge, the
# facade, the encoder), the estimates of every cycle saved to an npz.
ESTIMATE = """
import sys
import can
import numpy as np
from estimator.aot import runtime
runtime.choose()
from estimator.bench.accuracy import estimate_from_frames
from estimator.service_config import load_service_config
from estimator.variants import VARIANTS
service = load_service_config()
out = {}
for log in sys.argv[2:]:
    frames = list(can.LogReader(log))
    for mode in VARIANTS:
        for key, value in estimate_from_frames(frames, service, mode).items():
            out[f"{log}/{mode}/{key}"] = np.asarray(value)
out["numba imported"] = np.asarray("numba" in sys.modules)
out["aot"] = np.asarray(runtime.decision() is not None)
from estimator import step_program
out["programs"] = np.asarray(sorted(set(step_program.BUILT)))
np.savez(sys.argv[1], **out)
"""

MANEUVERS = ("paper_slalom", "split_mu_braking", "banked_turn")


def _env(**kw) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ESTIMATOR_")}
    return {**env, **kw}


def _under_mdwe(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    out = subprocess.run([sys.executable, "-c", UNDER_MDWE, *cmd], **kw)
    if out.returncode == 3:
        pytest.skip("this kernel has no prctl(PR_SET_MDWE) (Linux >= 6.3)")
    return out


@pytest.fixture(scope="module")
def fd_yaml(tmp_path_factory) -> Path:
    """The shipped service config with CAN FD outputs (other record layouts in the encoder)."""
    path = tmp_path_factory.mktemp("fd") / "service-fd.yaml"
    subprocess.run([sys.executable, str(ROOT / "tests" / "hil" / "fd_config.py"),
                    str(SERVICE_YAML), str(path)], check=True)
    return path


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory, fd_yaml) -> Path:
    """A build made for this module, traced with the FD config too (``--config``)."""
    out = tmp_path_factory.mktemp("aot")
    r = subprocess.run([sys.executable, "-m", "estimator.aot.build", "--out", str(out),
                        "--config", str(fd_yaml)],
                       capture_output=True, text=True, timeout=1800, env=_env())
    if r.returncode != 0 and not shutil.which("cc"):
        pytest.skip(f"no C compiler: the AOT build cannot be made ({r.stderr[-300:]})")
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> list[str]:
    """The plant's frames of three manoeuvres, as CAN logs."""
    out = []
    for name in MANEUVERS:
        path = tmp_path_factory.mktemp("logs") / f"{name}.log"
        with can.Logger(str(path)) as writer:
            for frame in simulate(name, seed=0).frames:
                writer(frame)
        out.append(str(path))
    return out


def test_every_variant_on_the_plants_frames_is_bit_for_bit_the_jit(build_dir, logs, tmp_path):
    jit, aot = tmp_path / "jit.npz", tmp_path / "aot.npz"
    r = subprocess.run([sys.executable, "-c", ESTIMATE, str(jit), *logs], capture_output=True,
                       text=True, timeout=1800, env=_env(ESTIMATOR_KERNELS="jit"))
    assert r.returncode == 0, r.stderr
    r = _under_mdwe([sys.executable, "-c", ESTIMATE, str(aot), *logs], capture_output=True,
                    text=True, timeout=1800,
                    env=_env(ESTIMATOR_KERNELS="aot", ESTIMATOR_AOT_DIR=str(build_dir)))
    assert r.returncode == 0, r.stderr
    a, b = np.load(jit), np.load(aot)
    assert not bool(a["aot"]) and bool(b["aot"]) and not bool(b["numba imported"])
    # the compiled steps (estimator.step_program) of every mode are the build's too
    assert list(b["programs"]) == list(a["programs"]) and len(a["programs"]) >= 4
    keys = sorted(k for k in a.files if "/" in k)
    assert keys == sorted(k for k in b.files if "/" in k)
    assert len(keys) > 4 * len(MANEUVERS) * 5
    differ = [k for k in keys if a[k].dtype != b[k].dtype or a[k].shape != b[k].shape
              or a[k].tobytes() != b[k].tobytes()]
    assert differ == []
    assert all(len(a[f"{log}/fused/t"]) > 500 for log in logs)


def test_the_jit_cannot_run_under_mdwe():
    # the restriction the AOT build runs under: numba fails at import
    r = _under_mdwe([sys.executable, "-c", "import estimator.facade"], capture_output=True,
                    text=True, timeout=300, env=_env(ESTIMATOR_KERNELS="jit"))
    assert r.returncode != 0
    assert "cannot allocate executable memory" in r.stderr


def test_the_daemon_runs_under_mdwe_and_stops_on_sigterm(build_dir, notify_socket):
    path = notify_socket.path
    env = _env(NOTIFY_SOCKET=path, ESTIMATOR_KERNELS="aot", ESTIMATOR_AOT_DIR=str(build_dir))
    env.pop("WATCHDOG_USEC", None)
    cmd = [sys.executable, "-c", UNDER_MDWE, sys.executable, "-m", "estimator", "run",
           "--config", str(SERVICE_YAML), "--interface", "virtual", "--channel", "mdwe"]
    daemon = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, text=True)
    try:
        ready = notify_socket.until("READY=1", 60.0)
        if daemon.poll() == 3:
            pytest.skip("this kernel has no prctl(PR_SET_MDWE) (Linux >= 6.3)")
        assert ready and "READY=1" in ready[-1], daemon.poll()
        time.sleep(0.5)                          # cycles on a bus without inputs
        daemon.send_signal(signal.SIGTERM)
        rc = daemon.wait(5.0)
    finally:
        if daemon.poll() is None:
            daemon.kill()
            daemon.wait()
    err = daemon.stderr.read()
    assert rc == 0, err
    assert "kernels: AOT build in" in err and "Traceback" not in err


def test_replay_under_mdwe_writes_what_the_jit_writes(build_dir, logs, tmp_path):
    outs = {}
    for kernels in ("jit", "aot"):
        csv = tmp_path / f"{kernels}.csv"
        cmd = [sys.executable, "-m", "estimator", "replay", logs[0], "--out", str(csv),
               "--no-progress"]
        env = _env(ESTIMATOR_KERNELS=kernels, ESTIMATOR_AOT_DIR=str(build_dir))
        if kernels == "aot":
            r = _under_mdwe(cmd, capture_output=True, text=True, timeout=600, env=env)
        else:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
        assert r.returncode == 0, r.stderr
        assert "steady cycles run in one compiled loop: " in r.stdout, r.stdout   # both
        outs[kernels] = csv.read_bytes()
    assert len(outs["aot"].splitlines()) > 500
    assert outs["aot"] == outs["jit"]


def _stale_copy(build_dir: Path, tmp_path: Path, source: str) -> Path:
    """A copy of the build whose index says ``source`` had other contents when it was built
    (as after an edit of that file)."""
    out = tmp_path / "stale"
    shutil.copytree(build_dir, out, ignore=shutil.ignore_patterns("*.py", "__pycache__"))
    idx = json.loads((out / "kernels.json").read_text())
    assert source in idx["sources"]
    idx["sources"][source] = "0" * 64
    (out / "kernels.json").write_text(json.dumps(idx))
    return out


def test_a_stale_build_is_named_and_not_used(build_dir, tmp_path):
    stale = _stale_copy(build_dir, tmp_path, "estimator/observers/roll.py")
    reason = index.stale_reason(stale, index.read(stale))
    assert reason == "estimator/observers/roll.py changed since it was built"
    cmd = [sys.executable, "-m", "estimator", "check-config"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                       env=_env(ESTIMATOR_KERNELS="aot", ESTIMATOR_AOT_DIR=str(stale)))
    assert r.returncode == 2
    assert "ESTIMATOR_KERNELS=aot" in r.stderr and reason in r.stderr
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                       env=_env(ESTIMATOR_KERNELS="auto", ESTIMATOR_AOT_DIR=str(stale)))
    assert r.returncode == 0, r.stderr
    assert "WARNING estimator.aot: kernels: JIT (numba)" in r.stderr and reason in r.stderr


def test_an_absent_build_falls_back_to_the_jit_under_auto(tmp_path):
    r = subprocess.run([sys.executable, "-m", "estimator", "check-config"],
                       capture_output=True, text=True, timeout=300,
                       env=_env(ESTIMATOR_KERNELS="auto", ESTIMATOR_AOT_DIR=str(tmp_path)))
    assert r.returncode == 0, r.stderr
    assert "INFO estimator.aot: kernels: JIT (numba), as ESTIMATOR_KERNELS=auto and no AOT " \
           "build" in r.stderr


def test_an_unknown_kernels_mode_is_a_start_error():
    r = subprocess.run([sys.executable, "-m", "estimator", "check-config"],
                       capture_output=True, text=True, timeout=300,
                       env=_env(ESTIMATOR_KERNELS="fast"))
    assert r.returncode == 2
    assert "ESTIMATOR_KERNELS: 'fast' is not one of jit, auto, aot" in r.stderr


def test_a_signature_the_build_lacks_is_a_start_error_naming_the_fix(build_dir):
    """An AOT kernel called with argument types the trace never saw (a service config whose
    DBC layouts the build was not given): a ConfigError, exit code 2 at start, naming the
    build's index, the kernel, the types and the command that fixes it."""
    from estimator.errors import ConfigError
    from estimator.observers import roll

    build = runtime.load(build_dir)
    k = build.kernel(roll._step.py_func)
    assert k.entries, "the roll observer's kernel is in the build"
    with pytest.raises(ConfigError) as err:
        k(np.zeros((2, 1), np.float32))
    assert err.value.file == str(build_dir / "kernels.json")
    assert err.value.key == "estimator.observers.roll:_step"
    assert "no entry point for these argument types (array(<f4, 2d, C))" in err.value.problem
    assert "python -m estimator.aot.build --config SERVICE_YAML" in err.value.problem


def test_a_new_kernel_is_in_the_trace_without_a_list():
    # what the build compiles is what jit.trace sees called from Python, by decorator alone
    from estimator import jit

    @jit.kernel
    def twice(x, out):
        for k in range(x.shape[0]):
            out[k] = 2.0 * x[k]

    x, out = np.arange(3.0), np.zeros(3)
    calls = jit.trace(lambda: (twice(x, out), jit.bind(twice, x[::2], out[:2])()))
    assert [(d is twice, key) for d, key, _ in calls] == [
        (True, "array(<f8, 1d, C); array(<f8, 1d, C)"),
        (True, "array(<f8, 1d, A); array(<f8, 1d, C)")]
    assert [str(t) for t in calls[1][2]] == ["array(float64, 1d, A)", "array(float64, 1d, C)"]
    assert out.tolist() == [0.0, 4.0, 4.0]
    assert twice in jit.KERNELS


# A config the build traced runs under MDWE; its service's frames are decoded and stepped.
PLAY_CONFIG = """
import sys
import can
from estimator.aot import runtime
runtime.choose()
from estimator.service.loop import Service
from estimator.service_config import load_service_config
svc = Service(load_service_config(sys.argv[1]), None)
svc.play_all(can.LogReader(sys.argv[2]))
print(svc.cycles, svc.dec.stats.accepted, svc.dec.stats.rejected, "numba" in sys.modules)
"""


def test_a_config_given_to_the_build_runs_on_it(build_dir, fd_yaml, logs):
    r = _under_mdwe([sys.executable, "-c", PLAY_CONFIG, str(fd_yaml), logs[1]],
                    capture_output=True, text=True, timeout=600,
                    env=_env(ESTIMATOR_KERNELS="aot", ESTIMATOR_AOT_DIR=str(build_dir)))
    assert r.returncode == 0, r.stderr
    cycles, accepted, rejected, numba = r.stdout.split()
    assert int(cycles) > 900 and int(accepted) > 9000 and int(rejected) == 0
    assert numba == "False"
