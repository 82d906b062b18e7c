"""Checks of the HIL scenario's recordings (tests/hil/scenario_full.sh), run after the bus part.

    python3 tests/hil/verify.py check OUTDIR      exit 0 when every check passed

``check`` reads what the guest left in OUTDIR: the candump -l recordings (rec-classic/,
rec-fd/), events.txt (unix times of each step), the /proc/net/can/rcvlist_* snapshots, the
daemon logs and exit codes, and the simulator's drive.log and truth.csv.  The recorded output
frames are decoded with cantools from dbc/estimator.dbc (strict), their checksums and alive
counters checked with estimator.canbus.e2e, and the estimates compared with the truth with the
error bounds of tests/hil/bounds.py.  Each check prints "verify: ok|FAIL <what> <measured>".
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bounds  # noqa: E402  (tests/hil/bounds.py)

CAN_ERR_FLAG = 0x20000000
CLASSIC_OUT = range(0x300, 0x307)
FD_OUT = 0x30A
STATUS, DIAG = 0x305, 0x306
results: list[tuple[str, bool, str]] = []


def check(name: str, ok, detail: str = "") -> bool:
    results.append((name, bool(ok), detail))
    print(f"verify: {'ok  ' if ok else 'FAIL'} {name}: {detail}", flush=True)
    return bool(ok)


# -- candump -l files ------------------------------------------------------------------------

@dataclass(frozen=True)
class Frame:
    t: float              # s, kernel receive time (unix)
    can_id: int           # without flags
    extended: bool
    fd: bool
    error: bool
    data: bytes


_LINE = re.compile(r"\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]+)(##?)(\S*)")


def read_candump(path: Path) -> list[Frame]:
    """Frames of a candump -l / -L file (classic, FD `##<flags>`, RTR `#R`, error frames)."""
    frames = []
    for line in path.read_text().splitlines():
        m = _LINE.match(line.strip())
        if not m:
            continue
        t, _iface, ident, sep, rest = m.groups()
        raw_id = int(ident, 16)
        fd = sep == "##"
        if fd:
            rest = rest[1:]                     # the flags nibble
        data = b"" if rest.startswith("R") else bytes.fromhex(rest)
        error = len(ident) == 8 and bool(raw_id & CAN_ERR_FLAG)
        frames.append(Frame(float(t), raw_id & (0x1FFFFFFF if len(ident) == 8 else 0x7FF),
                            len(ident) == 8 and not error, fd, error, data))
    return frames


def read_events(path: Path) -> dict[str, list[float]]:
    events: dict[str, list[float]] = {}
    for line in path.read_text().splitlines():
        name, t = line.split()
        events.setdefault(name, []).append(float(t))
    return events


# -- decoding the outputs ----------------------------------------------------------------------

def decode_outputs(frames: list[Frame], ids) -> tuple[dict[int, list], dict[str, int]]:
    """{frame_id: [(t, {signal: value or NaN})]} for the output IDs, plus e2e/decoding counts."""
    import cantools

    from estimator.canbus.e2e import CHECKSUMS

    db = cantools.database.load_file(str(REPO / "dbc" / "estimator.dbc"), strict=True)
    crc = CHECKSUMS["crc8_j1850_id"]
    out: dict[int, list] = {i: [] for i in ids}
    counts = {"frames": 0, "checksum": 0, "decode": 0, "counter_jumps": 0}
    last_counter: dict[int, int] = {}
    for fr in frames:
        if fr.error or fr.extended or fr.can_id not in out:
            continue
        counts["frames"] += 1
        msg = db.get_message_by_frame_id(fr.can_id)
        if crc(fr.can_id, fr.data, 0) != fr.data[0]:
            counts["checksum"] += 1
            continue
        try:
            values = msg.decode(fr.data, decode_choices=False)
        except Exception:  # noqa: BLE001  (any decoding failure is counted)
            counts["decode"] += 1
            continue
        for sig in msg.signals:                # the most negative raw pattern: not a number
            if sig.minimum is not None and values[sig.name] < sig.minimum:
                values[sig.name] = math.nan
        counter = int(values[next(s.name for s in msg.signals if s.name.endswith("_Counter"))])
        prev = last_counter.get(fr.can_id)
        if prev is not None and counter != (prev + 1) % 16:
            counts["counter_jumps"] += 1
        last_counter[fr.can_id] = counter
        out[fr.can_id].append((fr.t, values))
    return out, counts


ESTIMATES = {  # output name -> (DBC signal names, Valid_ bit)
    "vx": (("Vx",), "Valid_Vx"), "vy": (("Vy",), "Valid_Vy"),
    "yaw_rate": (("YawRate",), "Valid_YawRate"), "beta": (("Beta",), "Valid_Beta"),
    "roll": (("Roll",), "Valid_Roll"), "grade": (("Grade",), "Valid_Grade"),
    "bank": (("Bank",), "Valid_Bank"),
    "fx": (("Fx_FL", "Fx_FR", "Fx_RL", "Fx_RR"), "Valid_Fx"),
    "fy": (("Fy_FL", "Fy_FR", "Fy_RL", "Fy_RR"), "Valid_Fy"),
}


def estimates_table(decoded: dict[int, list], fd: bool) -> dict[str, np.ndarray]:
    """Per status cycle: "t" and every estimate (NaN where its Valid_ bit is 0), SI units.

    Classic: the 0x300-0x304 frame of the same cycle is the latest one sent at or before the
    status frame (the encoder sends a cycle's frames together, status last but one)."""
    if fd:
        rows = decoded[FD_OUT]
        t = np.array([r[0] for r in rows])
        merged = [r[1] for r in rows]
    else:
        rows = decoded[STATUS]
        t = np.array([r[0] for r in rows])
        merged = []
        for ts, status in rows:
            vals = dict(status)
            for fid in range(0x300, 0x305):
                times = [r[0] for r in decoded[fid]]
                k = np.searchsorted(times, ts + 1e-4) - 1
                if k >= 0 and ts - times[k] < 5e-3:
                    vals.update(decoded[fid][k][1])
            merged.append(vals)
    table = {"t": t}
    for name, (signals, valid) in ESTIMATES.items():
        col = np.array([[v.get(s, math.nan) if v.get(valid) == 1 else math.nan for s in signals]
                        for v in merged], dtype=float).reshape(len(merged), len(signals))
        table[name] = col[:, 0] if len(signals) == 1 else col
    for name in ("CycleTime", "Overruns", "LateCycles", "SendErrors", "RejectedFrames"):
        table[name] = np.array([v.get(name, math.nan) for v in merged], dtype=float)
    def any_stale(values: dict) -> bool:
        return any(v == 1 for k, v in values.items() if k.startswith("Stale_"))

    if fd:
        table["stale"] = np.array([any_stale(v) for v in merged], dtype=bool)
    else:
        diag = decoded[DIAG]
        td = [r[0] for r in diag]
        at = np.searchsorted(td, t + 5e-3) - 1          # the EST_DIAG of the same cycle
        for name in ("LateCycles", "SendErrors", "RejectedFrames"):
            table[name] = np.array([diag[k][1][name] if k >= 0 else math.nan for k in at],
                                   dtype=float)
        table["stale"] = np.array([k >= 0 and any_stale(diag[k][1]) for k in at], dtype=bool)
    return table


# -- the checks ----------------------------------------------------------------------------------

def info(name: str, detail: str) -> None:
    """A measured figure that is printed, not judged (see tests/hil/bounds.py)."""
    print(f"verify: info {name}: {detail}", flush=True)


def errors_vs_truth(est: dict[str, np.ndarray], truth: dict[str, np.ndarray],
                    t_sim: np.ndarray, name: str) -> tuple[float, int, int]:
    """RMS error of the valid estimates of `name` after SETTLE_S; valid and compared cycles."""
    keep = t_sim >= bounds.SETTLE_S
    e = est[name].reshape(len(t_sim), -1)[keep]
    true = truth[name].reshape(len(truth["t"]), -1)            # (samples, 1 or 4 wheels)
    ref = np.stack([np.interp(t_sim[keep], truth["t"], true[:, i])
                    for i in range(true.shape[1])], axis=1)
    valid = np.isfinite(e).all(axis=1)
    err = (e - ref)[valid]
    rms = float(np.sqrt(np.mean(err ** 2))) if err.size else math.nan
    return rms, int(valid.sum()), int(keep.sum())


def accuracy(label: str, est, truth, t_sim, realtime: bool) -> None:
    """The virtual-bus test's RMS bounds, on the estimates flagged valid; in real time also
    every cycle after SETTLE_S valid (as that test).  In the VM judged only when the daemon's
    inputs were fresh (bounds.MAX_STALE_SHARE_VM)."""
    keep = t_sim >= bounds.SETTLE_S
    stale = float(np.mean(est["stale"][keep])) if keep.any() else 1.0
    judged = realtime or stale <= bounds.MAX_STALE_SHARE_VM
    if realtime:
        for name in bounds.VALID_AFTER_SETTLE:
            ok = np.isfinite(est[name].reshape(len(t_sim), -1)[keep]).all(axis=1)
            check(f"{label}: {name} flagged valid in every cycle after {bounds.SETTLE_S:g} s",
                  ok.size and ok.all(), f"{int(ok.sum())} of {ok.size} cycles")
    elif not judged:
        info(f"{label}: accuracy NOT JUDGED",
             f"{100 * stale:.1f} % of the cycles after {bounds.SETTLE_S:g} s had a stale input "
             f"(> {100 * bounds.MAX_STALE_SHARE_VM:g} %): the VM did not give the daemon the CPU "
             f"for 100 Hz; figures below for information")
    for name, bound in bounds.RMS_BOUNDS.items():
        rms, n_valid, n = errors_vs_truth(est, truth, t_sim, name)
        text = f"rms {rms:.4g} over {n_valid} valid of {n} cycles (bound {bound:g})"
        if judged:
            check(f"{label}: {name} error of the valid estimates", n_valid and rms <= bound, text)
        else:
            info(f"{label}: {name} error", text)
    for name in bounds.REPORTED:
        rms, n_valid, n = errors_vs_truth(est, truth, t_sim, name)
        info(f"{label}: {name} error", f"rms {rms:.4g} over {n_valid} valid of {n} cycles")


def unwrap_mod256(counts: np.ndarray) -> np.ndarray:
    """A total sent modulo 256, unwrapped (it grows by less than 256 between two frames)."""
    ok = np.isfinite(counts)
    out = np.full(counts.shape, math.nan)
    c = counts[ok]
    if c.size:
        out[ok] = c[0] + np.concatenate([[0], np.cumsum(np.diff(c) % 256)])
    return out


def rate_in(t: np.ndarray, a: float, b: float, rate_hz: float) -> float:
    """Output cycles seen in [a, b] as a share of the cycles due at rate_hz."""
    return float(((t >= a) & (t <= b)).sum()) / max(1.0, (b - a) * rate_hz)


def kernel_filters(outdir: Path, name: str, input_ids: set[int]) -> None:
    rows = []
    for kind in ("fil", "sff"):
        p = outdir / f"rcvlist_{kind}-{name}.txt"
        if p.exists():
            rows += [ln.split() for ln in p.read_text().splitlines()
                     if re.match(r"\s*v?can\d", ln)]
    ids = {int(r[1], 16) & 0x1FFFFFFF for r in rows}
    missing = sorted(hex(i) for i in input_ids - ids)
    all_file = outdir / f"rcvlist_all-{name}.txt"
    everything = [ln for ln in (all_file.read_text() if all_file.exists() else "").splitlines()
                  if re.match(r"\s*v?can\d", ln)]
    check(f"{name}: the daemon's receive filters are in the kernel",
          not missing and len(everything) == 1,
          f"{len(rows)} id filters in rcvlist_fil/sff covering the {len(input_ids)} input IDs"
          f"{' (missing ' + ', '.join(missing) + ')' if missing else ''}; rcvlist_all has "
          f"{len(everything)} socket(s) (1 = only the candump recorder)")


def mapped_ids(config) -> set[int]:
    """Frame IDs of the config's mapped input messages (what the decoder's filters pass)."""
    return {m.frame_id for m in config.inputs.messages.values()}


def run_check(outdir: Path) -> int:
    import os

    from estimator.service_config import load_service_config
    from sim.truth import read_truth

    config = load_service_config(REPO / (outdir / "config.txt").read_text().strip())
    rate_hz = float(config.rate_hz)
    period = 1.0 / rate_hz
    ev = read_events(outdir / "events.txt")
    in_vm = "in-vm" in ev
    realtime = os.environ.get("HIL_REALTIME", "0" if in_vm else "1") == "1"
    min_rate = bounds.MIN_RATE_SHARE if realtime else bounds.MIN_RATE_SHARE_VM
    max_gap = 5 * period if realtime else bounds.MAX_GAP_VM_S
    fifo = [k.split("-")[-1] for k in ev if k.startswith("daemon-fifo-")]
    sched = f"daemon at SCHED_FIFO {fifo[0]}" if fifo else "daemon at normal priority"
    print(f"verify: {'real-time' if realtime else 'VM (TCG)'} mode: rate share >= {min_rate:g}"
          f", error-frame gap < {1e3 * max_gap:.0f} ms; bounds from tests/hil/bounds.py; "
          f"{sched}", flush=True)
    truth = read_truth(outdir / "truth.csv")          # the simulator's own reader
    drive = read_candump(outdir / "drive.log")
    ids_in = {f.can_id for f in drive}
    t_drive = drive[-1].t - drive[0].t

    # "classic": the config as it is (FD outputs if it asks for them); "fd": its FD variant
    variants = [("classic", bool(config.outputs.fd))] + (
        [] if "fd-skipped" in ev else [("fd", True)])
    for name, fd in variants:
        recs = sorted((outdir / f"rec-{name}").glob("candump-*.log"))
        if not check(f"{name}: candump -l recorded the bus", recs, ", ".join(r.name for r in recs)):
            continue
        frames = [f for r in recs for f in read_candump(r)]
        rc = (outdir / f"daemon-{name}.rc").read_text().strip()
        log = (outdir / f"daemon-{name}.log").read_text()
        check(f"{name}: daemon exit code 0 on SIGTERM, no traceback",
              rc == "0" and "Traceback" not in log, f"exit code {rc}")
        kernel_filters(outdir, name, mapped_ids(config))
        stopped = re.search(r"stopped after .*", log)
        counts = re.search(r"frames: .*", log)
        info(f"{name}: daemon log", f"{stopped.group(0) if stopped else 'no stop line'}; "
             f"{counts.group(0) + '; ' if counts else ''}"
             f"{log.count(': down (')} times the bus went down, {log.count(': up again')} "
             f"reopens; {log.count(chr(10))} lines")

        # time base: the first recorded copy of the drive's first frame after "play"
        t_play = ev[f"{name}-play"][0]
        first = drive[0]
        t0 = next((f.t for f in frames if f.t >= t_play - 0.5 and f.can_id == first.can_id
                   and f.data == first.data), None)
        if not check(f"{name}: canplayer's frames are in the recording", t0 is not None,
                     f"{sum(1 for f in frames if f.can_id in ids_in)} input frames "
                     f"(drive has {len(drive)})"):
            continue
        played = [f for f in frames if f.can_id in ids_in and t0 <= f.t <= t0 + t_drive + 1]
        span = played[-1].t - played[0].t
        check(f"{name}: canplayer played in real time", abs(span - t_drive) < 0.05 * t_drive,
              f"{len(played)} frames over {span:.3f} s (log spans {t_drive:.3f} s)")

        ids = [FD_OUT] if fd else list(CLASSIC_OUT)
        decoded, counts = decode_outputs(frames, ids)
        check(f"{name}: output frames decode with cantools, checksums ok",
              counts["frames"] > 0 and counts["checksum"] == 0 and counts["decode"] == 0,
              f"{counts['frames']} frames, {counts['checksum']} bad checksums, "
              f"{counts['decode']} undecodable; alive-counter jumps {counts['counter_jumps']} "
              f"(frames dropped by the faults)")
        if fd:
            fdf = [f for f in frames if f.can_id == FD_OUT]
            check(f"{name}: EST_ALL_FD frames are CAN FD, 64 bytes, no classic outputs",
                  fdf and all(f.fd and len(f.data) == 64 for f in fdf)
                  and not any(f.can_id in CLASSIC_OUT for f in frames),
                  f"{len(fdf)} frames")
        est = estimates_table(decoded, fd)
        t = est["t"]
        t_sim = t - t0 + drive[0].t
        during = (t >= t0) & (t <= t0 + t_drive)
        share = rate_in(t, t0 + 0.5, t0 + t_drive, rate_hz)
        stale = est["stale"][during]
        check(f"{name}: output rate during the drive", share >= min_rate,
              f"{100 * share:.1f} % of {rate_hz:g} Hz; overruns "
              f"{int(np.nanmax(est['Overruns'][during])) if during.any() else -1}, cycle time "
              f"median {1e3 * np.nanmedian(est['CycleTime'][during]):.2f} ms, max "
              f"{1e3 * np.nanmax(est['CycleTime'][during]):.2f} ms; "
              f"{100 * np.mean(stale) if stale.size else 0:.1f} % of cycles with a stale input")
        accuracy(name, {k: v[during] for k, v in est.items()}, truth, t_sim[during], realtime)

        if name != "classic":
            continue
        # error frames during the drive: on the bus, and the outputs went on around them
        errs = [f for f in frames if f.error]
        gaps = [float(np.max(np.diff(t[(t > e.t - 0.5) & (t < e.t + 0.5)]), initial=0))
                for e in errs]
        check("classic: error frames on the bus, outputs go on through them",
              len(errs) == len(ev.get("error-frame", [])) and errs and max(gaps) < max_gap,
              f"{len(errs)} error frames recorded (sent {len(ev.get('error-frame', []))}); "
              f"largest output gap around them {1e3 * max(gaps, default=0):.1f} ms")
        # link down/up: lost cycles and recovery
        # link-down is stamped after `ip link set down` returned, link-up-cmd before `up` ran
        # and link-up after it returned: the link was down for at least link-up-cmd - link-down
        t_down, t_up_cmd, t_up = ev["link-down"][0], ev["link-up-cmd"][0], ev["link-up"][0]
        before = t[t < t_down]
        after = t[t > t_down]
        if check("classic: outputs resume after ip link set down/up",
                 before.size and after.size and after[0] - t_up_cmd < bounds.RECONNECT_S,
                 f"down {t_up_cmd - t_down:.2f}-{t_up - t_down:.2f} s; first output "
                 f"{after[0] - t_up_cmd:.2f} s after `ip link set up` was run"
                 if after.size else "no output after the link went down"):
            lost = int(round((after[0] - before[-1]) / period)) - 1
            share = rate_in(t, after[0] + 0.5, after[0] + 3.0, rate_hz)
            check("classic: cycle rate after the reconnect", share >= min_rate,
                  f"{lost} lost cycles (the link was down for {(t_up_cmd - t_down) / period:.0f}"
                  f"-{(t_up - t_down) / period:.0f} of them); {100 * share:.1f} % of "
                  f"{rate_hz:g} Hz after")
        # full transmit queue: ENOBUFS counted in SendErrors, not fatal
        t_f0, t_f1 = ev["flood-start"][0], ev["flood-end"][0]
        se = unwrap_mod256(est["SendErrors"])              # the DBC counts modulo 256
        pre = se[t < t_f0]
        post = se[t > t_f1 + 0.2]
        qdisc = (outdir / "txqueue-after.txt").read_text().strip()
        drops = re.search(r"dropped (\d+)", qdisc)
        share = rate_in(t, t_f1 + 0.5, ev["classic-sigterm"][0], rate_hz)
        check("classic: full txqueue (ENOBUFS) counted in SendErrors, outputs go on",
              pre.size and post.size and post[0] > pre[-1] and share >= min_rate,
              f"SendErrors {int(pre[-1]) if pre.size else -1} before, "
              f"{int(post[0]) if post.size else -1} after ({drops.group(0) if drops else qdisc}"
              f" at the one-frame queue); {100 * share:.1f} % of {rate_hz:g} Hz after")

    failed = [n for n, ok, _ in results if not ok]
    print(f"verify: {len(results) - len(failed)} checks ok, {len(failed)} failing", flush=True)
    (outdir / "verify.txt").write_text(
        "".join(f"{'ok' if ok else 'FAIL'}\t{n}\t{d}\n" for n, ok, d in results))
    return 1 if failed else 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "check":
        sys.exit(run_check(Path(sys.argv[2])))
    sys.exit(__doc__)
