"""Run a manoeuvre: :func:`simulate` (one vehicle, with CAN frames), :func:`simulate_batch`
(many perturbed vehicles at once, no frames) and :func:`play` (frames onto a python-can bus)."""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np

from estimator.conventions import G
from estimator.params import DEFAULT_VEHICLE, VehicleParams, load_vehicle
from sim import vehicle as vm
from sim.frames import DEFAULT_DBC, encode_frames
from sim.integrator import RK4
from sim.maneuver import Maneuver, load_maneuver
from sim.plant_params import DEFAULT_PLANT, PlantParams, load_plant
from sim.sensors import BIAS_OVERRIDES, TORQUE_SCALE_OVERRIDE, imu_truth, measure

SLIP_GUARD = 0.5
"""m/s: truth slip and sideslip divide by max(|u|, SLIP_GUARD), u the wheel-centre speed."""

OVERRIDES = vm.PER_VEHICLE + BIAS_OVERRIDES + (TORQUE_SCALE_OVERRIDE,)
"""Names :func:`simulate_batch` accepts in ``overrides`` (each an array of shape (n,))."""

WHEEL_KEYS = ("mu", "fx", "fy", "fz", "slip", "sideslip", "wheel_speed", "motor_torque",
              "brake_torque", "brake_pressure", "steer")
SCALAR_KEYS = ("vx", "vy", "beta", "yaw_rate", "roll", "roll_rate", "pitch", "grade", "bank",
               "distance", "ax", "ay", "az", "steering_wheel_angle")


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
    delta = vm.steering_angles(swa, vehicle, plant.ackermann)
    kin, force = vm.wheel_matrices(delta, vehicle)
    drive = np.stack([p(t_step) for p in man.drive_torque], axis=-1)
    brake = np.maximum(np.stack([p(t_step) for p in man.brake_pressure], axis=-1), 0.0)
    target = man.speed_target(t_step) if man.speed_target is not None else None

    pl = vm.Plant(vehicle, plant, n, {k: v for k, v in overrides.items() if k in vm.PER_VEHICLE})
    rk = RK4(pl, dt)
    y, R = pl.y, vehicle.effective_radius
    road0 = man.road.lookup(np.zeros(n), vehicle.wheel_x)
    grade0, bank0 = road0[:, 0], road0[:, 1]
    ms_gh = pl.sprung_mass * G * pl.h_roll
    y[:, vm.VX] = man.initial_speed
    y[:, vm.OMEGA] = man.initial_speed / R
    y[:, vm.AXF] = G * np.sin(grade0)
    y[:, vm.AYF] = G * np.sin(bank0) * np.cos(grade0)
    y[:, vm.PHI] = ms_gh * np.sin(bank0) / (pl.roll_stiffness - ms_gh)
    y[:, vm.TM] = drive[0]
    y[:, vm.P] = brake[0]
    if man.initial_speed == 0.0:
        _hold_still(pl, man, vehicle, kin[0], force[0], drive[0], brake[0])

    truth = {k: np.zeros((n, nsamp)) for k in SCALAR_KEYS if k not in ("ax", "ay", "az")}
    truth.update({k: np.zeros((n, nsamp, 4)) for k in WHEEL_KEYS})
    spec = np.zeros((n, nsamp, 3))
    lookup = man.road.bind(y[:, vm.S:vm.S + 1], vehicle.wheel_x, pl.road)
    prepare, step = pl.prepare, rk.step
    control = _speed_control(man, pl, plant, target, drive) if target is not None else None
    j = 0
    start, cpu = time.perf_counter(), time.process_time()
    for k in range(nsteps + 1):
        lookup()
        sample = k % spp == 0
        prepare(kin[k], force[k], control(k) if control else drive[k], brake[k], sample)
        if sample:
            _record(pl, truth, spec, j, swa[k], delta[k])
            j += 1
        if k < nsteps:
            step()
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    truth["t"] = np.broadcast_to(np.arange(nsamp) * dt * spp, (n, nsamp)).copy()
    return truth, spec, wall, cpu


