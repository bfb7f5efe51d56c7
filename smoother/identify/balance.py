"""Eq. 5b integrated over identification windows: the equation error of one mission.

With the relative velocity ``nu_r = [v_r; omega_b]`` eq. 5b reads ``M nu_r_dot = n`` with
the generalised force

    n = tau(t) - C(nu_r) nu_r - D(nu_r) nu_r + G z_b(q)                      (eq. 8b)

(``g(q) = -G z_b``, :attr:`smoother.vehicle.HydrodynamicModel.restoring_matrix`). Over a
window ``[t_s, t_e]`` its integral is the impulse balance

    r = M (nu_r(t_e) - nu_r(t_s)) - int_{t_s}^{t_e} n dt        (N s, N m s per axis)

which needs no differentiated data; :mod:`smoother.identify.fit` makes ``r`` small. The
thrust's integral is exact for the inputs held between their stamps; the rest is a
trapezoid rule on the grid (a trapezoid over held inputs would shift each step by up to
half a grid step, which reads as inertia). ``C(nu) nu = [w x a; v x a + w x b]`` with
``a = M11 v + M12 w``, ``b = M21 v + M22 w`` from the symmetrised ``M`` (eqs. 11-12),
``D(nu) nu = (d_l + d_q |nu|) nu`` per axis (eqs. 16-18). The thrust is ``tau = T_b f``
(eqs. 21-23), the thruster forces ``f`` following the configured curves ``F(u)`` through
the first-order lag ``T f_dot = F(u) - f`` (``T = 0``: ``f = F``): over a hold ``[t_k,
t_k + d]`` of ``F_k``, ``f = F_k + (f_k - F_k) e^(-s/T)`` and its integral ``F_k d + (f_k -
F_k) T (1 - e^(-d/T))``.

**Nuisances** (per mission, vector ``z``): the horizontal current at knots ``t_k`` (linear
between them, ``c_n = sum_k h_k(t) c_k``, down 0); the residual error of the smoother's
DVL calibration, a scale ``s`` and a boresight rotation ``phi`` (DVL frame, rad), so that

    v_r = v_b - s v_b - (R_b_dvl phi) x v_b - R_bn c_n;

and a constant tilt ``delta`` (rad, body roll and pitch) of the smoothed attitude,
``R_nb,true = R_nb Exp(delta)``, which turns the restoring term into ``G (z_b + z_b x
delta)``.

:meth:`ImpulseBalance.jacobian` gives ``d r / d(theta, z)`` analytically (the lag's time
constant by a central difference of the thrust): the model parameters enter ``M``,
``C`` and ``D`` linearly, the nuisances through ``d n / d v_r``, which is
``-[S(w) A1 + diag(d_l + 2 d_q |v|); S(v) A1 - S(a) + S(w) B1]`` with ``A1 = M11``,
``B1 = M21`` (the derivative of ``|x| x`` is ``2 |x|``), and ``d n / d delta_m = G (z_b x
e_m)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Vehicle
from smoother.identify.parameters import Parameter
from smoother.identify.series import MissionSeries
from smoother.quaternions import to_rotation_matrices
from smoother.thrusters import ThrusterBank
from smoother.vehicle import HydrodynamicModel

FloatArray = NDArray[np.float64]

#: Prior sigma of the nuisance current about the smoother's own, m/s.
CURRENT_PRIOR_SIGMA = 0.2
#: Step of the central difference in the thrusters' time constant, s.
TIME_CONSTANT_STEP_S = 1e-3
_THRUST_CACHE = 16
_SIGMA_FLOOR = 1e-6
_DVL_TERMS = 4  # scale and three boresight angles


class ImpulseBalance:
    """The windows' impulse residuals of one mission (module docstring)."""

    def __init__(self, series: MissionSeries, vehicle: Vehicle, *, current_knot_s: float) -> None:
        self.series = series
        bank = ThrusterBank(vehicle.thrusters)
        self._static_forces = bank.static_forces(series.inputs)  # (K, n), N, per input
        self._allocation = bank.allocation_b  # (6, n)
        self._hold = np.clip(
            np.searchsorted(series.input_t_ns, series.t_ns, side="right") - 1, 0, None
        )  # the input held at each grid stamp
        self._held_s = (series.t_ns - series.input_t_ns[self._hold]).astype(np.float64) * 1e-9
        self._input_step_s = np.diff(series.input_t_ns).astype(np.float64) * 1e-9
        self._impulse: dict[float, FloatArray] = {}
        self._R_bn = np.transpose(to_rotation_matrices(series.q_nb_wxyz), (0, 2, 1))
        self._z_b = self._R_bn[:, :, 2]
        self._step_s = np.diff(series.t_ns).astype(np.float64) * 1e-9
        t = series.t_s
        count = max(1, math.ceil(t[-1] / current_knot_s))
        self.knot_s: FloatArray = np.linspace(0.0, t[-1], count + 1)
        self._hat = np.column_stack(
            [np.interp(t, self.knot_s, np.eye(self.knot_s.shape[0])[k]) for k in range(count + 1)]
        )
        v = series.v_b
        axes_b = series.R_b_dvl.T  # rows: the DVL axes in the body frame
        self._dvl_error = [-v] + [-np.cross(axes_b[m], v) for m in range(3)]  # d v_r / d(s, phi)
        smoothed = np.column_stack([np.interp(self.knot_s, t, series.c_n[:, j]) for j in range(2)])
        self._tilt = [np.cross(self._z_b, np.eye(3)[m]) for m in range(2)]  # d z_b / d delta
        self.nuisance_prior_mean: FloatArray = np.concatenate(
            [smoothed[:, 0], smoothed[:, 1], np.zeros(4 + len(self._tilt))]
        )
        self.nuisance_prior_sigma: FloatArray = np.concatenate(
            [
                np.full(2 * self.knot_s.shape[0], CURRENT_PRIOR_SIGMA),
                [max(series.dvl_scale_sigma, _SIGMA_FLOOR)],
                np.maximum(series.dvl_boresight_sigma, _SIGMA_FLOOR),
                np.maximum(series.tilt_sigma, _SIGMA_FLOOR),
            ]
        )

    @property
    def nuisance_size(self) -> int:
        """Length of the nuisance vector: current knots (north, then east), DVL scale and
        boresight, tilt."""
        return int(self.nuisance_prior_mean.shape[0])

    def nuisance_names(self) -> list[str]:
        """A name per nuisance entry."""
        source = self.series.source
        knots = [f"current {a} at {t:.0f} s ({source})" for a in "NE" for t in self.knot_s]
        return [
            *knots,
            f"DVL scale ({source})",
            *(f"DVL boresight {a} ({source})" for a in ("roll", "pitch", "yaw")),
            *(f"attitude tilt {a} ({source})" for a in ("roll", "pitch")),
        ]

    def current(self, nuisance: FloatArray) -> FloatArray:
        """``c_n`` (N, 3) of the nuisance vector, m/s NED."""
        k = self.knot_s.shape[0]
        c = np.zeros((len(self.series), 3))
        c[:, 0] = self._hat @ nuisance[:k]
        c[:, 1] = self._hat @ nuisance[k : 2 * k]
        return c

    def thrust(self, time_constant: float) -> FloatArray:
        """``tau = T_b f`` (N, 6) at the grid stamps, the forces lagged by ``time_constant`` (s)."""
        F, f0 = self._lagged(time_constant)
        k = self._hold
        forces = F[k] + (f0[k] - F[k]) * _decay(self._held_s, time_constant)[:, None]
        result: FloatArray = forces @ self._allocation.T
        return result

    def thrust_impulse(self, time_constant: float) -> FloatArray:
        """``int tau dt`` (W, 6) over every window, exact for the held inputs (module doc)."""
        cached = self._impulse.get(time_constant)
        if cached is not None:
            return cached
        F, f0 = self._lagged(time_constant)
        step = self._input_step_s
        at_inputs = np.zeros_like(F)  # the impulse from the first input to each input
        at_inputs[1:] = np.cumsum(_held_impulse(F[:-1], f0[:-1], step, time_constant), axis=0)
        k = self._hold
        at_grid = at_inputs[k] + _held_impulse(F[k], f0[k], self._held_s, time_constant)
        start, end = self.series.windows[:, 0], self.series.windows[:, 1]
        result: FloatArray = (at_grid[end] - at_grid[start]) @ self._allocation.T
        if len(self._impulse) >= _THRUST_CACHE:
            self._impulse.clear()
        self._impulse[time_constant] = result
        return result

    def _lagged(self, time_constant: float) -> tuple[FloatArray, FloatArray]:
        """The static forces of the inputs (K, n) and the lagged forces at the input stamps
        (starting from the first input's static force)."""
        F = self._static_forces
        if time_constant <= 0.0:
            return F, F
        decay = _decay(self._input_step_s, time_constant)
        f = np.empty_like(F)
        f[0] = F[0]
        for k in range(F.shape[0] - 1):
            f[k + 1] = F[k] + (f[k] - F[k]) * decay[k]
        return F, f

    def relative_velocity(self, nuisance: FloatArray) -> FloatArray:
        """``nu_r = [v_r; omega_b]`` (N, 6) for the nuisance vector (module docstring)."""
        k2 = 2 * self.knot_s.shape[0]
        v_r = self.series.v_b - np.einsum("nij,nj->ni", self._R_bn, self.current(nuisance))
        for value, rate in zip(
            nuisance[k2 : k2 + _DVL_TERMS].tolist(), self._dvl_error, strict=True
        ):
            v_r = v_r + value * rate
        return np.hstack([v_r, self.series.omega_b])

    def generalised_force(
        self, model: HydrodynamicModel, nu_r: FloatArray, tilt: FloatArray
    ) -> FloatArray:
        """``n = tau - C(nu_r) nu_r - D(nu_r) nu_r + G (z_b + z_b x delta)`` (N, 6), N and N m,
        for the tilt ``delta`` (2,) rad."""
        result: FloatArray = self.thrust(_time_constant(model)) + self._unforced(model, nu_r, tilt)
        return result

    def _unforced(self, model: HydrodynamicModel, nu_r: FloatArray, tilt: FloatArray) -> FloatArray:
        """``n - tau`` (N, 6): the Coriolis, damping and restoring forces."""
        vehicle = model.vehicle
        M_sym = 0.5 * (model.M + model.M.T)
        a = nu_r @ M_sym[:3, :].T
        b = nu_r @ M_sym[3:, :].T
        v, w = nu_r[:, :3], nu_r[:, 3:]
        coriolis = np.hstack([np.cross(w, a), np.cross(v, a) + np.cross(w, b)])
        linear = np.asarray(vehicle.linear_damping, dtype=float)
        quadratic = np.asarray(vehicle.quadratic_damping, dtype=float)
        damping = (linear + quadratic * np.abs(nu_r)) * nu_r
        result: FloatArray = (
            -coriolis - damping + self._tilted_down(tilt) @ model.restoring_matrix.T
        )
        return result

    def _tilted_down(self, tilt: FloatArray) -> FloatArray:
        """``z_b + z_b x delta`` (N, 3) for the tilt ``delta`` (2,) rad."""
        result: FloatArray = self._z_b + tilt[0] * self._tilt[0] + tilt[1] * self._tilt[1]
        return result

    def residuals(self, model: HydrodynamicModel, nuisance: FloatArray) -> FloatArray:
        """``r`` (W, 6) of every window for ``model`` and the nuisance vector."""
        nu_r = self.relative_velocity(nuisance)
        force = self._unforced(model, nu_r, nuisance[-len(self._tilt) :])
        start, end = self.series.windows[:, 0], self.series.windows[:, 1]
        result: FloatArray = (
            (nu_r[end] - nu_r[start]) @ model.M.T
            - self._integral(force)
            - self.thrust_impulse(_time_constant(model))
        )
        return result

    def jacobian(
        self, model: HydrodynamicModel, parameters: Sequence[Parameter], nuisance: FloatArray
    ) -> FloatArray:
        """``d r / d(parameters, nuisance)`` (W, 6, P + Z) at ``model`` (module docstring)."""
        nu_r = self.relative_velocity(nuisance)
        start, end = self.series.windows[:, 0], self.series.windows[:, 1]
        n_params = len(parameters)
        force = np.zeros((nu_r.shape[0], 6, n_params + self.nuisance_size))
        inertia = np.zeros((start.shape[0], 6, n_params + self.nuisance_size))
        delta = nu_r[end] - nu_r[start]
        z_b = self._tilted_down(nuisance[-len(self._tilt) :])
        for j, parameter in enumerate(parameters):
            self._parameter_terms(
                model, parameter, (nu_r, delta, z_b), force[:, :, j], inertia[:, :, j]
            )
        k = self.knot_s.shape[0]
        rates = np.empty((nu_r.shape[0], 3, 2 * k + _DVL_TERMS))  # d v_r / d z
        for j in range(2):
            rates[:, :, j * k : (j + 1) * k] = -self._R_bn[:, :, j, None] * self._hat[:, None, :]
        for m, rate in enumerate(self._dvl_error):
            rates[:, :, 2 * k + m] = rate
        velocity = slice(n_params, n_params + rates.shape[2])
        d_force_d_v = self._force_velocity_jacobian(model, nu_r)
        force[:, :, velocity] = np.einsum("nij,njk->nik", d_force_d_v, rates)
        inertia[:, :, velocity] = np.einsum(
            "ij,wjk->wik", model.M[:, :3], rates[end] - rates[start]
        )
        G = model.restoring_matrix
        for m, rate in enumerate(self._tilt):
            force[:, :, velocity.stop + m] = rate @ G.T
        result: FloatArray = inertia - self._integral(force)
        return result

    @staticmethod
    def endpoint_sensitivity(model: HydrodynamicModel) -> FloatArray:
        """``d r / d e(t_e) = -d r / d e(t_s) = M[:, :3]`` (6, 3) for errors ``e`` of the
        data's ``v_b`` at a window's end and start: the change of ``nu_r`` they make."""
        result: FloatArray = model.M[:, :3]
        return result

    def data_sensitivity(self, model: HydrodynamicModel, nuisance: FloatArray) -> FloatArray:
        """``d r / d e`` (W, 6, 5) for errors ``e`` of the data's ``v_b`` (3) and roll and
        pitch (2) inside a window, each taken as constant there: ``-int (d n / d e) dt``
        (what they change at the window's ends: :meth:`endpoint_sensitivity`)."""
        d_force_d_v = self._force_velocity_jacobian(model, self.relative_velocity(nuisance))
        G = model.restoring_matrix
        d_force_d_tilt = np.stack([rate @ G.T for rate in self._tilt], axis=2)
        result: FloatArray = -self._integral(np.concatenate([d_force_d_v, d_force_d_tilt], axis=2))
        return result

    def _parameter_terms(
        self,
        model: HydrodynamicModel,
        parameter: Parameter,
        state: tuple[FloatArray, FloatArray, FloatArray],
        force: FloatArray,
        inertia: FloatArray,
    ) -> None:
        """Fill ``d n / d parameter`` (N, 6) and ``d (M Delta nu_r) / d parameter`` (W, 6)
        at ``state``: ``nu_r`` (N, 6), its change over each window (W, 6), ``z_b`` (N, 3)."""
        nu_r, delta, z_b = state
        i = parameter.index
        if parameter.group == "added_mass":
            inertia[:, i] = delta[:, i]
            along = np.eye(3)[i % 3] * nu_r[:, i : i + 1]
            if i < 3:
                force[:, :3] = -np.cross(nu_r[:, 3:], along)
                force[:, 3:] = -np.cross(nu_r[:, :3], along)
            else:
                force[:, 3:] = -np.cross(nu_r[:, 3:], along)
        elif parameter.group == "linear_damping":
            force[:, i] = -nu_r[:, i]
        elif parameter.group == "quadratic_damping":
            force[:, i] = -np.abs(nu_r[:, i]) * nu_r[:, i]
        elif parameter.group == "r_b_cb":
            force[:, 3:] = -model.vehicle.buoyancy * np.cross(np.eye(3)[i], z_b)
        else:  # d r / d T = -d (thrust impulse) / d T, by a central difference
            t = _time_constant(model)
            low = max(t - TIME_CONSTANT_STEP_S, 0.0)
            high = t + TIME_CONSTANT_STEP_S
            inertia -= (self.thrust_impulse(high) - self.thrust_impulse(low)) / (high - low)

    @staticmethod
    def _force_velocity_jacobian(model: HydrodynamicModel, nu_r: FloatArray) -> FloatArray:
        """``d n / d v_r`` (N, 6, 3) (module docstring)."""
        v, w = nu_r[:, :3], nu_r[:, 3:]
        M_sym = 0.5 * (model.M + model.M.T)
        A1, B1 = M_sym[:3, :3], M_sym[3:, :3]
        a = nu_r @ M_sym[:3, :].T
        S_w, S_v, S_a = _skews(w), _skews(v), _skews(a)
        J = np.empty((nu_r.shape[0], 6, 3))
        damping = np.asarray(model.vehicle.linear_damping, dtype=float)[:3] + 2.0 * np.asarray(
            model.vehicle.quadratic_damping, dtype=float
        )[:3] * np.abs(v)
        J[:, :3, :] = -(S_w @ A1)
        J[:, :3, :] -= damping[:, :, None] * np.eye(3)
        J[:, 3:, :] = -(S_v @ A1 - S_a + S_w @ B1)
        return J

    def _integral(self, force: FloatArray) -> FloatArray:
        """``int n dt`` over every window (W, ...) of samples (N, ...), trapezoid rule."""
        step = self._step_s.reshape((-1,) + (1,) * (force.ndim - 1))
        impulse = np.zeros_like(force)
        impulse[1:] = np.cumsum(0.5 * (force[1:] + force[:-1]) * step, axis=0)
        start, end = self.series.windows[:, 0], self.series.windows[:, 1]
        result: FloatArray = impulse[end] - impulse[start]
        return result


