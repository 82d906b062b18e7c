"""The paper's vehicle model as in-place functions over a leading batch axis (n vehicles).

- :mod:`.loads`: normal loads, eq. (6).
- :mod:`.slips`: steering angles, wheel-centre velocities, slips and sideslips (notes item 6).
- :mod:`.dugoff`: Dugoff tire forces, eqs. (4)-(5).
- :mod:`.forces`: total forces and yaw moment, eqs. (2)-(3), drag as notes item 5.

Every function writes into ``out=`` arrays and scratch arrays that the caller allocated once;
none allocates.  Per-wheel arrays have shape (n, 4) in wheel order 0 FL, 1 FR, 2 RL, 3 RR;
per-vehicle quantities that broadcast against them are passed as (n, 1) views.
"""
