"""python-can on real SocketCAN (run inside the HIL guest by scenario_smoke.sh).

One interpreter for every check (``import can`` costs ~5 s in the VM).  The peers are can-utils
and the kernel: kernel receive filters (proved in /proc/net/can/rcvlist_fil, not by python-can's
software fallback), error frames, ENETDOWN on ``ip link set down`` and recovery after ``up``,
ENOBUFS from a one-frame transmit queue under a ``cangen`` flood, and CAN FD at mtu 72.  One
check imports the service's raw receive path (estimator/service/socketcan.py, the standard
library only) to compare it with python-can's on the same kernel traffic.

    python3 tests/hil/smoke_bus.py CHANNEL OUTDIR      exit 0 when every check passed
"""

from __future__ import annotations

import errno
import subprocess
import sys
import time
from pathlib import Path

import can

CHANNEL = sys.argv[1] if len(sys.argv) > 1 else "vcan0"
OUT = Path(sys.argv[2] if len(sys.argv) > 2 else ".")
results: list[tuple[str, bool, str]] = []


def check(name: str, ok: bool, detail: str = "") -> None:
    results.append((name, bool(ok), detail))
    print(f"smoke: {'ok  ' if ok else 'FAIL'} {name} {detail}", flush=True)


def sh(*cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, check=False)


def receivers() -> int:
    """Receive-list entries on CHANNEL (every bound, filtering socket has at least one)."""
    return sum(ln.split()[0] == CHANNEL for f in Path("/proc/net/can").glob("rcvlist_*")
               for ln in f.read_text().splitlines() if ln.split())


def start_candump(*args: str) -> subprocess.Popen:
    """candump with `args`, once its socket is in the kernel's receive lists (at most 10 s)."""
    before = receivers()
    proc = subprocess.Popen(["candump", *args], stdout=subprocess.PIPE, text=True)
    end = time.monotonic() + 10.0
    while receivers() <= before and time.monotonic() < end:
        time.sleep(0.05)
    return proc


def drain(bus: can.BusABC, timeout: float) -> list[can.Message]:
    """Every frame that arrives until `timeout` s pass without one."""
    got = []
    while (msg := bus.recv(timeout)) is not None:
        got.append(msg)
    return got


def filters_in_kernel(bus: can.BusABC) -> None:
    sh("cansend", CHANNEL, "123#11")
    sh("cansend", CHANNEL, "124#22")
    sh("cansend", CHANNEL, "1ABCDE23#33")          # extended ID with the same low bits
    sh("cansend", CHANNEL, "123#44")
    got = drain(bus, 1.0)
    ids = [(m.arbitration_id, m.is_extended_id, bytes(m.data)) for m in got]
    check("kernel filter passes only 0x123 (standard)",
          ids == [(0x123, False, b"\x11"), (0x123, False, b"\x44")], f"got {ids}")
    check("python-can filters are in the kernel", bus._is_filtered is True)  # noqa: SLF001
    table = Path("/proc/net/can/rcvlist_fil").read_text()
    rows = [ln.split() for ln in table.splitlines() if ln.strip().startswith(CHANNEL)]
    check("/proc/net/can/rcvlist_fil lists 123/800007ff",
          any(r[1] == "123" and r[2] == "800007ff" for r in rows), f"rows {rows}")


def error_frames(bus: can.BusABC) -> None:
    # CAN_ERR_FLAG | CAN_ERR_CRTL, data[1] = CAN_ERR_CRTL_RX_WARNING: what a controller reports.
    r = sh("cansend", CHANNEL, "20000004#0004000000000000")
    got = drain(bus, 1.0)
    errs = [m for m in got if m.is_error_frame]
    check("error frame from cansend reaches python-can past the id filter",
          r.returncode == 0 and len(errs) == 1 and errs[0].arbitration_id == 0x4,
          f"cansend rc {r.returncode} {r.stderr.strip()} got {[str(m) for m in got]}")


