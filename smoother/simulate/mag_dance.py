"""A magnetometer calibration recording: the sensor turned through attitudes on its own.

Before a mission the magnetometer (in its housing on the vehicle) is turned by hand or on a
cradle and recorded alone. Two dances, each of ``rate_hz`` magnetometer samples:

- ``mag-dance``: roll, pitch and yaw sweep at rates without a common period
  (``yaw = 2 pi t / 40 s``, ``pitch = 80 deg sin(2 pi t / 57 s)``, ``roll = 170 deg
  sin(2 pi t / 83 s)``), so that three minutes cover the sphere of field directions;
- ``mag-dance-yaw``: level, yaw only (one turn per 60 s), what an ROV that cannot tumble
  gives: the calibration's fallback case.

The recording holds ``/imu/mag`` (sensor_msgs/MagneticField) and, with ``with_imu``, the
IMU's ``/imu/data`` too, in the simulator's conventions (:mod:`smoother.simulate.messages`).
The truth iron is the configured one with :class:`Iron` on top; ``config.toml`` holds only
``[sensors.magnetometer]``, ``[topics.magnetometer]`` (and the IMU's), as configured
before calibration; ``scenario.json`` records the truth.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

from smoother.config.loader import config_to_toml_dict
from smoother.config.model import Config, Convention, TopicSpec
from smoother.errors import OutputError, ScenarioError
from smoother.output import atomic_output_dir
from smoother.rotations import R_FLU_FRD, rpy_to_R, so3_log
from smoother.sensors import accelerometer, gyroscope, magnetometer
from smoother.simulate.messages import IMU_TOPIC, IMU_TYPE, MAG_TOPIC, MAG_TYPE, make_typestore
from smoother.simulate.options import DANCES, BagFormat
from smoother.simulate.timing import EPOCH_NS

FloatArray = NDArray[np.float64]

DEFAULT_DURATION_S = 180.0
_IRON_STREAM = 34
_FLU = np.diag(R_FLU_FRD)


@dataclass(frozen=True)
class Iron:
    """Uncalibrated iron added to the configured: ``hard_iron`` (3,) T, ``soft_iron`` (3, 3)."""

    hard_iron: FloatArray
    soft_iron: FloatArray

    @classmethod
    def drawn(cls, seed: int, hard_fraction: float, soft_fraction: float, field: float) -> Iron:
        """Hard iron of ``hard_fraction`` of the field ``field`` (T) in a random direction; soft
        iron ``I + S`` with ``S`` symmetric, its eigenvalues ``+-soft_fraction`` and in
        between, on random axes. Reproducible from ``seed``."""
        if not (0.0 <= hard_fraction < 1.0 and 0.0 <= soft_fraction < 0.5):
            raise ScenarioError(
                f"iron {hard_fraction}:{soft_fraction}: give HARD:SOFT fractions with "
                "0 <= HARD < 1 and 0 <= SOFT < 0.5"
            )
        rng = np.random.default_rng([seed, _IRON_STREAM])
        direction = rng.normal(size=3)
        hard = hard_fraction * field * direction / np.linalg.norm(direction)
        axes, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        eigenvalues = soft_fraction * np.array([1.0, rng.uniform(-1.0, 1.0), -1.0])
        soft = np.eye(3) + axes @ np.diag(eigenvalues) @ axes.T
        return cls(hard_iron=hard, soft_iron=soft)


def dance_attitudes(name: str, t_s: FloatArray) -> FloatArray:
    """``R_nb`` (N, 3, 3) of the dance ``name`` at ``t_s`` (module docstring)."""
    yaw_period = 60.0 if name == "mag-dance-yaw" else 40.0
    yaw = 2.0 * math.pi * t_s / yaw_period
    if name == "mag-dance-yaw":
        pitch = roll = np.zeros_like(t_s)
    else:
        pitch = math.radians(80.0) * np.sin(2.0 * math.pi * t_s / 57.0)
        roll = math.radians(170.0) * np.sin(2.0 * math.pi * t_s / 83.0)
    return np.array([rpy_to_R(r, p, y) for r, p, y in zip(roll, pitch, yaw, strict=True)])


def write_dance(
    folder: Path,
    name: str,
    *,
    seed: int,
    config: Config,
    iron: Iron,
    duration_s: float = DEFAULT_DURATION_S,
    with_imu: bool = False,
    bag_format: BagFormat = BagFormat.ROS2_MCAP,
) -> Path:
    """Write the dance ``name`` to ``folder`` (which must not exist): the bag,
    ``config.toml`` and ``scenario.json``. Returns the bag's path."""
    if name not in DANCES:
        raise ScenarioError(f"unknown dance {name!r}: choose one of {', '.join(DANCES)}")
    mag_spec = config.sensors.mag
    if mag_spec is None:
        raise ScenarioError("the configuration has no [sensors.magnetometer] to dance with")
    if not (math.isfinite(duration_s) and duration_s > 10.0):
        raise ScenarioError(f"dance duration must be more than 10 s, got {duration_s!r}")
    rate = mag_spec.rate_hz
    t_s = np.arange(round(duration_s * rate)) / rate
    R_nb = dance_attitudes(name, t_s)
    truth = replace(
        mag_spec,
        hard_iron=mag_spec.hard_iron + iron.hard_iron,
        soft_iron=iron.soft_iron @ mag_spec.soft_iron,
    )
    rng = np.random.default_rng([seed, _IRON_STREAM + 1])
    field = magnetometer(R_nb, truth) + rng.normal(0.0, mag_spec.noise_sigma, (t_s.shape[0], 3))
    t_ns = EPOCH_NS + np.round(t_s * 1e9).astype(np.int64)
    imu = _imu_samples(R_nb, t_s, config, rng) if with_imu else None
    topics = {"magnetometer": TopicSpec("magnetometer", MAG_TOPIC, MAG_TYPE, Convention.ENU_FLU)}
    if with_imu:
        topics["imu"] = TopicSpec("imu", IMU_TOPIC, IMU_TYPE, Convention.ENU_FLU)
    with atomic_output_dir(Path(folder)) as staging:
        bag = staging / bag_format.bag_name()
        _write_bag(bag, bag_format, t_ns=t_ns, field=field, sigma=mag_spec.noise_sigma, imu=imu)
        (staging / "config.toml").write_text(_config_text(config, topics), encoding="utf-8")
        record = {
            "scenario": name,
            "seed": seed,
            "duration_s": duration_s,
            "magnetometer": {
                "hard_iron_T": truth.hard_iron.tolist(),
                "soft_iron": truth.soft_iron.tolist(),
                "R_b_mag": truth.mounting.R_b_s.tolist(),
            },
        }
        (staging / "scenario.json").write_text(json.dumps(record, indent=2) + "\n", "utf-8")
    return Path(folder) / bag_format.bag_name()


