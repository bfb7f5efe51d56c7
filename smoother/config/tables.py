"""Typed access to one TOML table, with one-line errors that name the key and the fix.

Every value is read through a :class:`Table`, which knows the file and the
dotted key path; :meth:`Table.finish` rejects keys nobody asked for (with a
suggestion for likely typos), so a misspelt key never silently falls back to a
default.
"""

from __future__ import annotations

import difflib
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smoother.config.units import Quantity, accepted_units, unit_factor
from smoother.errors import ConfigError

FloatArray = NDArray[np.float64]
_MISSING = object()
#: Largest integer a configuration value may be (counts, indices).
MAX_INTEGER = 2**31 - 1
#: Characters of a bad value quoted in an error message.
_BRIEF = 60


def _finite(value: float) -> bool:
    """Whether a TOML number is finite as a float (a 400-digit integer is not)."""
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _brief(value: Any) -> str:
    """``repr(value)``, cut to :data:`_BRIEF` characters (a hostile value may be huge)."""
    text = repr(value) if not isinstance(value, int) or abs(value) < 10**_BRIEF else ""
    if not text:
        return f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
    return text if len(text) <= _BRIEF else text[: _BRIEF - 3] + "..."


class Table:
    """A TOML table being read: ``source`` is the file, ``path`` the dotted key prefix."""

    def __init__(self, data: dict[str, Any], path: str, source: str) -> None:
        self._data = data
        self._path = path
        self._source = source
        self._used: set[str] = set()

    @property
    def source(self) -> str:
        """The file the table came from."""
        return self._source

    def key(self, name: str) -> str:
        """Dotted name of ``name`` inside this table."""
        return f"{self._path}.{name}" if self._path else name

    def error(self, name: str, problem: str) -> ConfigError:
        """A ConfigError for key ``name``: ``FILE: KEY: PROBLEM``."""
        return ConfigError(f"{self._source}: {self.key(name)}: {problem}")

    def has(self, name: str) -> bool:
        """Whether the key is present."""
        return name in self._data

    def names(self) -> list[str]:
        """The keys present, in file order."""
        return list(self._data)

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        """The value as parsed by TOML; missing keys without default are errors."""
        self._used.add(name)
        if name in self._data:
            return self._data[name]
        if default is _MISSING:
            close = difflib.get_close_matches(name, list(self._data), n=1)
            if close:
                raise self.error(name, f'missing; found "{close[0]}": did you mean "{name}"?')
            raise self.error(name, "missing: add this key (see docs/config.md)")
        return default

    def number(
        self,
        name: str,
        *,
        unit: str,
        default: float | None = None,
        positive: bool = False,
        nonnegative: bool = False,
    ) -> float:
        """A finite number; ``unit`` is only used in messages."""
        value = self.raw(name, _MISSING if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not _finite(value):
            raise self.error(name, f"must be a finite number ({unit}), got {_brief(value)}")
        if positive and value <= 0:
            raise self.error(name, f"must be positive ({unit}), got {value}")
        if nonnegative and value < 0:
            raise self.error(name, f"must not be negative ({unit}), got {value}")
        return float(value)

    def integer(self, name: str, *, default: int | None = None, minimum: int = 0) -> int:
        """An integer not below ``minimum``."""
        value = self.raw(name, _MISSING if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(name, f"must be an integer >= {minimum}, got {_brief(value)}")
        if value > MAX_INTEGER:
            raise self.error(name, f"must be at most {MAX_INTEGER}, got {_brief(value)}")
        return int(value)

    def string(self, name: str, *, default: str | None = None) -> str:
        """A non-empty string."""
        value = self.raw(name, _MISSING if default is None else default)
        if not isinstance(value, str) or not value.strip():
            raise self.error(name, f"must be a non-empty string, got {_brief(value)}")
        return value

    def choice(self, name: str, choices: tuple[str, ...], *, default: str | None = None) -> str:
        """One of ``choices``."""
        value = self.string(name, default=default)
        if value not in choices:
            options = ", ".join(f'"{c}"' for c in choices)
            raise self.error(name, f"must be one of {options}, got {_brief(value)}")
        return value

    def boolean(self, name: str, *, default: bool) -> bool:
        """A TOML boolean."""
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {_brief(value)}")
        return value

    def vector(
        self, name: str, size: int, *, unit: str, default: FloatArray | None = None
    ) -> FloatArray:
        """A list of ``size`` finite numbers."""
        value = self.raw(name, _MISSING if default is None else list(default))
        return self._as_array(name, value, (size,), unit)

    def matrix(
        self, name: str, size: int, *, unit: str, default: FloatArray | None = None
    ) -> FloatArray:
        """A ``size`` x ``size`` matrix given in full (nested lists) or as its diagonal."""
        value = self.raw(name, _MISSING if default is None else default.tolist())
        if isinstance(value, list) and value and not isinstance(value[0], list):
            return np.diag(self._as_array(name, value, (size,), unit))
        return self._as_array(name, value, (size, size), unit)

    def array(self, name: str, shape: tuple[int, ...], *, unit: str) -> FloatArray:
        """Nested lists of finite numbers of exactly ``shape``."""
        return self._as_array(name, self.raw(name), shape, unit)

    def _as_array(self, name: str, value: Any, shape: tuple[int, ...], unit: str) -> FloatArray:
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError):
            array = np.empty(0)
        if array.shape != shape or not np.all(np.isfinite(array)):
            expected = "x".join(str(s) for s in shape)
            raise self.error(
                name, f"must be {expected} finite numbers ({unit}), got {_brief(value)}"
            )
        return array

    def quantity(
        self, name: str, quantity: Quantity, *, size: int | None = None, default: Any = _MISSING
    ) -> Any:
        """A ``{ value = ..., unit = "..." }`` table converted to SI (float or vector)."""
        value = self.raw(name, default)
        if value is default and default is not _MISSING:
            return default
        sub = self.subtable_of(name, value)
        factor = sub.unit(quantity)
        if size is None:
            result: Any = sub.number("value", unit=sub.string("unit")) * factor
        else:
            result = sub.vector("value", size, unit=sub.string("unit")) * factor
        sub.finish()
        return result

    def unit(self, quantity: Quantity) -> float:
        """Factor to SI of this table's ``unit`` key for ``quantity``."""
        unit = self.string("unit")
        factor = unit_factor(quantity, unit)
        if factor is None:
            raise self.error(
                "unit",
                f"{unit!r} is not a {quantity.value} unit: use one of {accepted_units(quantity)}",
            )
        return factor

    def noise(
        self,
        name: str,
        *,
        sigma: Quantity,
        density: Quantity | None = None,
        rate_hz: float | None = None,
        want: str = "sigma",
    ) -> float:
        """A noise table ``{ sigma | density = x, unit = "..." }`` in SI.

        ``want`` says what the caller stores: ``"sigma"`` (per sample) or
        ``"density"`` (continuous). Conversions use ``sigma = density sqrt(rate)``.
        """
        sub = self.subtable_of(name, self.raw(name))
        kinds = [k for k in ("sigma", "density") if sub.has(k)]
        if len(kinds) != 1:
            raise self.error(
                name,
                'give exactly one of "sigma" (per sample) or "density" (continuous), with "unit"',
            )
        kind = kinds[0]
        if kind == "density" and density is None:
            raise self.error(name, 'this sensor takes a per-measurement "sigma", not a "density"')
        quantity = density if kind == "density" and density is not None else sigma
        value = sub.number(kind, unit=sub.string("unit"), nonnegative=True) * sub.unit(quantity)
        sub.finish()
        if kind == want:
            return value
        if rate_hz is None:
            raise self.error(name, f"cannot convert a {kind} without the sensor's rate_hz")
        root = math.sqrt(rate_hz)
        return value * root if want == "sigma" else value / root

    def subtable_of(self, name: str, value: Any) -> Table:
        """Wrap a nested table value, checking it is a table."""
        if not isinstance(value, dict):
            raise self.error(name, f"must be a table {{ ... }}, got {_brief(value)}")
        return Table(value, self.key(name), self._source)

    def table(self, name: str) -> Table:
        """A required nested table."""
        return self.subtable_of(name, self.raw(name))

    def optional_table(self, name: str) -> Table | None:
        """A nested table, or None when absent."""
        value = self.raw(name, None)
        return None if value is None else self.subtable_of(name, value)

    def tables(self, name: str) -> list[Table]:
        """An array of tables (``[[name]]``)."""
        value = self.raw(name)
        if not isinstance(value, list) or not value or not all(isinstance(v, dict) for v in value):
            raise self.error(name, "must be a non-empty array of tables ([[...]] entries)")
        return [Table(v, f"{self.key(name)}[{i}]", self._source) for i, v in enumerate(value)]

    def finish(self) -> None:
        """Reject keys that were not read (typos, misplaced keys)."""
        unknown = sorted(set(self._data) - self._used)
        if unknown:
            name = unknown[0]
            close = difflib.get_close_matches(name, [*self._used], n=1)
            hint = f'did you mean "{close[0]}"?' if close else "remove it (see docs/config.md)"
            raise self.error(name, f"unknown key: {hint}")
