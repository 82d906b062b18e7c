"""The live loop when it cannot keep up, and a bus whose interface is still down when reopened.

* An estimator step longer than the period makes every cycle overrun: the loop must still read
  the frames waiting in the socket (else every input goes stale and the estimates invalid).
* SocketCAN opens a socket on an interface that is down, then fails its first recv with
  ENETDOWN: the reopen must back off, not retry every cycle.
"""

import errno
import threading
import time

import can

from estimator.service.bus import BusLink
from estimator.service.loop import Service
from tests.test_service_bus import FlakyBus, _msg
from tests.test_service_loop import config, weave


def test_a_loop_slower_than_its_period_still_reads_the_bus():
    channel = "late-loop"
    stop = threading.Event()
    svc = Service(config(), lambda: can.Bus(interface="virtual", channel=channel), stop=stop)
    real_step = svc.est.step

    def slow_step():                                 # 15 ms of work in a 10 ms period
        time.sleep(0.015)
        real_step()

    svc.est.step = slow_step
    player = can.Bus(interface="virtual", channel=channel)
    runner = threading.Thread(target=svc.run)
    runner.start()
    sent, stale_late = 0, []
    try:
        while not svc.link.up:
            time.sleep(0.005)
        t0 = time.monotonic()
        for f in weave().frames:
            if f.timestamp > 2.0:
                break
            delay = t0 + f.timestamp - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            player.send(f)
            sent += 1
            if f.timestamp > 1.0:
                stale_late.append(svc.dec.stale_mask)
        time.sleep(0.1)
    finally:
        stop.set()
        runner.join(2.0)
        player.shutdown()
    assert not runner.is_alive()
    assert svc.keeper.overruns > 50                  # it really was late all along
    assert svc.dec.stats.frames >= 0.98 * sent       # and read what came meanwhile
    assert stale_late and sum(1 for m in stale_late if m) < 0.05 * len(stale_late)


def test_reopen_onto_an_interface_still_down_backs_off():
    faults = {}
    link = BusLink(lambda: FlakyBus("still-down", faults), backoff_initial=0.02, backoff_max=0.32)
    peer = can.Bus(interface="virtual", channel="still-down")
    try:
        assert link.open()
        faults["recv"] = errno.ENETDOWN              # opens fine, every recv fails
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            link.recv(0.005)
        # 0.02 doubling to 0.32 s: about 7 reopens in a second (every cycle would be ~150)
        assert 3 <= link.opens <= 10, link.opens
        faults["recv"] = None                        # the interface is up again
        for _ in range(100):
            link.recv(0.01)
            if link.up:
                break
        assert link.up
        peer.send(_msg(0x42))
        got = None
        for _ in range(20):
            got = got or link.recv(0.05)
        assert got is not None
        assert link._backoff == link.backoff_initial  # a frame proved the link: backoff reset
    finally:
        link.shutdown()
        peer.shutdown()
