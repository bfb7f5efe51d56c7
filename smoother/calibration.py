"""The model scales and DVL boresight of an earlier mission's ``calibration.json``, as a
starting point.

The smoother writes ``calibration.json`` (:mod:`smoother.graph.outputs`) with, per
calibrated model axis, an entry ``surge_model`` / ``sway_model`` holding
``drag_scale``, ``thrust_scale`` (dimensionless factors on the identified
drag and thrust of that axis, eq. 12) and their 1-sigma ``drag_scale_sigma``,
``thrust_scale_sigma`` (``null`` in the file, NaN in memory, when the
marginals were not computed), and, where the smoother estimated one, ``dvl_boresight``
(``rpy_deg`` of the rotation ``B`` in the configured DVL frame, ``R_b_dvl =
R_b_dvl,configured B``, ``B = Rz Ry Rx``, with ``covariance_rad2`` on the right tangent
``B Exp(d)``, or only ``sigma_deg``).
:class:`ModelCalibration` is that content, checked: the workflow for a
mission without a DVL is to start its smoother from the scales a mission with
a DVL estimated (``hydronav reconstruct --calibration FILE``); for the boresight, a
short calibration pattern (sway steps, depth changes) determines the roll about the
direction of travel that a survey flown along its lines cannot, and the survey's
smoother starts from it (:class:`BoresightPrior`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smoother.errors import ConfigError
from smoother.rotations import R_to_rpy, rpy_to_R, so3_exp

#: The file the smoother writes its calibration into, in the run's folder.
CALIBRATION_JSON = "calibration.json"
#: How ``dvl_boresight`` is defined, as written beside it.
BORESIGHT_FRAME = "configured DVL frame: R_b_dvl_estimated = R_b_dvl B, B = Rz Ry Rx (rpy)"
#: The axes of ``dvl_boresight.sigma_body_deg``.
BORESIGHT_BODY_AXES = "about the body's x (roll), y (pitch), z (yaw) axes"

#: The model axes a calibration may hold, as named in ``calibration.json``.
AXES: tuple[str, ...] = ("surge", "sway")


@dataclass(frozen=True)
class AxisScales:
    """``(drag_scale, thrust_scale)`` of one model axis and their 1-sigma (``None``: unknown)."""

    scales: tuple[float, float]
    sigmas: tuple[float, float] | None

    def to_json(self) -> dict[str, Any]:
        """The entry as written into ``summary.json``."""
        return {
            "drag_scale": self.scales[0],
            "thrust_scale": self.scales[1],
            "drag_scale_sigma": None if self.sigmas is None else self.sigmas[0],
            "thrust_scale_sigma": None if self.sigmas is None else self.sigmas[1],
        }


@dataclass(frozen=True)
class BoresightPrior:
    """An earlier mission's DVL boresight: ``rpy_deg`` of ``B`` (module docstring) and its
    covariance ``cov_rad2`` (3, 3) rad^2 on the right tangent (``None``: not computed)."""

    rpy_deg: tuple[float, float, float]
    cov_rad2: tuple[tuple[float, float, float], ...] | None

    @classmethod
    def from_mapping(cls, entry: Any, *, source: str) -> BoresightPrior:
        """Parse a ``dvl_boresight`` entry; a ConfigError names ``source`` and the key."""
        key = "dvl_boresight"
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{source}: {key} must be a table, got {entry!r}")
        rpy = _vector(entry.get("rpy_deg"), source, f"{key}.rpy_deg")
        if rpy is None:
            raise ConfigError(f"{source}: {key}.rpy_deg is missing: give [roll, pitch, yaw] deg")
        cov = _covariance(entry, source, key)
        rows = None if cov is None else tuple((r[0], r[1], r[2]) for r in cov.tolist())
        return cls(rpy_deg=(rpy[0], rpy[1], rpy[2]), cov_rad2=rows)

    def rotation(self) -> NDArray[np.float64]:
        """``B`` (3, 3): ``Rz(yaw) Ry(pitch) Rx(roll)``."""
        return rpy_to_R(*np.radians(self.rpy_deg))

    def to_json(self) -> dict[str, Any]:
        """The entry as written into ``summary.json``."""
        cov = None if self.cov_rad2 is None else [list(r) for r in self.cov_rad2]
        return {"rpy_deg": list(self.rpy_deg), "covariance_rad2": cov}

    def with_beam_tilt(
        self,
        R_b_dvl_configured: NDArray[np.float64],
        theta_b: NDArray[np.float64],
        cov_theta_b: NDArray[np.float64],
    ) -> BoresightPrior:
        """This boresight updated with the DVL's tilt its beams showed on a map placed with
        it (:mod:`smoother.mapping.beam_tilt`: ``R_b_dvl,true = Exp(theta_x, theta_y, 0)
        R_b_dvl``, ``theta_b`` (2,) rad about body x and y, covariance ``cov_theta_b``).

        With ``R = R_b_dvl,configured B`` and the boresight's right tangent ``d``
        (``R Exp(d) = Exp(R d) R``) the tilt measures ``z = H R d``, ``H`` the first two
        rows of the identity; the Kalman update ``d = K z``,
        ``K = P (HR)^T (HR P (HR)^T + C)^-1``, ``P' = (I - K HR) P`` gives ``B Exp(d)``.
        The beams' tilt and the velocities' boresight are independent measurements: one
        of the seabed's shape under the beams, one of the vehicle's motion. ``P'`` stays on
        the tangent at ``B`` (the reset Jacobian ``I - S(d)/2`` differs from the identity by
        the update's angle, a hundredth for half a degree). Needs a covariance
        (``cov_rad2``)."""
        assert self.cov_rad2 is not None, "a boresight without covariance cannot be updated"
        B = self.rotation()
        P = np.asarray(self.cov_rad2, dtype=float)
        HR = (np.asarray(R_b_dvl_configured, dtype=float) @ B)[:2, :]
        innovation = HR @ P @ HR.T + np.asarray(cov_theta_b, dtype=float)
        K = P @ HR.T @ np.linalg.inv(innovation)
        d = K @ np.asarray(theta_b, dtype=float)
        P_new = (np.eye(3) - K @ HR) @ P
        P_new = 0.5 * (P_new + P_new.T)
        rpy = np.degrees(R_to_rpy(B @ so3_exp(d)))
        return BoresightPrior(
            rpy_deg=(float(rpy[0]), float(rpy[1]), float(rpy[2])),
            cov_rad2=tuple((r[0], r[1], r[2]) for r in P_new.tolist()),
        )


@dataclass(frozen=True)
class ModelCalibration:
    """Model scales per axis (``axes``: name in :data:`AXES` -> scales), the DVL boresight
    (``None`` when the file has none) and where they came from."""

    source: str
    axes: Mapping[str, AxisScales]
    dvl_boresight: BoresightPrior | None = None

    @classmethod
    def from_mapping(cls, content: Mapping[str, Any], *, source: str) -> ModelCalibration:
        """Parse a ``calibration.json``'s content; a ConfigError names ``source`` and the key."""
        axes: dict[str, AxisScales] = {}
        for axis in AXES:
            key = f"{axis}_model"
            entry = content.get(key)
            if entry is None:
                continue
            if not isinstance(entry, Mapping):
                raise ConfigError(f"{source}: {key} must be a table of scales, got {entry!r}")
            scales = (
                _number(entry, "drag_scale", source, key),
                _number(entry, "thrust_scale", source, key),
            )
            drag_sigma = _optional_number(entry, "drag_scale_sigma", source, key)
            thrust_sigma = _optional_number(entry, "thrust_scale_sigma", source, key)
            sigmas = (
                None if drag_sigma is None or thrust_sigma is None else (drag_sigma, thrust_sigma)
            )
            axes[axis] = AxisScales(scales=scales, sigmas=sigmas)
        boresight = content.get("dvl_boresight")
        prior = None if boresight is None else BoresightPrior.from_mapping(boresight, source=source)
        if not axes and prior is None:
            raise ConfigError(
                f"{source}: no surge_model, sway_model or dvl_boresight entry: use the "
                "calibration.json of a run with the DVL and the hydrodynamic model"
            )
        return cls(source=source, axes=axes, dvl_boresight=prior)

    def to_json(self) -> dict[str, Any]:
        """The calibration as written into ``summary.json``."""
        out: dict[str, Any] = {
            "source": self.source,
            **{f"{a}_model": s.to_json() for a, s in self.axes.items()},
        }
        if self.dvl_boresight is not None:
            out["dvl_boresight"] = self.dvl_boresight.to_json()
        return out


def boresight_cov_body(
    R_b_dvl: NDArray[np.float64], cov: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The boresight's covariance about the body axes (rad^2).

    The boresight ``B`` is perturbed on the right, ``R_b_dvl,est = R_b_dvl B Exp(d)`` with
    ``d`` in the estimated DVL frame; the same rotation about the body axes is
    ``d_b = R_b_dvl,est d``, so ``cov_b = R_b_dvl,est cov R_b_dvl,est^T`` (``R_b_dvl`` here
    the estimated mounting). A vehicle moving straight ahead leaves the roll about its
    direction of travel (body x) undetermined, whichever way the DVL is mounted."""
    body: NDArray[np.float64] = R_b_dvl @ cov @ R_b_dvl.T
    return body


def read_calibration(path: Path) -> ModelCalibration:
    """Read a ``calibration.json``; one-line ConfigError naming the file (and the key)."""
    path = Path(path)
    try:
        content = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ConfigError(f"cannot read the calibration {path}: {err.strerror}") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: not a JSON calibration file ({err})") from err
    if not isinstance(content, Mapping):
        raise ConfigError(f"{path}: a calibration.json holds one JSON object")
    return ModelCalibration.from_mapping(content, source=str(path))


def _number(entry: Mapping[str, Any], name: str, source: str, key: str) -> float:
    value = _optional_number(entry, name, source, key)
    if value is None:
        raise ConfigError(f"{source}: {key}.{name} is missing: give a positive number")
    return value


def _optional_number(entry: Mapping[str, Any], name: str, source: str, key: str) -> float | None:
    """The positive number ``entry[name]``; ``None`` when absent, null or NaN (not computed)."""
    value = entry.get(name)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{source}: {key}.{name} must be a positive number, got {value!r}")
    number = float(value)
    if not (math.isfinite(number) and number > 0.0):
        raise ConfigError(f"{source}: {key}.{name} must be a positive number, got {value!r}")
    return number


def _vector(value: Any, source: str, key: str) -> list[float] | None:
    """Three finite numbers, or ``None`` when absent or any is null or NaN (not computed:
    the smoother writes NaN as null)."""
    if value is None:
        return None
    if (
        not isinstance(value, list | tuple)
        or len(value) != 3
        or not all(
            v is None or (isinstance(v, int | float) and not isinstance(v, bool)) for v in value
        )
    ):
        raise ConfigError(f"{source}: {key} must be three numbers, got {value!r}")
    if any(v is None for v in value):
        return None
    numbers = [float(v) for v in value]
    if not all(math.isfinite(v) for v in numbers):
        return None
    return numbers


def _covariance(entry: Mapping[str, Any], source: str, key: str) -> NDArray[np.float64] | None:
    """``covariance_rad2`` (3 x 3, symmetric positive definite), else the diagonal of
    ``sigma_deg``; ``None`` when neither was computed."""
    rows = entry.get("covariance_rad2")
    if rows is not None:
        matrix = [_vector(row, source, f"{key}.covariance_rad2") for row in _rows(rows, source)]
        if all(row is not None for row in matrix):
            cov: NDArray[np.float64] = np.array(matrix, dtype=float)
            symmetric: NDArray[np.float64] = 0.5 * (cov + cov.T)
            if np.allclose(cov, symmetric, atol=1e-15, rtol=1e-6) and bool(
                np.all(np.linalg.eigvalsh(symmetric) > 0.0)
            ):
                return symmetric
            raise ConfigError(
                f"{source}: {key}.covariance_rad2 must be symmetric positive definite"
            )
    sigma = _vector(entry.get("sigma_deg"), source, f"{key}.sigma_deg")
    if sigma is None:
        return None
    if not all(v > 0.0 for v in sigma):
        raise ConfigError(f"{source}: {key}.sigma_deg must be positive, got {sigma!r}")
    diagonal: NDArray[np.float64] = np.diag(np.radians(sigma) ** 2)
    return diagonal


def _rows(value: Any, source: str) -> list[Any]:
    if not isinstance(value, list) or len(value) != 3:
        raise ConfigError(
            f"{source}: dvl_boresight.covariance_rad2 must be three rows of three numbers"
        )
    return value