def _imu_samples(
    R_nb: FloatArray, t_s: FloatArray, config: Config, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """Gyro and accelerometer of the turning IMU at the magnetometer's instants (noisy)."""
    imu = config.sensors.imu
    steps = np.array([so3_log(a.T @ b) for a, b in itertools.pairwise(R_nb)])
    omega_b = np.vstack([steps, steps[-1:]]) / np.diff(t_s).mean()
    zeros = np.zeros_like(omega_b)
    gyro = gyroscope(omega_b, imu.mounting) + rng.normal(0.0, imu.gyro_sigma, omega_b.shape)
    accel = accelerometer(R_nb, zeros, zeros, zeros, imu.mounting, config.vehicle.gravity)
    return gyro, accel + rng.normal(0.0, imu.accel_sigma, accel.shape)


def _config_text(config: Config, topics: dict[str, TopicSpec]) -> str:
    """The dance's configuration: the magnetometer (and the IMU) tables of ``config``."""
    import tomli_w

    document = config_to_toml_dict(replace(config, topics=topics))
    sensors = {k: v for k, v in document["sensors"].items() if k in topics}
    text = tomli_w.dumps({"sensors": sensors, "topics": document["topics"]})
    return (
        "# magnetometer calibration recording (simulated): the sensors before calibration\n" + text
    )


def _write_bag(
    path: Path,
    bag_format: BagFormat,
    *,
    t_ns: NDArray[np.int64],
    field: FloatArray,
    sigma: float,
    imu: tuple[FloatArray, FloatArray] | None,
) -> None:
    typestore = make_typestore(bag_format.is_ros1)
    types = typestore.types
    serialize = typestore.serialize_ros1 if bag_format.is_ros1 else typestore.serialize_cdr
    writer: Ros1Writer | Ros2Writer
    if bag_format.is_ros1:
        writer = Ros1Writer(path)
    else:
        plugin = StoragePlugin.MCAP if bag_format is BagFormat.ROS2_MCAP else StoragePlugin.SQLITE3
        writer = Ros2Writer(path, version=9, storage_plugin=plugin)
        if bag_format is BagFormat.ROS2_MCAP:
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    vector, header, time = (
        types["geometry_msgs/msg/Vector3"],
        types["std_msgs/msg/Header"],
        types["builtin_interfaces/msg/Time"],
    )

    def stamp(t: int, frame: str) -> Any:
        when = time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
        if bag_format.is_ros1:
            return header(seq=0, stamp=when, frame_id=frame)
        return header(stamp=when, frame_id=frame)

    try:
        writer.open()
        mag_connection = writer.add_connection(MAG_TOPIC, MAG_TYPE, typestore=typestore)
        imu_connection = (
            None if imu is None else writer.add_connection(IMU_TOPIC, IMU_TYPE, typestore=typestore)
        )
        covariance = np.diag(np.full(3, sigma**2)).ravel()
        unknown = np.zeros(9)
        unknown[0] = -1.0
        for k, (t, m) in enumerate(zip(t_ns.tolist(), (field * _FLU).tolist(), strict=True)):
            message = types[MAG_TYPE](
                header=stamp(t, "imu_link"),
                magnetic_field=vector(x=m[0], y=m[1], z=m[2]),
                magnetic_field_covariance=covariance,
            )
            writer.write(mag_connection, t, bytes(serialize(message, MAG_TYPE)))
            if imu is not None and imu_connection is not None:
                w, f = (imu[0][k] * _FLU).tolist(), (imu[1][k] * _FLU).tolist()
                reading = types[IMU_TYPE](
                    header=stamp(t, "imu_link"),
                    orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                    orientation_covariance=unknown,
                    angular_velocity=vector(x=w[0], y=w[1], z=w[2]),
                    angular_velocity_covariance=np.zeros(9),
                    linear_acceleration=vector(x=f[0], y=f[1], z=f[2]),
                    linear_acceleration_covariance=np.zeros(9),
                )
                writer.write(imu_connection, t, bytes(serialize(reading, IMU_TYPE)))
        writer.close()
    except OSError as err:
        raise OutputError(f"cannot write bag {path}: {err}") from err
