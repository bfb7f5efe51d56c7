"""Mass and drag of one body axis: the decoupled model a speed prediction integrates.

Along body axis ``a`` (FRD; 0 surge ``u_r``, 1 sway ``v_r``, 2 heave ``w_r``),
one row of ``M nu_dot + C(nu) nu + D(nu) nu = tau`` (paper eqs. 10, 11, 16)
with the diagonal terms only::

    m_a u_dot = X_a - (d_l u + d_q |u| u)       (u through the water, m/s)

``m_a`` (kg) includes the added mass (``m - X_u_dot`` for surge); ``d_l``
(N s/m) and ``d_q`` (N s^2/m^2) are the positive drag magnitudes ``-X_u``,
``-X_u|u|`` (``-Y_v``, ``-Y_v|v|`` for sway, ``-Z_w``, ``-Z_w|w|`` for heave).
:mod:`factors.axis_integration` integrates it; :mod:`factors.hydrodynamic_speed`
is the factor built on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from factors._linalg import positive


class Axis(IntEnum):
    """Body axis of a speed prediction (FRD)."""

    SURGE = 0
    SWAY = 1
    HEAVE = 2


@dataclass(frozen=True)
class AxisParameters:
    """Mass and drag of one body axis (module docstring).

    ``mass``: inertia along the axis including added mass, kg; ``linear_drag``:
    ``d_l``, N s/m; ``quadratic_drag``: ``d_q``, N s^2/m^2. Positive magnitudes
    (drag may be zero).
    """

    mass: float
    linear_drag: float
    quadratic_drag: float

    def __post_init__(self) -> None:
        positive(self.mass, "mass")
        for name in ("linear_drag", "quadratic_drag"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite magnitude >= 0, got {value}")
