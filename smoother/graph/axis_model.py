"""The decoupled axis models of the speed factors, read from the 6-DOF vehicle model.

The factor along body axis ``a`` (:mod:`factors.hydrodynamic_speed`) integrates
``m_a u_dot = X_a - d_l[a] u - d_q[a] |u| u``: the diagonal terms of
``M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r = tau`` (:mod:`smoother.vehicle`),
with ``m_a = M[a, a]`` (rigid body plus added mass, kg) and the configured drag
magnitudes ``d_l[a]`` (N s/m) and ``d_q[a]`` (N s^2/m^2).
"""

from __future__ import annotations

from factors.axis_parameters import Axis, AxisParameters
from smoother.vehicle import HydrodynamicModel


def axis_parameters(model: HydrodynamicModel, axis: Axis) -> AxisParameters:
    """Mass and drag of body axis ``axis`` of the navigation ``model`` (module docstring)."""
    a = int(axis)
    vehicle = model.vehicle
    return AxisParameters(
        mass=float(model.M[a, a]),
        linear_drag=float(vehicle.linear_damping[a]),
        quadratic_drag=float(vehicle.quadratic_damping[a]),
    )
