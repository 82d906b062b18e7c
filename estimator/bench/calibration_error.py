"""The self-calibration's learnt values against the perturbed plant's truth (robustness bench).

The robustness bench perturbs each plant against the vehicle file (:mod:`.robustness`); what
a perfect learner would then hold, per name of ``estimator.calibration.schema.QUANTITIES``:

  * ``radius_scale`` (per wheel) = 1 / (1 + e_R): the sensor reports (1 + e_R) times the true
    wheel speed omega, the estimator takes v = omega_measured R_file radius_scale, and the
    plant's wheel rolls at v = omega R_file;
  * ``ax_bias``, ``ay_bias`` (m/s^2), ``yaw_rate_bias`` (rad/s) = the plant's
    ``imu_bias_ax``, ``imu_bias_ay``, ``imu_bias_yaw_rate`` (measured = true + bias);
  * ``mass_scale`` = the plant's mass / the vehicle file's;
  * ``cornering_scale`` (front, rear axle) = the plant's ``cornering_scale`` on both axles
    times the stiffening of its tires by its own mass: the Magic Formula's
    K_y = pky1 F_z0 sin(2 atan(F_z / (pky2 F_z0))) grows with the load, and eq. (12) needs the
    stiffness at the car's load, sin(2 atan(q / pky2)) / sin(2 atan(1 / pky2)) for a mass q
    times the file's (the plant tire's own K_y is also a few percent above the vehicle file's
    C_alpha at nominal load, docs/simulator.md: a learner of the true stiffness reads that
    much higher).

``radius_relative`` (per wheel) is ``radius_scale`` over the mean of the car's four: what the
learner of relative radii holds against the truth's relative radii, the common scale (which it
does not learn: docs/calibration.md) taken out.

:func:`learnt_errors` gives, per quantity, the median and 95th percentile of
|learnt - truth| over every vehicle and element (wheel, axle), the same over the vehicles
that report the value valid, the fraction valid, and the error of the untrained value (what
the estimator holds before the prelude) for comparison.
"""

from __future__ import annotations

import numpy as np


def calibration_truth(pert: dict[str, np.ndarray], radius: np.ndarray, vehicle,
                      pky2: float) -> dict[str, np.ndarray]:
    """The values a perfect learner would hold for the plants of ``pert`` (the overrides of
    :func:`.robustness.perturbations`) and wheel-speed scale errors ``radius`` (n, 4) -,
    against ``vehicle`` (the estimator's VehicleParams), ``pky2`` the plant tire's (-);
    shapes (n,) or (n, width)."""
    q = pert["mass"] / vehicle.mass
    scale = pert["cornering_scale"] * (np.sin(2.0 * np.arctan(q / pky2))
                                       / np.sin(2.0 * np.arctan(1.0 / pky2)))
    return {
        "radius_scale": 1.0 / (1.0 + radius),
        "ax_bias": pert["imu_bias_ax"],
        "ay_bias": pert["imu_bias_ay"],
        "yaw_rate_bias": pert["imu_bias_yaw_rate"],
        "mass_scale": q,
        "cornering_scale": np.stack([scale, scale], axis=1),
    }


def _abs_error(values, true: np.ndarray) -> np.ndarray:
    """|values - true|, values reshaped to the truth's (n,) or (n, width)."""
    return np.abs(np.asarray(values, dtype=float).reshape(true.shape) - true)


def _stats(err: np.ndarray) -> tuple[float, float]:
    """Median and 95th percentile of ``err`` (NaN, NaN when empty)."""
    if err.size == 0:
        return float("nan"), float("nan")
    return float(np.median(err)), float(np.percentile(err, 95))


def learnt_errors(learnt: dict[str, np.ndarray], valid: dict[str, np.ndarray],
                  truth: dict[str, np.ndarray],
                  nominal: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """Per quantity of ``truth`` that ``learnt`` holds (values (n,) or (n, width), ``valid``
    (n,) bool): "median", "p95" of |learnt - truth| over every vehicle and element,
    "median_valid", "p95_valid" over the vehicles valid (NaN if none), "valid" the fraction
    valid, "nominal_median", "nominal_p95" of |nominal - truth| with ``nominal`` what an
    untrained estimator holds (its snapshot before the prelude).  Units are the quantity's
    (-, m/s^2, rad/s)."""
    out: dict[str, dict[str, float]] = {}
    for name, true in truth.items():
        if name not in learnt:
            continue
        ok = np.asarray(valid[name], dtype=bool).reshape(true.shape[0])
        out[name] = _errors(learnt[name], true, ok, nominal[name])
        if name == "radius_scale":
            out["radius_relative"] = _errors(
                _relative(learnt[name], true), _relative(true, true), ok,
                _relative(nominal[name], true))
    return out


def _relative(values, true: np.ndarray) -> np.ndarray:
    """Per-wheel ``values`` (reshaped to ``true``'s (n, 4)) over each vehicle's mean of the
    four: the relative radii, without the common scale."""
    x = np.asarray(values, dtype=float).reshape(true.shape)
    return x / x.mean(axis=1, keepdims=True)


def _errors(values, true: np.ndarray, ok: np.ndarray, nominal) -> dict[str, float]:
    """One quantity's entry of :func:`learnt_errors`."""
    err = _abs_error(values, true)
    median, p95 = _stats(err.ravel())
    median_valid, p95_valid = _stats(err[ok].ravel())
    nominal_median, nominal_p95 = _stats(_abs_error(nominal, true).ravel())
    return {"median": median, "p95": p95, "median_valid": median_valid,
            "p95_valid": p95_valid, "valid": float(ok.mean()),
            "nominal_median": nominal_median, "nominal_p95": nominal_p95}


def table_rows(maneuver: str, mode: str, errors: dict[str, dict]) -> list[str]:
    """Markdown rows of :func:`learnt_errors` (header: :data:`TABLE_HEADER`)."""
    return [f"| {maneuver} | {mode} | {name} | {e['nominal_median']:.3g} / "
            f"{e['nominal_p95']:.3g} | {e['median']:.3g} / {e['p95']:.3g} | "
            f"{e['valid']:.0%} | {e['median_valid']:.3g} / {e['p95_valid']:.3g} |"
            for name, e in errors.items()]


TABLE_HEADER = ("| manoeuvre | variant | quantity | untrained | learnt | valid | learnt, valid |\n"
                "|---|---|---|---|---|---|---|")
"""Header of :func:`table_rows`: |error| median / 95th percentile of the untrained value, of
the learnt value (every vehicle), the fraction valid and the learnt value's over the valid
ones."""
