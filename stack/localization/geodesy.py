"""WGS84 geodesy: geodetic (lat, lon, alt) <-> ECEF <-> local ENU tangent plane."""

from __future__ import annotations

import numpy as np

#: WGS84 semi-major axis (m) and flattening.
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
WGS84_B = WGS84_A * (1.0 - WGS84_F)


def geodetic_to_ecef(
    lat_deg: np.ndarray | float, lon_deg: np.ndarray | float, alt: np.ndarray | float
) -> np.ndarray:
    """(N,) or scalar latitude/longitude (deg) and ellipsoidal altitude (m) -> (N, 3) or (3,) ECEF metres."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    sl, cl = np.sin(lat), np.cos(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sl * sl)
    x = (n + alt) * cl * np.cos(lon)
    y = (n + alt) * cl * np.sin(lon)
    z = (n * (1.0 - WGS84_E2) + alt) * sl
    return np.stack([x, y, z], axis=-1)


def ecef_to_geodetic(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, 3) or (3,) ECEF -> latitude (deg), longitude (deg), altitude (m).

    Bowring's closed form as the start, then 3 fixed-point passes."""
    xyz = np.asarray(xyz, dtype=float)
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    ep2 = (WGS84_A**2 - WGS84_B**2) / WGS84_B**2
    theta = np.arctan2(z * WGS84_A, p * WGS84_B)
    lat = np.arctan2(z + ep2 * WGS84_B * np.sin(theta) ** 3, p - WGS84_E2 * WGS84_A * np.cos(theta) ** 3)
    for _ in range(3):  # refine: converges to < 1e-12 rad everywhere off the poles
        n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
        alt = p / np.cos(lat) - n
        lat = np.arctan2(z, p * (1.0 - WGS84_E2 * n / (n + alt)))
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
    alt = p / np.cos(lat) - n
    return np.degrees(lat), np.degrees(lon), alt


def ecef_to_enu_rotation(lat_deg: float, lon_deg: float) -> np.ndarray:
    """3x3 rotation mapping ECEF vectors to (east, north, up) at the given origin."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    return np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])


class LocalTangentPlane:
    """ENU frame at a datum (lat, lon, alt): ``to_enu`` / ``to_geodetic`` are exact inverses."""

    def __init__(self, lat_deg: float, lon_deg: float, alt: float = 0.0) -> None:
        self.datum = (float(lat_deg), float(lon_deg), float(alt))
        self._origin = geodetic_to_ecef(lat_deg, lon_deg, alt)
        self._R = ecef_to_enu_rotation(lat_deg, lon_deg)

    def to_enu(
        self, lat_deg: np.ndarray | float, lon_deg: np.ndarray | float, alt: np.ndarray | float
    ) -> np.ndarray:
        """Geodetic -> (N, 3) or (3,) east, north, up metres."""
        return (geodetic_to_ecef(lat_deg, lon_deg, alt) - self._origin) @ self._R.T

    def to_geodetic(self, enu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, 3) or (3,) ENU metres -> latitude (deg), longitude (deg), altitude (m)."""
        return ecef_to_geodetic(np.asarray(enu, dtype=float) @ self._R + self._origin)
