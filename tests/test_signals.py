"""The signal catalogue (estimator.signals) against what derives from it and the output DBC."""

from __future__ import annotations

from pathlib import Path

import cantools

from estimator import signals
from estimator.calibration.schema import QUANTITIES
from estimator.facade import INPUTS, OUTPUTS, Estimator
from estimator.observer_config import load_observer_config
from estimator.service.estimates import COLUMNS, ESTIMATES, FLAGS, UNITS, flag_of
from estimator.vehicle_config import load_vehicle

ESTIMATOR_DBC = Path(__file__).resolve().parent.parent / "dbc" / "estimator.dbc"


def _dbc_signal_names() -> set[str]:
    db = cantools.database.load_file(str(ESTIMATOR_DBC))
    return {s.name for m in db.messages for s in m.signals}


def _stems(entry, prefix: str = "") -> tuple[str, ...]:
    stem = prefix + entry.dbc
    return (stem,) if entry.width == 1 else signals.per_wheel(stem, upper=True)


def test_every_input_has_its_stale_bits_in_the_output_dbc_and_no_other_exists():
    names = _dbc_signal_names()
    expected = {s for i in signals.INPUTS for s in _stems(i, "Stale_")}
    assert expected <= names
    assert {n for n in names if n.startswith("Stale_")} == expected


def test_every_output_has_its_value_and_status_signals_in_the_output_dbc():
    names = _dbc_signal_names()
    for o in signals.OUTPUTS:
        assert set(_stems(o)) <= names, o.name
        assert {f"Valid_{o.dbc}", f"Saturated_{o.dbc}"} <= names, o.name
    flags = {n.partition("_")[2] for n in names if n.startswith(("Valid_", "Saturated_"))}
    # and the self-calibration's validity bits (estimator.calibration.schema), no other
    assert flags == {o.dbc for o in signals.OUTPUTS} | {q.dbc for q in QUANTITIES}
    assert not {f"Saturated_{q.dbc}" for q in QUANTITIES} & names


def test_facade_buffers_follow_the_catalogue():
    assert [n for n, _ in INPUTS] == [i.name for i in signals.INPUTS]
    assert [n for n, _ in OUTPUTS] == [o.name for o in signals.OUTPUTS]
    est = Estimator(load_vehicle(), load_observer_config(mode="paper"), n=3)
    for i in signals.INPUTS:
        shape = (3,) if i.width == 1 else (3, 4)
        assert getattr(est.inputs, i.name).shape == shape
    for o in signals.OUTPUTS:
        assert getattr(est.valid, o.name).shape == (3,)


def test_estimate_columns_units_and_flags_follow_the_catalogue():
    assert ESTIMATES[:7] == ("vx", "vy", "beta", "yaw_rate", "roll", "grade", "bank")
    assert ESTIMATES[7:] == sum((signals.per_wheel(stem) for stem in (
        "fx", "fy", "friction_use", "mu_peak", "mu_confidence")), ())
    assert FLAGS == tuple(o.name for o in signals.OUTPUTS)
    assert COLUMNS == ("t",) + ESTIMATES + tuple(f"valid_{f}" for f in FLAGS)
    assert UNITS["fy_rr"] == "N" and UNITS["beta"] == "rad" and UNITS["vx"] == "m/s"
    assert flag_of("fx_rl") == "fx" and flag_of("yaw_rate") == "yaw_rate"


def test_dependencies_name_known_inputs_only():
    known = {i.name for i in signals.INPUTS}
    for o in signals.OUTPUTS:
        assert o.depends and set(o.depends) <= known, o.name


def test_the_can_mapping_and_the_decoder_derive_from_the_catalogue():
    from estimator.canbus import mapping, output_spec
    from estimator.canbus.decoder import REASONS

    names = [f"{i.name}_{w}" if i.width == 4 else i.name
             for i in signals.INPUTS for w in (("fl", "fr", "rl", "rr") if i.width == 4 else ("",))]
    assert list(mapping.INPUTS) == names
    assert {k.attribute for k in mapping.INPUTS.values()} == {i.name for i in signals.INPUTS}
    assert [k for k, v in mapping.INPUTS.items() if not v.required] == [
        *signals.per_wheel("motor_torque"), *signals.per_wheel("brake_pressure"), "roll_rate"]
    assert set(output_spec.ESTIMATE_FLAGS.values()) == {o.name for o in signals.OUTPUTS}
    assert len(output_spec.OUTPUT_ESTIMATES) == len(signals.columns(signals.OUTPUTS))
    assert REASONS == signals.REJECT_REASONS