def _decay(seconds: FloatArray, time_constant: float) -> FloatArray:
    """``e^(-s/T)`` (0 for ``T = 0``)."""
    if time_constant <= 0.0:
        return np.zeros_like(seconds)
    result: FloatArray = np.exp(-seconds / time_constant)
    return result


def _held_impulse(
    F: FloatArray, f: FloatArray, seconds: FloatArray, time_constant: float
) -> FloatArray:
    """``int_0^d f dt`` (rows) with ``F`` held from ``f``: ``F d + (f - F) T (1 - e^(-d/T))``."""
    d = seconds[:, None]
    if time_constant <= 0.0:
        result: FloatArray = F * d
        return result
    lagged: FloatArray = F * d + (f - F) * time_constant * (1.0 - np.exp(-d / time_constant))
    return lagged


def _time_constant(model: HydrodynamicModel) -> float:
    constants = model.thrusters.time_constants
    return float(np.mean(constants)) if constants.size else 0.0


def _skews(vectors: FloatArray) -> FloatArray:
    """``S(x)`` (N, 3, 3) of vectors (N, 3)."""
    out = np.zeros((vectors.shape[0], 3, 3))
    x, y, z = vectors.T
    out[:, 0, 1], out[:, 0, 2] = -z, y
    out[:, 1, 0], out[:, 1, 2] = z, -x
    out[:, 2, 0], out[:, 2, 1] = -y, x
    return out
