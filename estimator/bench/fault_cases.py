"""The cases of the fault matrix (:mod:`estimator.bench.faults`), by group: broken config
files (``CONFIG_CASES``), broken logs and frame streams (``REPLAY_CASES``), and signals to the
daemon (``LIFECYCLE_CASES``).  A case is ``case(ctx, outcome)``: it breaks one thing, runs the
real parts on it and fills in the :class:`~estimator.bench.fault_context.Outcome`."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

from estimator.bench.fault_context import ROOT, FaultContext, Outcome, cli_output, shifted

# ---------------------------------------------------------------------------- config cases

def _config_case(edit: Callable[[Path], str], expect: str, file_name: str = "service.yaml"):
    """``edit(config_dir) -> the file the error must name``; check-config must exit 2 with a
    short ``FILE: ... PROBLEM`` line that contains ``expect``."""

    def case(ctx: FaultContext, o: Outcome) -> None:
        base = ctx.dir() / "config"
        named = edit(base)
        rc, text = cli_output("check-config", str(base / "service.yaml"))
        line = next((ln for ln in text.splitlines() if ln.startswith("ERROR")), "")
        o.traceback = "Traceback" in text
        o.handled = rc == 2 and expect in line and named in line and len(line) < 400
        o.detail = line[:200] or f"exit {rc}"

    return case


def _replace(name: str, old: bytes, new: bytes):
    def edit(base: Path) -> str:
        p = base / name
        raw = p.read_bytes()
        assert old in raw, (name, old)
        p.write_bytes(raw.replace(old, new, 1))
        return str(p)

    return edit


def _alias_bomb(base: Path) -> str:
    p = base / "service.yaml"
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, 9)]
    p.write_text("\n".join(lines) + "\n" + p.read_text().replace("rate_hz: 100", "rate_hz: *a8"))
    return str(p)


def _too_large(base: Path) -> str:
    p = base / "observer.yaml"
    p.write_text(p.read_text() + "#" * (2 << 20) + "\n")
    return str(p)


CONFIG_CASES = {
    "service.yaml not UTF-8": _config_case(_replace("service.yaml", b"rate_hz", b"rate_hz\xff"),
                                           "not UTF-8 text"),
    "vehicle.yaml not UTF-8": _config_case(_replace("vehicle.yaml", b"mass", b"m\xe9ss"),
                                           "not UTF-8 text"),
    "observer.yaml not UTF-8": _config_case(
        _replace("observer.yaml", b"\n", b"\n# \xc3\x28\n"), "not UTF-8 text"),
    "alias bomb under rate_hz": _config_case(_alias_bomb, "aliases expand to more than"),
    "duplicate key (timeout twice)": _config_case(
        _replace("service.yaml", b"timeout: 0.05}", b"timeout: 0.05, timeout: 30}"),
        "'timeout' given twice"),
    "vehicle: /dev/zero": _config_case(
        lambda b: (_replace("service.yaml", b"vehicle: vehicle.yaml", b"vehicle: /dev/zero")(b),
                   "/dev/zero")[1], "not a regular file"),
    "observer.yaml of 2 MiB": _config_case(_too_large, "file too large"),
    "unknown DBC signal (earlier tests)": _config_case(
        _replace("service.yaml", b"signal: AccelX,", b"signal: AccelXX,"), "AccelXX"),
    "unknown unit (earlier tests)": _config_case(
        _replace("service.yaml", b"unit: m/s^2", b"unit: furlong"), "furlong"),
}


# ---------------------------------------------------------------------------- replay cases

def _replay(ctx: FaultContext, log: Path, *extra: str) -> tuple[int, str, dict | None]:
    from estimator.service.estimates import read_csv

    out = log.with_suffix(".csv")
    if out.exists():
        out.unlink()
    rc, text = cli_output("replay", str(log), "--out", str(out), "--no-progress", *extra)
    return rc, text, read_csv(out) if out.exists() and out.stat().st_size else None


def _bad_line(kind: bytes):
    def case(ctx: FaultContext, o: Outcome) -> None:
        log = ctx.log("run.log", ctx.frames)
        lines = log.read_bytes().split(b"\n")
        lines[len(lines) // 2] = kind
        log.write_bytes(b"\n".join(lines))
        rc, text, est = _replay(ctx, log)
        rows = 0 if est is None else len(est["t"])
        o.traceback = "Traceback" in text
        o.data_lost = rows < ctx.plain_rows() or rc == 0    # exit 0 would hide the lost line
        o.handled = rc == 3 and "1 bad lines skipped" in text
        o.flags_wrong = est is not None and not bool(est["valid_vx"][-1])
        o.detail = f"exit {rc}, {rows} of {ctx.plain_rows()} rows"

    return case


def _jump(ctx: FaultContext, o: Outcome) -> None:
    frames = list(ctx.frames)
    k = len(frames) // 3
    frames[k] = shifted([frames[k]], 1e6)[0]
    rc, text, est = _replay(ctx, ctx.log("jump.log", frames))
    rows = 0 if est is None else len(est["t"])
    o.traceback = "Traceback" in text
    o.data_lost = rows < ctx.plain_rows() - 3
    o.handled = rc == 0 and "in 3 segments" in text
    o.flags_wrong = est is None or not bool(est["valid_vx"][-1])
    o.detail = f"exit {rc}, {rows} rows (plain {ctx.plain_rows()})"


def _concatenated(ctx: FaultContext, o: Outcome) -> None:
    rc, text, est = _replay(ctx, ctx.log("two.log", list(ctx.frames) * 2))
    rows = 0 if est is None else len(est["t"])
    o.traceback = "Traceback" in text
    o.data_lost = rows != 2 * ctx.plain_rows()
    o.handled = rc == 0 and "in 2 segments" in text
    if est is not None and rows == 2 * ctx.plain_rows():
        n = ctx.plain_rows()
        o.flags_wrong = not (est["valid_vx"][n - 1] and est["valid_vx"][-1]
                             and not est["valid_vx"][n])     # warm-up again after the restart
    o.detail = f"exit {rc}, {rows} rows of 2 x {ctx.plain_rows()}"


def _earlier(ctx: FaultContext, o: Outcome) -> None:
    from estimator.service.loop import Service

    frames = [shifted([f], -0.3)[0] if i % 20 == 7 and f.timestamp > 1.0 else f
              for i, f in enumerate(ctx.frames)]
    svc = Service(ctx.config, None)
    stale = []
    svc.on_cycle.append(lambda now: stale.append(svc.dec.stale_mask))
    svc.play_all(frames)
    bad = sum(1 for m in stale[110:] if m)
    o.handled = svc.segments == 1
    o.flags_wrong = bad > 0
    o.detail = f"{bad} cycles with an input falsely stale"


def _truncated_blf(ctx: FaultContext, o: Outcome) -> None:
    log = ctx.log("run.blf", ctx.frames)
    raw = log.read_bytes()
    log.write_bytes(raw[:len(raw) // 2])
    rc, text, est = _replay(ctx, log)
    o.traceback = "Traceback" in text
    o.handled = rc == 3 and f"truncated: {len(raw) // 2} of {len(raw)} bytes" in text
    o.data_lost = rc == 0
    o.detail = next((ln for ln in text.splitlines() if "truncated" in ln), f"exit {rc}")[:200]


def _file_case(name: str, content: bytes, expect: str):
    def case(ctx: FaultContext, o: Outcome) -> None:
        log = ctx.dir() / name
        log.write_bytes(content)
        rc, text, _ = _replay(ctx, log)
        o.traceback = "Traceback" in text
        o.handled = rc == 2 and expect in text and str(log) in text
        o.data_lost = rc == 0
        o.detail = f"exit {rc}"

    return case


def _stale_gyro(ctx: FaultContext, o: Outcome) -> None:
    """Earlier fault tests: the gyro message drops out for 1 s; yaw rate flagged, recovers."""
    import cantools

    from estimator.service.estimates import EstimateRecorder
    from estimator.service.loop import Service

    db = cantools.database.load_file(str(ROOT / "dbc" / "vehicle.dbc"))
    rates = db.get_message_by_name("IMU_RATES").frame_id
    frames = [f for f in ctx.frames if not (f.arbitration_id == rates
                                            and 2.0 <= f.timestamp < 3.0)]
    svc = Service(ctx.config, None)
    rec = EstimateRecorder(svc.est)
    svc.on_cycle.append(rec)
    svc.play_all(frames)
    a = rec.arrays()
    t, ok = a["t"], a["valid_yaw_rate"]
    during = (t > 2.1) & (t < 3.0)
    after = (t > 4.0)
    o.handled = svc.stale_events >= 1 and svc.step_errors == 0
    o.flags_wrong = bool(ok[during].any()) or not bool(ok[after].all())
    o.detail = f"valid_yaw_rate during the dropout {int(ok[during].sum())} cycles"


def _hostile_frames(ctx: FaultContext, o: Outcome) -> None:
    """Earlier fault tests: 20,000 random frames on mapped and unmapped IDs."""
    import random

    import can

    from estimator.service.loop import Service

    rnd = random.Random(0)
    ids = sorted({f.arbitration_id for f in ctx.frames})
    frames, t = [], 0.0
    for _ in range(20000):
        t += rnd.choice((0.0, 0.0001, 0.003, 0.011))
        n = rnd.randrange(9)
        fid = rnd.choice(ids) if rnd.random() < 0.7 else rnd.randrange(0x800)
        frames.append(can.Message(timestamp=t, arbitration_id=fid, is_extended_id=False,
                                  data=bytes(rnd.randrange(256) for _ in range(n)), check=False))
    svc = Service(ctx.config, None)
    svc.play_all(frames)
    s = svc.dec.stats
    o.handled = svc.step_errors == 0 and s.frames == s.unmapped + s.accepted + s.rejected
    o.data_lost = s.frames != len(frames)
    o.flags_wrong = any(bool(getattr(svc.est.valid, k)[0]) and not math.isfinite(
        float(getattr(svc.est.outputs, k)[0])) for k in ("vx", "vy", "roll", "yaw_rate"))
    o.detail = f"{s.rejected} rejected, {s.unmapped} unmapped, {s.accepted} accepted"


REPLAY_CASES = {
    "log line truncated": _bad_line(b"(12.5) vcan0 1A"),
    "log line not UTF-8": _bad_line(b"(12.5) vcan0 1A0#0011\xff\xfe"),
    "frame stamped +1e6 s": _jump,
    "two logs concatenated (clock restarts)": _concatenated,
    "frames stamped 0.3 s early": _earlier,
    "truncated .blf": _truncated_blf,
    "garbage .blf": _file_case("junk.blf", bytes(range(256)) * 40, "not a log python-can reads"),
    "empty .log": _file_case("empty.log", b"", "no frames in the log"),
    "gyro drops out for 1 s (earlier tests)": _stale_gyro,
    "20,000 random frames (earlier tests)": _hostile_frames,
}


# ---------------------------------------------------------------------------- lifecycle cases

class _Daemon:
    def __init__(self, config: Path, env: dict | None = None) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "estimator", "run", "--config", str(config), "--interface",
             "virtual", "--channel", f"faults-{os.getpid()}"],
            env=dict(os.environ, **(env or {})), stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self.reader = threading.Thread(target=lambda: self.lines.extend(
            ln.rstrip("\n") for ln in self.proc.stderr), daemon=True)
        self.reader.start()

    def wait_line(self, part: str, timeout: float = 300.0) -> bool:
        until = time.monotonic() + timeout
        while time.monotonic() < until and self.proc.poll() is None:
            if any(part in ln for ln in list(self.lines)):
                return True
            time.sleep(0.02)
        self.reader.join(2.0)
        return any(part in ln for ln in self.lines)

    def finish(self, timeout: float = 30.0) -> tuple[int | None, str]:
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = None
            self.proc.wait()
        self.reader.join(2.0)
        return rc, "\n".join(self.lines)


def _sigterm_while_building(ctx: FaultContext, o: Outcome) -> None:
    cache = ctx.dir() / "numba-cache"
    cache.mkdir()
    d = _Daemon(ctx.config_src / "service.yaml", {"NUMBA_CACHE_DIR": str(cache)})
    d.wait_line("estimator.run: config ")
    time.sleep(0.5)
    t0 = time.monotonic()
    d.proc.send_signal(signal.SIGTERM)
    rc, text = d.finish(30.0)
    took = time.monotonic() - t0
    o.traceback = "Traceback" in text
    o.handled = rc == 0 and "stopped while starting" in text
    o.detail = f"exit {rc} {took:.2f} s after SIGTERM (empty compile cache)"


def _stop_signal(signum: int):
    """A running daemon (READY, cycling) gets ``signum``: exit 0, and the seconds from the
    signal to the exit (the figure tests do not time; systemd waits TimeoutStopSec=)."""

    def case(ctx: FaultContext, o: Outcome) -> None:
        d = _Daemon(ctx.config_src / "service.yaml")
        running = d.wait_line("running at ")
        time.sleep(0.3)
        t0 = time.monotonic()
        d.proc.send_signal(signum)
        rc, text = d.finish(30.0)
        took = time.monotonic() - t0
        name = signal.Signals(signum).name
        o.traceback = "Traceback" in text
        o.handled = running and rc == 0 and f"{name}: stopping" in text
        o.detail = f"exit {rc} {took:.3f} s after {name} while running"

    return case


def _sighup(ctx: FaultContext, o: Outcome) -> None:
    base = ctx.dir() / "config"
    config = base / "service.yaml"
    good = config.read_text()
    d = _Daemon(config)
    running = d.wait_line("running at ")
    config.write_text(good.replace("signal: AccelX,", "signal: AccelXX,", 1))
    d.proc.send_signal(signal.SIGHUP)
    kept = d.wait_line("SIGHUP: the new config is not used", 30.0) and d.proc.poll() is None
    config.write_text(good)
    d.proc.send_signal(signal.SIGHUP)
    rc, text = d.finish(30.0)
    o.traceback = "Traceback" in text
    o.handled = running and kept and rc == 75 and "AccelXX" in text
    o.detail = f"bad config kept the old one: {kept}; good config: exit {rc}"


LIFECYCLE_CASES = {
    "SIGTERM while compiling on first start": _sigterm_while_building,
    "SIGTERM while running": _stop_signal(signal.SIGTERM),
    "SIGINT while running": _stop_signal(signal.SIGINT),
    "SIGHUP with a bad, then a good config": _sighup,
}
