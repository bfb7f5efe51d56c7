"""Identification from recordings: the vehicle's hydrodynamic model (``hydronav calibrate
model``: :func:`smoother.identify.run.identify_model`) and the magnetometer's iron
(``hydronav calibrate magnetometer``: :mod:`smoother.identify.magnetometer`).

Above the estimators: the model identification runs the smoother through the pipeline's
registry and fits eq. 5 to its estimate. This module holds only the defaults the command
line shows, so that ``hydronav --help`` imports nothing heavy.
"""

#: Length of the impulse-balance windows, s.
WINDOW_S = 1.0
#: Spacing of the nuisance current's knots, s.
CURRENT_KNOT_S = 60.0
