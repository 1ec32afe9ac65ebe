"""Disturbance torque kernels against closed forms and hand computations."""

import numba
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from adcs.environment import disturbances as dist

MU = dist.MU_EARTH_M3_S2
INERTIA = np.diag([0.047, 0.052, 0.041])


def _params(**kw):
    base = dict(inertia_b_kg_m2=INERTIA, panels=dist.cube_panels(0.2), drag_coefficient=2.2,
                reflect_specular=0.1, reflect_diffuse=0.1, dipole_b_a_m2=np.zeros(3),
                enable_gravity_gradient=True, enable_aero=True, enable_srp=True, enable_magnetic=True)
    base.update(kw)
    return dist.make_params(**base)


def test_gravity_gradient_closed_form_random_attitudes():
    """Principal axes: tau = 3 mu / r^3 [(Iz - Iy) o2 o3, (Ix - Iz) o3 o1, (Iy - Ix) o1 o2]."""
    rng = np.random.default_rng(7)
    r_i = np.array([1200e3, -6500e3, 2300e3])
    r = np.linalg.norm(r_i)
    ix, iy, iz = np.diag(INERTIA)
    out = np.zeros(3)
    for c_bi in Rotation.random(20, random_state=rng).as_matrix():
        dist.gravity_gradient_into(c_bi, r_i, INERTIA, out)
        o = c_bi @ r_i / r
        expected = 3 * MU / r**3 * np.array([(iz - iy) * o[1] * o[2], (ix - iz) * o[2] * o[0], (iy - ix) * o[0] * o[1]])
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-20)
        assert np.linalg.norm(out) > 0.0


def test_gravity_gradient_non_diagonal_inertia_matches_principal_frame():
    rng = np.random.default_rng(8)
    q = Rotation.random(random_state=rng).as_matrix()  # body -> principal
    inertia = q.T @ INERTIA @ q
    c_bi = Rotation.random(random_state=rng).as_matrix()
    r_i = np.array([7e6, 1e5, -3e5])
    out_b, out_p = np.zeros(3), np.zeros(3)
    dist.gravity_gradient_into(c_bi, r_i, inertia, out_b)
    dist.gravity_gradient_into(q @ c_bi, r_i, INERTIA, out_p)
    np.testing.assert_allclose(q @ out_b, out_p, rtol=1e-12, atol=1e-22)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_gravity_gradient_vanishes_with_a_principal_axis_along_nadir(axis):
    r_i = np.array([0.0, 0.0, 6.978e6])
    # Build C_bi whose body axis `axis` points along r (then along nadir after a flip: same torque).
    c_bi = np.roll(np.eye(3), axis - 2, axis=0)
    assert np.allclose(c_bi @ (r_i / np.linalg.norm(r_i)), np.eye(3)[axis])
    out = np.ones(3)
    dist.gravity_gradient_into(c_bi, r_i, INERTIA, out)
    np.testing.assert_allclose(out, 0.0, atol=1e-25)


def test_symmetric_cube_gives_zero_aero_and_srp_torque():
    rng = np.random.default_rng(9)
    panels = dist.cube_panels(0.2, (0.0, 0.0, 0.0))
    out = np.ones(3)
    one_face = np.zeros(3)
    for c_bi in Rotation.random(20, random_state=rng).as_matrix():
        v = rng.normal(size=3) * 7.5e3
        dist.aero_torque_into(c_bi, v, 1e-13, panels, 2.2, out)
        # Zero to rounding: 1e-12 of a single face's torque |c| |F| ~ 1e-8 N m.
        dist.aero_torque_into(c_bi, v, 1e-13, panels[:1], 2.2, one_face)
        np.testing.assert_allclose(out, 0.0, atol=1e-12 * max(np.linalg.norm(one_face), 1e-9))
        s = rng.normal(size=3)
        dist.srp_torque_into(c_bi, s / np.linalg.norm(s), dist.AU_M, 1.0, panels, 0.3, 0.2, out)
        np.testing.assert_allclose(out, 0.0, atol=1e-20)


def test_aero_single_face_on_panel_hand_computation():
    """One 0.04 m^2 panel facing the flow (n = v_hat = +x_b), c = [0.1, 0.005, 0.003] m:
    F = -1/2 rho Cd A v^2 x_b; tau = c x F = [0, c_z F, -c_y F] with F the (negative) x-force."""
    rho, cd, area, speed = 1.454e-13, 2.2, 0.04, 7560.0
    panels = np.array([[1.0, 0.0, 0.0, area, 0.1, 0.005, 0.003]])
    c_bi = np.eye(3)
    out = np.zeros(3)
    dist.aero_torque_into(c_bi, np.array([speed, 0.0, 0.0]), rho, panels, cd, out)
    # by hand: v^2 = 5.71536e7 m^2/s^2; 1/2 rho Cd A v^2 = 0.5 x 1.454e-13 x 2.2 x 0.04 x 5.71536e7
    # = 3.6564587e-7 N against the flow; tau_y = c_z F = -1.0969376e-9, tau_z = -c_y F = +1.8282294e-9 N m
    np.testing.assert_allclose(out, [0.0, -1.0969376e-9, 1.8282294e-9], rtol=1e-7, atol=0)
    # Flow from behind: the panel is not wetted.
    dist.aero_torque_into(c_bi, np.array([-speed, 0.0, 0.0]), rho, panels, cd, out)
    np.testing.assert_allclose(out, 0.0, atol=0)


