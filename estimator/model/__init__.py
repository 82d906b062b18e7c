"""The paper's vehicle model as in-place functions over a leading batch axis (n vehicles).

- :mod:`.loads`: normal loads, eq. (6).
- :mod:`.geometry`: wheel positions, steering, the wheel-centre projection both ways and the
  standstill test (notes item 6).
- :mod:`.slips`: slips and sideslips (notes item 6).
- :mod:`.dugoff`: Dugoff tire forces, eqs. (4)-(5).
- :mod:`.forces`: total forces and yaw moment, eqs. (2)-(3), drag as notes item 5.

Every function writes into ``out=`` arrays and scratch arrays that the caller allocated once;
none allocates.  The element-wise functions only broadcast, so they work in either layout:
wheel-major, per-wheel arrays (4, n) with per-wheel constants as (4, 1) columns and
per-vehicle quantities as (n,) rows (what the paper variant uses: every numpy call then runs
over contiguous rows of length n and needs no iterator buffer, see docs/estimator.md); or
vehicle-major (n, 4) with (4,) constants and (n, 1) per-vehicle columns.  :mod:`.forces` is
wheel-major.  Wheel order 0 FL, 1 FR, 2 RL, 3 RR.
"""
