"""The plant imports nothing of the estimator but its data, conventions, checksum and
default-file modules, and estimator.jit with the estimator.aot modules it selects kernels
through (the compile policy: numpy's floating-point semantics, the cache or the ahead-of-time
build; no physics), with which its kernels are compiled like the observers'."""

import subprocess
import sys

ALLOWED = {"estimator", "estimator.vehicle_config", "estimator.conventions", "estimator.canbus",
           "estimator.canbus.e2e", "estimator.canbus.crc", "estimator.canbus.crc_checksum",
           "estimator.canbus.protection",
           "estimator.yamlfile", "estimator.errors", "estimator.jit",
           "estimator.aot", "estimator.aot.index", "estimator.aot.runtime",
           "estimator.aot.signature", "estimator.resources"}


def test_sim_imports_only_allowed_estimator_modules():
    code = ("import sys, sim.run, sim.truth, sim.maneuver; "
            "print('\\n'.join(m for m in sys.modules if m.split('.')[0] == 'estimator'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(out.stdout.split())
    assert "estimator.vehicle_config" in loaded          # the check sees estimator modules at all
    assert loaded <= ALLOWED, f"sim pulled in {sorted(loaded - ALLOWED)}"