def _hold_still(pl: vm.Plant, man: Maneuver, vehicle: VehicleParams, kin: np.ndarray,
                force: np.ndarray, drive: np.ndarray, brake: np.ndarray) -> None:
    """Start a standing car in static equilibrium on its slope: each tire already carries its
    share (by load) of the gravity components along the road, F_x = F_z tan(theta_r),
    F_y = F_z tan(phi_r) / cos(theta_r), as linear-range slip; the brake stiction spring carries
    the wheel's torque.  (Starting with unloaded tires would make the car lurch.)"""
    y = pl.y
    pl.road[:] = man.road.lookup(y[:, vm.S], vehicle.wheel_x)
    pl.prepare(kin, force, np.broadcast_to(drive, (pl.n, 4)), np.broadcast_to(brake, (pl.n, 4)))
    grade, bank = pl.road[:, 0:1], pl.road[:, 1:2]
    fx = pl.fz * np.tan(grade)
    fy = pl.fz * np.tan(bank) / np.cos(grade)
    y[:, vm.KAPPA] = fx / pl._k[:, 0:4]
    y[:, vm.ALPHA] = fy / pl._k[:, 4:8]
    y[:, vm.Z] = -(vehicle.effective_radius * fx - y[:, vm.TM]) / pl.plant.brake_stiffness


def _speed_control(man: Maneuver, pl: vm.Plant, plant: PlantParams, target: np.ndarray,
                   drive: np.ndarray):
    """Driver speed controller: wheel torque (n, 4) N m for step k, the manoeuvre's drive torque
    plus an equal share of m R (gain (v_target - v_x) + resistance / m), the resistance being
    drag, rolling resistance and grade as the driver would feel them."""
    y, road, R = pl.y, pl.road, pl.radius
    n = pl.n
    vx, grade = y[:, vm.VX], road[:, 0]
    c_drag, c_grade = pl.drag / pl.mass, np.full(n, G)
    c_roll = np.full(n, G * plant.tire.rolling_resistance)
    gain, share = np.full(n, man.speed_gain), (pl.mass * R / 4.0)[:, None]
    a, t = np.zeros(n), np.zeros(n)
    out, tq = np.zeros((n, 4)), np.zeros((n, 1))
    mul, add, sub, absolute, sin = np.multiply, np.add, np.subtract, np.abs, np.sin

    def control(k: int) -> np.ndarray:
        absolute(vx, t)
        mul(t, vx, t)
        mul(t, c_drag, t)                       # drag / m
        sin(grade, a)
        mul(a, c_grade, a)
        add(a, t, a)
        add(a, c_roll, a)                       # + g sin(theta_r) + f_r g
        sub(target[k], vx, t)
        mul(t, gain, t)
        add(a, t, a)                            # commanded acceleration
        mul(a[:, None], share, tq)
        add(drive[k], tq, out)
        return out

    return control


def _record(pl: vm.Plant, truth: dict, spec: np.ndarray, j: int, swa: float,
            delta: np.ndarray) -> None:
    """Write sample j of the truth from the plant state at the start of a step."""
    y, f = pl.y, pl.feat
    np.copyto(pl.ys, y)
    pl.derivative()
    u, v = pl.u, -pl.sv[:, 4:8]
    den = np.maximum(np.abs(u), SLIP_GUARD)
    truth["vx"][:, j] = y[:, vm.VX]
    truth["vy"][:, j] = y[:, vm.VY]
    truth["beta"][:, j] = np.arctan2(y[:, vm.VY], np.maximum(np.abs(y[:, vm.VX]), SLIP_GUARD))
    truth["yaw_rate"][:, j] = y[:, vm.R]
    truth["roll"][:, j] = y[:, vm.PHI]
    truth["roll_rate"][:, j] = y[:, vm.PHID]
    truth["pitch"][:, j] = pl.pitch_gain * y[:, vm.AXF]
    truth["grade"][:, j] = pl.road[:, 0]
    truth["bank"][:, j] = pl.road[:, 1]
    truth["distance"][:, j] = y[:, vm.S]
    truth["steering_wheel_angle"][:, j] = swa
    truth["mu"][:, j] = pl.mu
    truth["fx"][:, j] = f[:, vm.FXW]
    truth["fy"][:, j] = f[:, vm.FXW.stop:vm.F8.stop]
    truth["fz"][:, j] = pl.fz
    truth["slip"][:, j] = (pl.radius * y[:, vm.OMEGA] - u) / den
    truth["sideslip"][:, j] = -np.arctan2(v, den)
    truth["wheel_speed"][:, j] = y[:, vm.OMEGA]
    truth["motor_torque"][:, j] = y[:, vm.TM]
    truth["brake_torque"][:, j] = f[:, vm.TB]
    truth["brake_pressure"][:, j] = y[:, vm.P]
    truth["steer"][:, j] = delta
    spec[:, j, 0] = (f[:, vm.SFX] - pl.drag * f[:, vm.DRAG]) / pl.mass
    spec[:, j, 1] = f[:, vm.SFY] / pl.mass
    spec[:, j, 2] = G * np.cos(pl.road[:, 0]) * np.cos(pl.road[:, 1])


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
