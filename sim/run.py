"""Run a manoeuvre: :func:`simulate` (one vehicle, with CAN frames), :func:`simulate_batch`
(many perturbed vehicles at once, no frames) and :func:`play` (frames onto a python-can bus)."""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np

from estimator.jit import bind
from estimator.vehicle_config import DEFAULT_VEHICLE, VehicleParams, load_vehicle
from sim import layout as L
from sim import vehicle as vm
from sim.driver import speed_control
from sim.frames import DEFAULT_DBC, encode_frames
from sim.maneuver import Maneuver, load_maneuver
from sim.plant_params import DEFAULT_PLANT, PlantParams, load_plant
from sim.recorder import TruthRecorder
from sim.sensors import BIAS_OVERRIDES, TORQUE_SCALE_OVERRIDE, imu_truth, measure
from sim.stepper import Schedule, begin_step, run_steps

OVERRIDES = vm.PER_VEHICLE + BIAS_OVERRIDES + (TORQUE_SCALE_OVERRIDE,)
"""Names :func:`simulate_batch` accepts in ``overrides`` (each an array of shape (n,))."""


@dataclass
class SimResult:
    """Output of one run.  ``truth``/``sensors``: arrays over samples (batch axis first in a batch
    run); ``extra``: further signals the frames carry (az, pitch_rate, steering_wheel_speed,
    motor_speed); ``frames``: CAN frames, sorted, timestamps in s from 0 (empty in a batch run)."""

    maneuver: str
    seed: int | list[int]
    truth: dict[str, np.ndarray]
    sensors: dict[str, np.ndarray]
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    frames: list[can.Message] = field(default_factory=list)
    wall_time: float = 0.0          # s, wall clock spent integrating the plant
    cpu_time: float = 0.0           # s, process CPU time of the same (robust on a busy machine)


def _run_plant(man: Maneuver, vehicle: VehicleParams, plant: PlantParams, n: int,
               overrides: dict[str, np.ndarray]) -> tuple[dict, np.ndarray, float, float]:
    """Integrate n vehicles; truth (n, samples[, 4]), road-frame specific force (n, samples, 3)."""
    dt, spp = plant.step, plant.steps_per_sample
    nsteps = int(round(man.duration / dt / spp)) * spp
    nsamp = nsteps // spp + 1
    t_step = np.arange(nsteps + 1) * dt
    swa = man.steering_wheel(t_step)
    delta = vm.road_wheel_angles(swa, vehicle, plant.ackermann)
    kin, force = vm.wheel_matrices(delta, vehicle)
    drive = np.stack([p(t_step) for p in man.drive_torque], axis=-1)
    brake = np.maximum(np.stack([p(t_step) for p in man.brake_pressure], axis=-1), 0.0)
    target = man.speed_target(t_step) if man.speed_target is not None else None

    pl = vm.Plant(vehicle, plant, n, {k: v for k, v in overrides.items() if k in vm.PER_VEHICLE})
    table = man.road.stacked(vehicle.wheel_x)
    man.road.bind(pl.y[:, L.S:L.S + 1], vehicle.wheel_x, pl.road)()
    pl.start(man.initial_speed, kin[0], force[0], drive[0], brake[0])
    schedule = Schedule(np.ascontiguousarray(kin), np.ascontiguousarray(force),
                        np.ascontiguousarray(drive), np.ascontiguousarray(brake),
                        speed_control(pl, target, man.speed_gain), table, float(dt),
                        np.zeros(1, dtype=np.int64))
    begin = bind(begin_step, pl.arrays, schedule)
    steps = bind(run_steps, pl.arrays, schedule, spp)
    rec = TruthRecorder(n, nsamp)
    record, k_now = rec.record, schedule.k
    start, cpu = time.perf_counter(), time.process_time()
    for j in range(nsamp):
        k = j * spp
        k_now[0] = k
        begin()
        record(pl, j, swa[k], delta[k])
        if k < nsteps:
            steps()
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    truth = rec.truth
    truth["t"] = np.broadcast_to(np.arange(nsamp) * dt * spp, (n, nsamp)).copy()
    return truth, rec.spec, wall, cpu