def test_srp_single_panel_hand_computation():
    """Sun along the normal (cos = 1): F = -P A [(1 - rs) + 2 (rs + rd / 3)] n, P = 1361 / c at 1 AU."""
    area, rs, rd = 0.04, 0.1, 0.1
    panels = np.array([[0.0, 0.0, 1.0, area, 0.01, 0.0, 0.1]])
    out = np.zeros(3)
    dist.srp_torque_into(np.eye(3), np.array([0.0, 0.0, 1.0]), dist.AU_M, 1.0, panels, rs, rd, out)
    p = 1361.0 / 299792458.0
    fz = -p * area * ((1 - rs) + 2 * (rs + rd / 3))
    np.testing.assert_allclose(out, [0.0, -0.01 * fz, 0.0], rtol=1e-12)
    # Half the disc eclipsed and twice as far: a factor 1/8.
    dist.srp_torque_into(np.eye(3), np.array([0.0, 0.0, 1.0]), 2 * dist.AU_M, 0.5, panels, rs, rd, out)
    np.testing.assert_allclose(out, [0.0, -0.01 * fz / 8, 0.0], rtol=1e-12)


def test_magnetic_dipole_torque():
    rng = np.random.default_rng(11)
    c_bi = Rotation.random(random_state=rng).as_matrix()
    b_i = np.array([2e-5, -1e-5, 3.5e-5])
    m = np.array([1e-3, -2e-3, 0.5e-3])
    out = np.zeros(3)
    dist.magnetic_dipole_torque_into(c_bi, b_i, m, out)
    np.testing.assert_allclose(out, np.cross(m, c_bi @ b_i), rtol=1e-12)
    dist.magnetic_dipole_torque_into(c_bi, b_i, c_bi @ b_i * 10.0, out)  # m parallel to B
    np.testing.assert_allclose(out, 0.0, atol=1e-22)


def test_combined_kernel_rows_flags_and_corotation():
    rng = np.random.default_rng(12)
    c_bi = Rotation.random(random_state=rng).as_matrix()
    r_i = np.array([6.9e6, 0.5e6, 0.8e6])
    v_i = np.array([-0.4e3, 1.2e3, 7.4e3])
    b_i = np.array([2e-5, -1e-5, 3e-5])
    s_i = np.array([0.6, 0.8, 0.0])
    panels = dist.cube_panels(0.2, (0.005, 0.003, 0.002))
    p = _params(panels=panels, dipole_b_a_m2=np.array([1e-3, 1e-3, 1e-3]))
    out = np.zeros((4, 3))
    dist.disturbance_torques_into(c_bi, r_i, v_i, b_i, s_i, dist.AU_M, 0.7, 1e-13, p, out)
    ref = np.zeros(3)
    dist.gravity_gradient_into(c_bi, r_i, INERTIA, ref)
    np.testing.assert_allclose(out[0], ref, rtol=1e-14)
    v_rel = v_i - np.cross([0.0, 0.0, dist.EARTH_ROTATION_RAD_S], r_i)
    dist.aero_torque_into(c_bi, v_rel, 1e-13, panels, 2.2, ref)
    np.testing.assert_allclose(out[1], ref, rtol=1e-14)
    dist.srp_torque_into(c_bi, s_i, dist.AU_M, 0.7, panels, 0.1, 0.1, ref)
    np.testing.assert_allclose(out[2], ref, rtol=1e-14)
    dist.magnetic_dipole_torque_into(c_bi, b_i, p.dipole_b_a_m2, ref)
    np.testing.assert_allclose(out[3], ref, rtol=1e-14)
    assert np.all(np.linalg.norm(out, axis=1) > 0.0)
    off = dist.no_disturbances(INERTIA)
    dist.disturbance_torques_into(c_bi, r_i, v_i, b_i, s_i, dist.AU_M, 0.7, 1e-13, off, out)
    assert np.all(out == 0.0)


def test_kernel_is_callable_from_another_njit_function():
    """The lead's simulation kernel calls it inside its own njit loop."""

    @numba.njit
    def loop(c_bi, r_i, v_i, b_i, s_i, params, n):
        out = np.zeros((4, 3))
        acc = np.zeros(3)
        for _ in range(n):
            dist.disturbance_torques_into(c_bi, r_i, v_i, b_i, s_i, dist.AU_M, 1.0, 1e-13, params, out)
            for j in range(3):
                acc[j] += out[0, j] + out[1, j] + out[2, j] + out[3, j]
        return acc

    p = _params(dipole_b_a_m2=np.array([1e-3, 0.0, 0.0]), panels=dist.cube_panels(0.2, (0.005, 0.0, 0.0)))
    acc = loop(np.eye(3), np.array([7e6, 0.0, 0.0]), np.array([0.0, 7.5e3, 0.0]),
               np.array([0.0, 0.0, 3e-5]), np.array([0.0, 1.0, 0.0]), p, 10)
    assert np.all(np.isfinite(acc)) and np.linalg.norm(acc) > 0.0


def test_cube_panels_layout():
    panels = dist.cube_panels(0.2, (0.005, 0.003, 0.002))
    assert panels.shape == (6, 7)
    np.testing.assert_allclose(panels[:, 3], 0.04)
    np.testing.assert_allclose(panels[:, :3].sum(axis=0), 0.0)
    np.testing.assert_allclose(panels[0, 4:], [0.105, 0.003, 0.002])
    np.testing.assert_allclose(panels[5, 4:], [0.005, 0.003, -0.098])