def send_seen_by_candump(bus: can.BusABC) -> None:
    dump = start_candump("-L", "-n", "2", f"{CHANNEL},321:7FF")
    bus.send(can.Message(arbitration_id=0x321, data=b"\x01\x02\x03", is_extended_id=False))
    bus.send(can.Message(arbitration_id=0x321, data=b"\x04", is_extended_id=False))
    try:
        out, _ = dump.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        dump.kill()
        out, _ = dump.communicate()
    lines = [ln.split()[-1] for ln in out.splitlines()]
    check("python-can send -> candump", lines == ["321#010203", "321#04"], f"got {lines}")


def link_down_up(bus: can.BusABC) -> None:
    sh("ip", "link", "set", CHANNEL, "down")
    code = None
    try:
        bus.recv(0.5)
    except can.CanOperationError as exc:
        code = exc.error_code
    check("recv reports the down interface once (sk_err ENETDOWN)", code == errno.ENETDOWN,
          f"errno {code}")
    code = None
    try:
        bus.send(can.Message(arbitration_id=0x123, data=b"\x00", is_extended_id=False))
    except can.CanOperationError as exc:
        code = exc.error_code
    check("send on a down interface raises ENETDOWN", code == errno.ENETDOWN, f"errno {code}")
    sh("ip", "link", "set", CHANNEL, "up")
    sh("cansend", CHANNEL, "123#55")
    got = drain(bus, 1.0)
    check("same socket receives again after up",
          [bytes(m.data) for m in got] == [b"\x55"], f"got {[str(m) for m in got]}")


def raw_reader_matches_python_can(bus: can.BusABC, raw_bus: can.BusABC) -> None:
    """The service's raw receive path (estimator/service/socketcan.py, stdlib only) on a second
    socket with the same kernel filter: the same frames, payloads, flags and kernel timestamps
    as python-can's recv; ENETDOWN raised when the interface goes down; reading again after up.
    """
    from estimator.service.socketcan import CAN_EFF_FLAG, CAN_ERR_FLAG, raw_reader

    reader = raw_reader(raw_bus)
    check("raw reader for python-can's SocketcanBus", reader is not None)
    if reader is None:
        return
    for frame in ("123#01", "1ABCDE23#02", "20000004#0004000000000000", "123#0102030405060708",
                  "124#03"):
        sh("cansend", CHANNEL, frame)
    time.sleep(0.2)
    theirs = [(m.arbitration_id, m.is_extended_id, m.is_error_frame, bytes(m.data),
               m.timestamp) for m in drain(bus, 0.5)]
    got: list[tuple] = []
    more = reader.drain(lambda i, d, t: got.append((i, d, t)), time.monotonic, time.monotonic()
                        + 1.0)
    mine = [(i & 0x1FFFFFFF if i & CAN_EFF_FLAG else i & 0x7FF, bool(i & CAN_EFF_FLAG),
             bool(i & CAN_ERR_FLAG), d, t) for i, d, t in got]
    check("raw reader == python-can recv on the same filtered socket traffic (ids, flags, data, "
          "kernel timestamps)", not more and mine == theirs and len(mine) == 3,
          f"raw {mine} python-can {theirs}")
    sh("ip", "link", "set", CHANNEL, "down")
    code = None
    try:
        reader.drain(lambda *_: None, time.monotonic, time.monotonic() + 1.0)
    except OSError as exc:
        code = exc.errno
    check("raw reader raises ENETDOWN on a down interface", code == errno.ENETDOWN,
          f"errno {code}")
    try:
        bus.recv(0.2)                     # python-can's socket has its own ENETDOWN pending
    except can.CanOperationError:
        pass
    sh("ip", "link", "set", CHANNEL, "up")
    sh("cansend", CHANNEL, "123#66")
    time.sleep(0.2)
    got.clear()
    reader.drain(lambda i, d, t: got.append((i, d)), time.monotonic, time.monotonic() + 1.0)
    check("raw reader reads again after up", got == [(0x123, b"\x66")], f"got {got}")
    drain(bus, 0.1)                       # the same frame on python-can's socket


def txqueue(mode: str) -> str:
    """tests/hil/txqueue.sh CHANNEL full|normal; returns its `tc -s qdisc` line."""
    r = sh(str(Path(__file__).with_name("txqueue.sh")), CHANNEL, mode)
    return (r.stdout + r.stderr).strip()


