"""Control surfaces in the smoother's speed factors: the fins' deflections over each span.

A vehicle with ``[[vehicle.fins]]`` and a fin stream (``[topics.fins]``) adds, per model
span and axis, the fins' force profiles of :mod:`factors.fin_forcing` to the speed
factor: the deflections (clipped to each fin's range) are held between samples and
averaged over the span's sub-steps like the thrust, the body rates are the span's
gyro means (:meth:`smoother.graph.builder.GraphBuilder._model_factors`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from factors.fin_forcing import FinForcing, fin_forcing
from smoother.config.model import Vehicle
from smoother.fins import FinBank
from smoother.graph.measurements import HeldSignal
from smoother.streams import FinAngles

FloatArray = NDArray[np.float64]


class FinTerms:
    """The fins' forcing of the speed factors (none without fins or fin inputs)."""

    def __init__(self, vehicle: Vehicle, fins: FinAngles | None) -> None:
        self.bank = FinBank(vehicle.fins)
        self.active = self.bank.n > 0 and fins is not None and len(fins) > 0
        self._deflections: HeldSignal | None = None
        if self.active and fins is not None:
            self._deflections = HeldSignal(fins.t_ns, self.bank.clipped(fins.angle))

    def forcing(
        self, axis: int, edges_ns: NDArray[np.int64], omega_b: FloatArray
    ) -> FinForcing | None:
        """The profiles along ``axis`` over the segments between ``edges_ns`` (rates
        ``omega_b`` (N, 3), rad/s, one row per segment)."""
        if self._deflections is None:
            return None
        return bank_forcing(self.bank, axis, self._deflections.mean(edges_ns), omega_b)


def bank_forcing(
    bank: FinBank, axis: int, deflections: FloatArray, omega_b: FloatArray
) -> FinForcing:
    """The profiles of ``bank``'s fins along ``axis`` for ``deflections`` (N, n) rad and the
    body rates ``omega_b`` (N, 3) rad/s held over N segments."""
    return fin_forcing(
        axis,
        positions_b=bank.positions,
        lift_directions_b=bank.lift_directions,
        lift_coefficients=bank.lift,
        drag_coefficients=bank.drag,
        deflections=deflections,
        omega_b=omega_b,
    )
