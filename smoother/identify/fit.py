"""Least squares on the impulse balance of eq. 5b, with the nuisances, and what the data
determine.

Unknowns: the free model parameters (:mod:`smoother.identify.parameters`: inertia,
damping, CB, thruster time constant) and each mission's nuisances
(:mod:`smoother.identify.balance`: the horizontal current at knots, the residual DVL scale
and boresight error of the smoothed velocity, a tilt of the smoothed attitude). Cost

    sum_w |r_w / sigma|^2 + sum_k ((x_k - prior_k) / sigma_k)^2

with ``r_w`` the window residuals and ``sigma`` per axis and speed class the RMS residual
of the previous pass (``PASSES`` passes from the configured model; model error grows with
speed, so slow windows get the weight their smaller residuals earn). The priors are at the
configured values and, for the nuisances, at the smoother's current, DVL calibration and
attitude (sigmas from its ``calibration.json`` and its attitude covariance). Solved by
Levenberg-Marquardt on the normal equations in the units of the prior sigmas (analytic
Jacobian; bounds by projection: damping and added mass non-negative, ``0 <= T <= 2 s``;
the unknowns are few, so this beats a trust region that factors the whole Jacobian).

**Uncertainty.** Model error makes neighbouring windows' residuals correlated, so the
covariance is the sandwich ``H^-1 (Omega + P^-1 + E) H^-1`` with ``H = J^T J + P^-1`` and
``Omega`` the Newey-West (Bartlett) estimate of the windows' score covariance over
``HAC_LAG_S`` within each mission (with independent residuals it is ``H^-1``). ``E`` is
what the data's own errors carry into the parameters (errors in the variables, which the
residuals do not show): the smoothed velocity's and roll and pitch errors ``e`` (their
1-sigma ``sigma_a(t)`` from the smoother, per axis ``a``) enter each window ``w`` as

    r_w + G_w e(t_w) + M_v (e_v(t_e,w) - e_v(t_s,w))

with ``G_w = d r_w / d e`` the damping, Coriolis and restoring terms over the window (the
error at its mid time ``t_w``) and ``M_v = M[:, :3]`` the change of the relative velocity
between its ends (velocity errors only). With the points ``i`` (each window's mid, end and
start) and ``A_ia`` the whitened score's sensitivity to ``e_a`` there (``J_w^T G_w``,
``+-J_w^T M_v``), ``E = sum_a A_a^T K_a A_a``, ``K_a,ij = sigma_a(t_i) sigma_a(t_j)
k(|t_i - t_j| / T_a)`` with the Matern-3/2 correlation ``k(x) = (1 + x) e^-x`` and the
times ``DATA_ERROR_TIME_S`` per axis. Measured on the simulator (the smoother's errors
against the truth on three identification missions): the velocity's horizontal errors
correlate 0.84, 0.61, 0.40 after 1, 2, 3 s (``T = 1.5 s``; ``k``: 0.86, 0.62, 0.41), the
vertical one and the roll and pitch 0.4 after 1 s and none after 2 (``T = 0.5 s``); their
1-sigma is honest to 10-30 %. Without ``E`` the yaw damping pair came out 4-6 of its
sigmas from the truth, moved there by the smoothed sway velocity's millimetres per second,
and the pitch damping 5 by the attitude's hundredths of a degree. (The gyro's errors are
left out: the smoother leaves less than 1e-5 rad/s of bias, and its white noise, 8e-4
rad/s after the average, is in the residuals, hence in ``Omega``.)

**What is determined.** A parameter is *identified* when its sigma is below
``DETERMINED_FRACTION`` of its prior sigma. Otherwise, when the data alone would
determine it with every other unknown known (its conditional sigma ``1 / sqrt(J_i^T
J_i)`` below the same fraction), it is *not separable*: another unknown (the one it
correlates with most) trades against it on these data, and the pair gets a warning; the
prior then splits the determined combination. Else it is *not excited*: the data do not
see it; it is held at its configured value and the fit repeated without it, its prior's
uncertainty carried into the others' covariance (``S P S^T``, ``S = -H^-1 J^T J_held``:
a held parameter that correlates with a fitted one must widen its sigma).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Vehicle
from smoother.errors import EstimationError
from smoother.identify.balance import ImpulseBalance
from smoother.identify.least_squares import levenberg_marquardt
from smoother.identify.parameters import Parameter, configured_values, with_parameters
from smoother.identify.series import MissionSeries
from smoother.vehicle import HydrodynamicModel

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

DETERMINED_FRACTION = 0.1
HAC_LAG_S = 10.0
#: Correlation times of the data's errors (module docstring): velocity x, y, z; roll, pitch.
DATA_ERROR_TIME_S = (1.5, 1.5, 0.5, 0.5, 0.5)
PASSES = 2
SPEED_CLASSES = 4
_SIGMA_FLOOR = 1e-9


class Status(StrEnum):
    """What the data say about one parameter."""

    IDENTIFIED = "identified"
    NOT_SEPARABLE = "not separable"
    NOT_EXCITED = "not excited"


@dataclass(frozen=True)
class ParameterEstimate:
    """One parameter's result: ``value`` and 1-sigma in its unit (NaN when held),
    ``status``, and the unknown it correlates with most (``partner``, ``correlation``)."""

    parameter: Parameter
    value: float
    sigma: float
    status: Status
    partner: str | None
    correlation: float


@dataclass(frozen=True)
class MissionNuisance:
    """One mission's nuisances: the current ``c_ne`` (north, east; m/s) at knots ``t_s`` (s
    from its start) with sigmas, the residual DVL ``scale`` and ``boresight`` (rad), and the
    attitude's ``tilt`` (roll, pitch; rad)."""

    source: str
    t_s: FloatArray
    c_ne: FloatArray
    sigma_ne: FloatArray
    scale: float
    boresight: FloatArray
    tilt: FloatArray

    def c_n(self, t_s: FloatArray) -> FloatArray:
        """The current (N, 3), m/s NED, at ``t_s`` (s from the mission's start)."""
        c = np.zeros((np.shape(t_s)[0], 3))
        for j in range(2):
            c[:, j] = np.interp(t_s, self.t_s, self.c_ne[:, j])
        return c


