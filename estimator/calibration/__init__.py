"""Online self-calibration: what the estimator learns about its own car while it drives.

:mod:`.schema` names the learnt quantities (units, nominal values, bounds) once, for the
learners (estimator.observers.calibration*), the persisted state, the CAN output and the CLI.
"""
