"""WGS84 geodesy: ECEF reference values, the values of the stack's former closed-form implementation (kept
when pymap3d replaced it), and lat/lon/alt <-> ENU round trips."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from stack.localization.geodesy import WGS84_A, WGS84_B, LocalTangentPlane, ecef_to_geodetic, geodetic_to_ecef


def test_ecef_reference_points():
    np.testing.assert_allclose(geodetic_to_ecef(0.0, 0.0, 0.0), [WGS84_A, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(geodetic_to_ecef(0.0, 90.0, 10.0), [0.0, WGS84_A + 10.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(geodetic_to_ecef(90.0, 0.0, 0.0), [0.0, 0.0, WGS84_B], atol=1e-6)


def test_values_of_the_former_implementation_are_kept():
    """ENU and geodetic values as the stack computed them before pymap3d (WGS84 in closed form, Bowring's
    start and three fixed-point passes): the EKF's GNSS positions do not move by more than micrometres."""
    ltp = LocalTangentPlane(42.3758, -71.1474, 7.0)
    cases = {
        (42.3758, -71.1464, 7.0): (82.361586151895722, 4.8442390088121744e-04, -5.3096206882063404e-04),
        (42.38, -71.14, 30.0): (609.4373168747812, 466.56735735299344, 22.953826717088166),
        (42.37, -71.16, -5.0): (-1037.8495144732601, -644.1896511346034, -12.116912436691974),
    }
    for geo, enu in cases.items():
        np.testing.assert_allclose(ltp.to_enu(*geo), enu, atol=1e-6)
    back = {
        (120.5, -340.25, 2.0): (42.37273690267201, -71.14593701085317, 9.010231596417725),
        (-2500.0, 4000.0, -50.0): (42.41180599468498, -71.17777154269201, -41.25380030181259),
    }
    for enu, (lat, lon, alt) in back.items():
        la, lo, al = ltp.to_geodetic(np.array(enu))
        assert abs(la - lat) < 1e-10 and abs(lo - lon) < 1e-10 and abs(al - alt) < 1e-6
    np.testing.assert_allclose(
        geodetic_to_ecef(48.71, 2.21, 100.0),
        [4213650.227355657, 162608.62474647578, 4769414.470464626],
        atol=1e-6,
    )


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
