"""Discrete-time stability checks (notes item 8), raising ConfigError naming the gain key.

The observers are integrated with explicit Euler at the fixed step dt.  Near e = 0 the smoothed
switch rho*e/(|e| + eta) of eq. (17) is a linear gain rho/eta; a scalar error loop
e' = -k e stepped by Euler is e_{k+1} = (1 - k dt) e_k, stable only while k dt < 2.
"""

from __future__ import annotations

from estimator.yamlfile import Section


def check_euler_gain(sec: Section, key: str, gain: float, dt: float, what: str) -> None:
    """Raise unless ``gain * dt < 2`` (gain in 1/s): the Euler step of e' = -gain e is stable."""
    if gain * dt >= 2.0:
        raise sec.error(key, f"{what} = {gain:g} 1/s gives gain*dt = {gain * dt:.3g} >= 2 at "
                        f"dt = {dt:g} s: the discrete observer is unstable (notes item 8)")


def check_switch(sec: Section, rho_key: str, rho: float, eta: float, dt: float) -> None:
    """Raise unless rho*dt/eta < 2 for a smoothed switch rho*e/(|e| + eta) (notes item 8)."""
    check_euler_gain(sec, rho_key, rho / eta, dt, f"rho/eta ({rho:g}/{eta:g})")
