"""The ``paper`` mode: the paper's observers in the order of its Figure 3.

Per step (fixed dt):
  1. steering: front road-wheel angle = steering-wheel angle / ratio, rear 0, and its cos
     and sin (model.slips.steering_cos_sin);
  2. wheel forces F_x, eqs. (9)-(11), from wheel speeds and net torques (observers.wheel_force);
  3. slips from the current velocity estimate and the measured yaw rate (notes item 6);
  4. lateral forces F_y, eq. (12) with the small-slip rule (observers.lateral_force); with
     ``lateral_force.load_dependent`` each tire's C_sigma, C_alpha at its eq. (6) load
     (model.tire_stiffness), else the vehicle file's constants;
  5. total forces and yaw moment, eqs. (2)-(3), drag as notes item 5 (model.forces);
  6. roll angle, eq. (14) corrected (observers.roll);
  7. velocities and yaw rate, eqs. (16)-(19) corrected (observers.velocity);
  8. grade and bank from the sliding terms (observers.road_angles), beta from the velocities.
A step is these calls in order, built once as calls without arguments
(:func:`estimator.jit.bind`: a kernel's compiled entry point bound to arrays and records
allocated at construction).  First step after construction or reset: v_x starts at
R_eff * mean(omega) (free-rolling estimate), v_y at 0, r_hat at the measured yaw rate; the
wheel observer at omega_hat = omega.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from estimator.jit import bind
from estimator.model.forces import body_forces, force_matrix, total_forces
from estimator.model.geometry import Geometry, geometry
from estimator.model.slips import slips, steering_cos_sin, wheel_velocities
from estimator.model.tire_stiffness import TireStiffness, load_stiffness
from estimator.observers.lateral_force import (
    LateralForceGains,
    LateralForceObserver,
    parse_lateral_force_gains,
)
from estimator.observers.road_angles import (
    RoadAngleGains,
    RoadAngleObserver,
    parse_road_angle_gains,
)
from estimator.observers.roll import RollGains, RollObserver, parse_roll_gains
from estimator.observers.velocity import (
    VelocityGains,
    VelocityObserver,
    parse_velocity_gains,
    sideslip,
)
from estimator.observers.wheel_force import (
    WheelForceGains,
    WheelForceObserver,
    parse_wheel_force_gains,
)
from estimator.vehicle_config import VehicleParams
from estimator.yamlfile import Section


@dataclass(frozen=True)
class ChainGains:
    """The gains of the observers in :class:`Chain` (``fused.base`` has these alone)."""

    v_min: float                 # m/s, low-speed guard of slips and beta
    wheel_force: WheelForceGains
    lateral_force: LateralForceGains
    roll: RollGains
    velocity: VelocityGains


@dataclass(frozen=True)
class Gains(ChainGains):
    road_angles: RoadAngleGains


def parse_chain_gains(section: Section, vehicle: VehicleParams, dt: float) -> ChainGains:
    """Read the chain's keys (slip, wheel_force, lateral_force, roll, velocity) of ``section``
    and check them at ``dt``; the caller reads the rest and calls ``section.done()``."""
    slip = section.section("slip")
    v_min = slip.positive("v_min", hi=10.0, unit="m/s")
    slip.done()
    return ChainGains(
        v_min=v_min,
        wheel_force=parse_wheel_force_gains(section.section("wheel_force"), vehicle, dt),
        lateral_force=parse_lateral_force_gains(section.section("lateral_force"), vehicle, dt),
        roll=parse_roll_gains(section.section("roll"), vehicle, dt),
        velocity=parse_velocity_gains(section.section("velocity"), vehicle, dt, v_min),
    )


def parse_gains(section: Section, vehicle: VehicleParams, dt: float) -> Gains:
    """Read the ``paper:`` section of config/observer.yaml and check it at ``dt``."""
    chain = parse_chain_gains(section, vehicle, dt)
    road = parse_road_angle_gains(section.section("road_angles"), vehicle, dt)
    section.done()
    return Gains(**{f.name: getattr(chain, f.name) for f in fields(ChainGains)},
                 road_angles=road)


@dataclass(frozen=True)
class ChainConstants:
    """What the paper chain (and ``fused``, built on it) takes from the vehicle, once."""

    geometry: Geometry         # wheel positions from the CoG and steering (model.geometry)
    accel_matrix: np.ndarray   # (3, 8): body forces -> [F_x/m, F_y/m, M_z/J_z] (eqs. (2)-(3))
    drag: float                # C_x / m, 1/m
    mean_speed: np.ndarray     # (4,) R_eff/4: v_x = mean_speed @ omega, the first step's v_x


def chain_constants(vehicle: VehicleParams) -> ChainConstants:
    geo = geometry(vehicle)
    return ChainConstants(
        geometry=geo,
        accel_matrix=force_matrix(geo.x, geo.y, (1.0 / vehicle.mass, 1.0 / vehicle.mass,
                                                 1.0 / vehicle.yaw_inertia)),
        drag=vehicle.drag_coefficient / vehicle.mass,
        mean_speed=np.full(4, vehicle.effective_radius / 4.0))


class Chain:
    """The observers of eqs. (9)-(11), (12), (14) and (16)-(19), the constants they take from
    the vehicle and the chain's working arrays for n vehicles, and how they start and restart:
    what :class:`Variant` and ``fused.Variant`` share (``gains``: :class:`ChainGains`).

    Internally wheel-major: per-wheel arrays are (4, n), so every call runs over contiguous
    rows (``inputs.wheel_speed.T`` is such a view when the facade's buffers are used)."""

    def __init__(self, vehicle: VehicleParams, gains: Gains, n: int, dt: float, inputs,
                 outputs) -> None:
        self.vehicle, self.gains, self.n, self.dt = vehicle, gains, n, dt
        self.inputs, self.outputs = inputs, outputs
        self.wheel = WheelForceObserver(vehicle, gains.wheel_force, n, dt)
        self.lateral = LateralForceObserver(vehicle, gains.lateral_force, n, dt)
        self.stiffness = TireStiffness(vehicle, n)
        self.roll = RollObserver(vehicle, gains.roll, n, dt)
        self.velocity = VelocityObserver(vehicle, gains.velocity, n, dt)
        k = chain_constants(vehicle)
        self.geometry, self._w = k.geometry, k.accel_matrix
        self._drag, self._mean_speed = k.drag, k.mean_speed
        z4 = lambda: np.zeros((4, n))  # noqa: E731
        self._cos_d, self._sin_d = np.ones((4, n)), z4()
        self._vwx, self._vwy = z4(), z4()
        self._sigma, self._tan_alpha, self._den = z4(), z4(), z4()
        self._body = np.zeros((8, n))
        self._accel3 = np.zeros((3, n))
        i, o = inputs, outputs
        self._omega, self._motor, self._brake = (i.wheel_speed.T, i.motor_torque.T,
                                                 i.brake_pressure.T)
        self._out_fx, self._out_fy = o.fx.T, o.fy.T
        self._roll_ay = i.ay
        """The lateral acceleration eq. (14)'s roll moment takes (fused: the learnt payload's)."""
        self._primed = False

    @property
    def primed(self) -> bool:
        """True once the first step after construction or a reset has run (a step is then
        :meth:`primed_calls`, which the facade may compile with its own)."""
        return self._primed

    def _reset_chain(self) -> None:
        for obs in (self.wheel, self.lateral, self.roll, self.velocity, self.stiffness):
            obs.reset()
        self._primed = False

    def _reset_chain_vehicles(self, mask: np.ndarray) -> None:
        """Restart the chain's observers where ``mask`` (n,) is True, from the current inputs
        (the facade's rare path after a non-finite state; allocates)."""
        vx = self._mean_speed @ self._omega
        self.wheel.reset_vehicles(mask, self._omega)
        self.lateral.reset_vehicles(mask)
        self.roll.reset_vehicles(mask)
        self.velocity.reset_vehicles(mask, vx, np.asarray(self.inputs.yaw_rate))

    def _prime(self) -> None:
        """First step: v_x = R_eff mean(omega), v_y = 0, r_hat = the measured yaw rate."""
        v = self.velocity
        np.matmul(self._mean_speed, self._omega, out=v.vx)
        v.vy.fill(0.0)
        np.copyto(v.r_hat, self.inputs.yaw_rate)
        self.wheel.start(self._omega)
        self._primed = True

    def _tire_calls(self) -> tuple:
        """Steps 1-4 of the module doc as bound calls: steering, F_x, slips, loads and
        stiffnesses, F_y (the wheel observer is started by :meth:`_prime`)."""
        i, v, p, wheel, geo = self.inputs, self.velocity, self.vehicle, self.wheel, self.geometry
        st = self.stiffness
        loads = ((bind(load_stiffness, st.params, i.ax, i.ay, st.load, st.c_sigma, st.c_alpha),)
                 if self.gains.lateral_force.load_dependent else ())
        return (
            bind(steering_cos_sin, i.steering_wheel_angle, p.steering_ratio, self._cos_d,
                 self._sin_d),
            wheel.bound_step(self._omega, self._motor, self._brake),
            bind(wheel_velocities, v.vx, v.vy, i.yaw_rate, geo.x, geo.y, self._cos_d,
                 self._sin_d, self._vwx, self._vwy),
            bind(slips, self._omega, self._vwx, self._vwy, p.effective_radius, self.gains.v_min,
                 self._sigma, self._tan_alpha, self._den),
        ) + loads + self._pre_lateral_calls() + (
            self.lateral.bound_step(self._lateral_fx(), self._sigma, self._tan_alpha,
                                    self._den, st.c_sigma, st.c_alpha),
        )

    def _pre_lateral_calls(self) -> tuple:
        """Calls between the stiffnesses at load and eq. (12) (none here; fused's)."""
        return ()

    def _lateral_fx(self) -> np.ndarray:
        """The F_x (4, n) eq. (12) reads: the wheel observer's here."""
        return self.wheel.force

    def _body_calls(self) -> tuple:
        """Steps 5-6 of the module doc as bound calls: total forces and yaw moment, roll."""
        i, lat = self.inputs, self.lateral
        return (
            bind(body_forces, self.wheel.force, lat.force, self._cos_d, self._sin_d, self._body),
            bind(total_forces, self._body, self._w, self.velocity.vx, self._drag, self._accel3),
            self.roll.bound_step(i.roll_rate, self._roll_ay),
        )


class Variant(Chain):
    """The paper's observer chain for n vehicles, reading ``inputs`` and writing ``outputs``."""

    def __init__(self, vehicle: VehicleParams, gains: Gains, n: int, dt: float, inputs,
                 outputs) -> None:
        super().__init__(vehicle, gains, n, dt, inputs, outputs)
        self.road = RoadAngleObserver(vehicle, gains.road_angles, n, dt)
        self._sequence = self._build_sequence()
        """The step's bound calls (the facade compiles them with its own,
        estimator.step_program)."""

    def reset(self) -> None:
        self._reset_chain()
        self.road.reset()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        """Restart only the vehicles where ``mask`` (n,) is True (the facade's rare path)."""
        self._reset_chain_vehicles(mask)
        self.road.reset_vehicles(mask)

    def step(self) -> None:
        if not self._primed:
            self._prime()
        for call in self._sequence:
            call()

    def primed_calls(self) -> tuple:
        """The bound calls of a step once primed (:meth:`Chain.primed`), in order."""
        return self._sequence

    def _build_sequence(self) -> tuple:
        i, o, v = self.inputs, self.outputs, self.velocity
        return self._tire_calls() + self._body_calls() + (
            v.bound_step(i.ax, i.ay, i.yaw_rate, self.roll.phi, self._accel3),
            self.road.bound_step(self.velocity.sliding_rows[:2]),
            bind(np.copyto, o.vx, v.vx),
            bind(np.copyto, o.vy, v.vy),
            bind(np.copyto, o.yaw_rate, v.r_hat),
            bind(np.copyto, o.roll, self.roll.phi),
            bind(np.copyto, o.grade, self.road.grade),
            bind(np.copyto, o.bank, self.road.bank),
            bind(np.copyto, self._out_fx, self.wheel.force),
            bind(np.copyto, self._out_fy, self.lateral.force),
            bind(sideslip, v.vx, v.vy, self.gains.v_min, o.beta),
        )
