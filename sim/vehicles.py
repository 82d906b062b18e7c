"""The reference vehicles of the simulator: a name -> its estimator vehicle file and plant file.

Each car is a pair of files with the same keys: the shared physical quantities that the
estimator also reads (``config/vehicle.yaml`` format,
:func:`estimator.vehicle_config.load_vehicle`) and the plant-only ones (``sim/plant.yaml``
format, :func:`sim.plant_params.load_plant`).  All three send the same ``dbc/vehicle.dbc``
frames.  See docs/simulator.md (Reference vehicles).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from estimator.resources import CONFIG_DIR
from estimator.vehicle_config import DEFAULT_VEHICLE
from sim.plant_params import DEFAULT_PLANT

_ROOT = Path(__file__).resolve().parent.parent
_PLANTS = Path(__file__).resolve().parent / "plants"


@dataclass(frozen=True)
class ReferenceVehicle:
    """One simulated car: ``vehicle_file`` (estimator vehicle parameters) and ``plant_file``."""

    name: str
    vehicle_file: Path
    plant_file: Path
    description: str

    @property
    def files(self) -> str:
        """The two files, relative to the project root where they lie in it."""
        def rel(path: Path) -> str:
            return str(path.relative_to(_ROOT)) if path.is_relative_to(_ROOT) else str(path)
        return f"{rel(self.vehicle_file)} + {rel(self.plant_file)}"


REFERENCE_VEHICLES: dict[str, ReferenceVehicle] = {
    ref.name: ref for ref in (
        ReferenceVehicle("saloon", DEFAULT_VEHICLE, DEFAULT_PLANT,
                         "mid-size saloon, 1830 kg, wheelbase 2.66 m, CoG 0.52 m, 53 % front"),
        ReferenceVehicle("compact", CONFIG_DIR / "vehicles" / "compact.yaml",
                         _PLANTS / "compact.yaml",
                         "light compact, 1250 kg, wheelbase 2.50 m, CoG 0.60 m, soft (5.6 deg/g)"),
        ReferenceVehicle("suv", CONFIG_DIR / "vehicles" / "suv.yaml",
                         _PLANTS / "suv.yaml",
                         "heavy SUV, 2600 kg, wheelbase 3.05 m, CoG 0.68 m, 47 % front"),
    )
}
"""The shipped cars by name; the saloon first (the default everywhere)."""
DEFAULT_REFERENCE = "saloon"
ALL = "all"
"""``--vehicle all``: every reference vehicle."""


def reference_vehicle(name: str) -> ReferenceVehicle:
    """The reference vehicle ``name``; ValueError naming the known ones otherwise."""
    try:
        return REFERENCE_VEHICLES[name]
    except KeyError:
        raise ValueError(f"unknown vehicle {name!r}; known: "
                         f"{', '.join(REFERENCE_VEHICLES)}") from None


def select(name: str) -> list[ReferenceVehicle]:
    """``name`` as a list of one, or every reference vehicle for ``all``."""
    if name == ALL:
        return list(REFERENCE_VEHICLES.values())
    return [reference_vehicle(name)]
