"""``estimator demo``: the simulated car and the service on a virtual CAN bus, then the errors.

No hardware and no setup: the plant simulator plays a manoeuvre's sensor frames onto a
python-can ``virtual`` bus, the service estimates from them and sends its outputs, a listener
decodes those with cantools from dbc/estimator.dbc, and a table of the estimate errors against
the simulator's truth (RMS and maximum) is printed.  ``--vehicle NAME`` simulates another
reference vehicle of :mod:`sim.vehicles` and points the estimator at its vehicle file (the
config's other files unchanged); by default the saloon, with the config's own vehicle file.
"""

from __future__ import annotations

import sys

from estimator.cli import add_mode_argument
from estimator.service_config import DEFAULT_SERVICE

DEFAULT_MANEUVER = "paper_slalom"


def add_parser(sub) -> None:
    p = sub.add_parser("demo", help="simulated car + service on a virtual bus: estimate errors",
                       description=__doc__.splitlines()[0])
    p.add_argument("--maneuver", default=DEFAULT_MANEUVER, metavar="NAME",
                   help=f"simulator manoeuvre (default {DEFAULT_MANEUVER}; --list shows all)")
    p.add_argument("--list", action="store_true", help="list the manoeuvres and exit")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    p.add_argument("--realtime", action="store_true",
                   help="play the frames on the wall clock and run the live loop (takes as long "
                        "as the manoeuvre); default: simulated time, as fast as possible")
    p.add_argument("--vehicle", metavar="NAME",
                   help="reference vehicle: saloon, compact or suv (default: the saloon, the "
                        "estimator reading the config's vehicle file)")
    p.add_argument("--config", default=str(DEFAULT_SERVICE), metavar="FILE",
                   help="service config (default config/service.yaml; its bus: is not used)")
    p.add_argument("--skip", type=float, default=1.0, metavar="S",
                   help="seconds at the start left out of the errors (default 1)")
    p.add_argument("--save-input", metavar="LOG",
                   help="also write the simulator's frames as a CAN log (for estimator replay)")
    p.add_argument("--save-truth", metavar="CSV", help="also write the truth as CSV")
    p.add_argument("--save-output", metavar="LOG", help="also write the service's output frames")
    add_mode_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    import can

    from estimator.bench.accuracy import service_for
    from estimator.canbus.decoder import format_rejections
    from estimator.service.demo import run_demo
    from estimator.service.estimates import format_error_table, write_columns
    from estimator.service_config import load_service_config
    from sim.maneuver import list_maneuvers
    from sim.run import simulate
    from sim.vehicles import DEFAULT_REFERENCE, reference_vehicle

    if args.list:
        for name in list_maneuvers():
            print(name)
        return 0
    try:
        ref = reference_vehicle(args.vehicle or DEFAULT_REFERENCE)
    except ValueError as exc:
        print(f"estimator demo: --vehicle: {exc}", file=sys.stderr)
        return 2
    config = load_service_config(args.config, mode=args.mode)
    if args.vehicle:
        config = service_for(config, ref.vehicle_file)
    result = simulate(args.maneuver, seed=args.seed, vehicle=ref.vehicle_file,
                      plant=ref.plant_file)
    if args.save_input:
        with can.Logger(args.save_input) as writer:
            for f in result.frames:
                writer(f)
    demo = run_demo(config, result.frames, result.truth, maneuver=args.maneuver,
                    realtime=args.realtime, skip=args.skip, log_path=args.save_output)
    if args.save_truth:
        write_columns(args.save_truth, demo.truth)
    dec = demo.service.dec.stats
    clock = "real time" if args.realtime else "simulated time"
    print(f"vehicle {ref.name} ({ref.files}); estimator vehicle file "
          f"{demo.service.est.vehicle.source} ({demo.service.est.vehicle.mass:g} kg); observer "
          f"mode {demo.service.est.config.mode}")
    print(f"manoeuvre {args.maneuver} (seed {args.seed}): {demo.sim_seconds:.1f} s simulated, "
          f"{demo.frames_in} frames in, {demo.listener.frames} output frames decoded; "
          f"{clock}, {demo.wall_seconds:.1f} s wall")
    print(f"inputs: accepted {dec.accepted}, rejected {dec.rejected}; service cycles "
          f"{demo.service.cycles}")
    if dec.rejected:
        print(f"rejected by reason and signal: {format_rejections(dec, limit=20)}")
    print(f"errors against the truth (after the first {args.skip:g} s, valid estimates only):")
    print(format_error_table(demo.errors))
    return 0

