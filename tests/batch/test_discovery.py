"""Mission discovery: ROS 1 bags, split bags, ROS 2 folders, overrides, stable unique ids."""

from __future__ import annotations

from pathlib import Path

import pytest

from smoother.batch.discovery import discover_missions
from smoother.errors import BagError
from tests.batch.conftest import write_bag


def _ros2(folder: Path, *storage: str) -> None:
    folder.mkdir(parents=True)
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    for name in storage:
        (folder / name).write_bytes(b"x")


def test_finds_each_kind_with_relative_ids(tmp_path: Path) -> None:
    root = tmp_path / "archive"
    write_bag(root / "a.bag")
    for i in range(11):
        write_bag(root / "sub" / f"b_{i}.bag")
    write_bag(root / "sub" / "dive_1.bag")
    write_bag(root / "sub" / "dive_3.bag")
    write_bag(root / "c.bag")
    write_bag(root / "c_0.bag")
    _ros2(root / "ros2" / "m1", "m1_0.mcap", "m1_1.mcap")
    write_bag(root / "ros2" / "m1" / "inner" / "ignored.bag")
    _ros2(root / "ros2" / "m2", "m2_0.db3")
    (root / "ros2" / "m2" / "notes.txt").write_text("not part of the bag")
    _ros2(root / "not-a-bag")  # metadata.yaml without storage files
    write_bag(root / ".hidden" / "x.bag")
    write_bag(root / ".skip.bag")
    (root / "readme.txt").write_text("hello")

    missions = {m.mission_id: m for m in discover_missions([root])}

    assert sorted(missions) == [
        "a", "c", "c_0", "ros2/m1", "ros2/m2", "sub/b", "sub/dive_1", "sub/dive_3",
    ]  # fmt: skip
    split = missions["sub/b"]
    assert [p.name for p in split.paths] == [f"b_{i}.bag" for i in range(11)]
    assert split.folder_name == "sub__b"
    ros2 = missions["ros2/m1"]
    assert ros2.paths == (root / "ros2" / "m1",)
    assert [p.name for p in ros2.files] == ["m1_0.mcap", "m1_1.mcap", "metadata.yaml"]
    assert [p.name for p in missions["ros2/m2"].files] == ["m2_0.db3", "metadata.yaml"]


def test_ids_do_not_depend_on_where_the_archive_is(tmp_path: Path) -> None:
    for name in ("one", "two"):
        write_bag(tmp_path / name / "archive" / "2024" / "dive.bag")
    ids = [
        [m.mission_id for m in discover_missions([tmp_path / n / "archive"])]
        for n in ("one", "two")
    ]
    assert ids == [["2024/dive"], ["2024/dive"]]


def test_a_root_that_is_a_ros2_folder_is_one_mission_named_after_it(tmp_path: Path) -> None:
    _ros2(tmp_path / "survey-07", "survey-07_0.mcap")
    (mission,) = discover_missions([tmp_path / "survey-07"])
    assert mission.mission_id == "survey-07"


def test_overrides_from_general_to_specific(tmp_path: Path) -> None:
    root = tmp_path / "archive"
    write_bag(root / "sub" / "b_0.bag")
    write_bag(root / "sub" / "b_1.bag")
    write_bag(root / "sub" / "other.bag")
    _ros2(root / "sub" / "m1", "m1_0.mcap")
    for path in ("hydronav.toml", "sub/hydronav.toml", "sub/b.hydronav.toml",
                 "sub/m1.hydronav.toml", "sub/m1/hydronav.toml"):  # fmt: skip
        (root / path).write_text("")
    missions = {m.mission_id: m for m in discover_missions([root])}
    rel = {k: [p.relative_to(root).as_posix() for p in m.overrides] for k, m in missions.items()}
    assert rel == {
        "sub/b": ["hydronav.toml", "sub/hydronav.toml", "sub/b.hydronav.toml"],
        "sub/other": ["hydronav.toml", "sub/hydronav.toml"],
        "sub/m1": ["hydronav.toml", "sub/hydronav.toml", "sub/m1/hydronav.toml",
                   "sub/m1.hydronav.toml"],
    }  # fmt: skip


def test_excluded_output_folder_is_not_searched(tmp_path: Path) -> None:
    write_bag(tmp_path / "a.bag")
    write_bag(tmp_path / "out" / "copy.bag")
    assert [m.mission_id for m in discover_missions([tmp_path], exclude=(tmp_path / "out",))] == [
        "a"
    ]


def test_same_id_from_two_roots_is_an_error(tmp_path: Path) -> None:
    write_bag(tmp_path / "x" / "dive.bag")
    write_bag(tmp_path / "y" / "dive.bag")
    with pytest.raises(BagError, match="common parent"):
        discover_missions([tmp_path / "x", tmp_path / "y"])


def test_empty_archive_and_missing_folder_are_errors(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no missions found"):
        discover_missions([tmp_path / "empty"])
    with pytest.raises(BagError, match="not a folder"):
        discover_missions([tmp_path / "missing"])
