"""WGS84 geodesy through pymap3d: geodetic (lat, lon, alt) <-> ECEF <-> a local ENU tangent plane."""

from __future__ import annotations

import numpy as np
import pymap3d

#: WGS84 semi-major and semi-minor axes (m), for reference values in tests and docs.
WGS84_A = pymap3d.Ellipsoid.from_name("wgs84").semimajor_axis
WGS84_B = pymap3d.Ellipsoid.from_name("wgs84").semiminor_axis


def geodetic_to_ecef(
    lat_deg: np.ndarray | float, lon_deg: np.ndarray | float, alt: np.ndarray | float
) -> np.ndarray:
    """(N,) or scalar latitude/longitude (deg) and ellipsoidal altitude (m) -> (N, 3) or (3,) ECEF metres."""
    return np.stack(pymap3d.geodetic2ecef(lat_deg, lon_deg, alt), axis=-1)


def ecef_to_geodetic(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, 3) or (3,) ECEF -> latitude (deg), longitude (deg), altitude (m)."""
    xyz = np.asarray(xyz, dtype=float)
    lat, lon, alt = pymap3d.ecef2geodetic(xyz[..., 0], xyz[..., 1], xyz[..., 2])
    return np.asarray(lat), np.asarray(lon), np.asarray(alt)


class LocalTangentPlane:
    """ENU frame at a datum (lat, lon, alt): ``to_enu`` / ``to_geodetic`` are inverses (to micrometres)."""

    def __init__(self, lat_deg: float, lon_deg: float, alt: float = 0.0) -> None:
        self.datum = (float(lat_deg), float(lon_deg), float(alt))

    def to_enu(
        self, lat_deg: np.ndarray | float, lon_deg: np.ndarray | float, alt: np.ndarray | float
    ) -> np.ndarray:
        """Geodetic -> (N, 3) or (3,) east, north, up metres."""
        return np.stack(pymap3d.geodetic2enu(lat_deg, lon_deg, alt, *self.datum), axis=-1)

    def to_geodetic(self, enu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, 3) or (3,) ENU metres -> latitude (deg), longitude (deg), altitude (m)."""
        enu = np.asarray(enu, dtype=float)
        lat, lon, alt = pymap3d.enu2geodetic(enu[..., 0], enu[..., 1], enu[..., 2], *self.datum)
        return np.asarray(lat), np.asarray(lon), np.asarray(alt)
