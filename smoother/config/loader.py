"""Load a hydronav TOML configuration into validated records, and write one back.

The schema is documented in docs/config.md. Every problem raises a
:class:`~smoother.errors.ConfigError` of one line: ``FILE: KEY: PROBLEM``.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from smoother.config.ahrs import ahrs_to_toml, parse_ahrs, parse_heading_source
from smoother.config.fins import fins_to_toml, parse_fins
from smoother.config.limits import limits_to_toml, parse_limits
from smoother.config.model import (
    Config,
    DepthSpec,
    DvlSpec,
    GeodeticOrigin,
    HeadingSource,
    ImuSpec,
    MagSpec,
    Mounting,
    Sensors,
    Thruster,
    ThrusterInputSpec,
    Vehicle,
)
from smoother.config.tables import FloatArray, Table
from smoother.config.topics import parse_topics, topics_to_toml
from smoother.config.tuning import parse_tuning, tuning_to_toml
from smoother.config.units import Quantity
from smoother.errors import ConfigError
from smoother.rotations import R_to_rpy, rpy_to_R

_UNIT_TOLERANCE = 1e-6


def load_config(path: Path | str) -> Config:
    """Read and validate the configuration file at ``path``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as err:
        raise ConfigError(f"{path}: no such configuration file: check the --config path") from err
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: cannot read the configuration file: {err}") from err
    return parse_config(text, source=str(path), path=path)


