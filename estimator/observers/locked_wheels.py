"""Longitudinal forces of wheels that do not turn: locked in a slide, or held by the brakes.

Eq. (7) sees a tire's force through the wheel's acceleration under a known torque.  A wheel
that does not turn (|omega_i| < OMEGA_STOP, :mod:`estimator.model.geometry`) shows neither:
its brake torque is the stiction's (anything up to k_b p), and :mod:`.wheel_force`'s smoothed
brake sign takes it as 0, so eqs. (9)-(11) read about 0 for a force of thousands of newtons.
What the car still measures is the sum of its tire forces, eq. (3)'s longitudinal line with
the specific force f_x (:mod:`.pitch`) and the aerodynamic drag C_x v_x |v_x|:
    sum_i F_x,i = M f_x + C_x v_x |v_x|,        M = sum_i F_z,i / g   (eq. (6) loads).
Two cases take the stopped wheels' share of it (``out_fx`` holds the other wheels' forces of
:mod:`.estimate_outputs` on entry):

* **Sliding** (|v_x| >= V_STOP): a locked tire slides at the road's friction, F_x,i =
  -mu F_z,i sign(v_x), the same mu under every locked wheel (one road, or one side of a split):
  the locked wheels carry the sum less the rolling wheels' observed forces, shared by their
  loads.  Four locked wheels: F_x,i = F_z,i / sum_j F_z,j (M f_x + C_x v_x |v_x|).
* **Held** (all four stopped, |v_x| < V_STOP): each corner holds its force by the deflection
  its compliance took at the stop (tire carcass C_sigma / sigma in series with the brake's and
  the suspension's fore-aft compliance).  The body settling on the held wheels moves the four
  corners alike, so each force changes by its corner's share of the change of the sum; the
  corners' stiffnesses are not in the vehicle file and are taken equal (the simulator's are
  within 3 %: a 0.12 m relaxation length's 600-670 kN/m per tire in series with the brake's
  200 kN/m):
      F_x,i = F_x,i(0) + (sum_j F_x,j - sum_j F_x,j(0)) / 4,
  (0) the outputs of the last step before the hold at which the wheels' forces were known:
  the car moving (|v_x| >= V_STOP), or its wheels turning for ROLL_TIME (a car creeping).  A
  wheel that turns for a step or two within a hold (the body's rebound winds the brakes'
  stiction springs: the compact's wheels turn back at 1 rad/s for 20-40 ms after its stop) is
  no new deflection.  Hard braking on a 6 % slope leaves the
  front tires holding about 990 N backwards and the rear pushing 450 N forwards, where the
  loads' share would give 290 and 245 N both backwards.  A hold with no step before it (a start
  at rest) has no deflections to remember: F_x,i = F_z,i / sum_j F_z,j sum_j F_x,j.
State: ``fx_held`` (4) N, the forces of that step; ``history`` 1 once there was one since the
last reset; ``rolling`` s counted while the car is slow with its wheels not all stopped,
from 0 at each hold (moving does not count it, nor restart it).
"""

from __future__ import annotations

import numpy as np

from estimator.conventions import G
from estimator.jit import kernel
from estimator.model.geometry import OMEGA_STOP, V_STOP
from estimator.observers.block import Block, record, row_starts
from estimator.vehicle_config import VehicleParams

ROLL_TIME = 0.3
"""s: wheels turning this long at |v_x| < V_STOP are a creeping car whose observed forces a
later hold starts from (the rebound of a stop turns them for tens of ms)."""

LAYOUT = (("fx_held", 4), ("history", 1), ("rolling", 1))
FX_HELD, HISTORY, ROLLING = row_starts(LAYOUT)

PARAMS = np.dtype([("drag_coefficient", "f8"), ("dt", "f8")])


def locked_wheel_params(vehicle: VehicleParams, dt: float) -> np.ndarray:
    return record(PARAMS, drag_coefficient=vehicle.drag_coefficient, dt=dt)


@kernel
def locked_wheel_forces(state, params, omega, velocity, load, f_x, out_fx):
    """``out_fx`` (4, n), N, of the wheels with |omega_i| < OMEGA_STOP (``omega`` (4, n)
    rad/s) rewritten from the force sum (module doc), with ``velocity`` (3, n) [v_x; ...] m/s,
    eq. (6) ``load`` (4, n) N and f_x (n,) m/s^2; the others kept."""
    p = params[0]
    for k in range(f_x.shape[0]):
        vx = velocity[0, k]
        load_sum = 0.0
        for i in range(4):
            load_sum += load[i, k]
        total = load_sum * (1.0 / G) * f_x[k] + p.drag_coefficient * vx * abs(vx)
        stopped = 0
        for i in range(4):
            if abs(omega[i, k]) < OMEGA_STOP:
                stopped += 1
        slow = abs(vx) < V_STOP
        if stopped == 4 and slow:
            state[ROLLING, k] = 0.0
            if state[HISTORY, k] > 0.5:
                held_sum = 0.0
                for i in range(4):
                    held_sum += state[FX_HELD + i, k]
                for i in range(4):
                    out_fx[i, k] = state[FX_HELD + i, k] + (total - held_sum) * 0.25
            else:
                for i in range(4):
                    out_fx[i, k] = load[i, k] / load_sum * total
            continue
        if stopped > 0 and not slow:
            rest, locked_load = total, 0.0
            for i in range(4):
                if abs(omega[i, k]) < OMEGA_STOP:
                    locked_load += load[i, k]
                else:
                    rest -= out_fx[i, k]
            for i in range(4):
                if abs(omega[i, k]) < OMEGA_STOP:
                    out_fx[i, k] = load[i, k] / locked_load * rest
        if slow:
            state[ROLLING, k] += p.dt
            if state[ROLLING, k] < ROLL_TIME:
                continue
        for i in range(4):
            state[FX_HELD + i, k] = out_fx[i, k]
        state[HISTORY, k] = 1.0


@kernel
def sliding_fx(omega, velocity, last_fx, observed_fx, out):
    """The F_x (4, n), N, that eq. (12) and the friction bound read, into ``out``: a wheel with
    |omega_i| < OMEGA_STOP while the car slides (|v_x| >= V_STOP) takes its slide force of
    the last step (``last_fx``, this module's output), the others the wheel observer's
    ``observed_fx``.  Eq. (12) is the Coulomb direction of a sliding tire's force, F_y / F_x =
    C_alpha tan(alpha) / (C_sigma sigma), mu cancelled; with eq. (7)'s F_x of about 0 it gave
    a locked tire no lateral force, whatever its slip angle, and v_y was left to the
    accelerometer's bias (braking_downhill, b_y 0.15 m/s^2: v_y 0.25 m/s off after the
    4.5 s slide)."""
    for k in range(omega.shape[1]):
        slide = abs(velocity[0, k]) >= V_STOP
        for i in range(4):
            if slide and abs(omega[i, k]) < OMEGA_STOP:
                out[i, k] = last_fx[i, k]
            else:
                out[i, k] = observed_fx[i, k]


class LockedWheels:
    """The stopped wheels' forces for n vehicles: ``state`` (Block of LAYOUT), ``params``."""

    def __init__(self, vehicle: VehicleParams, n: int, dt: float) -> None:
        self.state = Block(LAYOUT, n)
        self.params = locked_wheel_params(vehicle, dt)

    def reset(self) -> None:
        self.state.restart()

    def reset_vehicles(self, mask: np.ndarray) -> None:
        self.state.restart(None, mask)
