"""Observers, each a module with one job: its equations and units in the docstring, its state
and scratch arrays for n vehicles allocated when it is built.

The paper's (classes owning their arrays):

- :mod:`.wheel_force`: longitudinal tire forces, sliding-mode observer of eqs. (9)-(11).
- :mod:`.lateral_force`: lateral tire forces from eq. (12), with a well-posed small-slip rule.
- :mod:`.roll`: roll angle, eq. (14) as corrected in notes item 2, gains by pole placement.
- :mod:`.velocity`: v_x, v_y, r sliding-mode observer, eqs. (16)-(19), and the sideslip beta.
- :mod:`.road_angles`: grade and bank reconstructed from the velocity observer's sliding terms.
- :mod:`.discrete`: the discrete-time stability checks used when gains are loaded.

Each of these also has a frozen ``...Gains`` dataclass and a ``parse_...`` function that reads
it from a :class:`~estimator.yamlfile.Section` and checks it at the step ``dt``, so that
variants can compose the same observers with their own gain sections.

What ``fused`` adds to the paper chain (estimator.variants.fused sets their order); each keeps
its state as named rows of one block and its constants as one record (:mod:`.block`), which its
compiled kernel takes as two arguments:

- :mod:`.pitch`: the accelerometer's a_x without the body pitch;
- :mod:`.friction_bound`: eq. (12)'s F_y inside the Dugoff tire and the friction circle;
- :mod:`.wheel_speed`: slip-corrected wheel speeds as a v_x measurement, with their gates;
- :mod:`.grade_loop`: v_x correction and road grade from that residual;
- :mod:`.friction_fade`: v_y by the kinematics at the friction limit;
- :mod:`.road_bank`: road bank by integral action and from the roll gyro;
- :mod:`.kinematic_vy`: v_y anchored to l_R r without lateral force;
- :mod:`.standstill`: zero-velocity update and road angles at rest;
- :mod:`.rolling_resistance`: the rolling-resistance offset of F_x;
- :mod:`.axle_forces`: axle F_y from the lateral and yaw balances;
- :mod:`.estimate_outputs`: the outputs from those states.
"""
