"""Benchmarks behind ``estimator bench``: each module prints figures and can write JSON."""
