"""The simulated seabed: a bathymetry per scenario, and the DVL beams' echoes from it.

Depth ``d(n, e)`` (m, positive down) at NED positions (m from the start point):

    d = depth + slope_n n + slope_e e
        + undulation sin(2 pi n / L) cos(2 pi e / L)
        + sum_w a_w sin(2 pi (n cos(chi_w) + e sin(chi_w)) / lambda_w + phi_w)
        - sum_m h_m exp(-((n - n_m)^2 + (e - e_m)^2) / (2 r_m^2))

a rolling term of wavelength ``L``, sand waves (:class:`SandWaves`: amplitude ``a``,
wavelength ``lambda``, ``chi`` the direction across the crests, clockwise from
north) and mounds or boulders (:class:`Mound`: Gaussian bumps ``h`` m high,
``r`` m wide). :class:`RandomMounds` scatters mounds over an area from its own seed,
so a scenario's seabed is the same whatever the mission's seed.

:func:`beam_echoes` casts each DVL beam from the transducer along its direction in
NED and returns its slant range to the seabed (Newton's method on
``f(r) = p_d + r u_d - d(p_n + r u_n, p_e + r u_e)``, starting from the flat-seabed
range) and the incidence angle between the beam and the seabed's normal. A beam has no
echo beyond the DVL's range, at incidence steeper than :data:`MAX_INCIDENCE_DEG`, or
where the iteration does not meet the seabed; random weak echoes drop
:data:`BEAM_DROPOUT_PROBABILITY` of the others.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: The Water Linked A50's altitude range, m: outside it there is no bottom lock.
DVL_ALTITUDE_RANGE = (0.05, 50.0)
#: Steepest incidence (beam against the seabed's normal) that still returns an echo, deg.
MAX_INCIDENCE_DEG = 60.0
#: Probability that a beam with a geometric echo still has none (a weak return).
BEAM_DROPOUT_PROBABILITY = 0.01
#: Fewest beams with an echo for bottom lock (a velocity needs three beams).
LOCK_BEAMS = 3
_NEWTON_STEPS = 12
_HIT_TOLERANCE_M = 1e-4


@dataclass(frozen=True)
class SandWaves:
    """Sinusoidal sand waves: ``amplitude`` m, ``wavelength`` m, crests across
    ``direction_deg`` (clockwise from north), ``phase_deg``."""

    amplitude: float
    wavelength: float
    direction_deg: float = 0.0
    phase_deg: float = 0.0


@dataclass(frozen=True)
class Mound:
    """A Gaussian mound or boulder at ``(north, east)`` (m): ``height`` m above the
    surrounding seabed, ``radius`` m (its standard deviation)."""

    north: float
    east: float
    height: float
    radius: float


@dataclass(frozen=True)
class RandomMounds:
    """``count`` mounds scattered uniformly over ``north`` x ``east`` (ranges, m), heights and
    radii uniform in their ranges (m), drawn from ``seed``."""

    count: int
    north: tuple[float, float]
    east: tuple[float, float]
    height: tuple[float, float]
    radius: tuple[float, float]
    seed: int = 0

    def mounds(self) -> tuple[Mound, ...]:
        """The mounds this seed gives."""
        rng = np.random.default_rng(self.seed)
        columns = [rng.uniform(*span, self.count) for span in (self.north, self.east)]
        columns += [rng.uniform(*span, self.count) for span in (self.height, self.radius)]
        return tuple(Mound(*(float(c) for c in row)) for row in zip(*columns, strict=True))


@dataclass(frozen=True)
class Seabed:
    """Seabed depth (m, positive down) of a scenario (see the module docstring)."""

    depth: float
    slope_n: float = 0.0
    slope_e: float = 0.0
    undulation: float = 0.0
    wavelength: float = 50.0
    sand_waves: tuple[SandWaves, ...] = ()
    mounds: tuple[Mound, ...] = ()
    random_mounds: tuple[RandomMounds, ...] = ()
    _all_mounds: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        seeded = tuple(m for field in self.random_mounds for m in field.mounds())
        rows = [(m.north, m.east, m.height, m.radius) for m in (*self.mounds, *seeded)]
        object.__setattr__(self, "_all_mounds", np.array(rows, dtype=float).reshape(-1, 4))

    @property
    def all_mounds(self) -> tuple[Mound, ...]:
        """The listed and the seeded mounds."""
        return tuple(Mound(*(float(v) for v in row)) for row in self._all_mounds)

    def depth_at(self, north: FloatArray, east: FloatArray) -> FloatArray:
        """Seabed depth (m) at NED positions (any matching shapes)."""
        return self.depth_and_gradient(north, east)[0]

    def depth_and_gradient(
        self, north: FloatArray, east: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Depth (m) and its gradient ``(dd/dn, dd/de)`` (m/m) at NED positions."""
        n = np.asarray(north, dtype=float)
        e = np.asarray(east, dtype=float)
        k = 2.0 * math.pi / self.wavelength
        d = self.depth + self.slope_n * n + self.slope_e * e
        d = d + self.undulation * np.sin(k * n) * np.cos(k * e)
        d_n = self.slope_n + self.undulation * k * np.cos(k * n) * np.cos(k * e)
        d_e = self.slope_e - self.undulation * k * np.sin(k * n) * np.sin(k * e)
        for wave in self.sand_waves:
            chi = math.radians(wave.direction_deg)
            kw = 2.0 * math.pi / wave.wavelength
            arg = kw * (n * math.cos(chi) + e * math.sin(chi)) + math.radians(wave.phase_deg)
            d = d + wave.amplitude * np.sin(arg)
            slope = wave.amplitude * kw * np.cos(arg)
            d_n = d_n + slope * math.cos(chi)
            d_e = d_e + slope * math.sin(chi)
        for m_n, m_e, height, radius in self._all_mounds:
            dn, de = n - m_n, e - m_e
            bump = height * np.exp(-(dn * dn + de * de) / (2.0 * radius * radius))
            d = d - bump
            d_n = d_n + bump * dn / (radius * radius)
            d_e = d_e + bump * de / (radius * radius)
        return d, d_n, d_e

    def to_json(self) -> dict[str, Any]:
        """The parameters, for scenario.json (:meth:`from_json` reads them back)."""
        return {
            "depth_m": self.depth,
            "slope_n": self.slope_n,
            "slope_e": self.slope_e,
            "undulation_m": self.undulation,
            "wavelength_m": self.wavelength,
            "sand_waves": [
                {
                    "amplitude_m": w.amplitude,
                    "wavelength_m": w.wavelength,
                    "direction_deg": w.direction_deg,
                    "phase_deg": w.phase_deg,
                }
                for w in self.sand_waves
            ],
            "mounds": [
                {"north_m": m.north, "east_m": m.east, "height_m": m.height, "radius_m": m.radius}
                for m in self.all_mounds
            ],
        }

    @classmethod
    def from_json(cls, record: dict[str, Any]) -> Seabed:
        """The seabed of a :meth:`to_json` record (seeded mounds become listed ones)."""
        return cls(
            depth=float(record["depth_m"]),
            slope_n=float(record["slope_n"]),
            slope_e=float(record["slope_e"]),
            undulation=float(record["undulation_m"]),
            wavelength=float(record["wavelength_m"]),
            sand_waves=tuple(
                SandWaves(w["amplitude_m"], w["wavelength_m"], w["direction_deg"], w["phase_deg"])
                for w in record.get("sand_waves", [])
            ),
            mounds=tuple(
                Mound(m["north_m"], m["east_m"], m["height_m"], m["radius_m"])
                for m in record.get("mounds", [])
            ),
        )


