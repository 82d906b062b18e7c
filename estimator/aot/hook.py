"""The install hook: ``build_py`` also builds the AOT kernels (pyproject.toml ``cmdclass``).

Where the build environment has numba and the project's dependencies (``pip install
--no-build-isolation``, ``python -m build --no-isolation``), the kernels are compiled into the
wheel's ``estimator/aot/`` (into the checkout's for an editable install).  Where it cannot be
built (an isolated build environment holds only setuptools; no C compiler) the install goes on
without it, saying so, and the kernels are the JIT's until ``python -m estimator.aot.build`` is
run.  ``VSE4WID_AOT=0`` skips it.  This module imports setuptools and the standard library only.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import subprocess
import sys
from pathlib import Path

from setuptools.command.build_py import build_py


class BuildPy(build_py):
    """setuptools' build_py, then ``python -m estimator.aot.build`` into the build."""

    def run(self) -> None:
        super().run()
        if os.environ.get("VSE4WID_AOT", "1") == "0":
            self.warn("AOT kernels: not built (VSE4WID_AOT=0)")
            return
        missing = [m for m in ("numba", "numpy", "yaml", "cantools")
                   if importlib.util.find_spec(m) is None]
        if missing:
            self.warn(f"AOT kernels: not built: {', '.join(missing)} not in the build "
                      "environment (pip install --no-build-isolation, or run python -m "
                      "estimator.aot.build after the install); the kernels will be the JIT's")
            return
        source = Path(self.get_package_dir("estimator")).resolve().parent
        if self.editable_mode:
            out = Path(self.get_package_dir("estimator.aot")).resolve()
        else:
            out = Path(self.build_lib).resolve() / "estimator" / "aot"
        env = dict(os.environ, PYTHONPATH=str(source), ESTIMATOR_KERNELS="jit")
        r = subprocess.run([sys.executable, "-m", "estimator.aot.build", "--out", str(out)],
                           cwd=source, env=env, capture_output=True, text=True)
        said = [ln for ln in r.stderr.splitlines() if "AOT build:" in ln or "Error" in ln]
        last = (said or r.stderr.strip().splitlines() or [""])[-1]
        if r.returncode != 0:
            self.warn(f"AOT kernels: not built (the kernels will be the JIT's): {last}")
        else:
            self.announce(f"AOT kernels: {last}", level=logging.INFO)
