"""``estimator run``: the daemon.  Reads CAN, estimates every cycle, publishes the estimates.

Exit codes: 0 after SIGTERM/SIGINT (a clean stop within a second, at every stage: reading the
config, compiling the kernels, opening the bus, running); 2 for a bad config, DBC or bus
setting (the message names file, key and problem); :data:`EXIT_RELOAD` after a SIGHUP whose
config is valid.  Under systemd (``Type=notify``) it sends READY=1 once the bus is open,
WATCHDOG=1 while healthy, a short STATUS= line and STOPPING=1 on the way out; see
docs/service.md.  It keeps the self-calibration of ``fused`` across restarts where the
config's ``calibration`` section says (estimator.service.calibration_keeper).

**SIGHUP** re-reads the config file in a thread beside the running loop, with the checks of a
start.  A config with a problem is logged (``FILE: KEY: PROBLEM``) and the service runs on with
the one it has; a valid one stops the service (STOPPING=1) with exit code :data:`EXIT_RELOAD`,
and ``Restart=on-failure`` starts it again on the new config (the estimator restarts from its
inputs, as after any restart).  The reload is a restart because the estimator, the decoder and
the bus all depend on the config and nothing of them carries over safely.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading

from estimator.cli import add_mode_argument

log = logging.getLogger("estimator.run")

EXIT_RELOAD = 75
"""Exit code after a SIGHUP with a valid config (EX_TEMPFAIL): systemd restarts the service."""


UNUSED_BY_THE_DAEMON = ("asammdf",)
"""Modules python-can imports at ``import can`` when they are installed (for its MF4 reader and
writer), which the daemon never uses: asammdf brings pandas with it, 4 s of start on the 2-core
development machine and minutes under the HIL lane's emulated CPU, and about 46 MB of memory."""


def skip_unused_imports() -> None:
    """Make ``import asammdf`` fail in this process (python-can then goes without MF4), unless
    it is imported already.  ``estimator run`` calls it before anything imports python-can."""
    for name in UNUSED_BY_THE_DAEMON:
        sys.modules.setdefault(name, None)


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run the estimator service on a CAN bus",
                       description=__doc__.splitlines()[0])
    p.add_argument("--config", required=True, metavar="FILE", help="service config (YAML)")
    p.add_argument("--interface", metavar="I",
                   help="python-can interface (socketcan, udp_multicast, ...); overrides the "
                        "config's bus.interface")
    p.add_argument("--channel", metavar="C", help="channel (can0, ...); overrides bus.channel")
    add_mode_argument(p)
    p.set_defaults(func=run)


def load(args):
    """The service config and the bus settings of ``args``, checked as a start checks them
    (:func:`estimator.service_config.run_bus_settings`, which ``check-config`` runs too);
    ConfigError when anything is wrong.  The DBC lint's warnings are logged first, before the bus is
    checked, so that they show even when the bus settings stop the start."""
    from estimator.canbus.lint import log_findings
    from estimator.service_config import load_service_config, run_bus_settings

    config = load_service_config(args.config, mode=args.mode)
    log_findings(config.findings, log)
    settings = run_bus_settings(config, interface=args.interface, channel=args.channel)
    return config, settings


def run(args) -> int:
    from estimator.service.sdnotify import Notifier

    stop = threading.Event()
    wake = threading.Event()    # set by a stop request and by the end of the build
    reload_ok = threading.Event()
    notifier = Notifier()

    def on_stop(signum, _frame) -> None:
        log.info("%s: stopping", signal.Signals(signum).name)
        stop.set()
        wake.set()

    def on_hup(_signum, _frame) -> None:
        threading.Thread(target=_reload, args=(args, stop, reload_ok, wake),
                         name="sighup-reload", daemon=True).start()

    signal.signal(signal.SIGTERM, on_stop)
    signal.signal(signal.SIGINT, on_stop)
    signal.signal(signal.SIGHUP, on_hup)
    service, settings = _build_or_stop(args, stop, wake, reload_ok, notifier)
    service.run()
    if reload_ok.is_set():
        log.info("exiting with code %d to restart on the new config", EXIT_RELOAD)
        return EXIT_RELOAD
    return 0


def _build_or_stop(args, stop, wake, reload_ok, notifier):
    """The service (config read, kernels compiled, nothing opened yet) and its bus settings,
    built in a worker thread while the main thread waits for the build or a stop request.  A
    stop (SIGTERM/SIGINT, or a SIGHUP's valid config) while building ends the process at once
    with exit code 0 (EXIT_RELOAD after the SIGHUP): the build holds nothing to save, and a
    compiler run cannot be interrupted from a signal handler safely (an exception raised there
    can land in a finaliser, which Python prints and ignores).  A ConfigError of the build is
    raised here, as if the build had run in this thread."""
    import can

    from estimator.service.loop import Service

    built: dict = {}

    def build() -> None:
        try:
            config, settings = load(args)
            log.info("config %s; bus %s %s", config.source, settings.get("interface"),
                     settings.get("channel"))
            built["result"] = (Service(config, lambda: can.Bus(**settings), stop=stop,
                                       notifier=notifier, persist=True,
                                       name=str(settings.get("channel")
                                                or settings.get("interface"))), settings)
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread
            built["error"] = exc
        finally:
            wake.set()

    threading.Thread(target=build, name="build", daemon=True).start()
    while not ("result" in built or "error" in built or stop.is_set()):
        wake.wait()
        wake.clear()
    if "error" in built and not stop.is_set():
        raise built["error"]
    if stop.is_set():
        code = EXIT_RELOAD if reload_ok.is_set() else 0
        notifier.stopping("stopped while starting")
        log.info("stopped while starting")
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return built["result"]


def _reload(args, stop: threading.Event, reload_ok: threading.Event,
            wake: threading.Event) -> None:
    """SIGHUP: check the config file again; stop the service if it is valid (module doc)."""
    from estimator.errors import ConfigError

    log.info("SIGHUP: checking %s", args.config)
    try:
        load(args)
    except ConfigError as exc:
        log.error("SIGHUP: the new config is not used, the service runs on with the old one: "
                  "%s", exc)
        return
    except Exception:  # noqa: BLE001 - whatever goes wrong, the running service stays
        log.exception("SIGHUP: checking the new config failed; the service runs on")
        return
    log.info("SIGHUP: %s is valid: stopping to restart on it", args.config)
    reload_ok.set()
    stop.set()
    wake.set()
