"""What all DVL adapters share: frame conversion, covariance and altitude conventions.

Every DVL message family ends in :func:`dvl_samples`: velocity over ground in
the DVL frame (FLU topics turned into FRD with ``R_FLU_FRD``, the covariance
with ``R cov R^T``), a covariance of NaN where the driver gave none (-1 or
zeros on the diagonal mark it unknown), altitude NaN where negative (drivers
send -1 without bottom lock) and beam ranges NaN where a beam is invalid.
beam directions the message carries become ``beam_unit_dvl`` (FRD axes).
``valid`` is the driver's own flag here; the input validation adds its
checks (sentinels, zeros, NaN, implausible speed) afterwards.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array, covariance_to_frd, to_frd
from smoother.bag.findings import Check, Decision
from smoother.config.model import Convention
from smoother.streams import DvlSamples

#: Flattened indices of the linear 3x3 block of a row-major 6x6 twist covariance.
TWIST_LINEAR_COVARIANCE = (0, 1, 2, 6, 7, 8, 12, 13, 14)


def covariance_from_rows(rows: FloatArray) -> FloatArray:
    """(N, 9) row-major values -> (N, 3, 3), NaN where the diagonal marks it unknown."""
    cov = rows.reshape(-1, 3, 3).copy()
    diagonal = np.diagonal(cov, axis1=1, axis2=2)
    unknown = np.any(diagonal <= 0.0, axis=1) | ~np.all(np.isfinite(diagonal), axis=1)
    cov[unknown] = np.nan
    return cov


def flag_invalid(
    adapter: Adapter, t_ns: Int64Array, valid: NDArray[np.bool_], flag: str = "velocity_valid"
) -> None:
    """Report the reports the driver marks invalid (``flag`` false): kept, never fused."""
    flagged = int((~valid).sum())
    if flagged:
        adapter.findings.add(
            Check.DVL_INVALID_FLAG,
            Decision.FLAG,
            f"topic {adapter.spec.topic}: {flagged} of {len(valid)} reports have "
            f"{flag} = false: kept with valid = False, never fused",
            role=adapter.role.value,
            topic=adapter.spec.topic,
            count=flagged,
            t_ns=int(t_ns[~valid][0]),
        )


def dvl_samples(
    t_ns: Int64Array,
    v: FloatArray,
    cov: FloatArray | None,
    convention: Convention,
    *,
    valid: NDArray[np.bool_] | None = None,
    altitude: FloatArray | None = None,
    beam_ranges: FloatArray | None = None,
    beam_unit: FloatArray | None = None,
) -> DvlSamples:
    """A :class:`DvlSamples` in FRD axes from columns in the topic's convention;
    ``beam_unit`` (N, B, 3): the beams' directions each message gave (their median,
    normalised, becomes ``beam_unit_dvl``)."""
    n = len(t_ns)
    cov_frd = np.full((n, 3, 3), np.nan) if cov is None else covariance_to_frd(cov, convention)
    alt = np.full(n, np.nan) if altitude is None else np.where(altitude >= 0.0, altitude, np.nan)
    ranges = (
        np.empty((n, 0))
        if beam_ranges is None
        else np.where(beam_ranges > 0.0, beam_ranges, np.nan)
    )
    return DvlSamples(
        t_ns=t_ns,
        v_dvl=to_frd(v, convention),
        cov_dvl=cov_frd,
        valid=np.ones(n, dtype=bool) if valid is None else valid.astype(bool),
        altitude=alt,
        beam_ranges=ranges,
        beam_unit_dvl=None if beam_unit is None else _median_directions(beam_unit, convention),
    )


def _median_directions(beam_unit: FloatArray, convention: Convention) -> FloatArray | None:
    """(B, 3) unit vectors in FRD axes: the per-beam median of the messages' (N, B, 3)
    directions; ``None`` when no message gave a usable one."""
    norms = np.linalg.norm(beam_unit, axis=2)
    usable = np.isfinite(norms) & (norms > 0.5)
    if beam_unit.shape[0] == 0 or not usable.any(axis=0).all():
        return None
    unit = np.where(usable[..., None], beam_unit / np.where(usable, norms, 1.0)[..., None], np.nan)
    median = np.nanmedian(unit, axis=0)
    frd = to_frd(median / np.linalg.norm(median, axis=1, keepdims=True), convention)
    return frd
