"""PNG figures of the accuracy benchmark (matplotlib, the optional extra ``plots``).

matplotlib is imported only inside this module's functions, so that the estimator runs without
it; a missing matplotlib is a clear error telling how to install the extra.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

RAD2DEG = 180.0 / np.pi


def _pyplot():
    try:
        import matplotlib
    except ImportError:
        raise SystemExit("plots need matplotlib: pip install 'vse4wid[plots]' "
                         "(or pip install matplotlib)") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_maneuver(name: str, t: np.ndarray, truth: dict, estimates: dict[str, dict],
                  out_dir: Path) -> list[Path]:
    """The paper's Figs. 7/11 (roll angle, yaw rate) and 8/12 (v_x, v_y) for one manoeuvre,
    every variant's estimate against the true value.  ``truth`` and each ``estimates[variant]``
    map signal names to arrays sampled at ``t`` (SI).  Returns the files written."""
    plt = _pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    pages = (
        ("roll_yaw", (("roll", "roll angle [deg]", RAD2DEG), ("yaw_rate", "yaw rate [deg/s]",
                                                                RAD2DEG))),
        ("velocity", (("vx", "v_x [m/s]", 1.0), ("vy", "v_y [m/s]", 1.0),
                      ("beta", "sideslip beta [deg]", RAD2DEG))),
    )
    for suffix, rows in pages:
        fig, axes = plt.subplots(len(rows), 1, figsize=(9, 2.8 * len(rows)), sharex=True)
        for ax, (key, label, scale) in zip(axes, rows, strict=True):
            ax.plot(t, truth[key] * scale, color="black", lw=2.0, label="true (simulator)")
            for variant, est in estimates.items():
                ax.plot(t, est[key] * scale, lw=1.0, label=variant)
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0].legend(loc="best", fontsize=8, ncol=3)
        axes[-1].set_xlabel("time [s]")
        fig.suptitle(f"{name}: estimated vs true")
        fig.tight_layout()
        path = out_dir / f"{name}_{suffix}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


ERROR_ROWS = (
    ("vx", "v_x error [m/s]", 1.0), ("vy", "v_y error [m/s]", 1.0),
    ("beta", "beta error [deg]", RAD2DEG), ("yaw_rate", "yaw rate error [deg/s]", RAD2DEG),
    ("roll", "roll error [deg]", RAD2DEG), ("fx", "F_x error (FL) [N]", 1.0),
    ("fy", "F_y error (FL) [N]", 1.0), ("grade", "grade error [deg]", RAD2DEG),
    ("bank", "bank error [deg]", RAD2DEG),
)


def plot_errors(name: str, t: np.ndarray, truth: dict, estimates: dict[str, dict],
                out_dir: Path) -> Path:
    """One page: the error (estimate - truth) of every signal for every variant."""
    plt = _pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(ERROR_ROWS), 1, figsize=(9, 1.7 * len(ERROR_ROWS)), sharex=True)
    for ax, (key, label, scale) in zip(axes, ERROR_ROWS, strict=True):
        for variant, est in estimates.items():
            err = est[key] - truth[key]
            if err.ndim == 2:
                err = err[:, 0]
            ax.plot(t, err * scale, lw=0.9, label=variant)
        ax.axhline(0.0, color="black", lw=0.5)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, ncol=4)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{name}: errors of every variant")
    fig.tight_layout()
    path = out_dir / f"{name}_errors.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
