"""`estimator run` as a real process: bad configs exit 2; across processes over udp_multicast
with sd_notify on a real unix datagram socket; SIGTERM and SIGINT end it with code 0 (how
soon is a benchmark figure: ``estimator bench faults`` times both on a running daemon).

The udp_multicast bus (python-can) sends to an IPv4 multicast group; for the datagrams to
stay on this machine the group must route over loopback.  The fixture adds
``ip route add 224.0.0.0/4 dev lo`` when no such route exists (that needs root or
CAP_NET_ADMIN) and skips, saying why, only when it cannot.
"""

import math
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from estimator.cli import main

ROOT = Path(__file__).resolve().parents[1]
SERVICE_YAML = ROOT / "config" / "service.yaml"
ESTIMATOR_DBC = ROOT / "dbc" / "estimator.dbc"


def _drop_observer(d):
    del d["observer"]


def _unknown_signal(d):
    d["inputs"]["signals"]["ax"]["signal"] = "AccelXX"


def _bad_unit(d):
    d["inputs"]["signals"]["ax"]["unit"] = "furlong"


def _broken_dbc(d, tmp_path):
    bad = tmp_path / "broken.dbc"
    bad.write_text('VERSION ""\n\nBO_ oops BROKEN: 8 X\n')      # a syntax error
    d["inputs"]["dbc"][0]["path"] = str(bad)


@pytest.mark.parametrize("edit, file_part, key_part, problem_part", [
    (_drop_observer, "service.yaml", "observer", "missing"),
    (_unknown_signal, "service.yaml", "inputs.signals.ax", "AccelXX"),
    (_bad_unit, "service.yaml", "inputs.signals.ax.unit", "furlong"),
    ("dbc", "broken.dbc", "", "does not load"),
])
def test_bad_config_exits_2_naming_file_key_and_problem(tmp_path, caplog, edit, file_part,
                                                        key_part, problem_part, service_yaml):
    if edit == "dbc":
        path = service_yaml(lambda d: _broken_dbc(d, tmp_path))
    else:
        path = service_yaml(edit)
    rc = main(["run", "--config", str(path), "--interface", "virtual", "--channel", "x"])
    assert rc == 2
    line = [r.getMessage() for r in caplog.records if r.levelname == "ERROR"][-1]
    assert file_part in line and key_part in line and problem_part in line, line


def test_unknown_interface_exits_2(tmp_path, caplog, service_yaml):
    rc = main(["run", "--config", str(service_yaml()), "--interface", "nosuchbus"])
    assert rc == 2
    assert "bus.interface" in caplog.text and "nosuchbus" in caplog.text


