"""The paper's observers, each a class that owns its state and scratch arrays for n vehicles.

- :mod:`.wheel_force`: longitudinal tire forces, sliding-mode observer of eqs. (9)-(11).
- :mod:`.lateral_force`: lateral tire forces from eq. (12), with a well-posed small-slip rule.
- :mod:`.roll`: roll angle, eq. (14) as corrected in notes item 2, gains by pole placement.
- :mod:`.velocity`: v_x, v_y, r sliding-mode observer, eqs. (16)-(19), and the sideslip beta.
- :mod:`.road_angles`: grade and bank reconstructed from the velocity observer's sliding terms.
- :mod:`.discrete`: the discrete-time stability checks used when gains are loaded.

Each module also has a frozen ``...Gains`` dataclass and a ``parse_...`` function that reads it
from a :class:`~estimator.yamlfile.Section` and checks it at the step ``dt``, so that variants
can compose the same observers with their own gain sections.
"""
