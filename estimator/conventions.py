"""The one place where axes, wheel order and sign conventions are written down.

Axes (ISO 8855, vehicle frame at the centre of gravity):
    x forward, y left, z up.
    Yaw rate r > 0 turning left.  Steering angle delta > 0 steers left.
    Roll angle phi > 0: left side up, right side down (right-hand rotation about +x).
    A left turn (a_y > 0) therefore rolls the body to phi > 0, as eq. (1) of the paper has it.
    Road grade theta_r > 0 nose up; road bank phi_r > 0 left side up (same sense as phi).

Specific force (what a body-fixed accelerometer measures):
    a_x = dv_x/dt - r*v_y + g*sin(theta_r)
    a_y = dv_y/dt + r*v_x + g*sin(phi_r) + g*sin(phi)
    i.e. the tire forces over mass plus the road-normal reaction seen through the body roll;
    standing still on a road banked by phi_r, a_y reads g*sin(phi_r + phi) > 0 for a left-up bank.
    (The paper writes dv_y/dt = a_y - r*v_x + g*sin(phi + phi_r); with roll defined as above the
    sign of the gravity term is minus.  See estimator/observers/velocity.py.)

Wheels (index into every per-wheel array, last axis of length 4):
    0 = 1 = front-left, 1 = 2 = front-right, 2 = 3 = rear-left, 3 = 4 = rear-right.
    The paper numbers them 1..4; code indexes them 0..3.

Units: m, s, rad, N, N*m, kg, Pa.  Conversions (km/h, deg, rpm, g, bar) happen only at the CAN edge.
"""

from __future__ import annotations

import numpy as np

G = 9.80665
"""Standard gravity, m/s^2."""

FL, FR, RL, RR = 0, 1, 2, 3
WHEELS = ("fl", "fr", "rl", "rr")
"""Wheel names in index order, as used in config keys and CAN signal mappings."""

IS_FRONT = np.array([True, True, False, False])
IS_LEFT = np.array([True, False, True, False])
SIDE = np.array([1.0, -1.0, 1.0, -1.0])
"""+1 for left wheels (y = +b/2), -1 for right wheels (y = -b/2)."""
