"""Per-mission configuration overrides: the deep-merge rule."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from smoother.batch.overrides import deep_merge, merged_document
from smoother.errors import ConfigError


def test_tables_merge_and_other_values_replace() -> None:
    base: dict[str, Any] = {
        "vehicle": {"mass": 1.0, "thrusters": [{"name": "a"}, {"name": "b"}]},
        "sensors": {"dvl": {"rate_hz": 8.0, "mounting": {"t_b": [0, 0, 0.3]}}},
    }
    override = {
        "vehicle": {"thrusters": [{"name": "c"}]},
        "sensors": {"dvl": {"mounting": {"t_b": [0.1, 0, 0.3]}}},
    }
    merged = deep_merge(base, override)
    assert merged == {
        "vehicle": {"mass": 1.0, "thrusters": [{"name": "c"}]},
        "sensors": {"dvl": {"rate_hz": 8.0, "mounting": {"t_b": [0.1, 0, 0.3]}}},
    }
    assert base["vehicle"]["thrusters"] == [{"name": "a"}, {"name": "b"}]  # inputs untouched
    merged["sensors"]["dvl"]["rate_hz"] = 1.0
    assert base["sensors"]["dvl"]["rate_hz"] == 8.0


def test_files_apply_in_order_later_wins(tmp_path: Path) -> None:
    first, second = tmp_path / "hydronav.toml", tmp_path / "m.hydronav.toml"
    first.write_text("[vehicle]\nmass = 2.0\nname = 'folder'\n")
    second.write_text("[vehicle]\nmass = 3.0\n")
    assert merged_document({"vehicle": {"mass": 1.0}}, (first, second)) == {
        "vehicle": {"mass": 3.0, "name": "folder"}
    }


def test_bad_override_names_its_file(tmp_path: Path) -> None:
    bad = tmp_path / "m.hydronav.toml"
    bad.write_text("[vehicle\n")
    with pytest.raises(ConfigError, match=r"m\.hydronav\.toml: not valid TOML"):
        merged_document({}, (bad,))
