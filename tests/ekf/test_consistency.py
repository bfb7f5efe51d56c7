"""NEES consistency on the lake transect with the truth model, over noise seeds.

The simulator runs with perfect sensors and the truth model (``mismatch=False``);
:mod:`tests.ekf.noise` adds white noise of the configured sigmas (and, for the
extended mode, IMU turn-on biases with random walks), so the data hold exactly
the errors the filters model. Filters start from the truth perturbed by a draw
from their P0. The criterion: at each output epoch, the mean NEES over the runs
must lie inside the two-sided 95 % chi-square band of that mean, in at least
90 % of the epochs (position and velocity, 3 dof each).

The kinematic EKF's test mounts the IMU at the body origin: eq. 32 models the
lever arm's centripetal term but not ``omega_dot x t_b_imu`` (the paper puts it
in the noise), and with the Falcon's 14 cm offset that correlated error pushes
the velocity NEES out of the band during sharp turns (docs/ekf.md gives the
numbers). The hydrodynamic EKF carries the angular acceleration and uses the
Falcon mounting; with the truth model its velocity errors are ~1e-4 m/s and
dominated by the deterministic Euler discretisation of eq. 24, so its test
checks the position band and the velocity NEES averaged over epochs and runs.
"""

from __future__ import annotations

import numpy as np
import pytest

from smoother.ekf.settings import EkfSettings, FilterKind
from smoother.ekf.tuning import EkfTuning
from tests.ekf.consistency import chi2_band, fraction_inside, monte_carlo, perfect_lake_transect

pytestmark = pytest.mark.slow

#: model-error densities of a navigation model equal to the truth (Euler discretisation only)
TRUTH_MODEL_TUNING = EkfTuning(
    model_linear_density=(5e-5, 5e-5, 5e-5), model_angular_density=(1e-3, 1e-3, 1e-3)
)


@pytest.mark.parametrize("extended", [False, True], ids=["paper", "extended"])
def test_kinematic_ekf_nees_inside_the_band(extended: bool) -> None:
    sim = perfect_lake_transect(imu_at_origin=True)
    seeds = range(20)
    runs = monte_carlo(
        sim, EkfSettings(kind=FilterKind.KINEMATIC, extended=extended), seeds, imu_biases=extended
    )
    band = chi2_band(len(seeds))
    inside_p = fraction_inside([r.position for r in runs], band)
    inside_v = fraction_inside([r.velocity for r in runs], band)
    print(
        f"kinematic {'extended' if extended else 'paper'}: position {inside_p:.3f}, "
        f"velocity {inside_v:.3f} of epochs inside {band}"
    )
    assert inside_p >= 0.9
    assert inside_v >= 0.9


def test_hydrodynamic_ekf_nees_with_the_truth_model() -> None:
    sim = perfect_lake_transect(imu_at_origin=False, duration_s=120.0)
    seeds = range(10)
    settings = EkfSettings(kind=FilterKind.HYDRODYNAMIC, tuning=TRUTH_MODEL_TUNING)
    runs = monte_carlo(sim, settings, seeds, imu_biases=False)
    band = chi2_band(len(seeds))
    inside_p = fraction_inside([r.position for r in runs], band)
    n = min(r.velocity.shape[0] for r in runs)
    mean_v = float(np.mean([r.velocity[:n] for r in runs]))
    inside_att = fraction_inside([r.attitude for r in runs], band)
    print(
        f"hydrodynamic paper: position {inside_p:.3f} inside {band}, mean velocity NEES "
        f"{mean_v:.2f}, attitude {inside_att:.3f} inside"
    )
    assert inside_p >= 0.9
    assert 1.5 <= mean_v <= 6.0
    assert inside_att >= 0.7
