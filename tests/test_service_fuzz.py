"""Fuzzing the service with hostile traffic: nothing escapes the loop and the counters add up;
after start-up the loop keeps no new numpy arrays and the collector is frozen and off."""

import gc
import itertools
import math
import time
import tracemalloc
from pathlib import Path

import can
import cantools
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from estimator.service.loop import Service

ROOT = Path(__file__).resolve().parents[1]
MAPPED = sorted(m.frame_id for m in cantools.database.load_file(
    str(ROOT / "dbc" / "vehicle.dbc")).messages)
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def _frame(draw_id, extended, fd, data, t):
    return can.Message(timestamp=t, arbitration_id=draw_id, is_extended_id=extended,
                       is_fd=fd, data=data, check=False)


@st.composite
def hostile(draw, real):
    """A stream mixing the simulator's ``real`` frames, mutated copies and random frames."""
    out = []
    t = 0.0
    for _ in range(draw(st.integers(20, 120))):
        kind = draw(st.sampled_from(("real", "mutated", "random", "burst")))
        t += draw(st.sampled_from((0.0, 0.0001, 0.003, 0.011, 0.06)))
        if kind == "real":
            f = draw(st.sampled_from(real))
            out.append(_frame(f.arbitration_id, False, False, bytes(f.data), t))
        elif kind == "mutated":
            f = draw(st.sampled_from(real))
            data = bytearray(f.data)
            how = draw(st.sampled_from(("flip", "shorten", "lengthen", "nan_ts", "other_id")))
            fid, ts = f.arbitration_id, t
            if how == "flip":
                data[draw(st.integers(0, len(data) - 1))] ^= draw(st.integers(1, 255))
            elif how == "shorten":
                data = data[:draw(st.integers(0, len(data) - 1))]
            elif how == "lengthen":
                data += bytes(draw(st.integers(1, 8)))
            elif how == "nan_ts":
                ts = draw(st.sampled_from((math.nan, math.inf, -math.inf)))
            else:
                fid = draw(st.sampled_from(MAPPED))
            out.append(_frame(fid, False, False, bytes(data), ts))
        else:
            n = 1 if kind == "random" else draw(st.integers(2, 30))
            for _ in range(n):
                extended = draw(st.booleans())
                fid = draw(st.sampled_from(MAPPED)) if draw(st.booleans()) else draw(
                    st.integers(0, 0x1FFFFFFF if extended else 0x7FF))
                fd = draw(st.booleans())
                size = draw(st.sampled_from(FD_LENGTHS if fd else range(9)))
                out.append(_frame(fid, extended, fd, draw(st.binary(min_size=size,
                                                                    max_size=size)), t))
    return out


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_no_exception_escapes_and_the_counters_add_up(data, weave, service_config):
    frames = data.draw(hostile(weave.frames[:600]))
    svc = Service(service_config, None)
    svc.play_all(frames)
    s = svc.dec.stats
    assert s.frames == len(frames)
    assert s.frames == s.unmapped + s.accepted + s.rejected
    assert svc.step_errors == 0 and svc.encode_errors == 0
    finite = [f.timestamp for f in frames if math.isfinite(f.timestamp)]
    if finite:
        span = max(finite) - finite[0]
        assert svc.segments == 1            # the stream's clock never jumps
        assert abs(svc.cycles - span * service_config.rate_hz) <= 2
    for name in ("vx", "vy", "roll", "yaw_rate"):
        value = float(getattr(svc.est.outputs, name)[0])
        assert math.isfinite(value) or not bool(getattr(svc.est.valid, name)[0])


