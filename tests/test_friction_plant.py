"""The friction estimate on the plant: wherever ``mu_confidence`` > 0 (the estimate claims
validity) the peak mu is within 0.1 of the road's mu under that wheel, on every manoeuvre of
every reference vehicle, seeds 0 and 1; the manoeuvres that take a wheel through its peak
slowly enough (split-mu and downhill braking) do get claims."""

import numpy as np
import pytest

from estimator.facade import INPUTS, Estimator
from estimator.observer_config import load_observer_config
from estimator.vehicle_config import load_vehicle
from sim.maneuver import list_maneuvers
from sim.run import simulate_batch
from sim.vehicles import REFERENCE_VEHICLES

SEEDS = (0, 1)
TOLERANCE = 0.1
CLAIMING = ("split_mu_braking", "braking_downhill")
"""Manoeuvres whose wheels pass their peak slowly enough for a claim on every vehicle."""


def claims(maneuver: str, ref) -> tuple[np.ndarray, np.ndarray]:
    """(claimed, |mu_peak - road mu|) per step, seed and wheel, fused, through the facade."""
    vehicle = load_vehicle(ref.vehicle_file)
    sim = simulate_batch(maneuver, list(SEEDS), vehicle=ref.vehicle_file, plant=ref.plant_file)
    est = Estimator(vehicle, load_observer_config(vehicle=vehicle, mode="fused"), len(SEEDS))
    steps = sim.sensors["ax"].shape[1]
    claimed = np.zeros((steps, len(SEEDS), 4), dtype=bool)
    error = np.zeros((steps, len(SEEDS), 4))
    for k in range(steps):
        for name, _ in INPUTS:
            getattr(est.inputs, name)[:] = sim.sensors[name][:, k]
        est.step()
        claimed[k] = (est.outputs.mu_confidence > 0) & est.valid.mu_peak[:, None]
        error[k] = np.abs(est.outputs.mu_peak - sim.truth["mu"][:, k])
    return claimed, error


@pytest.mark.parametrize("name", list(REFERENCE_VEHICLES))
def test_claimed_mu_is_within_a_tenth_of_the_road(name):
    ref = REFERENCE_VEHICLES[name]
    worst, fractions = {}, {}
    for man in list_maneuvers():
        claimed, error = claims(man, ref)
        worst[man] = float(error[claimed].max()) if claimed.any() else 0.0
        fractions[man] = float(claimed.mean())
    assert all(w <= TOLERANCE for w in worst.values()), (worst, fractions)
    assert all(fractions[man] > 0.005 for man in CLAIMING), fractions