@dataclass(frozen=True)
class BeamEchoes:
    """What the beams of ``N`` pings saw: slant ``ranges`` (N, B) m (NaN: no echo), the
    ``altitude`` (N,) m of the transducer above the seabed straight below it, and how many
    beams met the seabed within range and incidence (``geometric``, (N,), before the weak
    echoes are dropped)."""

    ranges: FloatArray
    altitude: FloatArray
    geometric: NDArray[np.int64]

    @property
    def locked(self) -> BoolArray:
        """Pings with bottom lock: the altitude in range and at least :data:`LOCK_BEAMS`
        beams meeting the seabed (a weak echo alone does not lose the lock)."""
        low, high = DVL_ALTITUDE_RANGE
        with np.errstate(invalid="ignore"):
            in_range = (self.altitude > low) & (self.altitude < high)
        result: BoolArray = in_range & (self.geometric >= LOCK_BEAMS)
        return result


def beam_echoes(
    seabed: Seabed,
    p_dvl_n: FloatArray,
    beams_n: FloatArray,
    *,
    range_noise: FloatArray,
    weak: BoolArray,
) -> BeamEchoes:
    """Slant ranges of the beams ``beams_n`` (N, B, 3), unit vectors in NED, cast from the
    transducers at ``p_dvl_n`` (N, 3); ``range_noise`` (N, B) m is added to each echo and
    the beams ``weak`` (N, B) return none (see the module docstring)."""
    p = p_dvl_n[:, None, :]
    u = beams_n
    depth_below = seabed.depth_at(p_dvl_n[:, 0], p_dvl_n[:, 1])
    altitude = depth_below - p_dvl_n[:, 2]
    down = u[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(down > 0.05, altitude[:, None] / down, np.nan)
        for _ in range(_NEWTON_STEPS):
            hit = p + r[..., None] * u
            d, d_n, d_e = seabed.depth_and_gradient(hit[..., 0], hit[..., 1])
            f = hit[..., 2] - d
            slope = down - d_n * u[..., 0] - d_e * u[..., 1]
            r = r - f / np.where(np.abs(slope) > 1e-3, slope, np.nan)
        hit = p + r[..., None] * u
        d, d_n, d_e = seabed.depth_and_gradient(hit[..., 0], hit[..., 1])
        met = np.abs(hit[..., 2] - d) < _HIT_TOLERANCE_M
        normal_up = np.stack([d_n, d_e, -np.ones_like(d_n)], axis=-1)
        cos_incidence = -np.sum(normal_up * u, axis=-1) / np.linalg.norm(normal_up, axis=-1)
        low, high = DVL_ALTITUDE_RANGE
        echo = (
            met
            & (r > low)
            & (r * down < high)
            & (cos_incidence > math.cos(math.radians(MAX_INCIDENCE_DEG)))
        )
    ranges = np.where(echo & ~weak, r + range_noise, np.nan)
    return BeamEchoes(ranges=ranges, altitude=altitude, geometric=np.sum(echo, axis=1))
