"""The factor-graph smoother: keyframed iSAM2 over IMU, DVL, magnetometer, depth and the
thruster-driven surge/sway model, with the water current and online model calibration.

Entry points: :func:`smoother.graph.run.run_isam2` (``SensorData`` + ``Config`` ->
:class:`~smoother.graph.run.SmootherResult`), :class:`~smoother.graph.options.SmootherOptions`,
:func:`smoother.graph.outputs.write_outputs` (the files of ``OUT/``) and the registered
estimator :func:`smoother.graph.estimator.isam2`. See docs/smoother.md.
"""
