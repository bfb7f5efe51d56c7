"""What one EKF run is: the filter, its mode, the sensors fused, gating, output and tuning.

One :class:`EkfSettings` record is built per run (from the registry name, the common
estimator options and the configuration's ``[ekf]`` table:
:func:`smoother.ekf.estimators.settings_from_options`) and read as it is by everything
that runs the filter (:mod:`smoother.ekf.estimators`, :class:`smoother.ekf.runner.EkfRunner`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from smoother.ekf.core import CovarianceForm
from smoother.ekf.initial import FilterState
from smoother.ekf.tuning import EkfTuning


class FilterKind(Enum):
    """Which process model the EKF uses."""

    KINEMATIC = "kinematic"  # paper section IV.C, eq. 29
    HYDRODYNAMIC = "hydrodynamic"  # paper section IV, eq. 24


@dataclass(frozen=True)
class EkfSettings:
    """Everything :func:`smoother.ekf.estimators.run_ekf` needs besides the data and the
    configuration.

    ``extended``: IMU bias states (paper mode without). ``smooth``: the RTS smoother
    after the filter. ``use_dvl``: ``None`` for the paper's default (kinematic: on,
    hydrodynamic: off; reports not fused are still logged, ``MONITORED``).
    ``use_mag``: fuse the magnetometer (else only monitored). ``dvl_outages_s``:
    (start, end) s from the start during which DVL reports are only monitored.
    ``covariance_form``: the measurement update's covariance form.
    ``gate_probability``: chi-square gate probability (e.g. 0.9999) or ``None`` for no
    gating (paper mode). ``gate_recovery_s``: a sensor none of whose measurements
    passed the gate for this long (s) has its next one fused ungated, so that a filter
    pushed off by a transient cannot lock a sensor out for good. ``max_step_s``:
    longest Euler step (s); longer intervals (data gaps) are sub-stepped.
    ``output_rate_hz``: the output epochs' rate (``None``: every epoch).
    ``tuning``: process noise, lever-arm noise and initial sigmas. ``initial``: a given
    initial filter state instead of the coarse alignment (e.g. a known start).
    ``checkpoint_interval``: epochs between the RTS smoother's checkpoints.
    """

    kind: FilterKind
    extended: bool = False
    smooth: bool = False
    use_dvl: bool | None = None
    use_mag: bool = True
    dvl_outages_s: tuple[tuple[float, float], ...] = ()
    covariance_form: CovarianceForm = CovarianceForm.JOSEPH
    gate_probability: float | None = None
    gate_recovery_s: float = 2.0
    max_step_s: float = 0.05
    output_rate_hz: float | None = 10.0
    tuning: EkfTuning = field(default_factory=EkfTuning)
    checkpoint_interval: int = 2000
    initial: FilterState | None = None

    @property
    def dvl_fused(self) -> bool:
        """Whether DVL reports are fused."""
        if self.use_dvl is None:
            return self.kind is FilterKind.KINEMATIC
        return self.use_dvl

    @property
    def kept_checkpoint_interval(self) -> int | None:
        """Epochs between the checkpoints the forward pass keeps: ``checkpoint_interval``
        for the RTS smoother, ``None`` (none kept) for a filter alone."""
        return self.checkpoint_interval if self.smooth else None

    @property
    def name(self) -> str:
        """The estimator's registry name, e.g. ``rts-hydro``."""
        kind = "kinematic" if self.kind is FilterKind.KINEMATIC else "hydro"
        return f"{'rts' if self.smooth else 'ekf'}-{kind}"