def test_the_live_loop_survives_a_flood_of_junk_on_a_virtual_bus(caplog, service_config, live):
    channel = "fuzz-flood"
    svc = Service(service_config, lambda: can.Bus(interface="virtual", channel=channel))
    rng = np.random.default_rng(1)
    mapped_sent = 0
    run = live(svc, channel)                       # frames before the bus opens are not seen
    try:
        for _ in range(3000):
            size = int(rng.integers(0, 9))
            fid = int(rng.choice(MAPPED)) if rng.random() < 0.5 else int(rng.integers(0, 0x800))
            run.player.send(can.Message(arbitration_id=fid, is_extended_id=False,
                                        data=rng.bytes(size)))
            mapped_sent += fid in MAPPED
        deadline = time.monotonic() + 10.0
        while svc.dec.stats.frames < mapped_sent and time.monotonic() < deadline:
            time.sleep(0.01)
        assert run.runner.is_alive()
    finally:
        run.stop()
    s = svc.dec.stats
    # the software filter of the virtual bus dropped the unmapped IDs before the decoder
    assert s.frames == mapped_sent and s.unmapped == 0
    # a frame read after its message's timeout is counted late, not decoded (a flood of 3000
    # frames at once is read over several cycles)
    assert s.frames == s.accepted + s.rejected + s.late
    assert s.rejected > 0 and svc.cycles > 0
    # thousands of bad frames, a handful of log lines (state changes, never one per frame)
    assert len([r for r in caplog.records if r.levelname == "WARNING"]) < 5


def test_after_start_up_no_numpy_array_is_kept_and_gc_is_frozen_and_off(weave, service_config,
                                                                       live):
    channel = "fuzz-alloc"
    svc = Service(service_config, lambda: can.Bus(interface="virtual", channel=channel))
    seen = {}

    def probe(now):
        if svc.cycles == 50:
            seen["enabled"] = gc.isenabled()
            seen["frozen"] = gc.get_freeze_count()
            tracemalloc.start()
            seen["before"] = tracemalloc.take_snapshot()
        elif svc.cycles == 150:
            seen["after"] = tracemalloc.take_snapshot()
            tracemalloc.stop()

    svc.on_cycle.append(probe)
    was_enabled = gc.isenabled()
    run = live(svc, channel)
    try:
        # The loop collects once a second of cycles when it has slack, and after
        # GC_FORCE_AFTER seconds of cycles anyway: play until it has collected twice (what
        # it did, not what it should have done in wall time; 30 s only bounds a broken loop).
        span = weave.frames[-1].timestamp + 0.01
        frames = (can.Message(timestamp=f.timestamp + span * (k // len(weave.frames)),
                              arbitration_id=f.arbitration_id, data=f.data,
                              is_extended_id=False)
                  for k, f in enumerate(itertools.cycle(weave.frames)))
        run.play(frames, until=30.0, stop_when=lambda: svc.cycles > 150 and svc.gc_runs >= 2)
    finally:
        run.stop()
        if tracemalloc.is_tracing():
            tracemalloc.stop()
    assert seen["enabled"] is False and seen["frozen"] > 1000
    assert svc.gc_runs >= 2 and svc.gc_collected == 0   # explicit collections found no cycle
    assert gc.isenabled() == was_enabled          # restored on exit
    domain = tracemalloc.DomainFilter(True, np.lib.tracemalloc_domain)
    grown = [s for s in seen["after"].filter_traces([domain]).compare_to(
        seen["before"].filter_traces([domain]), "traceback") if s.count_diff > 0]
    assert grown == [], grown[:3]


def test_a_stream_ending_on_a_non_finite_timestamp_ends(weave, service_config):
    """The last frame's time bounds the cycles still due: +inf must not run them forever."""
    real = weave.frames[:50]
    for bad in (math.inf, math.nan, -math.inf):
        frames = [_frame(f.arbitration_id, False, False, bytes(f.data), f.timestamp)
                  for f in real]
        frames.append(_frame(real[0].arbitration_id, False, False, bytes(real[0].data), bad))
        svc = Service(service_config, None)
        assert svc.play_all(frames) == real[-1].timestamp
        assert svc.dec.stats.frames == len(frames)
        assert svc.cycles <= 1 + real[-1].timestamp * service_config.rate_hz
