"""The DVL's rotation in the body frame, fitted from the recording alone.

Over windows of ``window_s`` seconds the IMU says how the velocity of its
point changed, in the body frame ``b0`` of the window's start; the DVL says
what that velocity was. With ``R_0j`` the gyro-integrated rotation from the
body at DVL instant ``j`` to ``b0``, ``F_0j = sum R_0k f_k dt`` the integrated
specific force (body axes, IMU point) and ``tau_j`` the time since the start:

    R_0j (R_b_dvl v_dvl,j + omega_j x (t_b_imu - t_b_dvl)) = v0 + g0 tau_j + F_0j

``v0`` (the velocity at the start) and ``g0`` (gravity in ``b0``: the
integral of gravity over the window is exactly ``g0 tau`` in the start frame)
are free per window and eliminated (projection on ``[1, tau]``), so neither
an attitude nor gravity's direction is needed; a constant acceleration over a
window is indistinguishable from a tilt and carries no information, speed
changes and turns do. Unknowns shared by all windows: ``R_b_dvl`` (a free
3x3 least-squares solution projected onto SO(3) to start, then Gauss-Newton
on ``R_b_dvl Exp(dtheta)``) and the gyro and accelerometer biases
(first-order, preintegration Jacobians, re-integrated each iteration), with
weak priors on the biases. Samples whose residual exceeds :data:`OUTLIER_SIGMAS` robust
sigmas are left out (DVL outliers).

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

from smoother.bag.findings import Check, ConfigFix, Decision, Findings
from smoother.bag.window_preintegration import preintegrate_windows, rebiased
from smoother.config.model import Mounting
from smoother.roles import Role
from smoother.rotations import R_to_rpy, rpy_to_R, so3_exp, so3_log
from smoother.streams import DvlSamples, ImuSamples

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: Default window length, s.
WINDOW_S = 10.0
#: Span of the moving mean over the DVL velocities, s: their noise, multiplied by the
#: unknown rotation, would otherwise shrink the fit (errors in the regressors).
SMOOTHING_S = 1.0
#: Gauss-Newton iterations at most (each re-integrates the IMU with the new biases); they
#: stop earlier when an update moves the rotation by less than CONVERGED_RAD and the
#: integrated velocity of a window by less than CONVERGED_M_S.
ITERATIONS = 10
#: Iterations of a quick fit (one that only has to tell whether the configured mounting is
#: wrong: the verdict's diagnosis).
DIAGNOSIS_ITERATIONS = 4
CONVERGED_RAD = 1e-4
CONVERGED_M_S = 1e-3
#: Residuals beyond this many robust sigmas are outliers. A sample once left out stays
#: out: re-admitted, samples near the threshold flipped in and out, and the solution with
#: them (by 0.4 deg of pitch on the lake transect), without end.
OUTLIER_SIGMAS = 4.0
#: Groups of consecutive windows of the block jackknife.
JACKKNIFE_GROUPS = 10
#: Velocity residual the priors are weighed against, m/s.
RESIDUAL_SIGMA = 0.01
#: Prior sigmas of the biases (a level, straight track cannot tell a body-z accelerometer
#: bias from gravity): gyro rad/s, accelerometer m/s^2.
GYRO_BIAS_PRIOR = 0.005
ACCEL_BIAS_PRIOR = 0.1
#: A rotation sigma above this (deg) means the manoeuvres do not determine that axis.
UNDETERMINED_DEG = 45.0


@dataclass(frozen=True)
class MountingFit:
    """The fitted DVL rotation and how well the recording determines it.

    ``R_b_dvl``: DVL frame to body; ``sigma_deg``: 1-sigma of the rotation
    about body x, y, z (deg, inf where not determined); ``residual_m_s``: RMS
    of the velocity residuals; ``windows`` and ``samples`` used; ``gyro_bias`` (rad/s) and
    ``accel_bias`` (m/s^2): body axes.
    """

    R_b_dvl: FloatArray
    sigma_deg: FloatArray
    residual_m_s: float
    windows: int
    samples: int
    gyro_bias: FloatArray
    accel_bias: FloatArray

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
            "windows": self.windows,
            "samples": self.samples,
            "gyro_bias_rad_s": self.gyro_bias.tolist(),
            "accel_bias_m_s2": self.accel_bias.tolist(),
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
    t_ns: Int64Array, omega_b: FloatArray, f_b: FloatArray, *, starts: Int64Array, pairs: _Pairs
) -> _Preintegrated:
    """Preintegration over the windows, read out at every pair (Forster et al.)."""
    R, F, A, B, C = preintegrate_windows(
        t_ns,
        omega_b,
        f_b,
        starts=starts,
        pair_window=pairs.window,
        pair_local=pairs.local,
        pair_partial_s=pairs.partial_s,
    )
    return _Preintegrated(
        R=R, F=F, A=A, B=B, C=C, omega=omega_b[starts[pairs.window] + pairs.local]
    )


def _project(pairs: _Pairs, columns: FloatArray, keep: NDArray[np.bool_]) -> FloatArray:
    """Remove each window's ``v0 + g0 tau`` from (n, 3, p) rows (kept rows only; rows not
    kept, and windows with fewer than 4 kept rows, are zero).

    The least-squares fit of ``a + b tau`` per window, in closed form for all windows at
    once: ``y - mean(y) - (tau - mean(tau)) S_ty / S_tt``."""
    out = np.zeros_like(columns)
    rows = np.flatnonzero(keep)
    if rows.size == 0:
        return out
    window = pairs.window[rows]
    count = np.bincount(window)
    used = count[window] >= 4
    rows, window = rows[used], window[used]
    if rows.size == 0:
        return out
    n_windows = int(window.max()) + 1
    count = np.bincount(window, minlength=n_windows).astype(float)
    tau = pairs.tau_s[rows]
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


def _smoothed(t_ns: Int64Array, v: FloatArray, span_s: float) -> FloatArray:
    """Centred moving mean of ``v`` over ``span_s`` seconds (the samples inside it)."""
    if span_s <= 0.0:
        return v
    half = round(span_s * 0.5e9)
    lo = np.searchsorted(t_ns, t_ns - half, side="left")
    hi = np.searchsorted(t_ns, t_ns + half, side="right")
    cum = np.vstack([np.zeros((1, 3)), np.cumsum(v, axis=0)])
    return np.asarray((cum[hi] - cum[lo]) / (hi - lo)[:, None], dtype=np.float64)


def fit_dvl_mounting(
    imu: ImuSamples,
    dvl: DvlSamples,
    *,
    R_b_imu: FloatArray,
    t_b_imu: FloatArray,
    t_b_dvl: FloatArray,
    window_s: float = WINDOW_S,
    quick: bool = False,
) -> MountingFit | None:
    """Fit ``R_b_dvl`` from validated IMU and DVL streams (None without enough DVL windows).

    ``quick``: :data:`DIAGNOSIS_ITERATIONS` Gauss-Newton iterations, the IMU integrated once
    and the bias updates applied to first order (:func:`rebiased`), at a third of the cost:
    a rotation within a few tenths of a degree of the full fit, its sigmas the same, enough
    to tell a wrong mounting (the verdict's diagnosis)."""
    iterations = DIAGNOSIS_ITERATIONS if quick else ITERATIONS
    use = dvl.valid & np.all(np.isfinite(dvl.v_dvl), axis=1)
    use &= (dvl.t_ns >= imu.t_ns[0]) & (dvl.t_ns <= imu.t_ns[-1]) if len(imu) else use
    if len(imu) < 10 or np.count_nonzero(use) < 20:
        return None
    d_t, v = dvl.t_ns[use], _smoothed(dvl.t_ns[use], dvl.v_dvl[use], SMOOTHING_S)
    omega_raw = imu.omega_imu @ R_b_imu.T
    f_raw = imu.f_imu @ R_b_imu.T
    starts, pairs = _windows(imu.t_ns, d_t, window_s)
    if pairs.window.shape[0] < 20:
        return None
    arm = np.asarray(t_b_imu, dtype=np.float64) - np.asarray(t_b_dvl, dtype=np.float64)
    v_j = v[pairs.sample]
    b_g, b_a = np.zeros(3), np.zeros(3)
    keep = np.ones(pairs.window.shape[0], dtype=bool)
    M: FloatArray | None = None
    result: tuple[FloatArray, FloatArray, FloatArray] | None = None
    unbiased = _preintegrate(imu.t_ns, omega_raw, f_raw, starts=starts, pairs=pairs)
    for iteration in range(iterations + 1):
        if iteration == 0:
            pre = unbiased
        elif quick:
            R, F = rebiased(
                unbiased.R, unbiased.F, unbiased.A, unbiased.B, unbiased.C, delta_g=b_g, delta_a=b_a
            )
            pre = replace(unbiased, R=R, F=F, omega=unbiased.omega - b_g)
        else:
            pre = _preintegrate(imu.t_ns, omega_raw - b_g, f_raw - b_a, starts=starts, pairs=pairs)
        lever = np.cross(pre.omega, arm)
        if M is None:
            # free 3x3 M (and an accelerometer bias) by linear least squares
            J_M = np.einsum("nia,nb->niab", pre.R, v_j).reshape(-1, 3, 9)
            cols = np.concatenate([J_M, -pre.C], axis=2)
            e0 = np.einsum("nij,nj->ni", pre.R, lever) - pre.F
            prior = _Prior(np.full(3, ACCEL_BIAS_PRIOR), np.zeros(3), first=9)
            x = _solve(pairs, cols, -e0, keep, prior)[0]
            # the rotation nearest the free fit along the velocities flown (Kabsch on X v, v):
            # a column of X along which the DVL never moved is not trusted
            U, _, Vt = np.linalg.svd(x[:9].reshape(3, 3) @ (v_j.T @ v_j))
            M = U @ np.diag([1.0, 1.0, float(np.linalg.det(U @ Vt))]) @ Vt
            continue
        u = np.einsum("ij,nj->ni", M, v_j) + lever
        e0 = np.einsum("nij,nj->ni", pre.R, u) - pre.F
        J_theta = -pre.R @ M @ _skew(v_j)
        J_g = -pre.R @ _skew(u) @ pre.A + pre.R @ _skew(np.broadcast_to(arm, u.shape)) - pre.B
        J_a = -pre.C
        cols = np.concatenate([J_theta, J_g, J_a], axis=2)
        prior = _Prior(
            np.concatenate([np.full(3, GYRO_BIAS_PRIOR), np.full(3, ACCEL_BIAS_PRIOR)]),
            np.concatenate([b_g, b_a]),
            first=3,
        )
        x, residual, normal = _solve(pairs, cols, -e0, keep, prior)
        robust = 1.4826 * float(np.median(np.linalg.norm(residual[keep], axis=1)))
        inliers = keep & (np.linalg.norm(residual, axis=1) <= OUTLIER_SIGMAS * max(robust, 1e-6))
        settled = bool(np.array_equal(inliers, keep))
        keep = inliers  # a sample once out stays out: the set can only shrink, so it settles
        if (settled and _negligible(x, window_s)) or iteration == iterations:
            result = (residual, normal, cols)
            break
        M = M @ so3_exp(x[:3])
        b_g = b_g + x[3:6]
        b_a = b_a + x[6:9]
    if result is None or M is None:
        return None
    residual, normal, cols = result
    sigma = np.max(
        [
            np.rad2deg(np.sqrt(np.maximum(np.diag(M @ cov @ M.T), 0.0)))
            for cov in _covariances(pairs, cols, residual, normal, keep)
        ],
        axis=0,
    )
    sigma[~(sigma <= UNDETERMINED_DEG)] = np.inf
    return MountingFit(
        R_b_dvl=M,
        sigma_deg=sigma,
        residual_m_s=float(np.sqrt(np.mean(np.sum(residual[keep] ** 2, axis=1)))),
        windows=int(np.unique(pairs.window[keep]).shape[0]),
        samples=int(np.count_nonzero(keep)),
        gyro_bias=b_g,
        accel_bias=b_a,
    )


def _negligible(x: FloatArray, window_s: float) -> bool:
    """Whether a Gauss-Newton update ``(dtheta, db_g, db_a)`` moves the rotation, and over a
    window the integrated rotation and velocity, by less than the convergence bounds."""
    rotation = max(float(np.max(np.abs(x[:3]))), float(np.max(np.abs(x[3:6]))) * window_s)
    velocity = float(np.max(np.abs(x[6:9]))) * window_s
    return rotation < CONVERGED_RAD and velocity < CONVERGED_M_S


@dataclass(frozen=True)
class _Prior:
    """Priors ``value + x ~ N(0, sigma^2)`` on the unknowns ``first, first + 1, ...``."""

    sigma: FloatArray
    value: FloatArray
    first: int


def _solve(
    pairs: _Pairs,
    cols: FloatArray,
    rhs: FloatArray,
    keep: NDArray[np.bool_],
    prior: _Prior,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Least squares of ``cols x = rhs`` after the per-window projection, with ``prior``.

    Returns x, the (n, 3) residuals and the normal matrix of the data and prior rows.
    """
    both = _project(pairs, np.concatenate([cols, rhs[..., None]], axis=2), keep)
    p = cols.shape[2]
    weight = RESIDUAL_SIGMA / prior.sigma
    prior_rows = np.zeros((prior.sigma.shape[0], p))
    columns = prior.first + np.arange(prior.sigma.shape[0])
    prior_rows[np.arange(prior.sigma.shape[0]), columns] = weight
    J = np.vstack([both[keep, :, :-1].reshape(-1, p), prior_rows])
    y = np.concatenate([both[keep, :, -1].reshape(-1), -weight * prior.value])
    normal = J.T @ J
    x = np.linalg.lstsq(normal, J.T @ y, rcond=None)[0]  # p x p: the minimum-norm solution
    residual = both[..., -1] - np.einsum("nip,p->ni", both[..., :-1], x)
    residual[~keep] = both[~keep, :, -1] - np.einsum("nip,p->ni", both[~keep, :, :-1], x)
    return x, residual, normal


def _covariances(
    pairs: _Pairs,
    cols: FloatArray,
    residual: FloatArray,
    normal: FloatArray,
    keep: NDArray[np.bool_],
) -> tuple[FloatArray, FloatArray]:
    """3x3 covariances of ``dtheta`` (DVL axes): formal and block jackknife."""
    p = normal.shape[0]
    dof = max(1, 3 * int(np.count_nonzero(keep)) - p)
    sigma2 = float(np.sum(residual[keep] ** 2)) / dof
    formal = sigma2 * np.linalg.pinv(normal, rcond=1e-15)[:3, :3]
    projected = _project(pairs, cols, keep)
    windows = np.unique(pairs.window[keep])
    groups = np.array_split(windows, min(JACKKNIFE_GROUPS, windows.shape[0]))
    if len(groups) < 3:
        return formal, formal
    # each group left out in turn: the normal equations of the data rows minus the group's
    J_all, r_all = projected[keep].reshape(-1, p), residual[keep].reshape(-1)
    data_normal, data_rhs = J_all.T @ J_all, J_all.T @ r_all
    estimates = []
    for group in groups:
        rows = keep & np.isin(pairs.window, group)
        J = projected[rows].reshape(-1, p)
        r = residual[rows].reshape(-1)
        solved = np.linalg.lstsq(data_normal - J.T @ J, data_rhs - J.T @ r, rcond=None)[0]
        estimates.append(solved[:3])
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


def proposed_rotation(fit: MountingFit, R_configured: FloatArray) -> FloatArray:
    """The rotation to configure: the fit snapped to multiples of 90 deg where it is near one.

    First the fit's rotation from the configured mounting (``R_c^T R_fit``: a
    DVL turned by right angles from where the configuration says), then the
    fit itself; within :data:`SNAP_DEG` (or 3 sigma) of such a rotation that is
    proposed, else the fitted rotation.
    """
    finite = fit.sigma_deg[np.isfinite(fit.sigma_deg)]
    tolerance = min(FAIL_DEG, max(SNAP_DEG, 3.0 * float(np.max(finite)) if finite.size else 0.0))
    relative = nearest_right_angles(R_configured.T @ fit.R_b_dvl)
    for candidate in (R_configured @ relative, nearest_right_angles(fit.R_b_dvl)):
        if rotation_error_deg(candidate, fit.R_b_dvl) <= tolerance:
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


#: A fit whose velocity residual exceeds this many times the DVL's noise does not explain
#: the data: its angles check nothing.
MOUNTING_RESIDUAL_RATIO = 2.0


def explains_data(fit: MountingFit, dvl_noise_sigma: float | None) -> bool:
    """Whether the fit's velocity residual (m/s) is within :data:`MOUNTING_RESIDUAL_RATIO`
    times the DVL's noise sigma (m/s; ``None``: not known, taken as explained)."""
    return dvl_noise_sigma is None or fit.residual_m_s <= MOUNTING_RESIDUAL_RATIO * dvl_noise_sigma


def report_mounting(
    fit: MountingFit | None,
    configured: Mounting,
    findings: Findings,
    *,
    topic: str,
    dvl_noise_sigma: float | None = None,
) -> None:
    """The fitted DVL rotation against ``configured``, with the ``[sensors.dvl]`` fix.

    Within ``max(1 deg, 3 sigma)`` of the configuration: agrees (keep). Further
    than :data:`FAIL_DEG` (an axis swap, a sign flip, a wrong yaw): fail.
    In between: a misalignment (keep) with the fitted angles to set. A fit that does not
    explain the data (:func:`explains_data` with the configured DVL noise) checks
    nothing: keep, no fix, and the message says so.
    """
    if fit is None:
        message, decision, fix, count = (
            f"topic {topic}: too few DVL reports over IMU data to fit the DVL mounting",
            Decision.KEEP,
            None,
            0,
        )
    else:
        message, decision, fix = _judged(fit, configured, topic, dvl_noise_sigma)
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
    fit: MountingFit, configured: Mounting, topic: str, dvl_noise_sigma: float | None
) -> tuple[str, Decision, ConfigFix | None]:
    """The finding's message, decision and fix (the proposed ``rpy_deg``, 0.1 deg) for
    ``fit`` against ``configured``."""
    sigma = ", ".join(f"{s:.2g}" if np.isfinite(s) else "not determined" for s in fit.sigma_deg)
    apart = rotation_error_deg(configured.R_b_s, fit.R_b_dvl)
    what = (
        f"topic {topic}: the DVL's rotation fitted from IMU and DVL (rpy "
        f"{_angles(fit.rpy_deg)} deg, 1-sigma about body x, y, z: {sigma} deg; "
        f"{fit.windows} windows, residual {fit.residual_m_s * 1e3:.1f} mm/s) is "
        f"{apart:.1f} deg from the configured mounting (rpy "
        f"{_angles(rpy_deg_of(configured.R_b_s))})"
    )
    if not explains_data(fit, dvl_noise_sigma):
        assert dvl_noise_sigma is not None
        return (
            f"{what}; the fit leaves {fit.residual_m_s * 1e3:.0f} mm/s against the DVL's "
            f"{dvl_noise_sigma * 1e3:.0f} mm/s of noise and does not explain the data, so it "
            "cannot check the mounting (look for a wrong lever arm, a time offset between "
            "the IMU and the DVL, or DVL noise above the configured)",
            Decision.KEEP,
            None,
        )
    finite = fit.sigma_deg[np.isfinite(fit.sigma_deg)]
    tolerance = max(1.0, 3.0 * float(np.max(finite)) if finite.size else 1.0)
    determined = finite.size == 3
    if apart <= tolerance or (not determined and apart <= FAIL_DEG):
        return f"{what}: agrees", Decision.KEEP, None
    rpy = np.round(rpy_deg_of(proposed_rotation(fit, configured.R_b_s)), 1) + 0.0
    return (
        f"{what}: {mounting_fix(fit, configured)}",
        Decision.FAIL if apart > FAIL_DEG else Decision.KEEP,
        ConfigFix("sensors.dvl.mounting", "rpy_deg", rpy.tolist()),
    )


def mounting_fix(fit: MountingFit, configured: Mounting) -> str:
    """``set mounting = { rpy_deg = [...], t_b = [...] } in [sensors.dvl]``: the proposed
    rotation (:func:`proposed_rotation`) with the configured lever arm."""
    rpy = rpy_deg_of(proposed_rotation(fit, configured.R_b_s))
    t_b = ", ".join(f"{v:g}" for v in configured.t_b_s)
    return f"set mounting = {{ rpy_deg = {_angles(rpy)}, t_b = [{t_b}] }} in [sensors.dvl]"