@dataclass(frozen=True)
class Fit:
    """The identified model and what came with it.

    ``estimates`` per parameter; ``nuisances``, window residuals ``residuals`` (W, 6)
    and the windows' mid times ``window_t_s`` (s from the mission's start) per mission;
    ``axis_sigma`` (6,) the RMS residual per axis (N s, N m s);
    ``correlation`` of the unknowns named by ``names``; the separability ``warnings``.
    """

    vehicle: Vehicle
    estimates: tuple[ParameterEstimate, ...]
    nuisances: tuple[MissionNuisance, ...]
    residuals: tuple[FloatArray, ...]
    window_t_s: tuple[FloatArray, ...]
    axis_sigma: FloatArray
    correlation: FloatArray
    names: tuple[str, ...]
    warnings: tuple[str, ...]

    def estimate(self, name: str) -> ParameterEstimate:
        """The estimate of the parameter called ``name`` (``added_mass.surge``, ...)."""
        for e in self.estimates:
            if e.parameter.name == name:
                return e
        raise KeyError(name)


def fit_model(
    balances: Sequence[ImpulseBalance], vehicle: Vehicle, parameters: Sequence[Parameter]
) -> Fit:
    """Identify ``parameters`` of ``vehicle`` from the missions of ``balances`` (module doc)."""
    if not balances:
        raise EstimationError("identification needs at least one mission")
    problem = _Problem(tuple(balances), vehicle, tuple(parameters))
    free = np.ones(len(parameters), dtype=bool)
    x = problem.start(free)
    while True:
        solution = problem.solve(free, x)
        status = problem.classify(solution, free)
        held = status == _NOT_EXCITED
        if not np.any(held):
            return problem.result(solution, free, status)
        keep = ~held[free]
        free = free & ~held
        x = np.concatenate([solution.x[: keep.shape[0]][keep], solution.x[keep.shape[0] :]])


_IDENTIFIED, _NOT_SEPARABLE, _NOT_EXCITED, _HELD = 0, 1, 2, 3


@dataclass(frozen=True)
class _Solution:
    x: FloatArray  # free model parameters, then each mission's nuisances
    axis_sigma: FloatArray
    jacobian: FloatArray  # whitened data rows, then the prior rows
    residual: FloatArray
    covariance: FloatArray
    data_rows: int


