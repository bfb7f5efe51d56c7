"""The identified parameters of eq. 5, their priors, and the vehicle they make.

Per body axis ``a`` of ``u v w p q r``: the diagonal added mass ``M_A[a, a]`` (so the
inertia ``M[a, a]`` = rigid body + added, kg or kg m^2), the linear and quadratic damping
magnitudes ``d_l[a]``, ``d_q[a]`` (eqs. 16-17); the centre of buoyancy ``r_b_cb`` (m, body
FRD, from the roll and pitch restoring behaviour); one first-order time constant ``T`` of
every thruster (s). Everything else of the vehicle (mass, rigid-body inertia, CG, volume,
the thruster geometry and force curves) is taken as configured.

**The force reference.** Eq. 5 is homogeneous in inertia, damping and thrust: scaling
``M``, ``D`` and ``tau`` together changes no motion, so no recording of motion and thruster
inputs separates a thrust scale from the inertia and damping. The configured force curves
(a bollard-pull measurement, eq. 20) are that reference; the identified inertia and damping
are those of a vehicle whose thrusters give the configured force.

Each parameter has a Gaussian prior at its configured value, wide enough not to bias what
the data determine: its configured magnitude (at least a tenth of its group's mean
magnitude over the translational or the rotational axes, so that a zero entry gets a scale
too), 0.2 m for the CB, 0.1 s for ``T``. The prior keeps the least squares well posed where the data
say nothing; :mod:`smoother.identify.fit` then says which parameters the data determined.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Vehicle

FloatArray = NDArray[np.float64]

AXES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
COORDINATES: tuple[str, ...] = ("x", "y", "z")
GROUPS: tuple[str, ...] = (
    "added_mass",
    "linear_damping",
    "quadratic_damping",
    "r_b_cb",
    "time_constant",
)
_UNITS = {
    "added_mass": ("kg", "kg m^2"),
    "linear_damping": ("N s/m", "N m s"),
    "quadratic_damping": ("N s^2/m^2", "N m s^2"),
}
CB_PRIOR_SIGMA_M = 0.2
TIME_CONSTANT_PRIOR_SIGMA_S = 0.1
TIME_CONSTANT_MAX_S = 2.0


@dataclass(frozen=True)
class Parameter:
    """One identified quantity: ``group`` and ``index`` (axis or coordinate), SI ``unit``,
    the ``configured`` value, its prior sigma and the bounds of the fit."""

    group: str
    index: int
    unit: str
    configured: float
    prior_sigma: float
    lower: float
    upper: float

    @property
    def name(self) -> str:
        """``group.axis`` (``added_mass.surge``), ``r_b_cb.z``, ``time_constant``."""
        if self.group == "time_constant":
            return self.group
        labels = COORDINATES if self.group == "r_b_cb" else AXES
        return f"{self.group}.{labels[self.index]}"


def model_parameters(vehicle: Vehicle) -> tuple[Parameter, ...]:
    """The parameters of ``vehicle`` in a fixed order (module docstring)."""
    diagonal_added = np.diag(np.asarray(vehicle.added_mass, dtype=float))
    groups = {
        "added_mass": diagonal_added,
        "linear_damping": np.asarray(vehicle.linear_damping, dtype=float),
        "quadratic_damping": np.asarray(vehicle.quadratic_damping, dtype=float),
    }
    parameters: list[Parameter] = []
    for group, values in groups.items():
        for axis in range(6):
            rotational = axis >= 3
            family = values[3:] if rotational else values[:3]
            scale = max(abs(float(values[axis])), 0.1 * float(np.mean(np.abs(family))), 1e-3)
            parameters.append(
                Parameter(
                    group=group,
                    index=axis,
                    unit=_UNITS[group][int(rotational)],
                    configured=float(values[axis]),
                    prior_sigma=scale,
                    lower=0.0,
                    upper=np.inf,
                )
            )
    parameters += [
        Parameter("r_b_cb", i, "m", float(vehicle.r_b_cb[i]), CB_PRIOR_SIGMA_M, -np.inf, np.inf)
        for i in range(3)
    ]
    time_constants = [t.time_constant for t in vehicle.thrusters]
    parameters.append(
        Parameter(
            "time_constant",
            0,
            "s",
            float(np.mean(time_constants)) if time_constants else 0.0,
            TIME_CONSTANT_PRIOR_SIGMA_S,
            0.0,
            TIME_CONSTANT_MAX_S,
        )
    )
    return tuple(parameters)


def configured_values(parameters: Sequence[Parameter]) -> FloatArray:
    """The configured value of each parameter."""
    return np.array([p.configured for p in parameters])


def with_parameters(
    vehicle: Vehicle, parameters: Sequence[Parameter], values: FloatArray
) -> Vehicle:
    """``vehicle`` with ``values`` of ``parameters`` in place (others unchanged)."""
    added = np.array(vehicle.added_mass, dtype=float)
    linear = np.array(vehicle.linear_damping, dtype=float)
    quadratic = np.array(vehicle.quadratic_damping, dtype=float)
    r_b_cb = np.array(vehicle.r_b_cb, dtype=float)
    thrusters = vehicle.thrusters
    for parameter, value in zip(parameters, np.asarray(values, dtype=float).tolist(), strict=True):
        i = parameter.index
        if parameter.group == "added_mass":
            added[i, i] = value
        elif parameter.group == "linear_damping":
            linear[i] = value
        elif parameter.group == "quadratic_damping":
            quadratic[i] = value
        elif parameter.group == "r_b_cb":
            r_b_cb[i] = value
        else:
            thrusters = tuple(replace(t, time_constant=value) for t in thrusters)
    return replace(
        vehicle,
        added_mass=added,
        linear_damping=linear,
        quadratic_damping=quadratic,
        r_b_cb=r_b_cb,
        thrusters=thrusters,
    )
