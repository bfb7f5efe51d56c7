"""Local NED positions <-> WGS-84 geodetic coordinates, about a geodetic origin.

The nav frame ``n`` is the local North-East-Down frame tangent to the WGS-84
ellipsoid at the origin (latitude ``phi0``, longitude ``lambda0``, ellipsoidal
height ``h0``). A point ``p_n`` (m) is exactly

    x_e = x_e0 + R_en p_n

in Earth-centred Earth-fixed coordinates, with ``x_e0`` the origin's ECEF
position and

    R_en = [[-sin phi0 cos lambda0, -sin lambda0, -cos phi0 cos lambda0],
            [-sin phi0 sin lambda0,  cos lambda0, -cos phi0 sin lambda0],
            [ cos phi0,              0,           -sin phi0            ]]

(columns: north, east, down at the origin). ECEF -> geodetic uses Bowring's
iteration, exact to well below a millimetre after three steps at any height a
vehicle under water can have. No flat-earth approximation: a 10 km survey's
positions are exact, not off by the Earth's curvature (~8 m of drop at 10 km).
Angles are degrees only at the API (``*_deg``), radians inside.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import GeodeticOrigin

FloatArray = NDArray[np.float64]

#: WGS-84 semi-major axis, m.
WGS84_A = 6_378_137.0
#: WGS-84 flattening.
WGS84_F = 1.0 / 298.257223563
_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared
_B = WGS84_A * (1.0 - WGS84_F)  # semi-minor axis, m
_EP2 = _E2 / (1.0 - _E2)  # second eccentricity squared
_BOWRING_STEPS = 3


def geodetic_to_ecef(lat_rad: FloatArray, lon_rad: FloatArray, height_m: FloatArray) -> FloatArray:
    """ECEF position (N, 3), m, of geodetic coordinates (rad, rad, m).

    ``x = (N + h) cos phi cos lambda``, ``y = (N + h) cos phi sin lambda``,
    ``z = (N (1 - e^2) + h) sin phi`` with ``N = a / sqrt(1 - e^2 sin^2 phi)``.
    """
    lat, lon, h = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (lat_rad, lon_rad, height_m))
    )
    prime = WGS84_A / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    return np.stack(
        [
            (prime + h) * np.cos(lat) * np.cos(lon),
            (prime + h) * np.cos(lat) * np.sin(lon),
            (prime * (1.0 - _E2) + h) * np.sin(lat),
        ],
        axis=-1,
    )


def ecef_to_geodetic(x_e: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Geodetic latitude (rad), longitude (rad), ellipsoidal height (m) of ECEF points (N, 3).

    Bowring: ``tan beta = (1 - f) tan phi``, iterate
    ``phi = atan2(z + e'^2 b sin^3 beta, rho - e^2 a cos^3 beta)``;
    ``h = rho cos phi + (z + e^2 N sin phi) sin phi - N``.
    """
    x = np.asarray(x_e, dtype=float)
    rho = np.hypot(x[..., 0], x[..., 1])
    z = x[..., 2]
    lon = np.arctan2(x[..., 1], x[..., 0])
    beta = np.arctan2(z, (1.0 - WGS84_F) * rho)
    lat = beta
    for _ in range(_BOWRING_STEPS):
        lat = np.arctan2(z + _EP2 * _B * np.sin(beta) ** 3, rho - _E2 * WGS84_A * np.cos(beta) ** 3)
        beta = np.arctan2((1.0 - WGS84_F) * np.sin(lat), np.cos(lat))
    prime = WGS84_A / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    height = rho * np.cos(lat) + (z + _E2 * prime * np.sin(lat)) * np.sin(lat) - prime
    return lat, lon, height


def R_en(origin: GeodeticOrigin) -> FloatArray:
    """Rotation (3, 3) from the local NED frame at ``origin`` to ECEF (module docstring)."""
    lat, lon = np.deg2rad(origin.latitude_deg), np.deg2rad(origin.longitude_deg)
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    return np.array([[-sl * co, -so, -cl * co], [-sl * so, co, -cl * so], [cl, 0.0, -sl]])


def _origin_ecef(origin: GeodeticOrigin) -> FloatArray:
    lat, lon = np.deg2rad(origin.latitude_deg), np.deg2rad(origin.longitude_deg)
    return geodetic_to_ecef(np.array(lat), np.array(lon), np.array(origin.height_m))


def ned_to_geodetic(p_n: FloatArray, origin: GeodeticOrigin) -> FloatArray:
    """``[latitude_deg, longitude_deg, height_m]`` (N, 3) of NED positions ``p_n`` (N, 3), m."""
    x_e = _origin_ecef(origin) + np.asarray(p_n, dtype=float) @ R_en(origin).T
    lat, lon, height = ecef_to_geodetic(x_e)
    return np.stack([np.rad2deg(lat), np.rad2deg(lon), height], axis=-1)


def geodetic_to_ned(lla: FloatArray, origin: GeodeticOrigin) -> FloatArray:
    """NED positions (N, 3), m, of ``[latitude_deg, longitude_deg, height_m]`` rows (N, 3)."""
    lla = np.asarray(lla, dtype=float)
    x_e = geodetic_to_ecef(np.deg2rad(lla[..., 0]), np.deg2rad(lla[..., 1]), lla[..., 2])
    result: FloatArray = (x_e - _origin_ecef(origin)) @ R_en(origin)
    return result


#: ``trajectory_geodetic.csv``: the trajectory in WGS-84 when the config has an ``[origin]``.
GEODETIC_CSV = "trajectory_geodetic.csv"


def geodetic_csv(
    t_ns: NDArray[np.int64], p_n: FloatArray, sigma_p_n: FloatArray, origin: GeodeticOrigin
) -> str:
    """``trajectory_geodetic.csv`` text: ``t_ns``, latitude and longitude (deg, 1e-9 deg is
    0.1 mm), ellipsoidal height (m), and the NED 1-sigma of the position (m), one row per pose."""
    lla = ned_to_geodetic(p_n, origin)
    header = (
        "t_ns,latitude [deg],longitude [deg],height [m],"
        "sigma_north [m],sigma_east [m],sigma_down [m]\n"
    )
    rows = (
        f"{t},{lat:.9f},{lon:.9f},{h:.4f},{sn:.6g},{se:.6g},{sd:.6g}\n"
        for t, (lat, lon, h), (sn, se, sd) in zip(
            t_ns.tolist(), lla.tolist(), np.asarray(sigma_p_n).tolist(), strict=True
        )
    )
    return header + "".join(rows)