def simulate_batch(maneuver: str | Path | Maneuver, seeds: Sequence[int],
                   overrides: dict[str, Iterable[float]] | None = None, *,
                   vehicle: VehicleParams | str | Path = DEFAULT_VEHICLE,
                   plant: PlantParams | str | Path = DEFAULT_PLANT,
                   ideal_sensors: bool = False) -> SimResult:
    """Run len(seeds) vehicles at once.  ``overrides`` maps names of :data:`OVERRIDES` to arrays
    of shape (n,).  Truth and sensors get a leading batch axis; no frames are built."""
    man = load_maneuver(maneuver)
    veh = vehicle if isinstance(vehicle, VehicleParams) else load_vehicle(vehicle)
    pp = plant if isinstance(plant, PlantParams) else load_plant(plant)
    seeds = [int(s) for s in seeds]
    n = len(seeds)
    ov: dict[str, np.ndarray] = {}
    for name, value in (overrides or {}).items():
        if name not in OVERRIDES:
            raise ValueError(f"unknown override {name!r}; known: {', '.join(OVERRIDES)}")
        arr = np.asarray(value, dtype=float)
        if arr.shape != (n,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"override {name!r} must be {n} finite values, got shape {arr.shape}")
        ov[name] = arr
    truth, spec, wall, cpu = _run_plant(man, veh, pp, n, ov)
    imu = imu_truth(truth, spec)
    truth.update(ax=imu["ax"], ay=imu["ay"], az=imu["az"])
    noise, bias = (0.0, 0.0) if ideal_sensors else (man.noise_scale, man.bias_scale)
    per = []
    for i, seed in enumerate(seeds):
        one_truth = {k: v[i] for k, v in truth.items()}
        one_imu = {k: v[i] for k, v in imu.items()}
        one_ov = {k: v[i] for k, v in ov.items() if k not in vm.PER_VEHICLE}
        per.append(measure(one_truth, one_imu, pp, seed, noise, bias, one_ov))
    sensors = {k: np.stack([p[0][k] for p in per]) for k in per[0][0]}
    extra = {k: np.stack([p[1][k] for p in per]) for k in per[0][1]}
    return SimResult(man.name, seeds, truth, sensors, extra, [], wall, cpu)


def simulate(maneuver: str | Path | Maneuver, seed: int = 0, *,
             vehicle: VehicleParams | str | Path = DEFAULT_VEHICLE,
             plant: PlantParams | str | Path = DEFAULT_PLANT,
             dbc: str | Path = DEFAULT_DBC, frames: bool = True,
             ideal_sensors: bool = False) -> SimResult:
    """Run one vehicle through a manoeuvre (name, path or :class:`Maneuver`).

    Truth and sensors are arrays over samples (``truth["t"]``, 100 Hz); ``frames`` encodes the
    sensors through ``dbc`` with counters and checksums.  ``ideal_sensors`` switches noise and
    biases off (for physics tests)."""
    batch = simulate_batch(maneuver, [seed], vehicle=vehicle, plant=plant,
                           ideal_sensors=ideal_sensors)
    res = SimResult(batch.maneuver, int(seed),
                    {k: v[0] for k, v in batch.truth.items()},
                    {k: v[0] for k, v in batch.sensors.items()},
                    {k: v[0] for k, v in batch.extra.items()}, [], batch.wall_time,
                    batch.cpu_time)
    if frames:
        res.frames = encode_frames(res.truth["t"], res.sensors, res.extra, dbc)
    return res


def play(frames: Sequence[can.Message], bus: can.BusABC, realtime: bool = True) -> float:
    """Send ``frames`` on ``bus``; with ``realtime`` each at its timestamp after the start on
    absolute monotonic deadlines (no drift), else as fast as possible.  Returns the largest
    lateness in s (0 when not real time)."""
    start = time.monotonic()
    late = 0.0
    for msg in frames:
        if realtime:
            deadline = start + msg.timestamp
            wait = deadline - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            else:
                late = max(late, -wait)
        bus.send(msg)
    return late
