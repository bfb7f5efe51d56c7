"""The EKF baselines of the paper: the kinematic (eq. 29) and hydrodynamic (eq. 24) filters
and their RTS smoothers.

Entry points: :func:`smoother.ekf.estimators.run_ekf` (``SensorData`` + ``Config`` ->
:class:`~smoother.estimate.Estimate`) and the registered estimators of
:mod:`smoother.ekf.estimators`. See docs/ekf.md.
"""