class _Problem:
    def __init__(
        self,
        balances: tuple[ImpulseBalance, ...],
        vehicle: Vehicle,
        parameters: tuple[Parameter, ...],
    ) -> None:
        self.balances = balances
        self.vehicle = vehicle
        self.parameters = parameters
        self.nuisance_mean = np.concatenate([b.nuisance_prior_mean for b in balances])
        self.nuisance_sigma = np.concatenate([b.nuisance_prior_sigma for b in balances])
        speeds = []
        for b in balances:
            nu = np.abs(np.hstack([b.series.v_b, b.series.omega_b]))
            speeds.append(0.5 * (nu[b.series.windows[:, 0]] + nu[b.series.windows[:, 1]]))
        self.window_speed = np.vstack(speeds)
        self.hac_lag = [
            max(1, round(HAC_LAG_S / float(np.median(np.diff(b.series.t_s[b.series.windows])))))
            for b in balances
        ]

    def _window_sigma(self, residuals: list[FloatArray]) -> FloatArray:
        """Each window's residual sigma (W, 6): per axis, the RMS residual of the windows of
        similar speed (``SPEED_CLASSES`` classes of equal count by ``|nu|`` in that axis)."""
        r = np.concatenate(residuals)
        sigma = np.empty_like(r)
        for axis in range(6):
            speed = self.window_speed[:, axis]
            edges = np.quantile(speed, np.linspace(0.0, 1.0, SPEED_CLASSES + 1)[1:-1])
            classes = np.searchsorted(edges, speed)
            for c in range(SPEED_CLASSES):
                rows = classes == c
                if np.any(rows):
                    sigma[rows, axis] = np.sqrt(np.mean(r[rows, axis] ** 2))
        result: FloatArray = np.maximum(sigma, _SIGMA_FLOOR)
        return result

    def _free(self, free: BoolArray) -> list[Parameter]:
        return [p for p, f in zip(self.parameters, free, strict=True) if f]

    def _prior(self, free: BoolArray) -> tuple[FloatArray, FloatArray]:
        params = self._free(free)
        mean = np.concatenate([[p.configured for p in params], self.nuisance_mean])
        sigma = np.concatenate([[p.prior_sigma for p in params], self.nuisance_sigma])
        return mean, sigma

    def start(self, free: BoolArray) -> FloatArray:
        """The configured model and the nuisances' prior means."""
        return self._prior(free)[0]

    def _model(self, x: FloatArray, free: BoolArray) -> tuple[HydrodynamicModel, list[FloatArray]]:
        values = configured_values(self.parameters)
        n_free = int(np.count_nonzero(free))
        values[free] = x[:n_free]
        model = HydrodynamicModel(with_parameters(self.vehicle, self.parameters, values))
        nuisances = []
        offset = n_free
        for balance in self.balances:
            nuisances.append(x[offset : offset + balance.nuisance_size])
            offset += balance.nuisance_size
        return model, nuisances

    def residuals(self, x: FloatArray, free: BoolArray) -> list[FloatArray]:
        model, nuisances = self._model(x, free)
        return [b.residuals(model, z) for b, z in zip(self.balances, nuisances, strict=True)]

    def _data_jacobian(self, x: FloatArray, free: BoolArray) -> FloatArray:
        """``d r / d x`` (6 W, len(x)), the missions' nuisance blocks on the diagonal."""
        model, nuisances = self._model(x, free)
        params = self._free(free)
        n_free = len(params)
        rows = []
        offset = n_free
        for balance, z in zip(self.balances, nuisances, strict=True):
            block = balance.jacobian(model, params, z)
            full = np.zeros((block.shape[0], 6, x.shape[0]))
            full[:, :, :n_free] = block[:, :, :n_free]
            full[:, :, offset : offset + balance.nuisance_size] = block[:, :, n_free:]
            offset += balance.nuisance_size
            rows.append(full.reshape(-1, x.shape[0]))
        return np.vstack(rows)

    def solve(self, free: BoolArray, x0: FloatArray) -> _Solution:
        mean, sigma = self._prior(free)
        params = self._free(free)
        n_nuisance = self.nuisance_mean.shape[0]
        lower = np.concatenate([[p.lower for p in params], np.full(n_nuisance, -np.inf)])
        upper = np.concatenate([[p.upper for p in params], np.full(n_nuisance, np.inf)])
        x = np.clip(x0, lower, upper)
        window_sigma = self._window_sigma(self.residuals(x, free))
        for _ in range(PASSES):
            weights = 1.0 / window_sigma

            def cost(z: FloatArray, w: FloatArray = weights) -> FloatArray:
                data = np.concatenate(self.residuals(z, free)) * w
                return np.concatenate([data.ravel(), (z - mean) / sigma])

            def jacobian(z: FloatArray, w: FloatArray = weights) -> FloatArray:
                data = self._data_jacobian(z, free) * w.reshape(-1, 1)
                return np.vstack([data, np.diag(1.0 / sigma)])

            x = levenberg_marquardt(cost, jacobian, x, bounds=(lower, upper), scale=sigma)
            window_sigma = self._window_sigma(self.residuals(x, free))
        weights = 1.0 / window_sigma
        data_rows = 6 * sum(b.series.windows.shape[0] for b in self.balances)
        residuals = np.concatenate(self.residuals(x, free))
        whitened = residuals * weights
        J_data = self._data_jacobian(x, free) * weights.reshape(-1, 1)
        J = np.vstack([J_data, np.diag(1.0 / sigma)])
        residual = np.concatenate([whitened.ravel(), (x - mean) / sigma])
        J_scaled = J * sigma  # inverted in the units of the prior sigmas: rows span decades
        H_inv = sigma[:, None] * np.linalg.inv(J_scaled.T @ J_scaled) * sigma[None, :]
        return _Solution(
            x=x,
            axis_sigma=np.sqrt(np.mean(residuals**2, axis=0)),
            jacobian=J,
            residual=residual,
            covariance=self._sandwich(J, residual, data_rows, H_inv)
            + self._carried(x, free, J[:data_rows], weights, H_inv),
            data_rows=data_rows,
        )

    def _sandwich(
        self, J: FloatArray, r: FloatArray, data_rows: int, H_inv: FloatArray
    ) -> FloatArray:
        """``H^-1 (Omega + P^-1) H^-1`` (module docstring)."""
        J_data, J_prior = J[:data_rows], J[data_rows:]
        scores = (J_data * r[:data_rows, None]).reshape(-1, 6, J.shape[1]).sum(axis=1)
        omega = J_prior.T @ J_prior
        start = 0
        for balance, lag in zip(self.balances, self.hac_lag, strict=True):
            s = scores[start : start + balance.series.windows.shape[0]]
            start += s.shape[0]
            omega += s.T @ s
            for shift in range(1, min(lag, s.shape[0] - 1) + 1):
                cross = s[shift:].T @ s[:-shift]
                omega += (1.0 - shift / (lag + 1.0)) * (cross + cross.T)
        covariance: FloatArray = H_inv @ omega @ H_inv
        return covariance

    def _carried(
        self,
        x: FloatArray,
        free: BoolArray,
        J_data: FloatArray,
        weights: FloatArray,
        H_inv: FloatArray,
    ) -> FloatArray:
        """What the data's errors and the held parameters' priors carry into the unknowns:
        ``H^-1 E H^-1`` (module docstring) plus ``S P_held S^T`` with ``S = -H^-1 J^T
        J_held`` (a consider covariance)."""
        model, nuisances = self._model(x, free)
        E = np.zeros((x.shape[0], x.shape[0]))
        held = [p for p, f in zip(self.parameters, free, strict=True) if not f]
        held_columns = []
        row = 0
        for balance, z in zip(self.balances, nuisances, strict=True):
            series = balance.series
            windows = series.windows
            count = windows.shape[0]
            w = weights[row : row + count]
            J_w = J_data[6 * row : 6 * (row + count)].reshape(count, 6, -1)
            inside = np.einsum(
                "wip,wia->wpa", J_w, balance.data_sensitivity(model, z) * w[:, :, None]
            )
            ends = np.einsum("wip,wi,ia->wpa", J_w, w, balance.endpoint_sensitivity(model))
            E += _errors_in_variables(series, inside, ends)
            if held:
                columns = balance.jacobian(model, held, z)[:, :, : len(held)]
                held_columns.append(columns.reshape(-1, len(held)))
            row += count
        result: FloatArray = H_inv @ E @ H_inv
        if held:
            J_held = np.vstack(held_columns) * weights.reshape(-1, 1)
            sensitivity = -H_inv @ (J_data.T @ J_held)
            prior = np.array([p.prior_sigma for p in held])
            result = result + (sensitivity * prior**2) @ sensitivity.T
        return result

    def classify(self, solution: _Solution, free: BoolArray) -> NDArray[np.int64]:
        """Each parameter's status (module docstring); held parameters stay held."""
        status = np.full(len(self.parameters), _HELD, dtype=np.int64)
        J_data = solution.jacobian[: solution.data_rows]
        sigma = np.sqrt(np.maximum(np.diag(solution.covariance), 0.0))
        conditional = 1.0 / np.sqrt(np.maximum(np.sum(J_data**2, axis=0), 1e-300))
        for k, i in enumerate(np.flatnonzero(free)):
            limit = DETERMINED_FRACTION * self.parameters[i].prior_sigma
            if sigma[k] < limit:
                status[i] = _IDENTIFIED
            elif conditional[k] < limit:
                status[i] = _NOT_SEPARABLE
            else:
                status[i] = _NOT_EXCITED
        return status

    def result(self, solution: _Solution, free: BoolArray, status: NDArray[np.int64]) -> Fit:
        model, nuisances = self._model(solution.x, free)
        cov = solution.covariance
        sigma = np.sqrt(np.maximum(np.diag(cov), 0.0))
        safe = np.maximum(sigma, 1e-300)
        correlation = cov / np.outer(safe, safe)
        names = [p.name for p in self._free(free)]
        for balance in self.balances:
            names += balance.nuisance_names()
        configured = configured_values(self.parameters)
        estimates: list[ParameterEstimate] = []
        warnings: dict[frozenset[str], str] = {}
        k = 0
        for i, parameter in enumerate(self.parameters):
            if not free[i]:
                estimates.append(
                    ParameterEstimate(
                        parameter, float(configured[i]), math.nan, Status.NOT_EXCITED, None, 0.0
                    )
                )
                continue
            row = np.abs(correlation[k])
            row[k] = 0.0
            j = int(np.argmax(row))
            partner, rho = names[j], float(correlation[k, j])
            state = Status.IDENTIFIED if status[i] == _IDENTIFIED else Status.NOT_SEPARABLE
            estimates.append(
                ParameterEstimate(
                    parameter, float(solution.x[k]), float(sigma[k]), state, partner, rho
                )
            )
            pair = frozenset((parameter.name, partner))
            if state is Status.NOT_SEPARABLE and pair not in warnings:
                warnings[pair] = _warning(parameter.name, partner, rho)
            k += 1
        return Fit(
            vehicle=model.vehicle,
            estimates=tuple(estimates),
            nuisances=self._nuisances(nuisances, sigma[k:]),
            residuals=tuple(self.residuals(solution.x, free)),
            window_t_s=tuple(
                np.mean(b.series.t_s[b.series.windows], axis=1) for b in self.balances
            ),
            axis_sigma=solution.axis_sigma,
            correlation=correlation,
            names=tuple(names),
            warnings=tuple(warnings.values()),
        )

    def _nuisances(
        self, nuisances: list[FloatArray], sigma: FloatArray
    ) -> tuple[MissionNuisance, ...]:
        out = []
        offset = 0
        for balance, z in zip(self.balances, nuisances, strict=True):
            knots = balance.knot_s.shape[0]
            s = sigma[offset : offset + balance.nuisance_size]
            offset += balance.nuisance_size
            out.append(
                MissionNuisance(
                    source=balance.series.source,
                    t_s=balance.knot_s,
                    c_ne=z[: 2 * knots].reshape(2, knots).T,
                    sigma_ne=s[: 2 * knots].reshape(2, knots).T,
                    scale=float(z[2 * knots]),
                    boresight=z[2 * knots + 1 : 2 * knots + 4],
                    tilt=z[2 * knots + 4 :],
                )
            )
        return tuple(out)


