"""sim/plant.yaml: the shipped file loads; a bad file names the file and the key."""

import pytest

from estimator.errors import ConfigError
from sim.plant_params import DEFAULT_PLANT, load_plant


def test_shipped_plant_parameters_load():
    p = load_plant()
    assert p.step == 0.001 and p.steps_per_sample == 10
    assert p.tire.relaxation_lat > p.tire.relaxation_long > 0


@pytest.mark.parametrize("old, new, key", [
    ("  relaxation_lat: 0.40", "  relaxation_lat: -0.40", "tire.relaxation_lat"),
    ("  lag: 0.012", "  lag: 0.012\n  lagg: 1.0", "motor.lagg"),
    ("  sample_rate: 100.0", "  sample_rate: 300.0", "integration.sample_rate"),
    ("    front: 17.63", "    front: fast", "tire.pky1.front"),
])
def test_bad_plant_file_names_file_and_key(edited, old, new, key):
    path = edited(DEFAULT_PLANT, old, new)
    with pytest.raises(ConfigError) as err:
        load_plant(path)
    assert err.value.file == str(path) and err.value.key == key
