"""Build the AOT kernels: ``python -m estimator.aot.build [--out DIR] [--config FILE ...]``.

1. Trace (:func:`estimator.jit.trace`): build the facade of every variant with the shipped
   vehicles and observer files, step it, step it on non-finite inputs and restart vehicles
   (what a daemon does), under the JIT: every kernel called from Python, with the numba
   types of its arguments.
2. Compile each (kernel, types) with ``numba.pycc`` into one extension module.  An exported
   function is a wrapper ``w(a0, ...)`` that calls the kernel: pycc compiles its exports with
   Python's error model, the kernel it calls keeps its own options (``error_model="numpy"``,
   no fast-math), so the code is that of the JIT.
3. Write the index (:mod:`estimator.aot.index`) with the SHA-256 of every source file of the
   modules the kernels read (their modules and, transitively, the estimator modules those
   import), so an edit makes the build stale.

Needs numba, numpy, setuptools and a C/C++ compiler.  numba's ``pycc`` is pending deprecation
(numba 0.57 on); when it goes, this module is the one to change.
"""

from __future__ import annotations

import argparse
import logging
import os
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path
from types import ModuleType

import numpy as np

from estimator.errors import EXIT_CONFIG, ConfigError

log = logging.getLogger("estimator.aot.build")


def exercise(configs: tuple[Path, ...] = ()) -> None:
    """What the daemon runs, for every variant and shipped vehicle: build (which steps once),
    steps on finite and on non-finite inputs, a restart of every vehicle and of the whole
    estimator; then the shipped service config on the plant's frames of a manoeuvre (the CAN
    edge and the loop around the facade, live and in a bulk replay of them), and each service
    config of ``configs`` on frames of its own mapped messages (:func:`_config_frames`), the
    same two ways.  Every kernel it calls from Python is
    what the build compiles."""
    from estimator.facade import Estimator
    from estimator.observer_config import load_observer_config
    from estimator.resources import CONFIG_DIR
    from estimator.service.loop import Service
    from estimator.service_config import load_service_config
    from estimator.variants import VARIANTS
    from estimator.vehicle_config import load_vehicle
    from sim.run import simulate

    for path in [CONFIG_DIR / "vehicle.yaml", *sorted((CONFIG_DIR / "vehicles").glob("*.yaml"))]:
        vehicle = load_vehicle(path)
        for mode in VARIANTS:
            est = Estimator(vehicle, load_observer_config(vehicle=vehicle, mode=mode), n=2)
            for _ in range(3):
                est.step()
            est.inputs.rows[:, 0] = np.nan
            est.step()
            reset_vehicles = getattr(est.variant, "reset_vehicles", None)
            if reset_vehicles is not None:
                reset_vehicles(np.array([False, True]))
            est.reset()
    frames = simulate("split_mu_braking", seed=0).frames
    Service(load_service_config(), None).play_all(frames)
    _bulk_replay(load_service_config(), frames)
    for path in configs:
        config = load_service_config(path)
        Service(config, None).play_all(_config_frames(config))
        _bulk_replay(config, _config_frames(config))


def _bulk_replay(config, frames) -> None:
    """The bulk replay's kernels (estimator.service.replay_bulk, candump_kernel, and
    csv_kernel for its table) on ``frames``, written as a candump log and replayed as
    ``estimator replay`` does."""
    import can

    from estimator.service.replay import replay

    with tempfile.TemporaryDirectory(prefix="estimator-aot-") as tmp:
        log = Path(tmp) / "frames.log"
        with can.Logger(str(log)) as writer:
            for frame in frames:
                writer(frame)
        replay(log, config, out=Path(tmp) / "estimates.csv")


def _config_frames(config, cycles: int = 5) -> list:
    """Every mapped input message of ``config`` each cycle for ``cycles`` cycles, zero
    payloads of the DBC's length: the decode, step and encode kernels run with the record
    layouts of that config's DBC files and mapping (their values do not matter to the build;
    most of the frames are rejected by their checks, which run in the same kernels)."""
    import can

    period = 1.0 / config.rate_hz
    return [can.Message(arbitration_id=spec.frame_id, is_extended_id=spec.extended,
                        is_fd=spec.is_fd, data=bytes(spec.length), timestamp=k * period)
            for k in range(1, cycles + 1) for spec in config.inputs.messages.values()]


