"""WGS84 geodesy: ECEF reference values and lat/lon/alt <-> ENU round trips."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from stack.localization.geodesy import WGS84_A, WGS84_B, LocalTangentPlane, ecef_to_geodetic, geodetic_to_ecef


def test_ecef_reference_points():
    np.testing.assert_allclose(geodetic_to_ecef(0.0, 0.0, 0.0), [WGS84_A, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(geodetic_to_ecef(0.0, 90.0, 10.0), [0.0, WGS84_A + 10.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(geodetic_to_ecef(90.0, 0.0, 0.0), [0.0, 0.0, WGS84_B], atol=1e-6)


def test_enu_axes_point_east_and_north():
    ltp = LocalTangentPlane(42.3758, -71.1474, 7.0)
    east = ltp.to_enu(42.3758, -71.1474 + 1e-4, 7.0)
    north = ltp.to_enu(42.3758 + 1e-4, -71.1474, 7.0)
    # 1e-4 deg of longitude at 42.4 N is ~8.2 m, of latitude ~11.1 m
    assert 8.0 < east[0] < 8.4 and abs(east[1]) < 1e-3
    assert 11.0 < north[1] < 11.2 and abs(north[0]) < 1e-6


@settings(max_examples=60, deadline=None)
@given(
    lat=st.floats(-85.0, 85.0),
    lon=st.floats(-179.9, 179.9),
    alt=st.floats(-100.0, 3000.0),
    e=st.floats(-5000.0, 5000.0),
    n=st.floats(-5000.0, 5000.0),
    u=st.floats(-200.0, 200.0),
)
def test_enu_round_trip(lat, lon, alt, e, n, u):  # noqa: PLR0917
    ltp = LocalTangentPlane(lat, lon, alt)
    la, lo, al = ltp.to_geodetic(np.array([e, n, u]))
    np.testing.assert_allclose(ltp.to_enu(la, lo, al), [e, n, u], atol=1e-6)
    la2, lo2, al2 = ecef_to_geodetic(geodetic_to_ecef(lat, lon, alt))
    assert abs(la2 - lat) < 1e-9 and abs(al2 - alt) < 1e-5