def _errors_in_variables(series: MissionSeries, inside: FloatArray, ends: FloatArray) -> FloatArray:
    """``E = sum_a A_a^T K_a A_a`` of one mission (module docstring) from the whitened
    score's sensitivities to the data's errors inside each window (W, P, 5: velocity, roll,
    pitch) and to the velocity's at its end (W, P, 3; the start's is the negative)."""
    windows = series.windows
    errors = np.hstack([series.sigma_v_b, series.sigma_tilt])
    t = series.t_s
    points = np.concatenate([np.mean(t[windows], axis=1), t[windows[:, 1]], t[windows[:, 0]]])
    lag = np.abs(points[:, None] - points[None, :])
    E = np.zeros((inside.shape[1], inside.shape[1]))
    for axis, time_s in enumerate(DATA_ERROR_TIME_S):
        mid_sigma = 0.5 * (errors[windows[:, 0], axis] + errors[windows[:, 1], axis])
        rows = [inside[:, :, axis] * mid_sigma[:, None]]
        if axis < ends.shape[2]:
            rows.append(ends[:, :, axis] * errors[windows[:, 1], axis, None])
            rows.append(-ends[:, :, axis] * errors[windows[:, 0], axis, None])
        A = np.vstack(rows)
        x = lag[: A.shape[0], : A.shape[0]] / time_s
        E += A.T @ ((1.0 + x) * np.exp(-x)) @ A
    return E


def _warning(name: str, partner: str, rho: float) -> str:
    return (
        f"{name} and {partner} are not separable on these data (correlation {rho:+.2f}): "
        "only a combination of them is determined; fly a mission that varies them "
        "independently (other speeds, force steps, turns)"
    )
