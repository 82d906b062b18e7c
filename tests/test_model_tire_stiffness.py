"""model.tire_stiffness: C_sigma(F_z), C_alpha(F_z) of each wheel at its eq. (6) load, the
vehicle file's values at the static load, degressive, and close in shape to the plant's Magic
Formula tire (sim/tire.py) without taking anything from it."""

import numpy as np
import pytest

from estimator.conventions import G
from estimator.model.tire_stiffness import TireStiffness, load_stiffness, stiffness_at_load
from estimator.vehicle_config import load_vehicle
from sim.plant_params import load_plant
from sim.tire import MagicFormula
from sim.vehicles import reference_vehicle

VEHICLE = load_vehicle()


def _at(ax, ay, vehicle=VEHICLE):
    st = TireStiffness(vehicle, len(ax))
    load_stiffness(st.params, np.asarray(ax, float), np.asarray(ay, float), st.load, st.c_sigma,
                   st.c_alpha)
    return st


def test_static_load_gives_the_vehicle_files_stiffnesses():
    st = _at([0.0], [0.0])
    np.testing.assert_allclose(st.c_sigma[:, 0], VEHICLE.long_stiffness, rtol=1e-12)
    np.testing.assert_allclose(st.c_alpha[:, 0], VEHICLE.cornering_stiffness, rtol=1e-12)
    assert st.load[:, 0].sum() == pytest.approx(VEHICLE.mass * G)


def test_load_transfer_splits_the_stiffness_less_than_the_load():
    st = _at([0.0], [6.0])                         # left turn: the right wheels (1, 3) loaded
    load, c = st.load[:, 0], st.c_alpha[:, 0]
    assert c[1] > VEHICLE.cornering_stiffness[1] > c[0]
    assert 1.0 < c[1] / c[0] < load[1] / load[0]    # degressive
    assert c[0] + c[1] < 2 * VEHICLE.cornering_stiffness[0]  # the axle loses stiffness


def test_load_elasticity_at_nominal_and_the_ends():
    p = VEHICLE.cornering_peak_load
    st = _at([-0.01, 0.0, 0.01], [0.0, 0.0, 0.0])
    dlnc = np.log(st.c_alpha[0, 0] / st.c_alpha[0, 2])
    dlnf = np.log(st.load[0, 0] / st.load[0, 2])
    assert dlnc / dlnf == pytest.approx((2 * p - 2) / (2 * p - 1), rel=1e-4)
    st = _at([0.0, 0.0], [40.0, -40.0])           # one wheel lifted, one far past the peak
    assert st.c_alpha[0, 0] == 0.0 and st.c_sigma[0, 0] == 0.0
    peak = VEHICLE.cornering_stiffness[0] * p * p / (2 * p - 1)
    assert st.c_alpha[0, 1] == pytest.approx(peak)


@pytest.mark.parametrize("name", ("saloon", "compact", "suv"))
def test_shape_follows_the_plants_tire_within_five_percent(name):
    """C(u F_z,static)/C(F_z,static) of the estimator against K(u F_z,static)/K(F_z,static) of
    the plant's Magic Formula for u in 0.4-1.5, on every reference car."""
    ref = reference_vehicle(name)
    vehicle = load_vehicle(ref.vehicle_file)
    mf = MagicFormula(load_plant(ref.plant_file).tire)
    static = _at([0.0], [0.0], vehicle).load[:, 0]
    for u in np.linspace(0.4, 1.5, 12):
        truth = mf.stiffness(u * static) / mf.stiffness(static)
        for nominal, peak, row in ((vehicle.long_stiffness, vehicle.long_peak_load, 0),
                                   (vehicle.cornering_stiffness, vehicle.cornering_peak_load, 4)):
            ours = [stiffness_at_load(c, u, peak) / c for c in nominal]
            np.testing.assert_allclose(ours, truth[row:row + 4], rtol=0.05, err_msg=f"u={u:.2f}")
