"""Estimator variants: each mode is one module here, named in :data:`VARIANTS`.

A variant module has (docs/architecture.md)::

    parse_gains(section, vehicle, dt) -> Gains      # frozen dataclass, checked at dt
    class Variant:
        def __init__(self, vehicle, gains, n, dt, inputs, outputs)   # allocate everything
        def step(self) -> None     # read inputs (already sanitised), write outputs in place
        def reset(self) -> None    # must restore every state step() touches: the facade
                                   # steps once on zeroed buffers to compile, then resets
        def reset_vehicles(self, mask) -> None   # optional (else the facade calls reset())
        input_fresh                # set by the facade: (n,) bools per input, fresh this step

Optionally a module may define ``DEPENDS``: a mapping output name -> tuple of input names, if
its outputs depend on the inputs differently from the facade's default table
(:data:`estimator.facade.DEPENDS`).

A new mode is one module and one line in :data:`VARIANTS`.
"""

from __future__ import annotations

import importlib
from types import ModuleType

VARIANTS: dict[str, str] = {
    "paper": "estimator.variants.paper",
    "ekf": "estimator.variants.ekf",
    "wheel": "estimator.variants.wheel",
    "fused": "estimator.variants.fused",
}
"""Mode name (``mode:`` in config/observer.yaml) -> module implementing it."""


def variant_module(mode: str) -> ModuleType:
    """The module of ``mode`` (KeyError for an unknown mode)."""
    return importlib.import_module(VARIANTS[mode])
