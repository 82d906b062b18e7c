"""State-estimation filters that know nothing of vehicles: the model is passed in.

- :mod:`.ekf`: extended Kalman filter over a batch, predict with a Jacobian, scalar updates.
"""
