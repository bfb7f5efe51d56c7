"""A truth vehicle whose hydrodynamic coefficients depart from the configured ones.

For identification experiments (``hydronav calibrate model``): the configured vehicle is
what the user believes, the truth what the water does. :class:`CoefficientOffsets` holds
one relative offset per coefficient,

    k_truth = k_configured (1 + f_k)

for the diagonal added mass ``-X_u_dot ... -N_r_dot`` (kg, kg m^2), the linear and
quadratic damping magnitudes (eqs. 16-17) of the six axes, and the height of the centre of
buoyancy above the CG (the z component of ``r_b_cb``, m). The thrust curve stays the
configured one: it is the force reference that makes the rest identifiable (eq. 5 is
homogeneous in inertia, damping and thrust). :meth:`CoefficientOffsets.drawn` draws each
``|f_k|`` uniformly from a range with a random sign, reproducibly from a seed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Vehicle
from smoother.errors import ScenarioError

FloatArray = NDArray[np.float64]

#: Coefficient groups of :class:`CoefficientOffsets`, six axes each (``u v w p q r``).
AXIS_GROUPS: tuple[str, ...] = ("added_mass", "linear_damping", "quadratic_damping")
#: Sub-stream of the seed the offsets are drawn from (apart from the sensor errors').
_OFFSET_STREAM = 18


@dataclass(frozen=True)
class CoefficientOffsets:
    """Relative offsets ``f`` of the truth's coefficients (``k_truth = k (1 + f)``, module doc).

    ``added_mass``, ``linear_damping``, ``quadratic_damping``: six fractions each, axes
    ``u v w p q r``; ``cb_height``: the fraction of the CB's height above the CG.
    Every fraction must be above -1 (a coefficient keeps its sign).
    """

    added_mass: tuple[float, ...] = (0.0,) * 6
    linear_damping: tuple[float, ...] = (0.0,) * 6
    quadratic_damping: tuple[float, ...] = (0.0,) * 6
    cb_height: float = 0.0

    def __post_init__(self) -> None:
        for group in AXIS_GROUPS:
            values = getattr(self, group)
            if len(values) != 6 or not all(np.isfinite(values)) or min(values) <= -1.0:
                raise ScenarioError(
                    f"truth offsets: {group} needs six finite fractions above -1, got {values}"
                )
        if not (np.isfinite(self.cb_height) and self.cb_height > -1.0):
            raise ScenarioError(
                f"truth offsets: cb_height must be a fraction above -1, got {self.cb_height}"
            )

    @classmethod
    def drawn(cls, seed: int, low: float, high: float) -> CoefficientOffsets:
        """Every ``|f|`` uniform in ``[low, high]`` with a random sign, from ``seed``."""
        if not (0.0 <= low <= high < 1.0):
            raise ScenarioError(
                f"truth offsets {low}:{high}: give LOW:HIGH fractions with 0 <= LOW <= HIGH < 1"
            )
        rng = np.random.default_rng([seed, _OFFSET_STREAM])
        size = 6 * len(AXIS_GROUPS) + 1
        values = rng.uniform(low, high, size) * rng.choice([-1.0, 1.0], size)
        groups = {g: tuple(values[6 * i : 6 * i + 6].tolist()) for i, g in enumerate(AXIS_GROUPS)}
        return cls(**groups, cb_height=float(values[-1]))

    def to_json(self) -> dict[str, object]:
        """The fractions, for scenario.json."""
        return {
            **{g: list(getattr(self, g)) for g in AXIS_GROUPS},
            "cb_height": self.cb_height,
        }


def truth_vehicle(vehicle: Vehicle, offsets: CoefficientOffsets) -> Vehicle:
    """``vehicle`` with its coefficients moved by ``offsets`` (module docstring)."""
    added = np.array(vehicle.added_mass, dtype=float)
    added[np.diag_indices(6)] *= 1.0 + np.asarray(offsets.added_mass)
    r_b_cb = np.array(vehicle.r_b_cb, dtype=float)
    r_b_cb[2] = vehicle.r_b_cg[2] + (r_b_cb[2] - vehicle.r_b_cg[2]) * (1.0 + offsets.cb_height)
    return replace(
        vehicle,
        added_mass=added,
        linear_damping=np.asarray(vehicle.linear_damping)
        * (1.0 + np.asarray(offsets.linear_damping)),
        quadratic_damping=np.asarray(vehicle.quadratic_damping)
        * (1.0 + np.asarray(offsets.quadratic_damping)),
        r_b_cb=r_b_cb,
    )


def vehicle_coefficients(vehicle: Vehicle) -> dict[str, object]:
    """The coefficients :class:`CoefficientOffsets` moves, as written into scenario.json."""
    return {
        "added_mass": np.diag(np.asarray(vehicle.added_mass)).tolist(),
        "linear_damping": np.asarray(vehicle.linear_damping).tolist(),
        "quadratic_damping": np.asarray(vehicle.quadratic_damping).tolist(),
        "r_b_cb": np.asarray(vehicle.r_b_cb).tolist(),
        "time_constants": [t.time_constant for t in vehicle.thrusters],
    }
