"""Ground-truth files: CSV (one header row ``name [unit]``, per-wheel columns ``name_fl`` ..
``name_rr``) or NumPy ``.npz`` (one array per key), chosen by suffix; :func:`read_truth` reads
either back into the dict of :attr:`sim.run.SimResult.truth`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from estimator.conventions import WHEELS

UNITS: dict[str, str] = {
    "t": "s", "vx": "m/s", "vy": "m/s", "beta": "rad", "yaw_rate": "rad/s", "roll": "rad",
    "roll_rate": "rad/s", "pitch": "rad", "grade": "rad", "bank": "rad", "distance": "m",
    "ax": "m/s^2", "ay": "m/s^2", "az": "m/s^2", "steering_wheel_angle": "rad",
    "mu": "-", "fx": "N", "fy": "N", "fz": "N", "slip": "-", "sideslip": "rad",
    "wheel_speed": "rad/s", "motor_torque": "N*m", "brake_torque": "N*m", "brake_pressure": "Pa",
    "steer": "rad",
}
"""Unit of every truth key (docs/simulator.md describes each)."""


def write_truth(path: str | Path, truth: dict[str, np.ndarray]) -> Path:
    """Write one run's truth (arrays over samples, per-wheel ones (samples, 4)) to ``path``."""
    path = Path(path)
    if path.suffix == ".npz":
        np.savez(path, **truth)
        return path
    if path.suffix != ".csv":
        raise ValueError(f"truth file must end in .csv or .npz, got {path.name!r}")
    names, cols = [], []
    for key in ["t"] + [k for k in truth if k != "t"]:
        arr = np.asarray(truth[key])
        if arr.ndim == 2:
            for i, w in enumerate(WHEELS):
                names.append(f"{key}_{w} [{UNITS.get(key, '')}]")
                cols.append(arr[:, i])
        else:
            names.append(f"{key} [{UNITS.get(key, '')}]")
            cols.append(arr)
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=",".join(names), comments="",
               fmt="%.9g")
    return path


def read_truth(path: str | Path) -> dict[str, np.ndarray]:
    """Read a truth file written by :func:`write_truth` (either format)."""
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    with path.open(encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    names = [h.split(" [")[0] for h in header]
    out: dict[str, np.ndarray] = {}
    i = 0
    while i < len(names):
        name = names[i]
        base, _, wheel = name.rpartition("_")
        if wheel == WHEELS[0] and names[i:i + 4] == [f"{base}_{w}" for w in WHEELS]:
            out[base] = data[:, i:i + 4].copy()
            i += 4
        else:
            out[name] = data[:, i].copy()
            i += 1
    return out
