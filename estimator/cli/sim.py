"""``estimator sim --maneuver NAME``: run the plant simulator; frames to a bus and/or a log file.

Frames go live on a python-can bus (``--interface``/``--channel``), paced to real time with
``--realtime`` or as fast as possible, and/or to ``--log FILE`` in the format python-can picks by
suffix (.log candump, .asc, .blf, ...).  ``--truth FILE`` writes the ground truth (.csv or .npz).
``--vehicle NAME`` picks a reference vehicle of :mod:`sim.vehicles` (its vehicle and plant
files; default the saloon); ``--vehicle FILE`` a vehicle parameter file (with ``--plant``).
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

log = logging.getLogger("estimator.sim")


def add_parser(sub) -> None:
    p = sub.add_parser("sim", help="run the plant simulator (frames to a bus or a log)",
                       description=__doc__.splitlines()[0])
    p.add_argument("--maneuver", metavar="NAME",
                   help="manoeuvre name (sim/maneuvers/NAME.yaml) or path to a YAML file")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--interface", metavar="I", help="python-can interface, e.g. socketcan, "
                   "virtual, udp_multicast")
    p.add_argument("--channel", metavar="C", help="python-can channel, e.g. vcan0")
    p.add_argument("--realtime", action="store_true", help="pace frames to real time on the bus")
    p.add_argument("--log", metavar="FILE", help="write the frames to a CAN log (by suffix)")
    p.add_argument("--truth", metavar="FILE", help="write the ground truth (.csv or .npz)")
    p.add_argument("--list", action="store_true", help="list the shipped manoeuvres and exit")
    p.add_argument("--dbc", metavar="FILE", help="vehicle DBC (default dbc/vehicle.dbc)")
    p.add_argument("--vehicle", metavar="NAME|FILE",
                   help="reference vehicle (saloon, compact, suv: its vehicle and plant files) "
                        "or a vehicle parameter file (default saloon: config/vehicle.yaml)")
    p.add_argument("--plant", metavar="FILE", help="plant parameters (default: the reference "
                   "vehicle's, sim/plant.yaml for a vehicle file)")
    p.set_defaults(func=run)


def run(args) -> int:
    import can

    from sim.frames import DEFAULT_DBC, load_dbc
    from sim.maneuver import list_maneuvers, load_maneuver
    from sim.plant_params import DEFAULT_PLANT
    from sim.run import play, simulate
    from sim.truth import write_truth
    from sim.vehicles import DEFAULT_REFERENCE, REFERENCE_VEHICLES

    if args.list:
        print("\n".join(list_maneuvers()))
        return 0
    if not args.maneuver:
        log.error("--maneuver NAME is required (see --list)")
        return 2
    if args.truth and not args.truth.endswith((".csv", ".npz")):
        log.error("--truth must end in .csv or .npz: %s", args.truth)
        return 2
    name = args.vehicle or DEFAULT_REFERENCE
    if name in REFERENCE_VEHICLES:
        ref = REFERENCE_VEHICLES[name]
        vehicle, plant = ref.vehicle_file, args.plant or ref.plant_file
    elif Path(name).is_file():
        vehicle, plant = name, args.plant or DEFAULT_PLANT
    else:
        print(f"estimator sim: --vehicle: unknown vehicle {name!r}; known: "
              f"{', '.join(REFERENCE_VEHICLES)}; nor is it a vehicle file", file=sys.stderr)
        return 2
    man = load_maneuver(args.maneuver)
    dbc = args.dbc or DEFAULT_DBC
    load_dbc(dbc)                        # fail early (exit 2) on an unusable DBC
    t0 = time.perf_counter()
    result = simulate(man, seed=args.seed, dbc=dbc, vehicle=vehicle, plant=plant)
    wall = time.perf_counter() - t0
    print(f"{man.name} on {name}: {man.duration:g} s simulated, plant {result.wall_time:.2f} s "
          f"({man.duration / result.wall_time:.1f}x real time), with frames {wall:.2f} s; "
          f"{len(result.frames)} frames")
    if args.truth:
        write_truth(args.truth, result.truth)
        print(f"truth: {args.truth}")
    if args.log:
        with can.Logger(args.log) as logger:
            for msg in result.frames:
                logger.on_message_received(msg)
        print(f"log: {args.log}")
    if args.interface or args.channel:
        with can.Bus(interface=args.interface, channel=args.channel) as bus:
            late = play(result.frames, bus, realtime=args.realtime)
        print(f"sent {len(result.frames)} frames on {args.interface}:{args.channel}"
              + (f", worst lateness {late * 1e3:.2f} ms" if args.realtime else ""))
    return 0
