"""Seabed points from the DVL's beam ranges and a trajectory, with their uncertainty.

Beam ``i`` of a report at time ``t`` with slant range ``r`` and unit vector ``u_i`` in the
DVL frame meets the seabed at

    x_n = p_n(t) + R_nb(t) l_b,    l_b = t_b_dvl + r R_b_dvl u_i

(``p_n`` the body origin, NED m; ``t_b_dvl``, ``R_b_dvl`` the DVL's mounting: the
configured one, times the boresight ``B`` where the estimate calibrated one,
``R_b_dvl = R_b_dvl,configured B``, :func:`beam_mounting`), with the
pose interpolated on SE(3) (:mod:`smoother.mapping.pose`). Its covariance propagates the
pose marginals and the range noise ``sigma_r``:

    C = C_p + J C_theta J^T + sigma_r^2 d d^T,    J = -R_nb S(l_b),   d = R_nb R_b_dvl u_i

(``C_theta`` the attitude covariance in body axes, right perturbation
``R = R_est Exp(dtheta)``; the position-attitude cross-covariance is not in an
:class:`~smoother.estimate.Estimate` and is left out). ``sigma_h = sqrt(C_nn + C_ee)``,
``sigma_v = sqrt(C_dd)``.

The beam directions come from the DVL's message where it carries them
(``DvlSamples.beam_unit_dvl``), else from ``[sensors.dvl]``
(:meth:`~smoother.config.model.DvlSpec.beam_unit_dvl`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.calibration import BoresightPrior
from smoother.config.model import DvlSpec
from smoother.errors import MapError
from smoother.estimate import Estimate
from smoother.mapping.pose import poses_at
from smoother.streams import DvlSamples

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]


@dataclass(frozen=True)
class BeamGeometry:
    """The beams' unit vectors in the DVL frame (B, 3), FRD axes, and where they came from
    (``"message"`` or ``"configuration"``)."""

    unit_dvl: FloatArray
    source: str


@dataclass(frozen=True)
class BeamMounting:
    """The DVL's rotation to the body (3, 3) and lever arm (3,) m the beams are placed
    with, and where the rotation came from (``"configuration"``, or ``"configuration and
    the estimated boresight"``)."""

    R_b_dvl: FloatArray
    t_b_dvl: FloatArray
    source: str


def beam_mounting(estimate: Estimate, spec: DvlSpec) -> BeamMounting:
    """The configured mounting, rotated by the DVL boresight the estimate calibrated
    (summary ``calibration.dvl_boresight.rpy_deg``: ``R_b_dvl = R_b_dvl,configured B``,
    ``B = Rz Ry Rx``): a DVL turned on its mounting turns its beams with its velocities."""
    R_b_dvl = np.asarray(spec.mounting.R_b_s, dtype=float)
    t_b_dvl = np.asarray(spec.mounting.t_b_s, dtype=float)
    calibration = estimate.summary.get("calibration")
    boresight = calibration.get("dvl_boresight") if isinstance(calibration, Mapping) else None
    if boresight is None:
        return BeamMounting(R_b_dvl, t_b_dvl, "configuration")
    B = BoresightPrior.from_mapping(boresight, source="the estimate's calibration").rotation()
    return BeamMounting(R_b_dvl @ B, t_b_dvl, "configuration and the estimated boresight")


def beam_geometry(dvl: DvlSamples, spec: DvlSpec) -> BeamGeometry:
    """The message's beam directions when it has them, else the configured ones; MapError
    when the count differs from the ranges'."""
    n_beams = dvl.beam_ranges.shape[1]
    if dvl.beam_unit_dvl is not None:
        geometry = BeamGeometry(np.asarray(dvl.beam_unit_dvl, dtype=float), "message")
    else:
        geometry = BeamGeometry(spec.beam_unit_dvl(), "configuration")
    if geometry.unit_dvl.shape != (n_beams, 3):
        raise MapError(
            f"the DVL reports {n_beams} beam ranges but the {geometry.source} gives "
            f"{geometry.unit_dvl.shape[0]} beam directions: set [sensors.dvl] beam_count "
            "(and beam_azimuths_deg or beam_directions) to the DVL's beams"
        )
    return geometry


@dataclass(frozen=True)
class SeabedPoints:
    """Seabed points in the nav frame, one per valid beam echo, in time order.

    ``t_ns`` (M,) the report's stamp; ``beam`` (M,) the beam id; ``p_n`` (M, 3) m NED
    (``p_n[:, 2]`` the depth); ``cov_n`` (M, 3, 3) m^2; ``sigma_h``, ``sigma_v`` (M,) m;
    ``ping`` (M,) the report's row in the DVL stream.
    """

    t_ns: Int64Array
    beam: NDArray[np.int32]
    p_n: FloatArray
    cov_n: FloatArray
    sigma_h: FloatArray
    sigma_v: FloatArray
    ping: Int64Array

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def rows(self, selection: NDArray[np.bool_] | Int64Array) -> SeabedPoints:
        """The points of ``selection`` (mask or indices)."""
        return SeabedPoints(
            t_ns=self.t_ns[selection],
            beam=self.beam[selection],
            p_n=self.p_n[selection],
            cov_n=self.cov_n[selection],
            sigma_h=self.sigma_h[selection],
            sigma_v=self.sigma_v[selection],
            ping=self.ping[selection],
        )


def seabed_points(
    estimate: Estimate,
    dvl: DvlSamples,
    spec: DvlSpec,
    geometry: BeamGeometry,
    mounting: BeamMounting,
) -> SeabedPoints:
    """Every finite beam range of ``dvl`` inside the estimate's span, as a seabed point
    (module docstring; ``spec`` gives the range noise); MapError when there is none."""
    ranges = dvl.beam_ranges
    if ranges.shape[1] == 0 or not np.isfinite(ranges).any():
        raise MapError(
            "the DVL topic carries no beam ranges: the seabed is mapped from the ranges of "
            "DVL messages that have them (waterlinked_a50_ros_driver/DVL, "
            "uuv_sensor_ros_plugins_msgs/DVL, marine_acoustic_msgs/Dvl)"
        )
    poses = poses_at(estimate, dvl.t_ns)
    rows = np.flatnonzero(poses.inside)
    ping, beam = np.nonzero(np.isfinite(ranges[rows]))
    if ping.size == 0:
        raise MapError("no beam range falls inside the trajectory's time span: nothing to map")
    r = ranges[rows[ping], beam]
    R_nb = poses.R_nb[ping]
    d_b = geometry.unit_dvl[beam] @ mounting.R_b_dvl.T
    l_b = mounting.t_b_dvl + r[:, None] * d_b
    p_n = poses.p_n[ping] + np.einsum("nij,nj->ni", R_nb, l_b)
    d_n = np.einsum("nij,nj->ni", R_nb, d_b)
    skew = np.zeros((l_b.shape[0], 3, 3))
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -l_b[:, 2], l_b[:, 1], -l_b[:, 0]
    skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = l_b[:, 2], -l_b[:, 1], l_b[:, 0]
    J = -R_nb @ skew
    cov = (
        poses.cov_p_n[ping]
        + J @ poses.cov_theta_b[ping] @ np.transpose(J, (0, 2, 1))
        + spec.range_sigma**2 * np.einsum("ni,nj->nij", d_n, d_n)
    )
    return SeabedPoints(
        t_ns=dvl.t_ns[rows[ping]],
        beam=beam.astype(np.int32),
        p_n=p_n,
        cov_n=cov,
        sigma_h=np.sqrt(np.maximum(cov[:, 0, 0] + cov[:, 1, 1], 0.0)),
        sigma_v=np.sqrt(np.maximum(cov[:, 2, 2], 0.0)),
        ping=rows[ping].astype(np.int64),
    )
