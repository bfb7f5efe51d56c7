"""Per-mission configuration: the base ``--config`` with partial TOML overrides merged in.

Deep merge: a table in the override merges into the same table of the base,
key by key, recursively; any other value (number, string, array, array of
tables such as ``[[vehicle.thrusters]]``) replaces the base value whole. Files
are applied in the order discovery lists them (general first), so the most
specific file wins. The result is validated like any configuration file.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

from smoother.errors import ConfigError


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """A new document: ``override`` merged over ``base`` (inputs are not modified)."""
    merged = copy.deepcopy(base)
    for key, value in override.items():
        current = merged.get(key)
        if isinstance(value, dict) and isinstance(current, dict):
            merged[key] = deep_merge(current, value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def read_toml(path: Path) -> dict[str, Any]:
    """Parse one TOML file; ConfigError names the file on any problem."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ConfigError(f"{path}: cannot read the configuration file: {err.strerror}") from err
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from err


def merged_document(base: dict[str, Any], overrides: tuple[Path, ...]) -> dict[str, Any]:
    """``base`` with every file of ``overrides`` merged over it in order."""
    document = base
    for path in overrides:
        document = deep_merge(document, read_toml(path))
    return document
