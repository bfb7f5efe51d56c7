"""The hydrodynamic EKF of a fin-steered vehicle: the fins' forces in its process model.

The held input of :class:`~smoother.ekf.hydrodynamic.HydrodynamicProcess` becomes
``[tau_thrusters (6); delta (n)]``: the thrusters' generalised force (eqs. 19-23) and
the fins' deflections (rad), both held over each interval from the thruster inputs'
instants (the deflection of each fin is its latest sample there,
:func:`held_inputs`). The step evaluates the model with
``tau = tau_thrusters + tau_fins(nu, delta)`` (:mod:`smoother.fins`) and adds the
fins' ``M^-1 d tau_fins / d nu`` to ``d nu_dot / d nu`` of eq. 38, so ``F`` stays the
exact Jacobian of the step.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.ekf import kernels
from smoother.ekf.hydrodynamic import HydrodynamicNoise, HydrodynamicProcess, thrust_from_inputs
from smoother.fins import FinBank
from smoother.streams import FinAngles, ThrusterInputs
from smoother.vehicle import HydrodynamicModel

FloatArray = NDArray[np.float64]


def held_inputs(
    model: HydrodynamicModel, thrusters: ThrusterInputs, fins: FinAngles | None
) -> FloatArray:
    """The held input at every thruster sample: ``tau`` (N, 6), then the fins' latest
    deflections (N, n) when the vehicle has fins and a fin stream (zero before the
    first fin sample)."""
    tau = thrust_from_inputs(model, thrusters.u)
    if fins is None or not model.vehicle.fins:
        return tau
    row = np.searchsorted(fins.t_ns, thrusters.t_ns, side="right") - 1
    deflections = np.where((row >= 0)[:, None], fins.angle[np.maximum(row, 0)], 0.0)
    return np.hstack([tau, deflections])


class FinnedHydrodynamicProcess(HydrodynamicProcess):
    """:class:`HydrodynamicProcess` with the fins' forces (module docstring)."""

    def __init__(
        self, model: HydrodynamicModel, noise: HydrodynamicNoise, *, extended: bool
    ) -> None:
        super().__init__(model, noise, extended=extended)
        self.fins = FinBank(model.vehicle.fins)
        lay = self.layout
        self._nu_rows = slice(lay.v.start, lay.omega.stop)

    def step(
        self, x: FloatArray, tau_b: FloatArray | None, dt: float
    ) -> tuple[FloatArray, FloatArray]:
        """Eq. 24 with the thrust and the fins' forces of the held input, and its Jacobian."""
        if tau_b is None or tau_b.shape[0] == 6:
            return super().step(x, tau_b, dt)
        nu = x[self._nu_rows]
        tau_fins, D_tau_nu = self.fins.tau_and_jacobian(nu, tau_b[6:])
        nu_dot, D_nudot_nu, D_nudot_q = self.model.nu_dot_and_jacobians(
            nu, x[self.layout.q], tau_b[:6] + tau_fins
        )
        D_nudot_nu = D_nudot_nu + self.model.M_inv @ D_tau_nu
        return kernels.hydrodynamic_step(x, dt, nu_dot, D_nudot_nu, D_nudot_q)
