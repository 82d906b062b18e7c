"""The two benchmark commands run end to end and write the documented JSON (small cases)."""

import json

from estimator.bench.accuracy import PER_WHEEL, SIGNALS
from estimator.cli import main


def test_accuracy_json_has_the_documented_shape(tmp_path, capsys):
    out = tmp_path / "acc.json"
    assert main(["bench", "accuracy", "--quick", "--maneuver", "standstill_banked",
                 "--variant", "wheel", "--variant", "fused", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    by_variant = doc["results"]["standstill_banked"]
    assert set(by_variant) == {"wheel", "fused"}
    for signals in by_variant.values():
        assert set(signals) == set(SIGNALS) | set(PER_WHEEL)
        for signal in SIGNALS:
            assert set(signals[signal]) == {"rms", "max"}
            assert 0.0 <= signals[signal]["rms"] <= signals[signal]["max"]
        for wheel in PER_WHEEL:
            value = signals[wheel]
            assert set(value) == {"rms", "bias", "peak", "rms_pct"}
            assert all(len(v) == 4 for v in value.values())
            assert all(abs(b) <= r for b, r in zip(value["bias"], value["rms"], strict=True))
    table = capsys.readouterr().out
    assert "| standstill_banked | fused |" in table and "vx [m/s]" in table
    assert "F_y rms [% of wheel peak]" in table


def test_robustness_reports_median_and_p95_per_variant(tmp_path, capsys):
    out = tmp_path / "rob.json"
    assert main(["bench", "robustness", "-n", "3", "--seconds", "4", "--maneuver", "coast_down",
                 "--variant", "ekf", "--variant", "fused", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["n"] == 3
    for stats in doc["results"]["coast_down"].values():
        for signal in SIGNALS:
            assert stats[signal]["median"] <= stats[signal]["p95"]
    assert "| coast_down | fused |" in capsys.readouterr().out


def test_a_manoeuvre_draws_the_same_vehicles_alone_as_among_others(tmp_path):
    """The perturbations of a manoeuvre come from the seed and its name, not from the order of
    the run: coast_down alone and after standstill_banked give the same figures."""
    alone, after = tmp_path / "alone.json", tmp_path / "after.json"
    common = ["bench", "robustness", "-n", "3", "--seconds", "2", "--variant", "wheel"]
    assert main(common + ["--maneuver", "coast_down", "--json", str(alone)]) == 0
    assert main(common + ["--maneuver", "standstill_banked", "--maneuver", "coast_down",
                          "--json", str(after)]) == 0
    first = json.loads(alone.read_text())["results"]["coast_down"]
    second = json.loads(after.read_text())["results"]["coast_down"]
    assert first == second
