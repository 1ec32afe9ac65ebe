"""Earth albedo cells against the Lambert-sphere closed form, the exact sphere integral, night and truncation."""

import numpy as np
import pytest

from adcs.environment import albedo as al

R = al.EARTH_RADIUS_M
E_SUN = al.SOLAR_IRRADIANCE_W_M2
RHO = 0.30
SUN = np.array([[1.0, 0.0, 0.0]])
AU = np.array([al.AU_M])


def _sub_solar_exact(r_m, rho=RHO):
    """Sum of E_i for a spacecraft at r over the sub-solar point, by the axisymmetric integral
    rho E / pi int cos(g) (r cos g - R) / d^3 2 pi R^2 sin(g) dg, g = 0..acos(R/r) (midpoint rule)."""
    g = np.linspace(0.0, np.arccos(R / r_m), 400_001)
    gm, dg = 0.5 * (g[1:] + g[:-1]), g[1] - g[0]
    d2 = r_m**2 + R**2 - 2.0 * r_m * R * np.cos(gm)
    f = np.cos(gm) * (r_m * np.cos(gm) - R) / d2**1.5 * 2.0 * np.pi * R**2 * np.sin(gm)
    return rho * E_SUN / np.pi * np.sum(f) * dg


def _total(r_i, sun_i=SUN, cell_deg=5.0, max_cells=100_000):
    return al.albedo_cells(np.atleast_2d(r_i), sun_i, AU, cell_deg=cell_deg, reflectivity=RHO,
                           max_cells=max_cells).e_total_w_m2[0]


def _polar_orbit(n=5800, altitude_m=615e3, inclination_deg=98.0):
    th = np.linspace(0.0, 2.0 * np.pi, n)
    i = np.radians(inclination_deg)
    r = (R + altitude_m) * np.stack([np.cos(th), np.sin(th) * np.cos(i), np.sin(th) * np.sin(i)], axis=-1)
    sun = np.tile([np.cos(0.4), np.sin(0.4), 0.0], (n, 1))
    return r, sun, np.full(n, al.AU_M)


def test_grid_covers_the_sphere_with_near_square_cells():
    for cell in (10.0, 5.0, 2.0):
        n, area = al.earth_grid(cell)
        np.testing.assert_allclose(area.sum(), 4.0 * np.pi * R**2, rtol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-12)
        nominal = (R * np.radians(cell)) ** 2
        assert 0.5 * nominal < area.min() and area.max() < 1.6 * nominal  # no polar slivers
        assert abs(n.sum(axis=0)).max() < 1e-9 * n.shape[0]  # symmetric
    with pytest.raises(ValueError, match="whole number"):
        al.earth_grid(7.0)


@pytest.mark.parametrize("k", [300.0, 1000.0])
def test_far_field_zero_phase_matches_lambert_sphere(k):
    """Far away over the sub-solar point: sum E_i -> (2/3) rho E_sun (R/r)^2 (Lambert sphere at zero
    phase); the finite-distance excess of this model is 0.75 R/r (the exact integral), so test to 1.5 R/r."""
    r = k * R
    closed = 2.0 / 3.0 * RHO * E_SUN * (R / r) ** 2
    total = _total([r, 0.0, 0.0], cell_deg=1.0)
    assert abs(total / closed - 1.0) < 1.5 / k
    np.testing.assert_allclose(total, _sub_solar_exact(r), rtol=1e-4)


def test_sub_solar_615_km_is_hundreds_of_w_m2_and_converges():
    r = R + 615e3
    exact = _sub_solar_exact(r)
    assert 470.0 < exact < 480.0  # 476.8 W/m^2: a face looking at the Earth's bright disc
    errors = [abs(_total([r, 0.0, 0.0], cell_deg=c) / exact - 1.0) for c in (10.0, 5.0, 3.0, 2.0, 1.0)]
    assert errors == sorted(errors, reverse=True), errors
    assert errors[1] < 0.01 and errors[-1] < 1e-4, errors  # 5 deg: 0.8 %; 1 deg: 1e-5
    # off the grid's symmetry axes too (sub-solar point at lat 6 deg, lon 17 deg)
    u = np.array([np.cos(0.1047) * np.cos(0.2967), np.cos(0.1047) * np.sin(0.2967), np.sin(0.1047)])
    assert abs(_total(r * u, sun_i=u[None], cell_deg=5.0) / exact - 1.0) < 0.01


