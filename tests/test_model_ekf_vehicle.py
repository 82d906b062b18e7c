"""The ekf mode's vehicle model: every Jacobian it gives the filter against central differences
of its own process and measurement functions, and the measurement functions' numbers at rest."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from estimator.filters.ekf import new_filter
from estimator.model import ekf_vehicle as m
from estimator.variants.records import SensorInputs
from estimator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
GAINS = SimpleNamespace(r_omega=0.1, r_accel=0.2, r_yaw=0.01, r_roll_rate=0.01, slip_std=0.1,
                        slip_rel=0.2, lat_std=0.1, lat_rel=0.2, gate=3.0, util_max=0.5,
                        slip_max=0.2, mu_max=1.0)
DT = 0.01
C = m.constants(VEHICLE, GAINS, DT)


def _setup(swa=0.6, brake=0.0):
    rng = np.random.default_rng(7)
    x = np.zeros(m.K)
    x[[m.VX, m.VY, m.R]] = [18.0, 0.4, 0.3]
    x[m.W:m.W + 4] = 18.0 / VEHICLE.effective_radius + rng.normal(0.0, 0.5, 4)
    x[m.FX:m.FX + 4] = rng.normal(300.0, 100.0, 4)
    x[[m.FYF, m.FYR]] = [2500.0, 2000.0]
    x[[m.GRADE, m.BANK, m.PHI, m.PHID]] = [0.03, -0.02, 0.02, 0.05]
    col = np.ones((4, 1))
    inp = SensorInputs(omega=x[m.W:m.W + 4].reshape(4, 1).copy(), motor=80.0 * col,
                       brake=brake * col, ax=np.array([1.2]), ay=np.array([5.0]),
                       yaw_rate=np.array([0.3]), roll_rate=np.array([0.05]),
                       swa=np.array([swa]))
    f, w = new_filter(1, m.K), m.new_work(1)
    f.x[0] = x
    w.started[0] = True
    m.wheel_inputs(f, inp, C, w, 0)
    return f, w, inp


def _central(fun, x, eps):
    cols = []
    for j in range(m.K):
        step = eps * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += step
        down[j] -= step
        cols.append((fun(up) - fun(down)) / (2 * step))
    return np.array(cols).T


def test_process_jacobian_is_the_derivative_of_the_process():
    f, w, inp = _setup()
    F = np.zeros((1, m.K, m.K))
    m.jacobian_constant_part(F, VEHICLE, DT)
    x0 = f.x[0].copy()

    def after(x):
        f.x[0] = x
        m.process(f, F, inp, C, w, 0)
        return f.x[0].copy()

    after(x0)
    F_model = F[0].copy()
    numeric = _central(after, x0, 1e-6)
    np.testing.assert_allclose(F_model, numeric, rtol=1e-6, atol=1e-9)
    # the derivatives that carry the physics are there (eqs. (1), (2), (7), (13))
    assert F_model[m.W, m.FX] == pytest.approx(-DT * VEHICLE.effective_radius
                                               / VEHICLE.wheel_inertia)
    assert F_model[m.R, m.FYR] == pytest.approx(-DT * VEHICLE.l_rear / VEHICLE.yaw_inertia)


def test_locked_wheel_neither_predicts_nor_feels_its_force():
    f, w, inp = _setup(brake=40e5)
    inp.omega[0, 0] = 0.3                        # braked and slower than OMEGA_BRAKE
    m.wheel_inputs(f, inp, C, w, 0)
    assert w.locked[:, 0].tolist() == [True, False, False, False]
    assert f.x[0, m.W] == 0.3                    # its state is the sensor's
    F = np.zeros((1, m.K, m.K))
    m.process(f, F, inp, C, w, 0)
    assert f.x[0, m.W] == 0.3 and w.xd[0, m.W] == 0.0


@pytest.mark.parametrize("name", ["accel_x", "accel_y", "slip0", "slip3", "front", "rear"])
def test_measurement_rows_are_the_derivatives_of_the_measurements(name):
    """Each function returns e = z - h(x) and writes dh/dx: the row is -de/dx."""
    f, w, inp = _setup()
    m.friction_use(f, inp, C, w, 0)
    delta = inp.swa[0] * C.steer[0]

    def innovation(x):
        f.x[0] = x
        if name == "accel_x":
            return m.accel_x(f, inp, C, w, 0)
        if name == "accel_y":
            return m.accel_y(f, inp, C, w, 0)
        if name.startswith("slip"):
            return m.slip(f, C, w, 0, int(name[-1]))[0]
        vxg = max(abs(x[m.VX]), m.V_MIN)
        return m.lateral(f, C, w, 0, name == "front", delta, vxg, 1.0)[0]

    x0 = f.x[0].copy()
    numeric = -_central(lambda x: np.array([innovation(x)]), x0, 1e-6)[0]
    innovation(x0)
    np.testing.assert_allclose(w.h[0], numeric, rtol=1e-6, atol=1e-9)


def test_measurements_of_a_car_at_rest_on_the_level():
    f, w, inp = _setup(swa=0.0)
    f.x[0] = 0.0
    inp.ax[0] = inp.ay[0] = 0.0
    m.wheel_inputs(f, inp, C, w, 0)
    assert m.accel_x(f, inp, C, w, 0) == 0.0
    assert m.accel_y(f, inp, C, w, 0) == 0.0
    e, var, use = m.slip(f, C, w, 0, 1)
    assert e == 0.0 and var == pytest.approx(GAINS.slip_std ** 2) and use
    m.friction_use(f, inp, C, w, 0)
    # the loads of eq. (6) sum to m g at rest
    assert w.fz[:, 0].sum() == pytest.approx(VEHICLE.mass * 9.80665, rel=1e-12)
    e, var, use = m.lateral(f, C, w, 0, True, 0.0, m.V_MIN, 0.0)
    assert e == 0.0 and var == pytest.approx(GAINS.lat_std ** 2) and use


def test_saturated_tire_is_not_used_as_a_linear_pseudo_measurement():
    f, w, inp = _setup()
    f.x[0, m.FX] = 0.9 * VEHICLE.mass * 9.80665 / 4     # friction use ~0.9 > util_max
    m.friction_use(f, inp, C, w, 0)
    assert w.util[0, 0] > GAINS.util_max
    assert not m.slip(f, C, w, 0, 0)[2]
    assert m.slip(f, C, w, 0, 2)[2]
    f.x[0, m.FYF] = 0.6 * VEHICLE.mass * 9.80665          # beyond mu util_max of the axle load
    assert not m.lateral(f, C, w, 0, True, 0.0, 18.0, 1.0)[2]
    assert math.isfinite(m.lateral(f, C, w, 0, False, 0.0, 18.0, 1.0)[0])
