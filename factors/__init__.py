"""GTSAM factors for underwater-vehicle navigation.

Pure maths on gtsam and numpy: no file or message I/O, no dependency on the
application package. One module per measurement or process model:

- :mod:`factors.imu`: preintegrated IMU (built-in ``CombinedImuFactor``).
- :mod:`factors.dvl`: DVL bottom-track velocity with lever arm, gyro bias and scale.
- :mod:`factors.heading`: magnetometer yaw (tilt compensated), and the 3-D field
  direction as a built-in ``AttitudeFactorPose3``.
- :mod:`factors.depth`: pressure-sensor depth with lever arm (built-in ``GPSFactorArm``).
- :mod:`factors.hydrodynamic_speed`: thruster-driven through-water speed prediction
  (surge, and optionally sway and heave), on
  :mod:`factors.axis_parameters` (mass and drag of one body axis) and
  :mod:`factors.axis_integration` (RK4 with forward sensitivities).
- :mod:`factors.current`: water-current random walk and prior (built-in factors).
- :mod:`factors.zoh`: zero-order-hold windows of sampled signals between keyframes.
- :mod:`factors.noise`: Gaussian and robust noise models.
- :mod:`factors.keys`: the variables and their ``gtsam.symbol_shorthand`` keys.
- :mod:`factors.testing`: finite-difference Jacobian check shared by the tests.

Frames: ``n`` is local NED, ``b`` the vehicle body (FRD, SNAME), sensor frames
are named after the sensor. SI units throughout.
"""
