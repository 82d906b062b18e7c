"""Plant simulator of a 4WID electric vehicle: independent of the estimator\x27s model code."""
