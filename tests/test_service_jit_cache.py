"""Without a writable compiled-code cache every kernel is still made, and that is said once."""

from __future__ import annotations

import os
import subprocess
import sys

BUILD = """
import logging
logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
import estimator.jit, estimator.observers, estimator.service.loop, estimator.variants
import pkgutil, importlib
for pkg in ("estimator.model", "estimator.observers", "estimator.variants"):
    for m in pkgutil.iter_modules(importlib.import_module(pkg).__path__):
        importlib.import_module(f"{pkg}.{m.name}")
print("built")
"""


def test_no_cache_location_logs_one_warning_line():
    # numba finds no place for any function's cache (as where no directory is writable): the
    # only locator asked is IPython's, which declines outside IPython.
    env = dict(os.environ, NUMBA_CACHE_LOCATOR_CLASSES="IPythonCacheLocator")
    r = subprocess.run([sys.executable, "-c", BUILD], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "built"
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("WARNING estimator.jit: compiled-code cache unavailable")
    assert "NUMBA_CACHE_DIR" in lines[0]
