"""Ingestion speed: IMU messages per second, and the cost of camera data in the same bag.

Run by hand (never in tests)::

    /tmp/venv/bin/python scripts/bench_ingest.py

1. IMU throughput: a bag of ``--imu-messages`` sensor_msgs/Imu messages per
   format (ROS 1, ROS 2 sqlite3, ROS 2 mcap), read four ways: rosbags' raw
   message iteration (no deserialisation), rosbags deserialisation of every
   message, a per-message loop over deserialised messages into column buffers
   (hydronav's FieldDecoder), and ``read_mission`` (the whole ingestion,
   validation included). Rates are messages per second, best of ``--repeat``.
2. Camera cost: a ``--mission-s`` mission (IMU and magnetometer 100 Hz, DVL and
   depth 10 Hz, thrusters 20 Hz) written twice, without and with ``--image-gb``
   of sensor_msgs/Image messages at 10 Hz interleaved; ``read_mission`` time of
   both and the extra time in percent (target < 10 %); the same for rosbags' own
   iteration over the navigation connections (no decoding), for comparison.

Bags are written into a temporary folder under ``--workdir`` and removed.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from smoother.bag import read_mission
from smoother.bag.decoders import FieldDecoder
from smoother.config.loader import load_config
from smoother.config.model import Config
from smoother.config.packaged import packaged_vehicle_path
from smoother.config.topics import parse_topics

NS = 1_000_000_000
EPOCH_NS = 1_704_067_200 * NS
FORMATS = ("ros1", "sqlite3", "mcap")
#: Camera-cost formats: the three, plus mcap with zstd chunk compression (the simulator's).
CAMERA_FORMATS = (*FORMATS, "mcap-zstd")
IMU_PATHS = (
    "angular_velocity.x",
    "angular_velocity.y",
    "angular_velocity.z",
    "linear_acceleration.x",
    "linear_acceleration.y",
    "linear_acceleration.z",
)
NAVIGATION_TOPICS = ("/imu/data", "/imu/mag", "/dvl/twist", "/pressure", "/thrusters/input")
TOPICS: dict[str, dict[str, Any]] = {
    "imu": {"topic": "/imu/data"},
    "magnetometer": {"topic": "/imu/mag"},
    "dvl": {"topic": "/dvl/twist"},
    "depth": {"topic": "/pressure"},
    "thrusters": {"topic": "/thrusters/input", "stamp": "log"},
}


class Messages:
    """Serialised messages of one format, built from templates (only stamps and values change)."""

    def __init__(self, fmt: str) -> None:
        self.ros1 = fmt == "ros1"
        self.ts: Typestore = get_typestore(Stores.ROS1_NOETIC if self.ros1 else Stores.ROS2_HUMBLE)
        self._serialize = self.ts.serialize_ros1 if self.ros1 else self.ts.serialize_cdr
        self._seq = 0

    def _new(self, msgtype: str, **fields: Any) -> Any:
        return self.ts.types[msgtype](**fields)

    def _header(self, t_ns: int, frame: str) -> Any:
        stamp = self._new("builtin_interfaces/msg/Time", sec=t_ns // NS, nanosec=t_ns % NS)
        if self.ros1:
            self._seq += 1
            return self._new("std_msgs/msg/Header", seq=self._seq, stamp=stamp, frame_id=frame)
        return self._new("std_msgs/msg/Header", stamp=stamp, frame_id=frame)

    def _vec(self, x: float, y: float, z: float) -> Any:
        return self._new("geometry_msgs/msg/Vector3", x=x, y=y, z=z)

    def imu(self, t_ns: int, k: int) -> bytes:
        cov = np.zeros(9)
        msg = self._new(
            "sensor_msgs/msg/Imu",
            header=self._header(t_ns, "imu_link"),
            orientation=self._new("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=cov,
            angular_velocity=self._vec(0.01 * np.sin(k), 0.02, 0.03),
            angular_velocity_covariance=cov,
            linear_acceleration=self._vec(0.1, 0.0, 9.81 + 0.01 * np.cos(k)),
            linear_acceleration_covariance=cov,
        )
        return bytes(self._serialize(msg, "sensor_msgs/msg/Imu"))

    def mag(self, t_ns: int) -> bytes:
        msg = self._new(
            "sensor_msgs/msg/MagneticField",
            header=self._header(t_ns, "imu_link"),
            magnetic_field=self._vec(15.6e-6, -1.1e-6, -48e-6),
            magnetic_field_covariance=np.zeros(9),
        )
        return bytes(self._serialize(msg, "sensor_msgs/msg/MagneticField"))

    def dvl(self, t_ns: int) -> bytes:
        cov = np.zeros(36)
        cov[[0, 7, 14]] = 1e-4
        twist = self._new(
            "geometry_msgs/msg/Twist", linear=self._vec(0.5, 0.0, 0.0), angular=self._vec(0, 0, 0)
        )
        msg = self._new(
            "geometry_msgs/msg/TwistWithCovarianceStamped",
            header=self._header(t_ns, "dvl_link"),
            twist=self._new("geometry_msgs/msg/TwistWithCovariance", twist=twist, covariance=cov),
        )
        return bytes(self._serialize(msg, "geometry_msgs/msg/TwistWithCovarianceStamped"))

    def pressure(self, t_ns: int) -> bytes:
        msg = self._new(
            "sensor_msgs/msg/FluidPressure",
            header=self._header(t_ns, "pressure"),
            fluid_pressure=101325.0 + 49050.0,
            variance=0.0,
        )
        return bytes(self._serialize(msg, "sensor_msgs/msg/FluidPressure"))

    def thrusters(self, n: int) -> bytes:
        layout = self._new("std_msgs/msg/MultiArrayLayout", dim=[], data_offset=0)
        msg = self._new("std_msgs/msg/Float64MultiArray", layout=layout, data=np.full(n, 10.0))
        return bytes(self._serialize(msg, "std_msgs/msg/Float64MultiArray"))

    def image(self, t_ns: int, size: int, pixels: np.ndarray) -> bytes:
        width = size // 3
        msg = self._new(
            "sensor_msgs/msg/Image",
            header=self._header(t_ns, "camera"),
            height=1,
            width=width,
            encoding="rgb8",
            is_bigendian=0,
            step=3 * width,
            data=pixels,
        )
        return bytes(self._serialize(msg, "sensor_msgs/msg/Image"))


Stream = Iterator[tuple[str, str, int, bytes]]


def write_bag(path: Path, fmt: str, ts: Typestore, stream: Stream) -> Path:
    """Write ``(topic, type, log_ns, data)`` tuples (in log-time order) as a bag of ``fmt``."""
    connections: dict[str, Any] = {}
    writer: Ros1Writer | Ros2Writer
    if fmt == "ros1":
        writer = Ros1Writer(path)
    else:
        plugin = StoragePlugin.SQLITE3 if fmt == "sqlite3" else StoragePlugin.MCAP
        writer = Ros2Writer(path, version=9, storage_plugin=plugin)
        if fmt == "mcap-zstd":
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        for topic, msgtype, log_ns, data in stream:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=ts)
            writer.write(connections[topic], log_ns, data)
    return path


def imu_stream(messages: Messages, count: int) -> Stream:
    for k in range(count):
        t = EPOCH_NS + k * 10_000_000
        yield "/imu/data", "sensor_msgs/msg/Imu", t + 2_000_000, messages.imu(t, k)


def mission_stream(
    messages: Messages, duration_s: float, thrusters: int, image_bytes: int
) -> Stream:
    """A mission at 100 Hz ticks; images at 10 Hz when ``image_bytes`` > 0."""
    ticks = round(duration_s * 100)
    image_size = image_bytes // max(1, ticks // 10)
    pixels = np.zeros(3 * (image_size // 3), dtype=np.uint8)
    thruster_data = messages.thrusters(thrusters)
    for k in range(ticks):
        t = EPOCH_NS + k * 10_000_000
        yield "/imu/data", "sensor_msgs/msg/Imu", t + 2_000_000, messages.imu(t, k)
        yield "/imu/mag", "sensor_msgs/msg/MagneticField", t + 2_000_000, messages.mag(t)
        if k % 5 == 0:
            yield "/thrusters/input", "std_msgs/msg/Float64MultiArray", t + 1_000, thruster_data
        if k % 10 == 3:
            yield "/pressure", "sensor_msgs/msg/FluidPressure", t + 3_000_000, messages.pressure(t)
        if k % 10 == 7:
            yield (
                "/dvl/twist",
                "geometry_msgs/msg/TwistWithCovarianceStamped",
                t + 5_000_000,
                messages.dvl(t),
            )
        if image_bytes and k % 10 == 5:
            data = messages.image(t, image_size, pixels)
            yield "/camera/image_raw", "sensor_msgs/msg/Image", t + 20_000_000, data


def best_of(repeat: int, run: Callable[[], object]) -> tuple[float, float]:
    """Shortest wall time and shortest CPU time (user + system) of ``repeat`` runs, s."""
    wall, cpu = [], []
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        run()
        cpu.append(time.process_time() - start_cpu)
        wall.append(time.perf_counter() - start)
    return min(wall), min(cpu)


def alternating(repeat: int, runs: list[Callable[[], object]]) -> list[tuple[float, float]]:
    """Best wall and CPU times of each run, the runs taking turns (load drift hits all alike)."""
    best = [(float("inf"), float("inf"))] * len(runs)
    for _ in range(repeat):
        for i, run in enumerate(runs):
            wall, cpu = best_of(1, run)
            best[i] = (min(best[i][0], wall), min(best[i][1], cpu))
    return best


def raw_read(path: Path) -> None:
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for _ in reader.messages():
            pass


def rosbags_navigation_read(path: Path) -> None:
    """rosbags' own iteration over the navigation connections (no decoding)."""
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        wanted = [c for c in reader.connections if c.topic in NAVIGATION_TOPICS]
        for _ in reader.messages(connections=wanted):
            pass


