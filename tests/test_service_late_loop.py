"""The live loop when it cannot keep up, and a bus whose interface is still down when reopened.

* An estimator step longer than the period makes every cycle overrun: the loop must still read
  the frames waiting in the socket (else every input goes stale and the estimates invalid).
* SocketCAN opens a socket on an interface that is down, then fails its first recv with
  ENETDOWN: the reopen must back off, not retry every cycle.

What is checked is what the loop did, counted on its own cycles, not what it should have done
in wall time: a loaded machine runs fewer cycles, and each of them must still behave.
"""

import errno
import itertools
import time

import can
import numpy as np

from estimator.service.bus import BusLink
from estimator.service.loop import Service


def test_a_loop_slower_than_its_period_still_reads_the_bus(weave, service_config, live):
    channel = "late-loop"
    svc = Service(service_config, lambda: can.Bus(interface="virtual", channel=channel))
    real_step = svc.est.step
    slow_steps = [0]

    def slow_step():                                 # 15 ms of work in a 10 ms period
        time.sleep(0.015)
        slow_steps[0] += 1
        real_step()

    svc.est.step = slow_step
    run = live(svc, channel)
    per_cycle = []                                   # (frames sent, frames read) at each cycle
    svc.on_cycle.append(lambda now: per_cycle.append((run.sent, svc.dec.stats.frames)))
    span = weave.frames[-1].timestamp + 0.01
    frames = (can.Message(timestamp=f.timestamp + span * (k // len(weave.frames)),
                          arbitration_id=f.arbitration_id, data=f.data, is_extended_id=False)
              for k, f in enumerate(itertools.cycle(weave.frames)))
    # play until the loop has made 100 slow steps (30 s only bounds a loop that never steps)
    run.play(frames, until=30.0, stop_when=lambda: slow_steps[0] >= 100)
    sent = run.sent
    until = time.monotonic() + 10.0
    while svc.dec.stats.frames < sent and time.monotonic() < until:
        time.sleep(0.01)                             # what is still queued is read next cycle
    run.stop()
    assert not run.runner.is_alive()
    assert slow_steps[0] >= 100
    # every cycle that made a slow step ended after the next deadline: all of them overran
    assert svc.keeper.overruns >= slow_steps[0] - 1
    # every frame sent was read, and no late cycle went without reading the frames that were
    # already waiting when the cycle before it ended
    assert svc.dec.stats.frames == sent
    starved = [k for k in range(1, len(per_cycle))
               if per_cycle[k - 1][0] > per_cycle[k - 1][1]
               and per_cycle[k][1] == per_cycle[k - 1][1]]
    assert not starved, f"{len(starved)} of {len(per_cycle)} cycles read nothing queued"


def test_reopen_onto_an_interface_still_down_backs_off(flaky_bus):
    # the link's own clock, stepped by the test: a second of 5 ms cycles, however slow the
    # machine (the bus and its failures are real)
    clock = [0.0]
    faults = {}
    link = BusLink(lambda: flaky_bus("still-down", faults), backoff_initial=0.02,
                   backoff_max=0.32, clock=lambda: clock[0])
    peer = can.Bus(interface="virtual", channel="still-down")
    try:
        assert link.open()
        faults["recv"] = errno.ENETDOWN              # opens fine, every recv fails
        opened_at = [0.0]
        for _ in range(200):
            clock[0] += 0.005
            before = link.opens
            link.recv(0.0)
            if link.opens > before:
                opened_at.append(clock[0])
        # 0.02 doubling to 0.32 s: 7 opens in a second (every cycle would be ~200)
        assert 3 <= link.opens <= 10, link.opens
        gaps = np.diff(opened_at)
        want = np.minimum(0.02 * 2.0 ** np.arange(len(gaps)), 0.32)
        assert np.all(gaps >= want - 1e-9) and np.all(gaps < want + 0.0051), (gaps, want)
        faults["recv"] = None                        # the interface is up again
        for _ in range(100):
            clock[0] += 0.5
            link.recv(0.01)
            if link.up:
                break
        assert link.up
        peer.send(can.Message(arbitration_id=0x42, data=b"\x01\x02", is_extended_id=False))
        got = None
        for _ in range(20):
            got = got or link.recv(0.05)
        assert got is not None
        assert link._backoff == link.backoff_initial  # a frame proved the link: backoff reset
    finally:
        link.shutdown()
        peer.shutdown()