def test_night_side_is_dark():
    r = R + 615e3
    out = al.albedo_cells([[-r, 0.0, 0.0]], SUN, AU)
    assert out.e_total_w_m2[0] == 0.0
    assert not out.e_w_m2.any() and not out.u_i.any()
    # over the terminator a little albedo remains, and it grows towards the day side
    totals = [_total(r * np.array([np.cos(a), np.sin(a), 0.0])) for a in np.radians([120.0, 100.0, 90.0, 60.0])]
    assert totals[0] == 0.0 and 0.0 < totals[1] < totals[2] < totals[3]


def test_cells_are_visible_sunlit_and_sorted():
    r, sun, d = _polar_orbit(n=600)
    out = al.albedo_cells(r, sun, d)
    e, u = out.e_w_m2, out.u_i
    lit = e > 0.0
    assert np.all(np.diff(e, axis=1) <= 0.0)  # brightest first, zero-padded
    np.testing.assert_allclose(np.linalg.norm(u[lit], axis=-1), 1.0, rtol=1e-12)
    assert not u[~lit].any()
    # every kept cell lies on the Earth's disc as seen from the spacecraft
    nadir = -r / np.linalg.norm(r, axis=1, keepdims=True)
    cos_edge = np.sqrt(1.0 - (R / np.linalg.norm(r, axis=1)) ** 2)
    assert np.all(np.einsum("tmi,ti->tm", u, nadir)[lit] > np.repeat(cos_edge[:, None], e.shape[1], 1)[lit])
    # and is sunlit: cell = r + d u with |cell| = R; its normal faces the sun
    t, m = np.nonzero(lit)
    d_cell = -np.einsum("ti,ti->t", u[t, m], r[t]) - np.sqrt(
        np.einsum("ti,ti->t", u[t, m], r[t]) ** 2 - np.einsum("ti,ti->t", r[t], r[t]) + R**2)
    cell = r[t] + d_cell[:, None] * u[t, m]
    np.testing.assert_allclose(np.linalg.norm(cell, axis=1), R, rtol=1e-9)
    assert np.all(np.einsum("ti,ti->t", cell, sun[t]) > 0.0)


def test_default_truncation_loses_little_over_an_orbit():
    r, sun, d = _polar_orbit()
    out = al.albedo_cells(r, sun, d)  # defaults: 5 deg, 0.30, 64 cells
    assert out.e_w_m2.shape == (r.shape[0], 64)
    kept = out.e_w_m2.sum(axis=1)
    assert np.all(kept <= out.e_total_w_m2 * (1 + 1e-12))
    assert np.max(out.e_total_w_m2 - kept) < 0.01 * out.e_total_w_m2.max()
    small = al.albedo_cells(r, sun, d, max_cells=8)  # the loss is visible when few cells are kept
    np.testing.assert_allclose(small.e_total_w_m2, out.e_total_w_m2)
    assert np.max(small.e_total_w_m2 - small.e_w_m2.sum(axis=1)) > 0.1 * out.e_total_w_m2.max()


def test_uniform_reflectivity_is_rotation_agnostic():
    """Rotating the whole geometry about the pole (what GMST would do) changes only the discretisation."""
    r, sun, d = _polar_orbit(n=50)
    a = 1.234
    rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    base = al.albedo_cells(r, sun, d, cell_deg=2.0).e_total_w_m2
    turned = al.albedo_cells(r @ rot.T, sun @ rot.T, d, cell_deg=2.0).e_total_w_m2
    np.testing.assert_allclose(turned, base, rtol=2e-3, atol=0.5)
