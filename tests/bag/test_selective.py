"""Index-based reading yields exactly the messages rosbags yields, in log-time order."""

from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from ruamel.yaml import YAML

from smoother.bag.reader import open_bags
from smoother.bag.selective import selected_messages
from tests.bag.bagkit import Message, MessageMaker, nav_mission, write_bag

CAMERA = "/camera/image_raw"


def _messages(fmt: str) -> tuple[MessageMaker, list[Message]]:
    maker = MessageMaker(fmt)
    messages, _ = nav_mission(maker, duration_s=2.0)
    images = [
        Message(CAMERA, "sensor_msgs/msg/Image", m.log_ns + 7, maker.image(m.log_ns, 300_000))
        for m in messages
        if m.topic == "/dvl/twist"
    ]
    return maker, messages + images


def _write(path: Path, fmt: str, compression: str | None) -> Path:
    maker, messages = _messages(fmt)
    store = maker.ts
    writer: Ros1Writer | Ros2Writer
    if fmt == "ros1":
        writer = Ros1Writer(path)
        if compression:
            writer.set_compression(Ros1Writer.CompressionFormat[compression])
        serialize = store.serialize_ros1
    else:
        plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
        writer = Ros2Writer(path, version=9, storage_plugin=plugin)
        if compression:
            writer.set_compression(CompressionMode[compression], CompressionFormat.ZSTD)
        serialize = store.serialize_cdr
    connections = {}
    with writer:
        for m in sorted(messages, key=lambda m: m.log_ns):
            if m.topic not in connections:
                connections[m.topic] = writer.add_connection(m.topic, m.msgtype, typestore=store)
            writer.write(connections[m.topic], m.log_ns, serialize(m.msg, m.msgtype))
    return path


CASES = [
    ("ros1", None),
    ("ros1", "LZ4"),
    ("ros1", "BZ2"),
    ("mcap", None),
    ("mcap", "STORAGE"),
    ("mcap", "MESSAGE"),
    ("sqlite3", None),
    ("sqlite3", "FILE"),
]


@pytest.mark.parametrize(("fmt", "compression"), CASES)
def test_same_messages_as_rosbags(tmp_path, fmt, compression):
    name = f"bag-{compression or 'none'}" + (".bag" if fmt == "ros1" else "")
    path = _write(tmp_path / name, fmt, compression)
    with open_bags([path]) as bags:
        wanted = [c for c in bags.reader.connections if c.topic != CAMERA]
        expected = [(c.topic, t, bytes(d)) for c, t, d in bags.reader.messages(connections=wanted)]
        got = [(c.topic, t, d) for c, t, d in selected_messages(bags, wanted)]
    assert len(got) == len(expected) > 0
    assert [t for _, t, _ in got] == [t for _, t, _ in expected]
    assert sorted(got) == sorted(expected)
    assert CAMERA not in {topic for topic, _, _ in got}


def test_split_files_and_a_bare_mcap_file(tmp_path):
    first = _write(tmp_path / "a", "mcap", None)
    second = _write(tmp_path / "b", "mcap", "STORAGE")
    bare = next(first.glob("*.mcap"))
    for paths in ([first, second], [bare]):
        with open_bags(paths) as bags:
            wanted = [c for c in bags.reader.connections if c.topic != CAMERA]
            expected = sorted(
                (c.topic, t, bytes(d)) for c, t, d in bags.reader.messages(connections=wanted)
            )
            got = sorted((c.topic, t, d) for c, t, d in selected_messages(bags, wanted))
        assert got == expected


def test_a_bag_folder_split_into_several_mcap_files(tmp_path, monkeypatch):
    """rosbag2 splits long recordings into several storage files listed in metadata.yaml."""
    _, messages = _messages("mcap")
    cut = sorted(m.log_ns for m in messages)[len(messages) // 2]
    halves = ([m for m in messages if m.log_ns < cut], [m for m in messages if m.log_ns >= cut])
    parts = [write_bag(tmp_path / f"p{i}", "mcap", half) for i, half in enumerate(halves)]
    folder = tmp_path / "split"
    folder.mkdir()
    yaml = YAML(typ="safe")
    meta = []
    for part in parts:
        storage = next(part.glob("*.mcap"))
        storage.rename(folder / storage.name)
        meta.append(yaml.load((part / "metadata.yaml").read_text())["rosbag2_bagfile_information"])
    start = meta[0]["starting_time"]["nanoseconds_since_epoch"]
    end = max(
        m["starting_time"]["nanoseconds_since_epoch"] + m["duration"]["nanoseconds"] for m in meta
    )
    counts: dict[str, int] = {}
    topics: dict[str, dict[str, object]] = {}
    for m in meta:
        for t in m["topics_with_message_count"]:
            name = t["topic_metadata"]["name"]
            counts[name] = counts.get(name, 0) + t["message_count"]
            topics[name] = t
    info = {
        **meta[0],
        "relative_file_paths": [f"{p.name}.mcap" for p in parts],
        "files": [f for m in meta for f in m["files"]],
        "message_count": sum(m["message_count"] for m in meta),
        "duration": {"nanoseconds": end - start},
        "topics_with_message_count": [
            {**t, "message_count": counts[name]} for name, t in topics.items()
        ],
    }
    with (folder / "metadata.yaml").open("w") as stream:
        yaml.dump({"rosbag2_bagfile_information": info}, stream)
    with open_bags([folder]) as bags:
        wanted = [c for c in bags.reader.connections if c.topic != CAMERA]
        expected = sorted(
            (c.topic, t, bytes(d)) for c, t, d in bags.reader.messages(connections=wanted)
        )
        monkeypatch.setattr(bags.reader, "messages", None)  # the indexes must do it alone
        got = [(c.topic, t, d) for c, t, d in selected_messages(bags, wanted)]
    assert sorted(got) == expected
    assert len(got) == sum(1 for m in messages if m.topic != CAMERA)
    assert [t for _, t, _ in got] == sorted(t for _, t, _ in got)
