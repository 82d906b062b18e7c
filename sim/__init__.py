"""Plant simulator of a 4WID electric vehicle, independent of the estimator's model code.

See docs/simulator.md.  Entry points: :func:`sim.run.simulate`, :func:`sim.run.simulate_batch`,
:func:`sim.run.play`, :func:`sim.maneuver.load_maneuver`, :func:`sim.truth.read_truth`.
"""
