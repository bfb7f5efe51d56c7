"""Typed, validated configuration records (the TOML schema is in docs/config.md).

All values are SI inside these records: metres, kilograms, seconds, radians,
tesla, pascal. Noise is stored the way each estimator uses it: IMU noise as
continuous-time densities, the other sensors as per-measurement sigmas.

Frames: ``R_b_s`` is the orientation of sensor frame ``s`` in the body frame
(it rotates sensor vectors into the body), ``t_b_s`` the sensor's position in
the body frame (lever arm from the body origin). The body origin is the
vehicle's reference point; the CG and CB are given relative to it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smoother.config.limits import Limits

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Thruster:
    """One thruster: where it is, where it pushes, and its force curve.

    Force (N) along ``direction_b`` for an input ``u`` (in ``input_unit``):
    ``F(u) = sum_k c_k sign(u) |u|^k`` for ``k = 1..len(c)``, evaluated at
    ``clip(u, -saturation_input, saturation_input)``. The paper's eq. 20 is
    ``c = (0.32, -0.16, 2.98e-4)``; see smoother/data/vehicles/falcon.toml for why the
    Falcon config uses ``c_2 = -0.0147``.
    """

    name: str
    position_b: FloatArray
    direction_b: FloatArray
    force_coefficients: tuple[float, ...]
    input_min: float
    input_max: float
    saturation_input: float
    time_constant: float = 0.0
    input_unit: str = "percent"


@dataclass(frozen=True)
class Fin:
    """One control surface (fin, rudder, stern plane): where it is, how it turns, its lift.

    ``position_b`` (m): its centre of pressure in the body frame. ``axis_b``: unit
    vector of its stock, perpendicular to the body x axis; a positive angle turns the
    fin about it (right hand), so its lift for a positive angle and forward flow points
    along ``axis_b x e_x``. ``lift_coefficient`` (N s^2/m^2 per rad) and
    ``drag_coefficient`` (N s^2/m^2 per rad^2): ``L = c_L (u_f |u_f| delta - |u_f| w_n)``,
    ``D = c_D u_f |u_f| delta^2`` (:mod:`smoother.fins`; from an area ``A`` and a lift
    slope ``C_L_alpha``: ``c_L = rho A C_L_alpha / 2``). ``angle_min``, ``angle_max``
    (rad): the deflection range (inputs are clipped to it); ``input_unit``: ``"deg"`` or
    ``"rad"``, the unit of the recorded fin inputs.
    """

    name: str
    position_b: FloatArray
    axis_b: FloatArray
    lift_coefficient: float
    drag_coefficient: float
    angle_min: float
    angle_max: float
    input_unit: str = "deg"


@dataclass(frozen=True)
class Vehicle:
    """Rigid-body, hydrostatic and hydrodynamic parameters (paper section IV).

    ``inertia_cg``: 3x3 inertia about the CG, kg m^2. ``added_mass``: the 6x6
    ``M_A`` (``-diag(X_u_dot, ...)`` when diagonal, eq. 10), SI. Damping
    entries are the positive magnitudes ``-X_u, ...`` (N s/m, N m s) and
    ``-X_u|u|, ...`` (N s^2/m^2, N m s^2) of eqs. 16-17, in order
    ``u v w p q r``. ``fins``: control surfaces (none for a thruster-steered ROV).
    """

    name: str
    mass: float
    inertia_cg: FloatArray
    r_b_cg: FloatArray
    r_b_cb: FloatArray
    displaced_volume: float
    water_density: float
    gravity: float
    added_mass: FloatArray
    linear_damping: FloatArray
    quadratic_damping: FloatArray
    thrusters: tuple[Thruster, ...]
    fins: tuple[Fin, ...] = ()

    @property
    def weight(self) -> float:
        """W = m g, N."""
        return self.mass * self.gravity

    @property
    def buoyancy(self) -> float:
        """B = rho g V, N."""
        return self.water_density * self.gravity * self.displaced_volume


@dataclass(frozen=True)
class Mounting:
    """Sensor frame ``s`` in the body frame: rotation ``R_b_s`` and lever arm ``t_b_s`` (m)."""

    R_b_s: FloatArray = field(default_factory=lambda: np.eye(3))
    t_b_s: FloatArray = field(default_factory=lambda: np.zeros(3))

    @property
    def R_s_b(self) -> FloatArray:
        """Rotation from body into sensor frame (the paper's R_IMUb, R_DVLb)."""
        return self.R_b_s.T


@dataclass(frozen=True)
class ImuSpec:
    """IMU rate, mounting and noise.

    Densities are continuous-time: gyro white noise rad/s/sqrt(Hz), gyro bias
    random walk rad/s^2/sqrt(Hz), accelerometer white noise m/s^2/sqrt(Hz),
    accelerometer bias random walk m/s^3/sqrt(Hz). The per-sample sigma at
    rate ``f`` is ``density * sqrt(f)``. Turn-on bias sigmas: rad/s and m/s^2.
    """

    rate_hz: float
    mounting: Mounting
    gyro_noise_density: float
    gyro_bias_random_walk: float
    gyro_bias_sigma: float
    accel_noise_density: float
    accel_bias_random_walk: float
    accel_bias_sigma: float

    @property
    def gyro_sigma(self) -> float:
        """Per-sample gyro sigma, rad/s."""
        return self.gyro_noise_density * float(np.sqrt(self.rate_hz))

    @property
    def accel_sigma(self) -> float:
        """Per-sample accelerometer sigma, m/s^2."""
        return self.accel_noise_density * float(np.sqrt(self.rate_hz))


@dataclass(frozen=True)
class MagSpec:
    """Magnetometer: rate, mounting, per-axis sigma (T), local field in NED (T).

    The measurement is ``m = A R_mag_b R_bn m_n + b_hard`` with soft-iron
    ``A`` and hard-iron ``b_hard`` (T) as calibrated; identity and zero mean
    an ideal sensor (paper eq. 34 uses the normalised field).
    """

    rate_hz: float
    mounting: Mounting
    noise_sigma: float
    field_n: FloatArray
    hard_iron: FloatArray = field(default_factory=lambda: np.zeros(3))
    soft_iron: FloatArray = field(default_factory=lambda: np.eye(3))


#: Azimuth of beam id 0 in the DVL frame (rad): the Water Linked A50's first beam points
#: aft and to starboard; the others follow clockwise seen from above (docs/mapping.md).
FIRST_BEAM_AZIMUTH = float(np.deg2rad(135.0))


@dataclass(frozen=True)
class DvlSpec:
    """DVL: nominal rate, mounting, per-axis velocity sigma (m/s), beam geometry.

    Beam ``i`` (the order the DVL's message lists its beams) points from the DVL
    towards the seabed along the unit vector ``u_i`` in the DVL frame (FRD axes):
    ``beam_directions`` (B, 3) when given, else ``[sin(tilt) cos(a_i),
    sin(tilt) sin(a_i), cos(tilt)]`` with the azimuths ``a_i`` (rad, clockwise
    from the DVL's x axis seen from above) of ``beam_azimuths``, by default
    ``135 deg + i 360 deg / B`` (the Water Linked A50 for B = 4).
    ``range_sigma``: slant-range noise of one beam, m.
    """

    rate_hz: float
    mounting: Mounting
    noise_sigma: float
    beam_tilt: float = float(np.deg2rad(22.5))
    beam_count: int = 4
    beam_azimuths: tuple[float, ...] | None = None
    beam_directions: FloatArray | None = None
    range_sigma: float = 0.01

    def beam_unit_dvl(self) -> FloatArray:
        """(B, 3) unit vectors of the beams in the DVL frame (FRD axes), beam id order."""
        if self.beam_directions is not None:
            directions = np.asarray(self.beam_directions, dtype=float)
            result: FloatArray = directions / np.linalg.norm(directions, axis=1, keepdims=True)
            return result
        azimuths = np.asarray(
            self.beam_azimuths
            if self.beam_azimuths is not None
            else FIRST_BEAM_AZIMUTH + 2.0 * np.pi * np.arange(self.beam_count) / self.beam_count
        )
        tilt = self.beam_tilt
        return np.stack(
            [
                np.sin(tilt) * np.cos(azimuths),
                np.sin(tilt) * np.sin(azimuths),
                np.full(azimuths.shape, np.cos(tilt)),
            ],
            axis=1,
        )


@dataclass(frozen=True)
class DepthSpec:
    """Pressure sensor: rate, lever arm, sigma (Pa), water density (kg/m^3), p_atm (Pa)."""

    rate_hz: float
    mounting: Mounting
    noise_sigma: float
    water_density: float
    atmospheric_pressure: float

    def depth_sigma(self, gravity: float) -> float:
        """Depth sigma, m: ``sigma_p / (rho g)`` at the vehicle's ``gravity`` (m/s^2)."""
        return self.noise_sigma / (self.water_density * gravity)


class AhrsFactor(Enum):
    """What of an AHRS's attitude the estimators use."""

    HEADING = "heading"  # the heading alone (roll and pitch come from the IMU)
    ATTITUDE = "attitude"  # roll, pitch and heading


@dataclass(frozen=True)
class AhrsSpec:
    """An attitude and heading reference (an IMU's own attitude filter, a DVL's, a compass).

    ``rate_hz``: nominal rate (Hz). ``mounting``: its sensor frame in the body
    (``R_b_s``; the lever arm does not matter). ``roll_pitch_sigma``,
    ``heading_sigma`` (rad): per-report sigmas used where the message gives no
    covariance. ``factor``: :class:`AhrsFactor`. ``heading_bias``: estimate a constant
    offset of its heading (an AHRS whose north is off, e.g. a wrong declination or a
    yawed mounting), with the prior sigma ``heading_bias_sigma`` (rad).
    """

    rate_hz: float
    mounting: Mounting
    roll_pitch_sigma: float
    heading_sigma: float
    factor: AhrsFactor = AhrsFactor.HEADING
    heading_bias: bool = False
    heading_bias_sigma: float = float(np.deg2rad(10.0))


class HeadingSource(Enum):
    """Which absolute heading the estimators use (``[sensors] heading_source``)."""

    AUTO = "auto"  # the magnetometer when there is one, else the AHRS, else none
    MAGNETOMETER = "magnetometer"
    AHRS = "ahrs"
    NONE = "none"


@dataclass(frozen=True)
class ThrusterInputSpec:
    """Thruster input stream: nominal rate (Hz)."""

    rate_hz: float


@dataclass(frozen=True)
class Sensors:
    """The sensor suite; the magnetometer, DVL, depth sensor and AHRS may be absent.

    ``heading_source``: which absolute heading to use (:class:`HeadingSource`).
    """

    imu: ImuSpec
    mag: MagSpec | None
    dvl: DvlSpec | None
    depth: DepthSpec | None
    thrusters: ThrusterInputSpec | None
    ahrs: AhrsSpec | None = None
    heading_source: HeadingSource = HeadingSource.AUTO


class Convention(Enum):
    """Axis convention of a topic's data."""

    ENU_FLU = "enu-flu"  # REP-103: world ENU, body/sensor FLU (the ROS default)
    NED_FRD = "ned-frd"  # marine drivers: world NED, body/sensor FRD


@dataclass(frozen=True)
class TopicSpec:
    """One role's topic: name, expected type (optional), convention, units, offset.

    ``time_offset_ns`` is added to the header stamp to give measurement time.
    ``options`` holds adapter-specific settings (e.g. the PWM map of RCOut).
    """

    role: str
    topic: str
    msgtype: str | None = None
    convention: Convention = Convention.ENU_FLU
    unit: str | None = None
    time_offset_ns: int = 0
    options: dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class GeodeticOrigin:
    """The WGS-84 position of the nav frame's origin: the sea surface above the first pose.

    The estimators put the horizontal origin at the vehicle's first pose and
    measure down from the surface (depth), so this is the launch point's
    latitude and longitude with the surface's ellipsoidal height.
    ``latitude_deg`` in [-90, 90], ``longitude_deg`` in [-180, 180],
    ``height_m`` ellipsoidal height of the sea surface (m, up; the geoid is
    tens of metres from the ellipsoid, so this is rarely 0).
    ``magnetic_declination_deg``: magnetic north east of true north there (deg), for a
    heading source that references magnetic north; ``None`` when not given.
    """

    latitude_deg: float
    longitude_deg: float
    height_m: float = 0.0
    magnetic_declination_deg: float | None = None


@dataclass(frozen=True)
class Tuning:
    """Overrides of the estimators' defaults from the ``[ekf]`` and ``[smoother]`` tables:
    setting name -> value, SI units (:mod:`smoother.config.tuning`)."""

    ekf: Mapping[str, Any] = field(default_factory=dict)
    smoother: Mapping[str, Any] = field(default_factory=dict)

    def of(self, table: str) -> Mapping[str, Any]:
        """The overrides of ``table`` (``"ekf"`` or ``"smoother"``)."""
        return self.ekf if table == "ekf" else self.smoother


@dataclass(frozen=True)
class Config:
    """A whole hydronav configuration, as loaded from one TOML file."""

    vehicle: Vehicle
    sensors: Sensors
    topics: dict[str, TopicSpec]
    origin: GeodeticOrigin | None = None
    tuning: Tuning = field(default_factory=Tuning)
    limits: Limits = field(default_factory=Limits)
    source: Path | None = None
    raw: dict[str, object] = field(default_factory=dict, repr=False, compare=False)