def test_bad_config_exit_code_of_the_real_process(tmp_path, service_yaml):
    path = service_yaml(_unknown_signal)
    out = subprocess.run([sys.executable, "-m", "estimator", "run", "--config", str(path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "inputs.signals.ax" in out.stderr and "AccelXX" in out.stderr


# ------------------------------------------------------------------ across processes


def _routes_multicast_over_lo(group: str) -> bool:
    out = subprocess.run(["ip", "route", "get", group], capture_output=True, text=True)
    return out.returncode == 0 and " dev lo " in out.stdout + " "


@pytest.fixture(scope="module")
def multicast_group():
    if shutil.which("ip") is None:
        pytest.skip("iproute2 ('ip') is not installed: cannot check the multicast route")
    group = f"239.74.163.{random.randint(20, 250)}"
    if not _routes_multicast_over_lo(group):
        add = subprocess.run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"],
                             capture_output=True, text=True)
        if not _routes_multicast_over_lo(group):
            pytest.skip("IPv4 multicast does not route over loopback and "
                        f"'ip route add 224.0.0.0/4 dev lo' failed: {add.stderr.strip()}")
    return group


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        return s.getsockname()[1]


LISTEN_BUFFER = 4 << 20
"""bytes asked for the listener's receive buffer: the default (rmem_default, about 200 of
this bus's datagrams, 0.1 s) overflows when a busy machine leaves the listener unscheduled for
longer, and a datagram it drops looks like a cycle the daemon skipped."""


def _widen_receive_buffer(bus) -> None:
    """The udp_multicast ``bus``'s socket buffer raised to LISTEN_BUFFER (SO_RCVBUFFORCE where
    the process may, else SO_RCVBUF, which the kernel caps at net.core.rmem_max)."""
    sock = bus._multicast._socket           # python-can's socket: no public handle to it
    for option in (getattr(socket, "SO_RCVBUFFORCE", None), socket.SO_RCVBUF):
        if option is None:
            continue
        try:
            sock.setsockopt(socket.SOL_SOCKET, option, LISTEN_BUFFER)
            return
        except PermissionError:
            continue


def test_daemon_across_processes_over_udp_multicast(tmp_path, multicast_group, notify_socket,
                                                    weave, service_yaml):
    """Its own group and port: a Linux socket bound to a port hears every group any socket on
    the host joined (IP_MULTICAST_ALL), so two runs of this test on python-can's default port
    would hear each other's daemon."""
    sim = weave
    port = _free_udp_port()
    config = service_yaml(lambda d: d.setdefault("bus", {}).update(port=port))
    log = tmp_path / "vehicle.log"
    with can.Logger(str(log)) as writer:
        for f in sim.frames:
            writer(f)
    path = notify_socket.path
    env = dict(os.environ, NOTIFY_SOCKET=path, WATCHDOG_USEC="400000",
               CAN_INTERFACE="virtual")          # the flags below must win over this
    env.pop("WATCHDOG_PID", None)
    daemon = subprocess.Popen(
        [sys.executable, "-m", "estimator", "run", "--config", str(config),
         "--interface", "udp_multicast", "--channel", multicast_group],
        env=env, stderr=subprocess.PIPE, text=True)
    listen = None
    player = None
    try:
        # 120 s only bounds a daemon that never starts (a loaded machine starts it slowly)
        first = notify_socket.until("READY=1", 120.0)
        assert first and "READY=1" in first[-1], (first, daemon.poll())
        db = cantools.database.load_file(str(ESTIMATOR_DBC))
        ids = {m.frame_id for m in db.messages}
        # from here the listener only receives (this bus carries 1900 frames/s; its buffer,
        # widened, holds about 2 s of them): decoding waits until the drive has been played
        listen = can.Bus(interface="udp_multicast", channel=multicast_group, port=port)
        _widen_receive_buffer(listen)
        player = subprocess.Popen([sys.executable, "-m", "can.player", "-i", "udp_multicast",
                                   "-c", multicast_group, f"--bus-kwargs=port={port}",
                                   str(log)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        heard = []
        t_end = time.monotonic() + 30.0
        notes = []
        while player.poll() is None and time.monotonic() < t_end:
            notes += notify_socket.drain()
            msg = listen.recv(0.1)
            while msg is not None:
                heard.append(msg)
                msg = listen.recv(0.0)
        assert player.returncode == 0, player.stderr.read()
        daemon.send_signal(signal.SIGTERM)
        rc = daemon.wait(30.0)                       # stops at all (not how fast)
        notes += notify_socket.until("STOPPING=1", 0.5)
    finally:
        for p in (player, daemon):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
        if listen is not None:
            listen.shutdown()
    rows = [(m.timestamp, m.arbitration_id,
             db.decode_message(m.arbitration_id, m.data, decode_choices=False))
            for m in heard if m.arbitration_id in ids]
    stderr = daemon.stderr.read()
    assert rc == 0, stderr
    joined = "\n".join(first + notes)
    assert "WATCHDOG=1" in joined and "STATUS=" in joined and "STOPPING=1" in joined
    assert "bus up" in joined
    # plain log lines with levels on stderr
    assert any(ln.startswith("INFO estimator") for ln in stderr.splitlines())
    # the outputs decoded by cantools from our DBC alone, counted on the daemon's own cycles
    # (a loaded machine runs fewer; each must still be whole and in order)
    by_name = {m.frame_id: m.name for m in db.messages}
    vel = [v for _, fid, v in rows if by_name[fid] == "EST_VELOCITY"]
    assert len(vel) > 50, stderr                    # enough cycles to judge them by
    steps = np.diff([v["VEL_Counter"] for v in vel]) % 16
    assert np.all(steps == 1), steps                # one frame per cycle, none lost
    # validity follows the inputs (v_x needs them all): never valid in a cycle whose EST_DIAG
    # shows an input stale, and valid in some (how many depends on how late a loaded
    # machine delivers the frames, and each restart's warm-up)
    cycles, status = [], None
    for _, fid, v in rows:
        if by_name[fid] == "EST_STATUS":
            status = v
        elif by_name[fid] == "EST_DIAG" and status is not None:
            if v["DIAG_Counter"] == status["STS_Counter"]:
                cycles.append((status["Valid_Vx"], any(v[k] for k in v if k.startswith("Stale_"))))
            status = None
    assert len(cycles) >= len(vel) - 2                  # every cycle's pair was heard
    assert not any(valid and stale for valid, stale in cycles)
    assert any(valid for valid, _ in cycles)
    # the estimates follow the truth
    vx = np.array([v["Vx"] for v in vel if v["Vx"] > -300])
    truth_vx = sim.truth["vx"]
    assert abs(np.median(vx) - np.median(truth_vx)) < 4.0
    yaw = np.array([v["YawRate"] for v in vel])
    peak = np.max(np.abs(sim.truth["yaw_rate"]))
    assert math.isclose(np.max(np.abs(yaw)), peak, rel_tol=0.3)


def test_a_bus_python_can_cannot_provide_exits_2(tmp_path, caplog, monkeypatch, service_yaml):
    # python-can's udp_multicast without its optional msgpack: no retry can fix that
    import can.interfaces.udp_multicast.utils as udp_utils

    monkeypatch.setattr(udp_utils, "msgpack", None)
    rc = main(["run", "--config", str(service_yaml()), "--interface", "udp_multicast",
               "--channel", "239.74.163.3"])
    assert rc == 2
    assert "bus" in caplog.text and "msgpack not installed" in caplog.text


def test_sigint_stops_the_daemon_cleanly(tmp_path, notify_socket, service_yaml):
    path = notify_socket.path
    env = dict(os.environ, NOTIFY_SOCKET=path)
    env.pop("WATCHDOG_USEC", None)
    daemon = subprocess.Popen([sys.executable, "-m", "estimator", "run", "--config",
                               str(service_yaml()), "--interface", "virtual",
                               "--channel", "sigint-test"],
                              env=env, stderr=subprocess.PIPE, text=True)
    try:
        ready = notify_socket.until("READY=1", 120.0)
        assert ready and "READY=1" in ready[-1], daemon.poll()
        daemon.send_signal(signal.SIGINT)
        rc = daemon.wait(30.0)                       # stops at all (not how fast)
    finally:
        if daemon.poll() is None:
            daemon.kill()
            daemon.wait()
    err = daemon.stderr.read()
    assert rc == 0, (rc, err)
    assert "SIGINT: stopping" in err and "Traceback" not in err


def test_fd_outputs_on_a_classic_bus_is_a_config_error(tmp_path, caplog, service_yaml):
    def fd_out(d):
        d["outputs"]["fd"] = True
        d["bus"]["fd"] = False

    rc = main(["run", "--config", str(service_yaml(fd_out)), "--interface", "virtual",
               "--channel", "fd-check"])
    assert rc == 2 and "bus.fd" in caplog.text


def test_the_daemon_does_not_import_what_it_never_uses():
    """python-can imports asammdf (and with it pandas) at ``import can`` where it is installed,
    for MF4 logs the daemon never reads; ``estimator run`` goes without it (cli.run)."""
    code = ("import sys; from estimator.cli import main; "
            "rc = main(['run', '--config', '/nonexistent/service.yaml']); "
            "print(rc, 'asammdf' in sys.modules and sys.modules['asammdf'] is not None, "
            "'pandas' in sys.modules, 'can' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.stdout.split() == ["2", "False", "False", "True"], (out.stdout, out.stderr)
    assert "/nonexistent/service.yaml" in out.stderr