def parse_config(text: str, *, source: str, path: Path | None = None) -> Config:
    """Parse configuration TOML text; ``source`` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: not valid TOML: {err}") from err
    except ValueError as err:  # an integer over Python's 4300-digit conversion limit
        raise ConfigError(f"{source}: a number is out of range: {err}") from err
    return config_from_dict(data, source=source, path=path)


def config_from_dict(data: dict[str, Any], *, source: str, path: Path | None = None) -> Config:
    """Validate an already parsed TOML document."""
    root = Table(data, "", source)
    vehicle = _vehicle(root.table("vehicle"))
    sensors = _sensors(root.table("sensors"))
    topics_table = root.optional_table("topics")
    topics = {} if topics_table is None else parse_topics(data["topics"], source)
    origin_table = root.optional_table("origin")
    origin = None if origin_table is None else _origin(origin_table)
    tuning = parse_tuning(root)
    limits = parse_limits(root)
    root.finish()
    return Config(
        vehicle=vehicle,
        sensors=sensors,
        topics=topics,
        origin=origin,
        tuning=tuning,
        limits=limits,
        source=path,
        raw=data,
    )


def _origin(t: Table) -> GeodeticOrigin:
    latitude = t.number("latitude_deg", unit="deg")
    longitude = t.number("longitude_deg", unit="deg")
    if not -90.0 <= latitude <= 90.0:
        raise t.error("latitude_deg", f"must be in [-90, 90] degrees, got {latitude}")
    if not -180.0 <= longitude <= 180.0:
        raise t.error("longitude_deg", f"must be in [-180, 180] degrees, got {longitude}")
    declination = None
    if t.has("magnetic_declination_deg"):
        declination = t.number("magnetic_declination_deg", unit="deg")
        if not -180.0 <= declination <= 180.0:
            raise t.error(
                "magnetic_declination_deg", f"must be in [-180, 180] degrees, got {declination}"
            )
    else:
        t.raw("magnetic_declination_deg", None)
    origin = GeodeticOrigin(
        latitude_deg=latitude,
        longitude_deg=longitude,
        height_m=t.number("surface_height", unit="m", default=0.0),
        magnetic_declination_deg=declination,
    )
    t.finish()
    return origin


def _vehicle(t: Table) -> Vehicle:
    name = t.string("name")
    mass = t.number("mass", unit="kg", positive=True)
    inertia = t.matrix("inertia_cg", 3, unit="kg m^2")
    _check_spd(t, "inertia_cg", inertia)
    added_mass = t.matrix("added_mass", 6, unit="kg, kg m^2")
    if not np.allclose(added_mass, added_mass.T, atol=1e-9):
        raise t.error("added_mass", "must be symmetric (M_A = M_A^T)")
    linear = t.vector("linear_damping", 6, unit="N s/m, N m s")
    quadratic = t.vector("quadratic_damping", 6, unit="N s^2/m^2, N m s^2")
    for key, values in (("linear_damping", linear), ("quadratic_damping", quadratic)):
        if np.any(values < 0):
            raise t.error(key, "give positive magnitudes (-X_u, ...): negative damping adds energy")
    defaults = t.optional_table("thruster_defaults")
    thrusters = tuple(_thruster(entry, defaults) for entry in t.tables("thrusters"))
    if defaults is not None:
        defaults.finish()
    names = [th.name for th in thrusters]
    if len(set(names)) != len(names):
        raise t.error("thrusters", f"thruster names must be unique, got {names}")
    water_density = t.number("water_density", unit="kg/m^3", positive=True)
    vehicle = Vehicle(
        name=name,
        mass=mass,
        inertia_cg=inertia,
        r_b_cg=t.vector("r_b_cg", 3, unit="m", default=np.zeros(3)),
        r_b_cb=t.vector("r_b_cb", 3, unit="m", default=np.zeros(3)),
        displaced_volume=t.number("displaced_volume", unit="m^3", positive=True),
        water_density=water_density,
        gravity=t.number("gravity", unit="m/s^2", positive=True, default=9.81),
        added_mass=added_mass,
        linear_damping=linear,
        quadratic_damping=quadratic,
        thrusters=thrusters,
        fins=parse_fins(t, water_density),
    )
    _check_spd(t, "added_mass", vehicle.added_mass + np.diag([mass] * 3 + [1.0] * 3), "M_RB + M_A")
    t.finish()
    return vehicle


def _check_spd(t: Table, key: str, matrix: FloatArray, what: str | None = None) -> None:
    sym = 0.5 * (matrix + matrix.T)
    if not np.allclose(matrix, sym, atol=1e-9) or np.min(np.linalg.eigvalsh(sym)) <= 0.0:
        raise t.error(key, f"{what or key} must be symmetric positive definite")


def _thruster(t: Table, defaults: Table | None) -> Thruster:
    def pick(key: str) -> Table:
        if t.has(key) or defaults is None or not defaults.has(key):
            return t
        return defaults

    direction = t.vector("direction_b", 3, unit="unit vector")
    norm = float(np.linalg.norm(direction))
    if abs(norm - 1.0) > _UNIT_TOLERANCE:
        raise t.error("direction_b", f"has norm {norm:.6g}: give a unit vector")
    coefficients_value = pick("force_coefficients").raw("force_coefficients")
    if (
        not isinstance(coefficients_value, list)
        or not coefficients_value
        or not all(
            isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c)
            for c in coefficients_value
        )
    ):
        raise t.error(
            "force_coefficients",
            "must be a non-empty list of numbers c_k of F(u) = sum c_k sign(u)|u|^k (N)",
        )
    input_range = pick("input_range").vector("input_range", 2, unit="input units")
    if not input_range[0] < 0.0 < input_range[1]:
        raise t.error("input_range", f"must be [min, max] with min < 0 < max, got {input_range}")
    saturation = pick("saturation_input").number(
        "saturation_input", unit="input units", positive=True
    )
    thruster = Thruster(
        name=t.string("name"),
        position_b=t.vector("position_b", 3, unit="m"),
        direction_b=direction,
        force_coefficients=tuple(float(c) for c in coefficients_value),
        input_min=float(input_range[0]),
        input_max=float(input_range[1]),
        saturation_input=saturation,
        time_constant=pick("time_constant").number(
            "time_constant", unit="s", nonnegative=True, default=0.0
        ),
        input_unit=pick("input_unit").string("input_unit", default="percent"),
    )
    t.finish()
    return thruster


def _mounting(t: Table, name: str = "mounting") -> Mounting:
    sub = t.optional_table(name)
    if sub is None:
        return Mounting()
    rpy = np.deg2rad(sub.vector("rpy_deg", 3, unit="deg", default=np.zeros(3)))
    mounting = Mounting(
        R_b_s=rpy_to_R(*rpy), t_b_s=sub.vector("t_b", 3, unit="m", default=np.zeros(3))
    )
    sub.finish()
    return mounting


def _sensors(t: Table) -> Sensors:
    imu = parse_imu(t.table("imu"))
    mag_t = t.optional_table("magnetometer")
    dvl_t = t.optional_table("dvl")
    depth_t = t.optional_table("depth")
    thr_t = t.optional_table("thrusters")
    ahrs_t = t.optional_table("ahrs")
    sensors = Sensors(
        imu=imu,
        mag=None if mag_t is None else parse_magnetometer(mag_t),
        dvl=None if dvl_t is None else _dvl(dvl_t),
        depth=None if depth_t is None else _depth(depth_t),
        thrusters=None if thr_t is None else _thruster_inputs(thr_t),
        ahrs=None if ahrs_t is None else parse_ahrs(ahrs_t, _mounting(ahrs_t)),
        heading_source=parse_heading_source(t),
    )
    t.finish()
    return sensors


def parse_imu(t: Table) -> ImuSpec:
    """The ``[sensors.imu]`` table."""
    rate = t.number("rate_hz", unit="Hz", positive=True)

    def density(key: str, sigma: Quantity, dens: Quantity) -> float:
        return t.noise(key, sigma=sigma, density=dens, rate_hz=rate, want="density")

    def random_walk(key: str, walk: Quantity) -> float:
        return t.noise(key, sigma=walk, density=walk, want="density")

    spec = ImuSpec(
        rate_hz=rate,
        mounting=_mounting(t),
        gyro_noise_density=density(
            "gyro_noise", Quantity.ANGULAR_RATE, Quantity.ANGULAR_RATE_DENSITY
        ),
        gyro_bias_random_walk=random_walk(
            "gyro_bias_random_walk", Quantity.ANGULAR_RATE_RANDOM_WALK
        ),
        gyro_bias_sigma=t.noise("gyro_bias", sigma=Quantity.ANGULAR_RATE),
        accel_noise_density=density(
            "accel_noise", Quantity.ACCELERATION, Quantity.ACCELERATION_DENSITY
        ),
        accel_bias_random_walk=random_walk(
            "accel_bias_random_walk", Quantity.ACCELERATION_RANDOM_WALK
        ),
        accel_bias_sigma=t.noise("accel_bias", sigma=Quantity.ACCELERATION),
    )
    t.finish()
    return spec


def parse_magnetometer(t: Table) -> MagSpec:
    """The ``[sensors.magnetometer]`` table."""
    field_n = t.quantity("field_n", Quantity.MAGNETIC_FIELD, size=3)
    if float(np.linalg.norm(field_n)) <= 0.0:
        raise t.error("field_n", "the local field must not be zero")
    soft = t.matrix("soft_iron", 3, unit="dimensionless", default=np.eye(3))
    if abs(float(np.linalg.det(soft))) < 1e-6:
        raise t.error("soft_iron", "is singular: give an invertible 3x3 matrix")
    spec = MagSpec(
        rate_hz=t.number("rate_hz", unit="Hz", positive=True),
        mounting=_mounting(t),
        noise_sigma=t.noise("noise", sigma=Quantity.MAGNETIC_FIELD),
        field_n=field_n,
        hard_iron=t.quantity("hard_iron", Quantity.MAGNETIC_FIELD, size=3, default=np.zeros(3)),
        soft_iron=soft,
    )
    t.finish()
    return spec


def _dvl(t: Table) -> DvlSpec:
    count = t.integer("beam_count", default=4, minimum=3)
    azimuths = None
    if t.has("beam_azimuths_deg"):
        values = t.raw("beam_azimuths_deg")
        size = len(values) if isinstance(values, list) else 0
        if size != count:
            raise t.error("beam_azimuths_deg", f"must give one azimuth per beam ({count} beams)")
        azimuths = tuple(np.deg2rad(t.vector("beam_azimuths_deg", count, unit="deg")).tolist())
    directions = None
    if t.has("beam_directions"):
        values = t.raw("beam_directions")
        rows = len(values) if isinstance(values, list) else 0
        if rows != count:
            raise t.error("beam_directions", f"must give one [x, y, z] per beam ({count} beams)")
        directions = t.array("beam_directions", (count, 3), unit="1")
        if np.any(np.linalg.norm(directions, axis=1) < 1e-6) or np.any(directions[:, 2] <= 0.0):
            raise t.error("beam_directions", "each beam needs a direction pointing down (z > 0)")
    spec = DvlSpec(
        rate_hz=t.number("rate_hz", unit="Hz", positive=True),
        mounting=_mounting(t),
        noise_sigma=t.noise("noise", sigma=Quantity.VELOCITY),
        beam_tilt=math.radians(t.number("beam_tilt_deg", unit="deg", default=22.5, positive=True)),
        beam_count=count,
        beam_azimuths=azimuths,
        beam_directions=directions,
        range_sigma=(
            t.noise("range_noise", sigma=Quantity.LENGTH) if t.has("range_noise") else 0.01
        ),
    )
    t.finish()
    return spec


def _depth(t: Table) -> DepthSpec:
    spec = DepthSpec(
        rate_hz=t.number("rate_hz", unit="Hz", positive=True),
        mounting=_mounting(t),
        noise_sigma=t.noise("noise", sigma=Quantity.PRESSURE),
        water_density=t.number("water_density", unit="kg/m^3", positive=True),
        atmospheric_pressure=t.quantity(
            "atmospheric_pressure", Quantity.PRESSURE, default=101325.0
        ),
    )
    t.finish()
    return spec


def _thruster_inputs(t: Table) -> ThrusterInputSpec:
    spec = ThrusterInputSpec(rate_hz=t.number("rate_hz", unit="Hz", positive=True))
    t.finish()
    return spec


def config_to_toml_dict(config: Config) -> dict[str, Any]:
    """The TOML document (plain dicts and lists) that loads back to ``config``."""
    v = config.vehicle
    vehicle: dict[str, Any] = {
        "name": v.name,
        "mass": v.mass,
        "inertia_cg": v.inertia_cg.tolist(),
        "r_b_cg": v.r_b_cg.tolist(),
        "r_b_cb": v.r_b_cb.tolist(),
        "displaced_volume": v.displaced_volume,
        "water_density": v.water_density,
        "gravity": v.gravity,
        "added_mass": v.added_mass.tolist(),
        "linear_damping": v.linear_damping.tolist(),
        "quadratic_damping": v.quadratic_damping.tolist(),
        "thrusters": [
            {
                "name": th.name,
                "position_b": th.position_b.tolist(),
                "direction_b": th.direction_b.tolist(),
                "force_coefficients": list(th.force_coefficients),
                "input_range": [th.input_min, th.input_max],
                "saturation_input": th.saturation_input,
                "time_constant": th.time_constant,
                "input_unit": th.input_unit,
            }
            for th in v.thrusters
        ],
    }
    if v.fins:
        vehicle["fins"] = fins_to_toml(v.fins)
    s = config.sensors
    imu = s.imu
    sensors: dict[str, Any] = {
        "imu": {
            "rate_hz": imu.rate_hz,
            "mounting": _mounting_dict(imu.mounting),
            "gyro_noise": {"density": imu.gyro_noise_density, "unit": "rad/s/sqrt(Hz)"},
            "gyro_bias_random_walk": {
                "density": imu.gyro_bias_random_walk,
                "unit": "rad/s^2/sqrt(Hz)",
            },
            "gyro_bias": {"sigma": imu.gyro_bias_sigma, "unit": "rad/s"},
            "accel_noise": {"density": imu.accel_noise_density, "unit": "m/s^2/sqrt(Hz)"},
            "accel_bias_random_walk": {
                "density": imu.accel_bias_random_walk,
                "unit": "m/s^3/sqrt(Hz)",
            },
            "accel_bias": {"sigma": imu.accel_bias_sigma, "unit": "m/s^2"},
        }
    }
    if s.mag is not None:
        sensors["magnetometer"] = {
            "rate_hz": s.mag.rate_hz,
            "mounting": _mounting_dict(s.mag.mounting),
            "noise": {"sigma": s.mag.noise_sigma, "unit": "T"},
            "field_n": {"value": s.mag.field_n.tolist(), "unit": "T"},
            "hard_iron": {"value": s.mag.hard_iron.tolist(), "unit": "T"},
            "soft_iron": s.mag.soft_iron.tolist(),
        }
    if s.dvl is not None:
        sensors["dvl"] = {
            "rate_hz": s.dvl.rate_hz,
            "mounting": _mounting_dict(s.dvl.mounting),
            "noise": {"sigma": s.dvl.noise_sigma, "unit": "m/s"},
            "beam_tilt_deg": math.degrees(s.dvl.beam_tilt),
            "beam_count": s.dvl.beam_count,
            "range_noise": {"sigma": s.dvl.range_sigma, "unit": "m"},
        }
        if s.dvl.beam_azimuths is not None:
            sensors["dvl"]["beam_azimuths_deg"] = np.rad2deg(s.dvl.beam_azimuths).tolist()
        if s.dvl.beam_directions is not None:
            sensors["dvl"]["beam_directions"] = np.asarray(s.dvl.beam_directions).tolist()
    if s.depth is not None:
        sensors["depth"] = {
            "rate_hz": s.depth.rate_hz,
            "mounting": _mounting_dict(s.depth.mounting),
            "noise": {"sigma": s.depth.noise_sigma, "unit": "Pa"},
            "water_density": s.depth.water_density,
            "atmospheric_pressure": {"value": s.depth.atmospheric_pressure, "unit": "Pa"},
        }
    if s.thrusters is not None:
        sensors["thrusters"] = {"rate_hz": s.thrusters.rate_hz}
    if s.ahrs is not None:
        sensors["ahrs"] = ahrs_to_toml(s.ahrs, _mounting_dict(s.ahrs.mounting))
    if s.heading_source is not HeadingSource.AUTO:
        sensors["heading_source"] = s.heading_source.value
    document: dict[str, Any] = {"vehicle": vehicle, "sensors": sensors}
    if config.topics:
        document["topics"] = topics_to_toml(config.topics)
    if config.origin is not None:
        document["origin"] = {
            "latitude_deg": config.origin.latitude_deg,
            "longitude_deg": config.origin.longitude_deg,
            "surface_height": config.origin.height_m,
        }
        if config.origin.magnetic_declination_deg is not None:
            document["origin"]["magnetic_declination_deg"] = config.origin.magnetic_declination_deg
    document.update(tuning_to_toml(config.tuning))
    document.update(limits_to_toml(config.limits))
    return document


#: Decimals of the mounting angles written back, deg: the rounding noise of the rotation
#: matrix (about 1e-14 deg) is not written.
_ANGLE_DECIMALS = 9


def _mounting_dict(mounting: Mounting) -> dict[str, Any]:
    return {
        "rpy_deg": [
            round(float(a), _ANGLE_DECIMALS) + 0.0  # + 0.0: no -0.0
            for a in np.rad2deg(R_to_rpy(mounting.R_b_s))
        ],
        "t_b": mounting.t_b_s.tolist(),
    }