def enobufs(bus: can.BusABC) -> None:
    setup = txqueue("full")
    flood = [subprocess.Popen(["cangen", CHANNEL, "-g", "0", "-i", "-I", "7FF", "-L", "8"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for _ in range(2)]
    sent = 0
    errors: dict[int | None, int] = {}
    end = time.monotonic() + 4.0
    try:
        while time.monotonic() < end:
            try:
                bus.send(can.Message(arbitration_id=0x100, data=b"\x00" * 8,
                                     is_extended_id=False))
                sent += 1
            except can.CanOperationError as exc:
                errors[exc.error_code] = errors.get(exc.error_code, 0) + 1
    finally:
        for p in flood:
            p.terminate()
            p.wait()
    qdisc = sh("tc", "-s", "qdisc", "show", "dev", CHANNEL).stdout.strip().replace("\n", " ")
    nobufs = errors.pop(errno.ENOBUFS, 0)
    check("one-frame txqueue + cangen flood gives ENOBUFS, socket stays usable",
          nobufs > 0 and sent > 0 and not errors,
          f"sent {sent} ENOBUFS {nobufs} other errno {errors}; {qdisc or setup}")
    txqueue("normal")


def can_fd() -> None:
    sh("ip", "link", "set", CHANNEL, "down")
    r = sh("ip", "link", "set", CHANNEL, "mtu", "72")
    sh("ip", "link", "set", CHANNEL, "up")
    check("vcan accepts mtu 72", r.returncode == 0, r.stderr.strip())
    dump = start_candump("-L", "-n", "1", f"{CHANNEL},300:7F0")
    with can.Bus(interface="socketcan", channel=CHANNEL, fd=True,
                 can_filters=[{"can_id": 0x300, "can_mask": 0x7F0, "extended": False}]) as fd:
        fd.send(can.Message(arbitration_id=0x301, data=bytes(range(24)), is_fd=True,
                            bitrate_switch=True, is_extended_id=False))
        sh("cansend", CHANNEL, "302##1" + "AB" * 12)
        got = drain(fd, 1.0)
    try:
        out, _ = dump.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        dump.kill()
        out, _ = dump.communicate()
    frame = out.split()[-1] if out.split() else ""        # 301##<flags><data>
    flags = int(frame[5], 16) if frame.startswith("301##") else 0
    check("python-can FD frame (24 bytes, BRS) -> candump",
          flags & 0x1 and frame[6:] == bytes(range(24)).hex().upper(), out.strip())
    check("cansend FD frame -> python-can fd bus",
          [(m.arbitration_id, m.is_fd, len(m.data)) for m in got] == [(0x302, True, 12)],
          f"got {[str(m) for m in got]}")
    sh("ip", "link", "set", CHANNEL, "down")
    sh("ip", "link", "set", CHANNEL, "mtu", "16")
    sh("ip", "link", "set", CHANNEL, "up")


def main() -> int:
    t0 = time.monotonic()
    with can.Bus(interface="socketcan", channel=CHANNEL,
                 can_filters=[{"can_id": 0x123, "can_mask": 0x7FF, "extended": False}]) as bus:
        filters_in_kernel(bus)
        error_frames(bus)
        send_seen_by_candump(bus)
        link_down_up(bus)
        with can.Bus(interface="socketcan", channel=CHANNEL, can_filters=[
                {"can_id": 0x123, "can_mask": 0x7FF, "extended": False}]) as raw_bus:
            raw_reader_matches_python_can(bus, raw_bus)
        enobufs(bus)
    can_fd()
    failed = [n for n, ok, _ in results if not ok]
    print(f"smoke: python-can checks: {len(results) - len(failed)} ok, {len(failed)} failing "
          f"({time.monotonic() - t0:.1f} s)", flush=True)
    (OUT / "smoke_bus.txt").write_text(
        "".join(f"{'ok' if ok else 'FAIL'}\t{n}\t{d}\n" for n, ok, d in results))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
