"""Thruster force curves, first-order thruster lag and thrust allocation (paper eqs. 20-23).

Each thruster ``i`` pushes along the unit vector ``d_i`` (body FRD) from its
position ``r_i`` (m, body frame). Its force (N) for an input ``u`` in the
configuration's input unit (percent for the Falcon, a normalised ``[-1, 1]`` for
the BlueROV2) is the odd polynomial

    F(u) = sum_{k=1..n} c_k sign(u) |u|^k                              (eq. 20)

evaluated at the input after clipping to ``[input_min, input_max]`` and to the
saturation ``+-saturation_input``. The generalised force of all thrusters is

    tau = sum_i [d_i; r_i x d_i] F_i = T_b F                      (eqs. 21-23)

with the allocation matrix ``T_b`` (6, n) in body FRD (N, N m).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smoother.config.model import Thruster
from smoother.errors import ConfigError

FloatArray = NDArray[np.float64]

_UNIT_TOLERANCE = 1e-6


def force_curve(coefficients: tuple[float, ...], u: ArrayLike) -> FloatArray:
    """``F(u) = sum_{k=1..n} c_k sign(u) |u|^k`` (N), elementwise for ``u`` of any shape.

    ``coefficients[k - 1]`` is ``c_k``; no clipping is applied here.
    """
    u_arr = np.asarray(u, dtype=float)
    magnitude = np.abs(u_arr)
    polynomial = np.zeros_like(magnitude)
    for c in reversed(coefficients):  # Horner in |u|: |u| (c_1 + |u| (c_2 + ...))
        polynomial = (polynomial + c) * magnitude
    result: FloatArray = np.sign(u_arr) * polynomial
    return result


def force_curve_derivative(coefficients: tuple[float, ...], u: ArrayLike) -> FloatArray:
    """``dF/du = sum_{k=1..n} k c_k |u|^(k-1)`` (N per input unit), elementwise.

    ``sign(u) |u|^k`` has the derivative ``k |u|^(k-1)`` for every ``k >= 1``,
    at ``u = 0`` too (where it is ``c_1``).
    """
    magnitude = np.abs(np.asarray(u, dtype=float))
    derivative: FloatArray = np.zeros_like(magnitude)
    for k in range(len(coefficients), 0, -1):
        derivative = derivative * magnitude + k * coefficients[k - 1]
    return derivative


class ThrusterBank:
    """The thrusters of one vehicle: input-to-force maps, lag and allocation.

    Arrays over thrusters follow the order of ``thrusters``; batched inputs put
    the sample index first, ``(N, n)``.
    """

    def __init__(self, thrusters: Sequence[Thruster]) -> None:
        if len(thrusters) == 0:
            raise ConfigError("vehicle has no thrusters: add at least one [[vehicle.thrusters]]")
        for thruster in thrusters:
            _validate_thruster(thruster)
        self.thrusters: tuple[Thruster, ...] = tuple(thrusters)
        self.n: int = len(self.thrusters)
        self.names: tuple[str, ...] = tuple(t.name for t in self.thrusters)
        self.time_constants: FloatArray = np.array([t.time_constant for t in self.thrusters])
        directions_b = np.array([np.asarray(t.direction_b, dtype=float) for t in self.thrusters])
        positions_b = np.array([np.asarray(t.position_b, dtype=float) for t in self.thrusters])
        self.allocation_b: FloatArray = np.vstack(
            [directions_b.T, np.cross(positions_b, directions_b).T]
        )
        self._lower = np.array(
            [max(t.input_min, -t.saturation_input) for t in self.thrusters], dtype=float
        )
        self._upper = np.array(
            [min(t.input_max, t.saturation_input) for t in self.thrusters], dtype=float
        )

    def clipped_inputs(self, u: ArrayLike) -> FloatArray:
        """Inputs clipped to ``[input_min, input_max]`` and then to ``+-saturation_input``."""
        u_arr = self._check_last_axis(u, "thruster inputs")
        return np.clip(u_arr, self._lower, self._upper)

    def static_forces(self, u: ArrayLike) -> FloatArray:
        """Steady-state thruster forces (N), shape of ``u``: (n,) or (N, n) (eq. 20)."""
        u_clipped = self.clipped_inputs(u)
        forces = np.empty_like(u_clipped)
        for i, thruster in enumerate(self.thrusters):
            forces[..., i] = force_curve(thruster.force_coefficients, u_clipped[..., i])
        return forces

    def lag_step(self, force_state: ArrayLike, force_target: ArrayLike, dt: float) -> FloatArray:
        """Advance the first-order lag ``T f_dot = target - f`` by ``dt`` s, exactly.

        ``f + (target - f) (1 - exp(-dt / T))`` per thruster, for a target held
        constant over the step; a thruster with ``T = 0`` reaches its target at once.
        """
        if dt < 0.0:
            raise ValueError(f"lag_step needs dt >= 0 s, got {dt}")
        f = self._check_last_axis(force_state, "thruster force state")
        target = self._check_last_axis(force_target, "thruster force target")
        lagged = self.time_constants > 0.0
        safe_t = np.where(lagged, self.time_constants, 1.0)
        gain = np.where(lagged, -np.expm1(-dt / safe_t), 1.0)
        result: FloatArray = f + (target - f) * gain
        return result

    def tau(self, forces: ArrayLike) -> FloatArray:
        """Generalised thrust ``T_b F`` [X, Y, Z, K, M, N] (N, N m), body FRD (eq. 23).

        ``forces`` (n,) gives (6,); (N, n) gives (N, 6).
        """
        f = self._check_last_axis(forces, "thruster forces")
        result: FloatArray = f @ self.allocation_b.T
        return result

    def _check_last_axis(self, values: ArrayLike, what: str) -> FloatArray:
        arr = np.asarray(values, dtype=float)
        if arr.ndim == 0 or arr.shape[-1] != self.n:
            raise ValueError(
                f"{what} need {self.n} values per sample ({', '.join(self.names)}), "
                f"got shape {arr.shape}"
            )
        return arr


def _validate_thruster(thruster: Thruster) -> None:
    where = f"thruster {thruster.name!r}"
    direction_b = np.asarray(thruster.direction_b, dtype=float)
    position_b = np.asarray(thruster.position_b, dtype=float)
    if direction_b.shape != (3,) or position_b.shape != (3,):
        raise ConfigError(f"{where}: position_b and direction_b must be 3-vectors (m, unit)")
    if abs(float(np.linalg.norm(direction_b)) - 1.0) > _UNIT_TOLERANCE:
        raise ConfigError(
            f"{where}: direction_b {direction_b.tolist()} is not a unit vector; normalise it"
        )
    if len(thruster.force_coefficients) == 0:
        raise ConfigError(f"{where}: force_coefficients is empty; give c_1..c_n of eq. 20")
    if thruster.input_min >= thruster.input_max:
        raise ConfigError(f"{where}: input_min must be below input_max")
    if thruster.saturation_input <= 0.0:
        raise ConfigError(f"{where}: saturation_input must be positive")
    if thruster.time_constant < 0.0:
        raise ConfigError(f"{where}: time_constant must be >= 0 s (0 means no lag)")
