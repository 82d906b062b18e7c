"""``--vehicle`` on sim, demo and the two benches reaches the plant and the estimator: the
estimator in that run has the chosen car's mass, the JSON is keyed by vehicle, a bad name is a
clear error (exit 2)."""

import json

import numpy as np
import pytest

from estimator.bench.accuracy import PER_WHEEL, SIGNALS, service_for
from estimator.cli import main
from estimator.conventions import G
from estimator.service_config import load_service_config
from estimator.vehicle_config import load_vehicle
from sim.truth import read_truth
from sim.vehicles import REFERENCE_VEHICLES

MASS = {name: load_vehicle(ref.vehicle_file).mass for name, ref in REFERENCE_VEHICLES.items()}


def test_reference_masses_differ():
    assert MASS == {"saloon": 1830.0, "compact": 1250.0, "suv": 2600.0}


def test_sim_vehicle_name_runs_that_cars_plant(tmp_path):
    truth = tmp_path / "truth.npz"
    assert main(["sim", "--maneuver", "coast_down", "--vehicle", "suv",
                 "--truth", str(truth)]) == 0
    fz = read_truth(truth)["fz"]
    assert fz[0].sum() == pytest.approx(MASS["suv"] * G, rel=1e-3)


def test_accuracy_vehicle_reaches_the_estimator(tmp_path, capsys):
    out = tmp_path / "acc.json"
    assert main(["bench", "accuracy", "--quick", "--maneuver", "standstill_banked",
                 "--variant", "fused", "--variant", "wheel", "--vehicle", "compact",
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert "results" not in doc and set(doc["vehicles"]) == {"compact"}
    compact = doc["vehicles"]["compact"]
    assert compact["estimator_mass_kg"] == {"fused": MASS["compact"], "wheel": MASS["compact"]}
    assert compact["vehicle_file"].endswith("config/vehicles/compact.yaml")
    signals = compact["results"]["standstill_banked"]["fused"]
    assert set(signals) == set(SIGNALS) | set(PER_WHEEL)
    assert "vehicle compact" in capsys.readouterr().out


def test_accuracy_vehicle_all_keys_every_car(tmp_path):
    out = tmp_path / "acc.json"
    assert main(["bench", "accuracy", "--quick", "--maneuver", "standstill_banked",
                 "--variant", "fused", "--vehicle", "all", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert list(doc["vehicles"]) == ["saloon", "compact", "suv"]
    for name, entry in doc["vehicles"].items():
        assert entry["estimator_mass_kg"] == {"fused": MASS[name]}
        assert set(entry["results"]["standstill_banked"]["fused"]) == set(SIGNALS) | set(PER_WHEEL)


def test_robustness_vehicle_perturbs_that_car(tmp_path, capsys):
    out = tmp_path / "rob.json"
    assert main(["bench", "robustness", "-n", "2", "--seconds", "4", "--maneuver", "coast_down",
                 "--variant", "fused", "--vehicle", "suv", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert "results" not in doc and set(doc["vehicles"]) == {"suv"}
    stats = doc["vehicles"]["suv"]["results"]["coast_down"]["fused"]
    assert all(stats[s]["median"] <= stats[s]["p95"] for s in SIGNALS)
    assert "vehicle suv" in capsys.readouterr().out


def test_demo_vehicle_runs_the_estimator_with_that_car(capsys):
    assert main(["demo", "--maneuver", "standstill_banked", "--vehicle", "compact"]) == 0
    out = capsys.readouterr().out
    assert "config/vehicles/compact.yaml (1250 kg)" in out


@pytest.mark.parametrize("command", [["sim", "--maneuver", "coast_down"], ["demo"],
                                     ["bench", "accuracy"], ["bench", "robustness"]])
def test_unknown_vehicle_is_refused_with_the_known_names(command, capsys):
    assert main([*command, "--vehicle", "lorry"]) == 2
    assert "unknown vehicle 'lorry'; known: saloon, compact, suv" in capsys.readouterr().err


def test_service_for_rederives_the_observer_for_the_car_and_mode():
    service = load_service_config()
    assert service_for(service) is service
    suv = service_for(service, REFERENCE_VEHICLES["suv"].vehicle_file, "paper")
    assert suv.vehicle.mass == MASS["suv"] and suv.observer.mode == "paper"
    assert set(suv.observer.gains) == {"paper"} and suv.observer.dt == service.observer.dt
    assert suv.inputs is not service.inputs          # wheel radius 0.37 m: mapping resolved again
    scale = {n: s.gain for n, s in suv.inputs.signals.items()}
    assert scale == {n: s.gain for n, s in service.inputs.signals.items()}   # rpm: no radius
    assert np.all(suv.vehicle.cornering_stiffness != service.vehicle.cornering_stiffness)