def _sources(modules) -> set[str]:
    """Source files (relative to the package root) of ``modules`` and of every estimator
    module they import, transitively: what a kernel's compiled code may depend on."""
    from estimator.aot import index

    seen: set[str] = set()
    todo = list(modules)
    while todo:
        name = todo.pop()
        if name in seen or not name.startswith("estimator"):
            continue
        seen.add(name)
        module = sys.modules[name]
        for value in vars(module).values():
            ref = value.__name__ if isinstance(value, ModuleType) else getattr(
                getattr(value, "py_func", value), "__module__", None)
            if isinstance(ref, str) and ref in sys.modules and ref.startswith("estimator"):
                todo.append(ref)
    files = {Path(sys.modules[name].__file__).resolve() for name in seen}
    return {str(f.relative_to(index.ROOT)) for f in files}


def _wrapper(dispatcher, n_args: int):
    """``def w(a0, ..., a{n-1}): return kernel(a0, ...)``, the function pycc exports."""
    names = ", ".join(f"a{i}" for i in range(n_args))
    scope = {"kernel": dispatcher}
    exec(f"def w({names}):\n    return kernel({names})\n", scope)  # noqa: S102 - fixed text
    return scope["w"]


def build(out: Path, cpu: str = "", configs: tuple[Path, ...] = ()) -> Path:
    """Trace (with the service ``configs`` too), compile and index the kernels into ``out`` for
    LLVM CPU ``cpu`` (empty: generic for the architecture, e.g. any x86-64); the index's
    path."""
    from numba.core import typing

    from estimator import jit
    from estimator.aot import EXTENSION, index, runtime

    t0 = time.perf_counter()
    calls = jit.trace(lambda: exercise(configs))
    t1 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # pycc's pending-deprecation warning
        from numba.pycc import CC
    cc = CC(EXTENSION, source_module=__name__)
    cc.target_cpu = cpu
    entries, symbols = [], {}
    for dispatcher, key, types in calls:
        name = runtime.kernel_name(dispatcher.py_func)
        sig = dispatcher.overloads[types].signature
        symbol = symbols.get((name, types))
        if symbol is None:
            symbol = symbols[name, types] = f"k{len(symbols):03d}"
            cc.export(symbol, typing.signature(sig.return_type, *types))(
                _wrapper(dispatcher, len(types)))
        entries.append({"kernel": name, "args": key, "symbol": symbol})
    entries = [dict(t) for t in {tuple(sorted(e.items())) for e in entries}]
    entries.sort(key=lambda e: (e["symbol"], e["args"]))
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="estimator-aot-") as tmp:
        cc.output_dir = tmp
        cc.compile()
        extension = out / cc.output_file
        shutil.copyfile(Path(tmp) / cc.output_file, extension.with_suffix(".tmp"))
        os.replace(extension.with_suffix(".tmp"), extension)
    modules = {d.py_func.__module__ for d in jit.KERNELS} | {"estimator.jit"}
    path = index.write(out, extension, _sources(modules), entries)
    called = {runtime.kernel_name(d.py_func) for d, _, _ in calls}
    unused = sorted(runtime.kernel_name(d.py_func) for d in jit.KERNELS
                    if runtime.kernel_name(d.py_func) not in called)
    log.info("AOT build: %d kernels, %d entry points, into %s (trace %.0f s, compile %.0f s)",
             len(called), len(symbols), extension, t1 - t0, time.perf_counter() - t1)
    if unused:
        log.info("not called from Python by the trace (called only inside kernels, or not "
                 "by a daemon): %s", ", ".join(unused))
    return path


def main(argv: list[str] | None = None) -> int:
    from estimator.aot import runtime

    parser = argparse.ArgumentParser(prog="python -m estimator.aot.build",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=runtime.DIRECTORY, metavar="DIR",
                        help=f"directory of the extension and its index ({runtime.DIRECTORY})")
    parser.add_argument("--cpu", default="", metavar="NAME",
                        help="LLVM CPU name to compile for, e.g. 'host' (default: generic for "
                             "the architecture, so the build runs on any x86-64)")
    parser.add_argument("--config", type=Path, action="append", default=[], metavar="FILE",
                        help="a service config the daemon will run (repeat for several): its "
                             "DBC files and mapping size some kernels' records, so a build "
                             "without it serves the shipped config only")
    args = parser.parse_args(argv)
    handler = logging.StreamHandler()     # its own: setuptools resets the root's level
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
    os.environ["ESTIMATOR_KERNELS"] = "jit"          # the trace runs the JIT
    if args.cpu == "host":
        import llvmlite.binding as llvm

        args.cpu = llvm.get_host_cpu_name()
    try:
        build(args.out, args.cpu, tuple(args.config))
    except ConfigError as exc:
        log.error("%s", exc)
        return EXIT_CONFIG
    return 0


if __name__ == "__main__":
    sys.exit(main())