def deserialize_all(path: Path) -> None:
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)


def field_decoder_loop(path: Path) -> None:
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        store = reader.typestore
        deserialize = store.deserialize_cdr if reader.is2 else store.deserialize_ros1
        decoder = FieldDecoder(
            "/imu/data",
            partial(deserialize, typename="sensor_msgs/msg/Imu"),
            IMU_PATHS,
            header=True,
        )
        for _, log_ns, raw in reader.messages():
            decoder.feed(log_ns, raw)
        decoder.finish()


def config_with(topics: dict[str, dict[str, Any]]) -> Config:
    base = load_config(packaged_vehicle_path("falcon"))
    return dataclasses.replace(base, topics=parse_topics(topics, "bench"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--imu-messages", type=int, default=200_000)
    parser.add_argument("--mission-s", type=float, default=300.0)
    parser.add_argument("--image-gb", type=float, default=1.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--formats", nargs="+", default=list(CAMERA_FORMATS), choices=CAMERA_FORMATS
    )
    parser.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()))
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="bench-ingest-", dir=args.workdir))
    try:
        imu_config = config_with({"imu": {"topic": "/imu/data"}})
        mission_config = config_with(TOPICS)
        thrusters = len(mission_config.vehicle.thrusters)
        print(f"IMU throughput, {args.imu_messages} messages, messages/s (best of {args.repeat})")
        if args.imu_messages <= 0:
            print("(skipped)")
        columns = ("raw read", "deserialise", "loop+buffers", "read_mission")
        print(f"{'format':10} " + " ".join(f"{c:>12}" for c in columns) + "   (wall; CPU)")
        for fmt in [f for f in args.formats if f in FORMATS and args.imu_messages > 0]:
            messages = Messages(fmt)
            name = "imu.bag" if fmt == "ros1" else f"imu-{fmt}"
            stream = imu_stream(messages, args.imu_messages)
            path = write_bag(folder / name, fmt, messages.ts, stream)
            runs = [
                best_of(args.repeat, partial(raw_read, path)),
                best_of(args.repeat, partial(deserialize_all, path)),
                best_of(args.repeat, partial(field_decoder_loop, path)),
                best_of(args.repeat, partial(read_mission, [path], imu_config)),
            ]
            n = args.imu_messages
            print(f"{fmt:10} " + " ".join(f"{n / wall:>12,.0f}" for wall, _ in runs))
            print(f"{'':10} " + " ".join(f"{n / cpu:>12,.0f}" for _, cpu in runs))
        print()
        image_bytes = int(args.image_gb * 1e9)
        print(
            f"camera cost: {args.mission_s:g} s mission, +{args.image_gb:g} GB of "
            f"sensor_msgs/Image at 10 Hz; read_mission, best of {args.repeat}"
        )
        header = ("nav only s", "with images s", "extra s", "extra %", "bag GB")
        print(f"{'format':10} {'reading':13} {'clock':5} " + " ".join(f"{h:>13}" for h in header))
        for fmt in args.formats:
            paths = []
            for with_images in (False, True):
                messages = Messages(fmt)
                stem = f"mission-{fmt}-{'img' if with_images else 'nav'}"
                paths.append(
                    write_bag(
                        folder / (f"{stem}.bag" if fmt == "ros1" else stem),
                        fmt,
                        messages.ts,
                        mission_stream(
                            messages, args.mission_s, thrusters, image_bytes if with_images else 0
                        ),
                    )
                )
            files = list(paths[1].rglob("*")) if paths[1].is_dir() else [paths[1]]
            size = sum(f.stat().st_size for f in files) / 1e9
            runs = alternating(
                args.repeat,
                [partial(read_mission, [p], mission_config) for p in paths]
                + [partial(rosbags_navigation_read, p) for p in paths],
            )
            for reading, (nav, img) in (("read_mission", runs[0:2]), ("rosbags", runs[2:4])):
                for clock, a, b in (("wall", nav[0], img[0]), ("CPU", nav[1], img[1])):
                    values = (
                        f"{a:.3f}",
                        f"{b:.3f}",
                        f"{b - a:+.3f}",
                        f"{100 * (b / a - 1):+.1f}",
                        f"{size:.2f}",
                    )
                    label = f"{fmt:10} {reading:13} {clock:5} "
                    print(label + " ".join(f"{v:>13}" for v in values))
            for stale in folder.glob(f"mission-{fmt}-*"):
                shutil.rmtree(stale) if stale.is_dir() else stale.unlink()
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
