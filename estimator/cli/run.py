"""``estimator run``: the daemon.  Reads CAN, estimates every cycle, publishes the estimates.

Exit codes: 0 after SIGTERM/SIGINT (a clean stop within a second), 2 for a bad config, DBC or
bus setting (the message names file, key and problem).  Under systemd (``Type=notify``) it
sends READY=1 once the bus is open, WATCHDOG=1 while healthy and a short STATUS= line; see
docs/service.md.
"""

from __future__ import annotations

import logging
import signal
import threading

log = logging.getLogger("estimator.run")


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run the estimator service on a CAN bus",
                       description=__doc__.splitlines()[0])
    p.add_argument("--config", required=True, metavar="FILE", help="service config (YAML)")
    p.add_argument("--interface", metavar="I",
                   help="python-can interface (socketcan, udp_multicast, ...); overrides the "
                        "config's bus.interface")
    p.add_argument("--channel", metavar="C", help="channel (can0, ...); overrides bus.channel")
    p.set_defaults(func=run)


def run(args) -> int:
    import can

    from estimator.canbus.lint import log_findings
    from estimator.config import load_service_config, run_bus_settings
    from estimator.service.loop import Service
    from estimator.service.sdnotify import Notifier

    config = load_service_config(args.config)
    log_findings(config.findings, log)
    settings = run_bus_settings(config, interface=args.interface, channel=args.channel)
    stop = threading.Event()

    def on_signal(signum, _frame) -> None:
        log.info("%s: stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    log.info("config %s; bus %s %s", config.source, settings.get("interface"),
             settings.get("channel"))
    service = Service(config, lambda: can.Bus(**settings), stop=stop, notifier=Notifier(),
                      name=str(settings.get("channel") or settings.get("interface")))
    service.run()
    return 0
