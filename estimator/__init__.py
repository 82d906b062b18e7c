"""Vehicle state estimator for a four-wheel independent drive electric vehicle.

Method: Zhao and Liu, "Vehicle velocity and roll angle estimation with road and
friction adaptation for four-wheel independent drive electric vehicle",
Math. Probl. Eng. 2014, article 801628 ("the paper"). Conventions are in
:mod:`estimator.conventions`; units are SI everywhere inside the package.
"""

__version__ = "0.1.0"
