"""The DVL's rotation in the body frame, fitted from the recording alone.

Over windows of ``window_s`` seconds the IMU says how the velocity of its
point changed, in the body frame ``b0`` of the window's start; the DVL says
what that velocity was. With ``R_0j`` the gyro-integrated rotation from the
body at DVL instant ``j`` to ``b0``, ``F_0j = sum R_0k f_k dt`` the integrated
specific force (body axes, IMU point) and ``tau_j`` the time since the start:

    R_0j (R_b_dvl v_dvl,j + omega_j x (t_b_imu - t_b_dvl)) = v0 + g0 tau_j + F_0j

``v0`` (the velocity at the start) and ``g0`` (gravity in ``b0``: the
integral of gravity over the window is exactly ``g0 tau`` in the start frame)
are free per window and eliminated, so neither an attitude nor gravity's
direction is needed; a constant acceleration over a window is indistinguishable
from a tilt and carries no information, speed changes and turns do. The IMU's
samples are integrated with their mean over each step (:func:`step_means`), the
DVL samples of each second averaged with their equations into one (:data:`ROW_SPAN_S`).
The equations of a window are weighed by the covariance of the DVL's and the IMU's
errors along it (:mod:`smoother.bag.window_noise`: the IMU's are integrated, smooth
and, on a consumer-grade IMU, larger than the DVL's), ``v0`` and ``g0`` removed in
the whitened space (generalised least squares).
Unknowns: ``R_b_dvl`` (a free 3x3 least-squares solution projected onto SO(3)
to start, then Gauss-Newton on ``R_b_dvl Exp(dtheta)``) and each window's gyro
and accelerometer biases (first-order, preintegration Jacobians, re-integrated
each iteration), with the configured turn-on spread as the prior of the first
and the configured random walk between neighbours (:class:`NoiseModel`).
Equations whose residual exceeds :data:`OUTLIER_SIGMAS` robust sigmas are left out
(DVL outliers).

How well it is determined: the formal covariance ``sigma^2 (J^T J)^-1`` of
``dtheta`` from the residuals, and a block jackknife over
:data:`JACKKNIFE_GROUPS` groups of consecutive windows (which sees the
correlation of integrated noise within a window); the larger is reported,
per body axis (rotation about body x, y, z). A direction the manoeuvres do
not excite (a straight line at constant speed cannot show a roll about the
direction of travel) has an infinite sigma.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy import linalg

from smoother.bag.findings import Check, ConfigFix, Decision, Findings
from smoother.bag.window_noise import SIGMA_FLOOR_M_S, ErrorDensities, Whitening
from smoother.bag.window_preintegration import preintegrate_windows, rebiased, step_means
from smoother.config.model import ImuSpec, Mounting
from smoother.roles import Role
from smoother.rotations import R_to_rpy, rpy_to_R, so3_exp, so3_log
from smoother.streams import DepthSamples, DvlSamples, ImuSamples

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: Default window length, s.
WINDOW_S = 10.0
#: The DVL samples of each span of this many seconds of a window, and the IMU's
#: predictions at their instants, are averaged into one equation: the average of exact
#: equations is exact, and the DVL noise in the regressors (multiplied by the unknown
#: rotation) falls ten-fold at 10 Hz. (A moving mean of the DVL velocities alone, compared
#: with the IMU at the sample's instant, misses their change within the span: 1 mm/s.)
ROW_SPAN_S = 1.0
#: Gauss-Newton iterations at most (each re-integrates the IMU with the new biases); they
#: stop earlier when an update moves the rotation by less than CONVERGED_RAD and the
#: integrated velocity of a window by less than CONVERGED_M_S.
ITERATIONS = 10
#: Iterations of a quick fit (one that only has to tell whether the configured mounting is
#: wrong: the verdict's diagnosis).
DIAGNOSIS_ITERATIONS = 4
CONVERGED_RAD = 1e-4
CONVERGED_M_S = 1e-3
#: The robust sigma the outlier threshold is taken from is at least this, m/s: a DVL is
#: never better, and on noise-free (simulated) data the robust sigma of the model's own
#: discretisation error, a few tenths of a mm/s, would make ordinary samples outliers.
ROBUST_SIGMA_FLOOR = 1e-3
#: Residuals beyond this many robust sigmas are outliers. A sample once left out stays
#: out: re-admitted, samples near the threshold flipped in and out, and the solution with
#: them (by 0.4 deg of pitch on the lake transect), without end.
OUTLIER_SIGMAS = 4.0
#: Groups of consecutive windows of the block jackknife.
JACKKNIFE_GROUPS = 10
#: A body axis whose 1-sigma is above this (deg) is named in the finding with what
#: determines it: half of the half degree a mounting should be known to.
WEAK_AXIS_DEG = 0.25
#: What each body axis's rotation is, and what shows it.
_AXIS_MANOEUVRES = (
    "the roll about body x (the direction of travel): sway steps and depth changes",
    "the pitch about body y: speed changes at constant depth and depth changes",
    "the yaw about body z: turns and speed changes",
)
#: A bias change between windows is allowed at least this fraction of the turn-on sigma
#: (a configured random walk of zero would make the priors infinitely stiff).
BIAS_STEADY = 1e-4
#: A rotation sigma above this (deg) means the manoeuvres do not determine that axis.
UNDETERMINED_DEG = 45.0


@dataclass(frozen=True)
class NoiseModel:
    """The errors the fit allows for: the IMU's biases (its unknowns) and the IMU's and
    the DVL's noise (``densities``, the weights of its equations,
    :mod:`smoother.bag.window_noise`).

    Each window has its own gyro and accelerometer bias (body axes); the first window's
    is ``N(0, sigma^2)`` (``gyro_sigma`` rad/s, ``accel_sigma`` m/s^2: the turn-on
    spread; a level, straight track cannot tell a body-z accelerometer bias from
    gravity), and from one window to the next they walk by ``N(0, q^2 dt)`` per axis
    (the densities' ``gyro_walk``, ``accel_walk``; ``dt`` s between the windows'
    starts). A consumer-grade IMU's biases walk by several mrad/s and tenths of m/s^2
    over half an hour: a bias constant over the recording leaves errors growing with the
    square of the time in every window, which no rotation explains.
    """

    gyro_sigma: float
    accel_sigma: float
    densities: ErrorDensities

    @classmethod
    def of(cls, imu: ImuSpec, dvl_sigma: float | None) -> NoiseModel:
        """The configured IMU's and DVL's (``None``: :data:`UNKNOWN_SENSORS`' DVL)."""
        densities = ErrorDensities(
            gyro_noise=imu.gyro_noise_density,
            gyro_walk=imu.gyro_bias_random_walk,
            accel_noise=imu.accel_noise_density,
            accel_walk=imu.accel_bias_random_walk,
            dvl_sigma=UNKNOWN_SENSORS.densities.dvl_sigma if dvl_sigma is None else dvl_sigma,
        )
        return cls(imu.gyro_bias_sigma, imu.accel_bias_sigma, densities)


#: Sensors not configured: a consumer-grade MEMS IMU and a DVL of 1 cm/s.
UNKNOWN_SENSORS = NoiseModel(
    gyro_sigma=0.005,
    accel_sigma=0.1,
    densities=ErrorDensities(
        gyro_noise=3.4e-4, gyro_walk=4e-5, accel_noise=4e-3, accel_walk=6e-3, dvl_sigma=0.01
    ),
)


@dataclass(frozen=True)
class HeldRotation:
    """A rotation checked against the data: ``R_b_dvl`` (DVL frame to body) held and the
    biases fitted again, ``excess`` the increase of the weighted squared residual over the
    fit's, in units of the fit's residual variance (chi-square, 3 degrees of freedom)."""

    R_b_dvl: FloatArray
    excess: float


@dataclass(frozen=True)
class MountingFit:
    """The fitted DVL rotation and how well the recording determines it.

    ``R_b_dvl``: DVL frame to body; ``sigma_deg``: 1-sigma of the rotation
    about body x, y, z (deg, inf where not determined); ``residual_m_s``: RMS
    of the velocity residuals (the 3 axes summed, after an unweighted removal of each
    window's ``v0 + g0 tau``); ``expected_m_s``: what the errors modelled would leave
    there (:class:`~smoother.bag.window_noise.Whitening`); ``windows`` and ``samples``
    used; ``gyro_bias`` (rad/s) and ``accel_bias`` (m/s^2): body axes, the mean over the
    windows; ``configured_excess``: by how much more the configured rotation leaves (the
    biases fitted again with it held; the increase of the weighted squared residual in
    units of the fit's residual variance, per window a DVL sample enters:
    :data:`REFUTED_CHI2`; None: not evaluated, the fit being within max(1 deg, 3 sigma) of
    it or no rotation configured); ``right_angles``: the rotations
    by multiples of 90 deg near the fit but outside the snap tolerance, each with its
    excess, the same test (:func:`fit_dvl_mounting`, :func:`proposed_rotation`).
    """

    R_b_dvl: FloatArray
    sigma_deg: FloatArray
    residual_m_s: float
    expected_m_s: float
    windows: int
    samples: int
    gyro_bias: FloatArray
    accel_bias: FloatArray
    configured_excess: float | None = None
    right_angles: tuple[HeldRotation, ...] = ()

    @property
    def rpy_deg(self) -> FloatArray:
        """Roll, pitch, yaw of ``R_b_dvl``, deg."""
        return rpy_deg_of(self.R_b_dvl)

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict (an undetermined sigma is null)."""
        return {
            "rpy_deg": self.rpy_deg.tolist(),
            "R_b_dvl": self.R_b_dvl.tolist(),
            "sigma_deg": [float(s) if np.isfinite(s) else None for s in self.sigma_deg],
            "residual_m_s": self.residual_m_s,
            "expected_residual_m_s": self.expected_m_s,
            "windows": self.windows,
            "samples": self.samples,
            "gyro_bias_rad_s": self.gyro_bias.tolist(),
            "accel_bias_m_s2": self.accel_bias.tolist(),
            "configured_excess_chi2": self.configured_excess,
            "right_angles": [
                {"rpy_deg": rpy_deg_of(held.R_b_dvl).tolist(), "excess_chi2": held.excess}
                for held in self.right_angles
            ],
        }


def _skew(v: FloatArray) -> FloatArray:
    """(..., 3) -> (..., 3, 3) cross-product matrices."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


@dataclass(frozen=True)
class _Pairs:
    """DVL samples in windows: window, IMU index before the sample, the rest of the step."""

    window: Int64Array
    sample: Int64Array
    local: Int64Array
    partial_s: FloatArray
    tau_s: FloatArray


@dataclass(frozen=True)
class _Preintegrated:
    """At each pair: R_0j, F_0j and the bias Jacobians A (rotation), B, C (velocity)."""

    R: FloatArray
    F: FloatArray
    A: FloatArray
    B: FloatArray
    C: FloatArray
    omega: FloatArray


def _windows(t_ns: Int64Array, dvl_t_ns: Int64Array, window_s: float) -> tuple[Int64Array, _Pairs]:
    """Window start indices (IMU) and the DVL samples inside each window (overlapping by
    half)."""
    dt = np.diff(t_ns) * 1e-9
    step = float(np.median(dt))
    length = max(2, round(window_s / step))
    starts = np.arange(0, t_ns.shape[0] - 1 - length, max(1, length // 2), dtype=np.int64)
    big = dt > 5.0 * step
    cum_big = np.concatenate([[0], np.cumsum(big)])
    starts = starts[cum_big[starts + length] == cum_big[starts]]
    window, sample, local, partial, tau = [], [], [], [], []
    for w, s in enumerate(starts.tolist()):
        lo = np.searchsorted(dvl_t_ns, t_ns[s], side="left")
        hi = np.searchsorted(dvl_t_ns, t_ns[s + length - 1], side="left")
        if hi - lo < 4:
            continue
        j = np.arange(lo, hi)
        k = np.searchsorted(t_ns, dvl_t_ns[j], side="right") - 1
        window.append(np.full(j.shape[0], w))
        sample.append(j)
        local.append(k - s)
        partial.append((dvl_t_ns[j] - t_ns[k]) * 1e-9)
        tau.append((dvl_t_ns[j] - t_ns[s]) * 1e-9)
    if not window:
        empty_i = np.zeros(0, dtype=np.int64)
        empty_f = np.zeros(0)
        return starts, _Pairs(empty_i, empty_i, empty_i, empty_f, empty_f)
    return starts, _Pairs(
        window=np.concatenate(window).astype(np.int64),
        sample=np.concatenate(sample).astype(np.int64),
        local=np.concatenate(local).astype(np.int64),
        partial_s=np.concatenate(partial),
        tau_s=np.concatenate(tau),
    )


def _preintegrate(
    t_ns: Int64Array,
    omega_b: FloatArray,
    f_b: FloatArray,
    *,
    starts: Int64Array,
    pairs: _Pairs,
    bias: FloatArray | None = None,
) -> _Preintegrated:
    """Preintegration over the windows, read out at every pair (Forster et al.), with each
    window's gyro and accelerometer ``bias`` (len(starts), 6; default zero) removed."""
    R, F, A, B, C = preintegrate_windows(
        t_ns,
        omega_b,
        f_b,
        starts=starts,
        pair_window=pairs.window,
        pair_local=pairs.local,
        pair_partial_s=pairs.partial_s,
        gyro_bias=None if bias is None else bias[:, :3],
        accel_bias=None if bias is None else bias[:, 3:],
    )
    omega = omega_b[starts[pairs.window] + pairs.local]
    if bias is not None:
        omega = omega - bias[pairs.window, :3]
    return _Preintegrated(R=R, F=F, A=A, B=B, C=C, omega=omega)


def _project(equations: _Rows, columns: FloatArray, keep: NDArray[np.bool_]) -> FloatArray:
    """Remove each window's ``v0 + g0 tau`` from (n, 3, p) rows (kept rows only; rows not
    kept, and windows with fewer than 4 kept rows, are zero).

    The least-squares fit of ``a + b tau`` per window, in closed form for all windows at
    once: ``y - mean(y) - (tau - mean(tau)) S_ty / S_tt``."""
    out = np.zeros_like(columns)
    rows = np.flatnonzero(keep)
    if rows.size == 0:
        return out
    window = equations.window[rows]
    count = np.bincount(window)
    used = count[window] >= 4
    rows, window = rows[used], window[used]
    if rows.size == 0:
        return out
    n_windows = int(window.max()) + 1
    count = np.bincount(window, minlength=n_windows).astype(float)
    tau = equations.tau_s[rows]
    y = columns[rows].reshape(rows.size, -1)
    safe = np.maximum(count, 1.0)
    tau_mean = np.bincount(window, weights=tau, minlength=n_windows) / safe
    y_sum = np.zeros((n_windows, y.shape[1]))
    np.add.at(y_sum, window, y)
    dt = tau - tau_mean[window]
    s_tt = np.bincount(window, weights=dt * dt, minlength=n_windows)
    s_ty = np.zeros_like(y_sum)
    np.add.at(s_ty, window, dt[:, None] * y)
    slope = s_ty / np.where(s_tt > 0.0, s_tt, 1.0)[:, None]
    fitted = (y_sum / safe[:, None])[window] + dt[:, None] * slope[window]
    out[rows] = (y - fitted).reshape(columns[rows].shape)
    return out


@dataclass(frozen=True)
class _Rows:
    """The equations the fit solves: per window, the DVL samples of each
    :data:`ROW_SPAN_S` averaged into one row. ``window`` and ``tau_s`` (the mean time since
    the window's start, s) per row; ``first`` (its first pair) and ``count`` (its pairs)."""

    window: Int64Array
    tau_s: FloatArray
    first: Int64Array
    count: Int64Array

    @classmethod
    def of(cls, pairs: _Pairs, span_s: float) -> _Rows:
        """Consecutive pairs of one window within ``span_s`` seconds of its start's multiples."""
        part = np.floor(pairs.tau_s / span_s).astype(np.int64) if span_s > 0.0 else pairs.sample
        new = np.ones(pairs.window.shape[0], dtype=bool)
        new[1:] = (np.diff(pairs.window) != 0) | (np.diff(part) != 0)
        first = np.flatnonzero(new).astype(np.int64)
        count = np.diff(np.append(first, pairs.window.shape[0])).astype(np.int64)
        return cls(
            window=pairs.window[first], tau_s=np.empty(0), first=first, count=count
        ).with_tau(pairs.tau_s)

    def with_tau(self, tau_s: FloatArray) -> _Rows:
        """These rows with their mean times from the pairs' ``tau_s``."""
        return replace(self, tau_s=self.mean(tau_s))

    def mean(self, per_pair: FloatArray) -> FloatArray:
        """The mean over each row's pairs of a per-pair array (n_pairs, ...)."""
        total = np.add.reduceat(per_pair, self.first, axis=0)
        result: FloatArray = total / self.count.reshape((-1,) + (1,) * (per_pair.ndim - 1))
        return result


def fit_dvl_mounting(
    imu: ImuSamples,
    dvl: DvlSamples,
    *,
    R_b_imu: FloatArray,
    t_b_imu: FloatArray,
    t_b_dvl: FloatArray,
    noise: NoiseModel = UNKNOWN_SENSORS,
    configured: FloatArray | None = None,
    depth: DepthInput | None = None,
    window_s: float = WINDOW_S,
    quick: bool = False,
) -> MountingFit | None:
    """Fit ``R_b_dvl`` from validated IMU and DVL streams (None without enough DVL windows).

    ``noise``: the IMU's and DVL's errors (:meth:`NoiseModel.of` the configured sensors).
    ``configured``: the configured ``R_b_dvl``; when the fit is more than max(1 deg,
    3 sigma) from it, the biases are fitted again with the rotation held there, for
    :attr:`MountingFit.configured_excess`; so for each rotation by multiples of 90 deg
    that :func:`proposed_rotation` considers (:func:`right_angle_candidates`) further from
    the fit than its snap tolerance (:func:`snap_tolerance_deg`) but within
    :data:`FAIL_DEG`: :attr:`MountingFit.right_angles` (at most two refits, and none when
    no right angle is near). ``depth``: the pressure sensor, whose
    depth rate adds an equation per row (:func:`_depth_rates`).
    ``quick``: :data:`DIAGNOSIS_ITERATIONS` Gauss-Newton iterations, the IMU integrated once
    and the bias updates applied to first order (:func:`rebiased`), at a third of the cost:
    a rotation within a few tenths of a degree of the full fit, its sigmas the same, enough
    to tell a wrong mounting (the verdict's diagnosis)."""
    use = dvl.valid & np.all(np.isfinite(dvl.v_dvl), axis=1)
    use &= (dvl.t_ns >= imu.t_ns[0]) & (dvl.t_ns <= imu.t_ns[-1]) if len(imu) else use
    if len(imu) < 10 or np.count_nonzero(use) < 20:
        return None
    use[use] = _screened(dvl.v_dvl[use], noise.densities.dvl_sigma)
    d_t = dvl.t_ns[use]
    omega_raw, f_raw = step_means(imu.t_ns, imu.omega_imu @ R_b_imu.T, imu.f_imu @ R_b_imu.T)
    starts, pairs = _windows(imu.t_ns, d_t, window_s)
    if pairs.window.shape[0] < 20:
        return None
    rows = _Rows.of(pairs, ROW_SPAN_S)
    unbiased = _preintegrate(imu.t_ns, omega_raw, f_raw, starts=starts, pairs=pairs)
    # gravity's direction in each window's start frame: its integrated specific force
    last = np.flatnonzero(np.diff(pairs.window, append=-1) != 0)
    down = np.zeros((starts.shape[0], 3))
    down[pairs.window[last]] = -unbiased.F[last]
    pair_t_ns = d_t[pairs.sample]
    problem = _Problem(
        t_ns=imu.t_ns,
        omega=omega_raw,
        f=f_raw,
        starts=starts,
        pairs=pairs,
        rows=rows,
        chain=_BiasChain.of(rows, imu.t_ns[starts], noise),
        arm=np.asarray(t_b_imu, dtype=np.float64) - np.asarray(t_b_dvl, dtype=np.float64),
        v=dvl.v_dvl[use][pairs.sample],
        unbiased=unbiased,
        down=down,
        noise=noise,
        quick=quick,
        window_s=window_s,
        depth=None
        if depth is None or len(depth.samples) < 3
        else _depth_rates(depth, rows, pair_t_ns, noise.densities.dvl_sigma, t_b_dvl),
    )
    keep = np.ones(rows.window.shape[0], dtype=bool)
    zero = np.zeros((starts.shape[0], 6))  # per window: gyro (rad/s), accelerometer (m/s^2)
    solved = _iterate(problem, _initial_rotation(problem, keep), keep, zero, hold=False)
    fit = solved.fit(problem)

    # the windows overlap by half: each DVL sample enters about two, and a squared residual
    # summed over them counts its information that many times
    overlap = pairs.sample.shape[0] / np.unique(pairs.sample).shape[0]

    def excess(R_held: FloatArray) -> float:
        held = _iterate(problem, R_held, solved.keep, solved.bias, hold=True)
        return float((held.chi2 - solved.chi2) / solved.scale / overlap)

    if configured is not None and rotation_error_deg(configured, fit.R_b_dvl) > _held_check_deg(
        fit
    ):
        fit = replace(fit, configured_excess=excess(configured))
    snap = snap_tolerance_deg(fit)
    right_angles = tuple(
        HeldRotation(
            candidate,
            fit.configured_excess
            if configured is not None
            and fit.configured_excess is not None
            and np.allclose(candidate, configured)
            else excess(candidate),
        )
        for candidate in right_angle_candidates(fit.R_b_dvl, configured)
        if snap < rotation_error_deg(candidate, fit.R_b_dvl) <= FAIL_DEG
    )
    return replace(fit, right_angles=right_angles)


def _held_check_deg(fit: MountingFit) -> float:
    """The angle (deg) from the configured rotation beyond which it is checked against the
    data: max(1 deg, 3 sigma), where the sigmas alone would call it wrong."""
    finite = fit.sigma_deg[np.isfinite(fit.sigma_deg)]
    return max(1.0, 3.0 * float(np.max(finite)) if finite.size else 0.0)


#: A configured rotation whose weighted squared residual exceeds the fit's by more than this
#: (in units of the fit's residual variance, divided by the number of windows a DVL sample
#: enters on average: the windows overlap by half, and each sample's residual is summed
#: once per window) is refuted by the data: the 99.7 % point of a chi-square with 3
#: degrees of freedom (the likelihood-ratio test of the 3 angles).
REFUTED_CHI2 = 14.2


@dataclass(frozen=True)
class _Problem:
    """What every iteration of a fit shares (see :func:`fit_dvl_mounting`): the IMU's
    stamps and step means (body axes), the windows, pairs and rows, the bias unknowns, the
    lever arm ``t_b_imu - t_b_dvl``, the DVL velocity at each pair, the preintegration at
    zero bias, gravity's direction per window, the noise model and the depth rates per row
    (None: no depth sensor)."""

    t_ns: Int64Array
    omega: FloatArray
    f: FloatArray
    starts: Int64Array
    pairs: _Pairs
    rows: _Rows
    chain: _BiasChain
    arm: FloatArray
    v: FloatArray
    unbiased: _Preintegrated
    down: FloatArray
    noise: NoiseModel
    quick: bool
    window_s: float
    depth: _DepthRates | None

    def preintegrated(self, bias: FloatArray) -> _Preintegrated:
        """The preintegration with each window's ``bias`` (len(starts), 6) removed: again,
        or to first order from the one at zero bias when quick."""
        if not np.any(bias):
            return self.unbiased
        if not self.quick:
            return _preintegrate(
                self.t_ns, self.omega, self.f, starts=self.starts, pairs=self.pairs, bias=bias
            )
        at_pair = bias[self.pairs.window]
        u = self.unbiased
        R, F = rebiased(u.R, u.F, u.A, u.B, u.C, delta_g=at_pair[:, :3], delta_a=at_pair[:, 3:])
        return replace(u, R=R, F=F, omega=u.omega - at_pair[:, :3])

    def whitening(self, keep: NDArray[np.bool_]) -> Whitening:
        """The weights of the kept rows."""
        rows = self.rows
        return Whitening.build(
            rows.window,
            rows.tau_s,
            rows.count,
            keep=keep,
            down=self.down,
            densities=self.noise.densities,
        )


#: A DVL sample is compared with the median of the five around it: this many times the
#: noise, on top of :data:`OUTLIER_SIGMAS`, is the spread of that difference.
SCREEN_SPREAD = 1.2


def _screened(v: FloatArray, sigma: float) -> NDArray[np.bool_]:
    """The DVL samples (n, 3) not outliers against their neighbours: on every axis within
    :data:`OUTLIER_SIGMAS` x :data:`SCREEN_SPREAD` x the noise (the configured ``sigma`` m/s,
    or the samples' robust spread if larger) of the median of the five around them (a trend
    over five samples moves the median with it). An outlier averaged into an equation
    would pass the equations' own test on a vehicle whose IMU errors dominate, and bias the
    depth-rate equations."""
    n = v.shape[0]
    if n < 5:
        return np.ones(n, dtype=bool)
    padded = np.pad(v, ((2, 2), (0, 0)), mode="edge")
    median = np.median(np.stack([padded[k : k + n] for k in range(5)]), axis=0)
    deviation = np.abs(v - median)
    spread = np.maximum(sigma, 1.4826 * np.median(deviation, axis=0) / SCREEN_SPREAD)
    result: NDArray[np.bool_] = np.all(deviation <= OUTLIER_SIGMAS * SCREEN_SPREAD * spread, axis=1)
    return result


def _initial_rotation(problem: _Problem, keep: NDArray[np.bool_]) -> FloatArray:
    """A free 3x3 ``X`` and the biases by linear least squares (the gyro bias through the
    integrated specific force alone), then the rotation nearest the free fit along the
    velocities flown (Kabsch on ``X v``, ``v``): a column of ``X`` along which the DVL never
    moved is not trusted."""
    pre, rows, v = problem.unbiased, problem.rows, problem.v
    lever = np.cross(pre.omega, problem.arm)
    J_arm = pre.R @ _skew(np.broadcast_to(problem.arm, lever.shape))
    J_M = np.einsum("nia,nb->niab", pre.R, v).reshape(-1, 3, 9)
    e0 = np.einsum("nij,nj->ni", pre.R, lever) - pre.F
    local = np.concatenate([J_arm - pre.B, -pre.C], axis=2)
    system = _System(rows, problem.chain, problem.whitening(keep), keep)
    zero = np.zeros((problem.starts.shape[0], 6))
    x = _solve(system, rows.mean(J_M), rows.mean(local), -rows.mean(e0), bias=zero).shared
    U, _, Vt = np.linalg.svd(x.reshape(3, 3) @ (v.T @ v))
    return np.asarray(U @ np.diag([1.0, 1.0, float(np.linalg.det(U @ Vt))]) @ Vt)


@dataclass(frozen=True)
class DepthInput:
    """The pressure sensor for the fit's depth-rate equations: its depth samples (m,
    positive down), its lever arm ``t_b`` (m, body) and its depth noise sigma (m)."""

    samples: DepthSamples
    t_b: FloatArray
    sigma_m: float


@dataclass(frozen=True)
class _DepthRates:
    """Per row: the depth rate over the row's span (m/s, positive down), the weight of its
    equation (1/sigma, s/m; zero where the span holds fewer than 3 depth samples), and the
    lever arm ``t_b_depth - t_b_dvl`` (m)."""

    rate: FloatArray
    weight: FloatArray
    arm: FloatArray


def _depth_rates(
    depth: DepthInput, rows: _Rows, pair_t_ns: Int64Array, dvl_sigma: float, t_b_dvl: FloatArray
) -> _DepthRates:
    """The depth rate over each row's span (its first to its last DVL sample, widened by
    half the DVL's period on each side): the least-squares slope of the depth samples
    there, ``(n S_tz - S_t S_z) / (n S_tt - S_t^2)``, of variance ``n sigma_z^2 / (n S_tt -
    S_t^2)``; the row's sigma adds the DVL's over its samples, ``sigma_dvl^2 / count``."""
    t_ns, z = depth.samples.t_ns, depth.samples.depth
    last = pair_t_ns[rows.first + rows.count - 1]
    half = np.median(np.diff(pair_t_ns)) / 2.0 if pair_t_ns.shape[0] > 1 else 0.0
    lo = np.searchsorted(t_ns, pair_t_ns[rows.first] - half, side="left")
    hi = np.searchsorted(t_ns, last + half, side="right")
    t = (t_ns - t_ns[0]) * 1e-9

    def window_sum(values: FloatArray) -> FloatArray:
        total = np.concatenate([[0.0], np.cumsum(values)])
        result: FloatArray = total[hi] - total[lo]
        return result

    n = (hi - lo).astype(np.float64)
    S_t, S_tt, S_z, S_tz = window_sum(t), window_sum(t * t), window_sum(z), window_sum(t * z)
    spread = n * S_tt - S_t**2
    usable = (n >= 3) & (spread > 0.0)
    safe = np.where(usable, spread, 1.0)
    rate = np.where(usable, (n * S_tz - S_t * S_z) / safe, 0.0)
    variance = n * depth.sigma_m**2 / safe + dvl_sigma**2 / rows.count
    weight = np.where(usable, 1.0 / np.sqrt(np.maximum(variance, SIGMA_FLOOR_M_S**2)), 0.0)
    return _DepthRates(
        rate=rate, weight=weight, arm=np.asarray(depth.t_b, dtype=np.float64) - t_b_dvl
    )


@dataclass(frozen=True)
class _DepthEquations:
    """The depth-rate equations of an iteration, weighed: columns ``J`` (m, 1, s + 6) of the
    shared unknowns and the row's window's biases, right-hand sides ``r`` (m, 1) and each
    one's window ``slot``."""

    J: FloatArray
    r: FloatArray
    slot: Int64Array


def _depth_equations(
    problem: _Problem,
    pre: _Preintegrated,
    M: FloatArray,
    *,
    shared: FloatArray,
    line: FloatArray,
    keep: NDArray[np.bool_],
) -> _DepthEquations | None:
    """The depth rate against the vertical velocity of the pressure sensor in each row:

        g^T mean_j R_0j (R_b_dvl v_dvl,j + omega_j x (t_b_depth - t_b_dvl)) = z_dot

    with ``g`` gravity's direction in the window's start frame, from the slope of the
    window's equations (``line``: their left-hand sides ``R_0j u_j - F_0j = v0 + g0 tau``,
    per row). Unlike the windows' equations it sees a constant vertical velocity, so a
    pitch of the DVL at steady speed (forward speed read as heave) and its roll in a crab
    (sway read as heave). ``shared`` (rows, 3, s): the rows' rotation columns."""
    rates, rows = problem.depth, problem.rows
    if rates is None:
        return None
    use = keep & (rates.weight > 0.0)
    down = _window_slopes(rows, line, keep)[rows.window]
    norm = np.linalg.norm(down, axis=1)
    use &= norm > 0.0
    g = down[use] / norm[use, None]
    u = np.einsum("ij,nj->ni", M, problem.v) + np.cross(pre.omega, rates.arm)
    velocity = rows.mean(np.einsum("nij,nj->ni", pre.R, u))[use]
    J_g = rows.mean(-pre.R @ _skew(u) @ pre.A + pre.R @ _skew(np.broadcast_to(rates.arm, u.shape)))[
        use
    ]
    weight = rates.weight[use]
    columns = np.concatenate(
        [
            np.einsum("ni,nip->np", g, shared[use]),
            np.einsum("ni,nip->np", g, J_g),
            np.zeros((g.shape[0], 3)),
        ],
        axis=1,
    )
    residual = np.einsum("ni,ni->n", g, velocity) - rates.rate[use]
    return _DepthEquations(
        J=(columns * weight[:, None])[:, None, :],
        r=(-residual * weight)[:, None],
        slot=problem.chain.slot[use],
    )


def _window_slopes(rows: _Rows, y: FloatArray, keep: NDArray[np.bool_]) -> FloatArray:
    """Per window (by window index): the least-squares slope over ``tau`` of the kept rows'
    ``y`` (n, 3)."""
    window, tau, values = rows.window[keep], rows.tau_s[keep], y[keep]
    n = int(rows.window.max()) + 1
    count = np.bincount(window, minlength=n)
    mean = np.bincount(window, weights=tau, minlength=n) / np.maximum(count, 1)
    dt = tau - mean[window]
    s_tt = np.bincount(window, weights=dt * dt, minlength=n)
    s_ty = np.zeros((n, 3))
    np.add.at(s_ty, window, dt[:, None] * values)
    result: FloatArray = s_ty / np.where(s_tt > 0.0, s_tt, 1.0)[:, None]
    return result


@dataclass(frozen=True)
class _Solved:
    """The end of the Gauss-Newton iterations: the rotation, the biases per window, the
    rows kept, their weights and the last step (its residuals); ``chi2`` the weighted
    squared residual and ``scale`` its variance per degree of freedom."""

    M: FloatArray
    bias: FloatArray
    keep: NDArray[np.bool_]
    whitening: Whitening
    normal: _Normal
    chi2: float
    scale: float

    def fit(self, problem: _Problem) -> MountingFit:
        """The :class:`MountingFit` with its sigmas."""
        M, keep, chain, rows = self.M, self.keep, problem.chain, problem.rows
        sigma = np.max(
            [
                np.rad2deg(np.sqrt(np.maximum(np.diag(M @ cov @ M.T), 0.0)))
                for cov in _covariances(chain, self.normal, keep)
            ],
            axis=0,
        )
        sigma[~(sigma <= UNDETERMINED_DEG)] = np.inf
        residual = self.normal.residual
        used = chain.windows
        return MountingFit(
            R_b_dvl=M,
            sigma_deg=sigma,
            residual_m_s=float(np.sqrt(np.mean(np.sum(residual[keep] ** 2, axis=1)))),
            expected_m_s=self.whitening.expected_m_s,
            windows=int(np.unique(rows.window[keep]).shape[0]),
            samples=int(np.sum(rows.count[keep])),
            gyro_bias=self.bias[used, :3].mean(axis=0),
            accel_bias=self.bias[used, 3:].mean(axis=0),
        )


def _iterate(
    problem: _Problem, M: FloatArray, keep: NDArray[np.bool_], bias: FloatArray, *, hold: bool
) -> _Solved:
    """Gauss-Newton from rotation ``M`` and per-window ``bias``: rows beyond
    :data:`OUTLIER_SIGMAS` robust sigmas left out as it goes; ``hold``: the rotation held
    at ``M`` and the rows kept as given (the biases alone fitted)."""
    rows, v, arm = problem.rows, problem.v, problem.arm
    whitening = problem.whitening(keep)
    iterations = DIAGNOSIS_ITERATIONS if problem.quick else ITERATIONS
    for iteration in range(1, iterations + 1):
        pre = problem.preintegrated(bias)
        lever = np.cross(pre.omega, arm)
        J_arm = pre.R @ _skew(np.broadcast_to(arm, lever.shape))
        u = np.einsum("ij,nj->ni", M, v) + lever
        e0 = np.einsum("nij,nj->ni", pre.R, u) - pre.F
        J_theta = -pre.R @ M @ _skew(v)
        J_g = -pre.R @ _skew(u) @ pre.A + J_arm - pre.B
        local = np.concatenate([J_g, -pre.C], axis=2)
        shared = rows.mean(J_theta) * (0.0 if hold else 1.0)
        rhs = -rows.mean(e0)
        normal = _solve(
            _System(rows, problem.chain, whitening, keep),
            shared,
            rows.mean(local),
            rhs,
            bias=bias,
            depth=_depth_equations(problem, pre, M, shared=shared, line=-rhs, keep=keep),
        )
        residual = normal.residual
        robust = 1.4826 * float(np.median(np.linalg.norm(residual[keep], axis=1)))
        threshold = OUTLIER_SIGMAS * max(robust, ROBUST_SIGMA_FLOOR)
        inliers = keep if hold else keep & (np.linalg.norm(residual, axis=1) <= threshold)
        settled = bool(np.array_equal(inliers, keep))
        if (settled and _negligible(normal, problem.window_s)) or iteration == iterations:
            break
        keep = inliers  # a row once out stays out: the set can only shrink, so it settles
        M = M @ so3_exp(normal.shared)
        bias = bias + normal.local_per_window
        if not settled:
            whitening = problem.whitening(keep)
    chi2 = float(np.sum(normal.white[keep] ** 2) + np.sum(normal.white_depth**2))
    equations = 3 * int(np.count_nonzero(keep)) + normal.white_depth.shape[0]
    dof = max(1, equations - 12 * problem.chain.windows.shape[0] - 3)
    return _Solved(
        M=M, bias=bias, keep=keep, whitening=whitening, normal=normal, chi2=chi2, scale=chi2 / dof
    )


def _negligible(normal: _Normal, window_s: float) -> bool:
    """Whether a Gauss-Newton update moves the rotation, and over a window the integrated
    rotation and velocity (the bias updates of every window), by less than the convergence
    bounds."""
    step = normal.local
    gyro = float(np.max(np.abs(step[:, :3]))) if step.size else 0.0
    accel = float(np.max(np.abs(step[:, 3:]))) if step.size else 0.0
    rotation = max(float(np.max(np.abs(normal.shared))), gyro * window_s)
    return rotation < CONVERGED_RAD and accel * window_s < CONVERGED_M_S


@dataclass(frozen=True)
class _BiasChain:
    """The per-window biases as unknowns: the windows holding DVL samples (``windows``,
    indices into the window starts; ``slot`` of each row among them) and their priors as
    weights (inverse sigmas, against the whitened equations' unit variance): ``first``
    (6,) on the first window's biases (the turn-on sigmas), ``step`` (K - 1, 6) on the
    change between consecutive windows (the random walk over the time between their
    starts)."""

    windows: Int64Array
    slot: Int64Array
    first: FloatArray
    step: FloatArray

    @classmethod
    def of(cls, rows: _Rows, start_t_ns: Int64Array, biases: NoiseModel) -> _BiasChain:
        windows = np.unique(rows.window)
        turn_on = np.array([biases.gyro_sigma] * 3 + [biases.accel_sigma] * 3)
        walk = np.array([biases.densities.gyro_walk] * 3 + [biases.densities.accel_walk] * 3)
        dt = np.diff(start_t_ns[windows]) * 1e-9
        step_sigma = np.maximum(walk * np.sqrt(dt)[:, None], BIAS_STEADY * turn_on)
        return cls(
            windows=windows,
            slot=np.searchsorted(windows, rows.window).astype(np.int64),
            first=1.0 / turn_on,
            step=1.0 / step_sigma,
        )


@dataclass(frozen=True)
class _Normal:
    """A solved Gauss-Newton step: ``shared`` (the unknowns of all windows), ``local`` (K, 6)
    (each window's bias update), the (n, 3) residuals of the linearised problem (m/s, after
    the unweighted removal of ``v0 + g0 tau``; and whitened: ``white``; those of the
    depth-rate equations, weighed: ``white_depth``), and the
    blocks of its normal equations: ``blocks`` (K, s + 6, s + 6) and ``gradient`` (K, s + 6)
    of each window's data rows (at the residuals: the jackknife's), ``prior_diag`` (K, 6)
    and ``prior_off`` (K - 1, 6) of the bias priors (diagonal per axis)."""

    shared: FloatArray
    local: FloatArray
    residual: FloatArray
    white: FloatArray
    white_depth: FloatArray
    blocks: FloatArray
    gradient: FloatArray
    prior_diag: FloatArray
    prior_off: FloatArray
    schur: FloatArray
    windows: Int64Array
    n_windows: int

    @property
    def local_per_window(self) -> FloatArray:
        """The bias updates (len(starts), 6), zero for windows without DVL samples."""
        out = np.zeros((self.n_windows, 6))
        out[self.windows] = self.local
        return out


@dataclass(frozen=True)
class _System:
    """What the equations of an iteration share: the rows, the bias unknowns, the weights
    and the rows kept."""

    rows: _Rows
    chain: _BiasChain
    whitening: Whitening
    keep: NDArray[np.bool_]


def _solve(
    system: _System,
    shared: FloatArray,
    local: FloatArray,
    rhs: FloatArray,
    *,
    bias: FloatArray,
    depth: _DepthEquations | None = None,
) -> _Normal:
    """Generalised least squares of ``shared x + local b_w = rhs`` (each window whitened,
    its ``v0 + g0 tau`` removed), with the bias priors of the chain at the current
    per-window ``bias`` (len(starts), 6).

    ``shared`` (n, 3, s): columns of the unknowns common to all windows; ``local`` (n, 3, 6):
    of the row's window's gyro and accelerometer bias. The normal equations are an arrow:
    block-tridiagonal in the biases (the random walk ties neighbours), dense in the shared
    unknowns; the biases are eliminated by a banded Cholesky factorisation (the Schur
    complement), the shared unknowns solved in the least-squares sense (minimum norm along
    a direction the data do not determine). ``depth``: the depth-rate equations, weighed,
    joined to the windows' ones.
    """
    chain, keep = system.chain, system.keep
    s, K = shared.shape[2], chain.windows.shape[0]
    both = system.whitening.apply(np.concatenate([shared, local, rhs[..., None]], axis=2))
    J, r = both[..., :-1], both[..., -1]
    blocks, gradient = _window_sums(chain.slot, K, J, r)
    if depth is not None:
        depth_blocks, depth_gradient = _window_sums(depth.slot, K, depth.J, depth.r)
        blocks, gradient = blocks + depth_blocks, gradient + depth_gradient
    value = bias[chain.windows]
    first2, step2 = chain.first**2, chain.step**2
    prior_diag = np.zeros_like(value)
    prior_diag[0] += first2
    prior_diag[1:] += step2
    prior_diag[:-1] += step2
    # the priors' gradient at the current biases: -W0 b_0 and the walk's -W (b_c - b_c+1)
    change = np.diff(value, axis=0) * step2
    prior_gradient = np.zeros_like(value)
    prior_gradient[0] -= first2 * value[0]
    prior_gradient[:-1] += change
    prior_gradient[1:] -= change
    x, b, schur = _arrow_solve(
        blocks,
        gradient,
        prior_diag=prior_diag,
        prior_off=-step2,
        prior_gradient=prior_gradient,
        s=s,
    )
    white = r - np.einsum("nip,p->ni", J[..., :s], x)
    white -= np.einsum("nip,np->ni", J[..., s:], b[chain.slot])
    _, data_gradient = _window_sums(chain.slot, K, J, white)
    white_depth = np.zeros((0, 1))
    if depth is not None:
        white_depth = depth.r - np.einsum("nip,p->ni", depth.J[..., :s], x)
        white_depth -= np.einsum("nip,np->ni", depth.J[..., s:], b[depth.slot])
        data_gradient += _window_sums(depth.slot, K, depth.J, white_depth)[1]
    left = rhs - np.einsum("nip,p->ni", shared, x) - np.einsum("nip,np->ni", local, b[chain.slot])
    return _Normal(
        shared=x,
        local=b,
        residual=_project(system.rows, left[..., None], keep)[..., 0],
        white=white,
        white_depth=white_depth,
        blocks=blocks,
        gradient=data_gradient,
        prior_diag=prior_diag,
        prior_off=-step2,
        schur=schur,
        windows=chain.windows,
        n_windows=bias.shape[0],
    )


def _window_sums(
    slot: Int64Array, K: int, J: FloatArray, r: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Per window: ``J^T J`` (K, p, p) and ``J^T r`` (K, p) of its (n, c, p) rows (``slot``:
    the window of each row, among ``K``)."""
    p = J.shape[2]
    outer, inner = np.zeros((K, p, p)), np.zeros((K, p))
    np.add.at(outer, slot, np.einsum("nia,nib->nab", J, J))
    np.add.at(inner, slot, np.einsum("nia,ni->na", J, r))
    return outer, inner


def _arrow_solve(
    blocks: FloatArray,
    gradient: FloatArray,
    *,
    prior_diag: FloatArray,
    prior_off: FloatArray,
    prior_gradient: FloatArray,
    s: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(x, b)`` of the arrow-shaped normal equations: per window ``blocks`` (K, s+6, s+6)
    and ``gradient`` (K, s+6) of the data, the priors' diagonal ``prior_diag`` (K, 6), their
    coupling of window c and c+1 ``prior_off`` (K-1, 6) and gradient ``prior_gradient``
    (K, 6). ``x``: the ``s`` shared unknowns; ``b`` (K, 6) the per-window ones; the Schur
    complement (s, s): the shared unknowns' normal matrix with the biases eliminated."""
    K = blocks.shape[0]
    N_bb = blocks[:, s:, s:].copy()
    N_bb[:, np.arange(6), np.arange(6)] += prior_diag
    # lower banded storage, bandwidth 11: diagonal blocks and the walk's coupling
    band = np.zeros((12, 6 * K))
    for i in range(6):
        for j in range(i + 1):
            band[i - j, 6 * np.arange(K) + j] = N_bb[:, i, j]
    band[6, 6 * np.arange(K - 1) + np.arange(6)[:, None]] = prior_off.T
    factor = linalg.cholesky_banded(band, lower=True)
    N_bs = blocks[:, s:, :s].reshape(6 * K, s)
    g_b = (gradient[:, s:] + prior_gradient).reshape(6 * K)
    X = linalg.cho_solve_banded((factor, True), np.column_stack([N_bs, g_b]))
    N_ss = blocks[:, :s, :s].sum(axis=0)
    g_s = gradient[:, :s].sum(axis=0)
    schur = N_ss - N_bs.T @ X[:, :s]
    x = np.linalg.lstsq(schur, g_s - N_bs.T @ X[:, s], rcond=None)[0]
    b = X[:, s] - X[:, :s] @ x
    return x, b.reshape(K, 6), schur


def _covariances(
    chain: _BiasChain, normal: _Normal, keep: NDArray[np.bool_]
) -> tuple[FloatArray, FloatArray]:
    """3x3 covariances of ``dtheta`` (DVL axes): formal and block jackknife."""
    white = normal.white
    n_kept = int(np.count_nonzero(keep))
    dof = max(1, 3 * n_kept - 12 * chain.windows.shape[0] - 3)
    formal = float(np.sum(white[keep] ** 2)) / dof * np.linalg.pinv(normal.schur, rcond=1e-15)
    used = np.unique(chain.slot[keep])
    groups = np.array_split(used, min(JACKKNIFE_GROUPS, used.shape[0]))
    if len(groups) < 3:
        return formal, formal
    # each group left out in turn: at the solution the gradient of all the rows is zero, so
    # without the group's data rows it is minus theirs; the priors stay
    estimates = []
    for group in groups:
        blocks, gradient = normal.blocks.copy(), np.zeros_like(normal.gradient)
        blocks[group], gradient[group] = 0.0, -normal.gradient[group]
        zero = np.zeros_like(normal.prior_diag)
        x = _arrow_solve(
            blocks,
            gradient,
            prior_diag=normal.prior_diag,
            prior_off=normal.prior_off,
            prior_gradient=zero,
            s=3,
        )[0]
        estimates.append(x)
    deltas = np.array(estimates)
    g = len(groups)
    centred = deltas - deltas.mean(axis=0)
    jackknife = (g - 1) / g * centred.T @ centred
    return formal, jackknife


def rotation_error_deg(R_a: FloatArray, R_b: FloatArray) -> float:
    """Angle of ``R_a^T R_b``, deg."""
    return float(np.rad2deg(np.linalg.norm(so3_log(R_a.T @ R_b))))


def nearest_right_angles(R: FloatArray) -> FloatArray:
    """The rotation of multiples of 90 deg (a signed permutation, det +1) nearest ``R``."""
    best: FloatArray = np.eye(3)
    best_angle = np.inf
    for roll in range(4):
        for pitch in range(4):
            for yaw in range(4):
                P = np.round(rpy_to_R(*np.deg2rad([90.0 * roll, 90.0 * pitch, 90.0 * yaw])))
                angle = rotation_error_deg(P, R)
                if angle < best_angle:
                    best, best_angle = P, angle
    return best


#: A fit within this angle (deg), or 3 of its sigmas (up to :data:`FAIL_DEG`), of a
#: rotation by multiples of 90 deg is proposed as that.
SNAP_DEG = 3.0
#: Further than this (deg) from the configured mounting is a failing finding.
FAIL_DEG = 10.0


def snap_tolerance_deg(fit: MountingFit) -> float:
    """The angle (deg) within which the fit is snapped to a rotation by multiples of 90 deg
    without asking the data: max(:data:`SNAP_DEG`, 3 sigma), at most :data:`FAIL_DEG`."""
    finite = fit.sigma_deg[np.isfinite(fit.sigma_deg)]
    return min(FAIL_DEG, max(SNAP_DEG, 3.0 * float(np.max(finite)) if finite.size else 0.0))


def right_angle_candidates(R_fit: FloatArray, R_configured: FloatArray | None) -> list[FloatArray]:
    """The rotations by multiples of 90 deg a fit ``R_fit`` may be snapped to, in order: the
    configured one turned by the right angles nearest the fit's turn from it (``R_c
    nearest(R_c^T R_fit)``: a DVL turned by right angles from where the configuration
    says), then the right angles nearest the fit itself (once, when they differ; only
    these without a configured rotation)."""
    candidates = (
        []
        if R_configured is None
        else [R_configured @ nearest_right_angles(R_configured.T @ R_fit)]
    )
    absolute = nearest_right_angles(R_fit)
    if not any(np.allclose(absolute, c) for c in candidates):
        candidates.append(absolute)
    return candidates


def proposed_rotation(fit: MountingFit, R_configured: FloatArray) -> FloatArray:
    """The rotation to configure: the fit snapped to multiples of 90 deg where it is near
    one, or where the data cannot refute one.

    The candidates of :func:`right_angle_candidates`, in order: the first within the snap
    tolerance of the fit (:func:`snap_tolerance_deg`) is proposed; else the first that
    the likelihood-ratio test does not refute (its :attr:`MountingFit.right_angles`
    excess, the biases fitted again with it held, within :data:`REFUTED_CHI2`: a fit a few
    sigmas from a right angle along a direction its curvature overstates); else the fitted
    rotation.
    """
    tolerance = snap_tolerance_deg(fit)
    candidates = right_angle_candidates(fit.R_b_dvl, R_configured)
    for candidate in candidates:
        if rotation_error_deg(candidate, fit.R_b_dvl) <= tolerance:
            return candidate
    for candidate in candidates:
        for held in fit.right_angles:
            if np.allclose(held.R_b_dvl, candidate) and held.excess <= REFUTED_CHI2:
                return candidate
    return fit.R_b_dvl


def rpy_deg_of(R: FloatArray) -> FloatArray:
    """Roll, pitch, yaw (deg) with ``rpy_to_R(*rad(rpy)) = R``, also at pitch +-90 deg.

    At the gimbal lock only ``yaw -+ roll`` is defined: roll is set to 0 and
    ``yaw = atan2(-R[0, 1], R[1, 1])``.
    """
    if abs(R[2, 0]) < 1.0 - 1e-9:
        return np.asarray(np.rad2deg(R_to_rpy(R)), dtype=np.float64)
    pitch = -np.pi / 2.0 * np.sign(R[2, 0])
    yaw = float(np.arctan2(-R[0, 1], R[1, 1]))
    return np.asarray(np.rad2deg([0.0, pitch, yaw]), dtype=np.float64)


def _angles(rpy_deg: FloatArray) -> str:
    return "[" + ", ".join(f"{a + 0.0:.1f}" for a in np.round(rpy_deg, 1)) + "]"


#: A fit whose velocity residual exceeds this many times the one the configured IMU and
#: DVL noise explain does not explain the data: its angles check nothing.
MOUNTING_RESIDUAL_RATIO = 2.0


def explains_data(fit: MountingFit) -> bool:
    """Whether the fit's velocity residual (m/s) is within :data:`MOUNTING_RESIDUAL_RATIO`
    times the one its noise model explains (``expected_m_s``)."""
    return fit.residual_m_s <= MOUNTING_RESIDUAL_RATIO * fit.expected_m_s


def configured_fits(fit: MountingFit) -> bool:
    """Whether the configured rotation explains the data as well as the fitted one, within
    the likelihood-ratio test (:data:`REFUTED_CHI2`): on a short or gentle recording the
    fit can wander far along a weak direction that its sigmas, from the curvature at the
    fit, do not show."""
    return fit.configured_excess is not None and fit.configured_excess <= REFUTED_CHI2


def report_mounting(
    fit: MountingFit | None,
    configured: Mounting,
    findings: Findings,
    *,
    topic: str,
) -> None:
    """The fitted DVL rotation against ``configured``, with the ``[sensors.dvl]`` fix.

    Within ``max(1 deg, 3 sigma)`` of the configuration: agrees (keep). Further
    than :data:`FAIL_DEG` (an axis swap, a sign flip, a wrong yaw): fail.
    In between: a misalignment (keep) with the fitted angles to set. A fit that does not
    explain the data (:func:`explains_data`) checks nothing: keep, no fix, and the
    message says so.
    """
    if fit is None:
        message, decision, fix, count = (
            f"topic {topic}: too few DVL reports over IMU data to fit the DVL mounting",
            Decision.KEEP,
            None,
            0,
        )
    else:
        message, decision, fix = _judged(fit, configured, topic)
        count = fit.samples
    findings.add(
        Check.DVL_MOUNTING,
        decision,
        message,
        role=Role.DVL.value,
        topic=topic,
        count=count,
        fix=fix,
    )


def _judged(
    fit: MountingFit, configured: Mounting, topic: str
) -> tuple[str, Decision, ConfigFix | None]:
    """The finding's message, decision and fix (the proposed ``rpy_deg``, 0.1 deg) for
    ``fit`` against ``configured``."""
    sigma = ", ".join(f"{s:.2g}" if np.isfinite(s) else "not determined" for s in fit.sigma_deg)
    apart = rotation_error_deg(configured.R_b_s, fit.R_b_dvl)
    what = (
        f"topic {topic}: the DVL's rotation fitted from IMU and DVL (rpy "
        f"{_angles(fit.rpy_deg)} deg, 1-sigma about body x, y, z: {sigma} deg"
        f"{_weakest_axis(fit.sigma_deg)}; "
        f"{fit.windows} windows, residual {fit.residual_m_s * 1e3:.1f} mm/s) is "
        f"{apart:.1f} deg from the configured mounting (rpy "
        f"{_angles(rpy_deg_of(configured.R_b_s))})"
    )
    if not explains_data(fit):
        return (
            f"{what}; the fit leaves {fit.residual_m_s * 1e3:.0f} mm/s where the configured "
            f"IMU and DVL noise explain {fit.expected_m_s * 1e3:.0f} mm/s and does not explain "
            "the data, so it cannot check the mounting (look for a wrong lever arm, a time "
            "offset between the IMU and the DVL, or IMU or DVL noise above the configured)",
            Decision.KEEP,
            None,
        )
    finite = fit.sigma_deg[np.isfinite(fit.sigma_deg)]
    tolerance = max(1.0, 3.0 * float(np.max(finite)) if finite.size else 1.0)
    determined = finite.size == 3
    if apart <= tolerance or (not determined and apart <= FAIL_DEG):
        return f"{what}: agrees", Decision.KEEP, None
    if configured_fits(fit):
        return (
            f"{what}: agrees (the configured rotation explains the data as well, within the "
            "3-sigma likelihood-ratio test)",
            Decision.KEEP,
            None,
        )
    rpy = np.round(rpy_deg_of(proposed_rotation(fit, configured.R_b_s)), 1) + 0.0
    return (
        f"{what}: {mounting_fix(fit, configured)}",
        Decision.FAIL if apart > FAIL_DEG else Decision.KEEP,
        ConfigFix("sensors.dvl.mounting", "rpy_deg", rpy.tolist()),
    )


def _weakest_axis(sigma_deg: FloatArray) -> str:
    """The finding's note on the least determined body axis when its 1-sigma exceeds
    :data:`WEAK_AXIS_DEG` (or is not determined): which rotation, and what manoeuvres
    of a few minutes would determine it; empty otherwise."""
    sigmas = np.where(np.isfinite(sigma_deg), sigma_deg, np.inf)
    axis = int(np.argmax(sigmas))
    if sigmas[axis] <= WEAK_AXIS_DEG:
        return ""
    beams = (
        "; or, with beam ranges, passes that cross (reconstruct --map finds the DVL's tilt "
        "from them)"
        if axis == 0
        else ""
    )
    return (
        f" (least determined: {_AXIS_MANOEUVRES[axis]} of a few minutes, in this recording "
        f"or a calibration dive inspected on its own, determine it{beams})"
    )


def mounting_fix(fit: MountingFit, configured: Mounting) -> str:
    """``set mounting = { rpy_deg = [...], t_b = [...] } in [sensors.dvl]``: the proposed
    rotation (:func:`proposed_rotation`) with the configured lever arm."""
    rpy = rpy_deg_of(proposed_rotation(fit, configured.R_b_s))
    t_b = ", ".join(f"{v:g}" for v in configured.t_b_s)
    return f"set mounting = {{ rpy_deg = {_angles(rpy)}, t_b = [{t_b}] }} in [sensors.dvl]"
