"""Attitude-dependent disturbance torques, body frame, N m: numba kernels for the RK4 substeps.

Every ``*_into`` function is ``numba.njit(cache=True)``, writes its result into ``out`` (3,) and
allocates nothing. Inputs are single-member float64 arrays; C_bi (3, 3) maps inertial components to
body components (v_b = C_bi @ v_i).

Gravity gradient (Hughes, *Spacecraft Attitude Dynamics*, 1986, ch. 8; Wertz, *Spacecraft Attitude
Determination and Control*, 1978, sec. 17.2; rigid body, point-mass Earth, body small against r)::

    tau_gg = 3 mu / |r|^3  o_b x (I_b o_b),   o_b = C_bi r_i / |r_i|,   mu = 3.986004418e14 m^3/s^2

Aerodynamic torque, flat-plate panels, free-molecular flow with full momentum accommodation
(Wertz 1978, sec. 17.2; Vallado, 4th ed., sec. 8.6.2): for each panel k with outward normal n_k, area A_k
and centre of pressure c_k (body frame, m, relative to the centre of mass), wetted when
cos a_k = n_k . v_hat > 0::

    F_k = -1/2 rho C_d A_k |v|^2 cos a_k v_hat,     tau_aero = sum_k c_k x F_k

v is the spacecraft's velocity relative to the co-rotating atmosphere, v_rel = v_i - omega_E x r_i
(winds ignored). No panel shadows another (exact for a convex body such as a cube).

Solar radiation pressure, flat plates (Montenbruck & Gill, *Satellite Orbits*, 2000, sec. 3.4;
Wertz 1978, sec. 17.2; Vallado, 4th ed., sec. 8.6.4): with s the unit vector to the sun (body
frame), cos t_k = n_k . s > 0 (illuminated), specular and diffuse reflectivities r_s, r_d
(absorbed 1 - r_s - r_d)::

    P = (1361 W/m^2 / c) (1 AU / d)^2 nu            (nu = sunlit fraction from the shadow model)
    F_k = -P A_k cos t_k [ (1 - r_s) s + 2 (r_s cos t_k + r_d / 3) n_k ],   tau_srp = sum_k c_k x F_k

1361 W/m^2: total solar irradiance at 1 AU (Kopp & Lean 2011). The geocentric sun direction is used
for s (parallax < 0.003 deg in LEO).

Residual magnetic dipole (Wertz 1978, sec. 17.2)::

    tau_mag = m_b x B_b,   B_b = C_bi B_i   (m in A m^2, B in T)

Panels are packed as a (P, 7) float64 array: [n_x, n_y, n_z, area_m2, c_x, c_y, c_z] (n unit,
body frame; c in m relative to the centre of mass).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

__all__ = [
    "MU_EARTH_M3_S2",
    "SOLAR_IRRADIANCE_W_M2",
    "SPEED_OF_LIGHT_M_S",
    "DisturbanceParams",
    "make_params",
    "no_disturbances",
    "cube_panels",
    "gravity_gradient_into",
    "aero_torque_into",
    "srp_torque_into",
    "magnetic_dipole_torque_into",
    "disturbance_torques_into",
]

MU_EARTH_M3_S2 = 3.986004418e14
SOLAR_IRRADIANCE_W_M2 = 1361.0
SPEED_OF_LIGHT_M_S = 299792458.0
AU_M = 149597870700.0
EARTH_ROTATION_RAD_S = 7.292115146706979e-5


class DisturbanceParams(NamedTuple):
    """Parameters of :func:`disturbance_torques_into` (a numba-compatible NamedTuple).

    Enable flags are float64 0.0 / 1.0 (numba types the tuple once; floats keep every field numeric).
    """

    enable_gravity_gradient: float
    enable_aero: float
    enable_srp: float
    enable_magnetic: float
    inertia_b_kg_m2: np.ndarray  # (3, 3) about the centre of mass, body frame
    panels: np.ndarray  # (P, 7): [n_b (3), area_m2, cp_b_m (3)]
    drag_coefficient: float
    reflect_specular: float
    reflect_diffuse: float
    dipole_b_a_m2: np.ndarray  # (3,) residual dipole, body frame


def _f64(a, shape, name):
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has non-finite entries")
    return arr


def make_params(
    *,
    inertia_b_kg_m2,
    panels,
    drag_coefficient: float,
    reflect_specular: float,
    reflect_diffuse: float,
    dipole_b_a_m2,
    enable_gravity_gradient: bool,
    enable_aero: bool,
    enable_srp: bool,
    enable_magnetic: bool,
) -> DisturbanceParams:
    """Validated :class:`DisturbanceParams` (arrays made contiguous float64)."""
    panels = _f64(panels, None, "panels").reshape(-1, 7) if np.size(panels) else np.zeros((0, 7))
    if not (reflect_specular >= 0.0 and reflect_diffuse >= 0.0 and reflect_specular + reflect_diffuse <= 1.0):
        raise ValueError(f"reflect_specular={reflect_specular}, reflect_diffuse={reflect_diffuse}: "
                         "expected non-negative with a sum <= 1")
    return DisturbanceParams(
        enable_gravity_gradient=float(bool(enable_gravity_gradient)),
        enable_aero=float(bool(enable_aero)),
        enable_srp=float(bool(enable_srp)),
        enable_magnetic=float(bool(enable_magnetic)),
        inertia_b_kg_m2=_f64(inertia_b_kg_m2, (3, 3), "inertia_b_kg_m2"),
        panels=panels,
        drag_coefficient=float(drag_coefficient),
        reflect_specular=float(reflect_specular),
        reflect_diffuse=float(reflect_diffuse),
        dipole_b_a_m2=_f64(dipole_b_a_m2, (3,), "dipole_b_a_m2"),
    )


def no_disturbances(inertia_b_kg_m2) -> DisturbanceParams:
    """Params with every torque disabled (no panels, zero dipole); the inertia is kept for shape."""
    return make_params(
        inertia_b_kg_m2=inertia_b_kg_m2, panels=np.zeros((0, 7)), drag_coefficient=0.0,
        reflect_specular=0.0, reflect_diffuse=0.0, dipole_b_a_m2=np.zeros(3),
        enable_gravity_gradient=False, enable_aero=False, enable_srp=False, enable_magnetic=False,
    )


def cube_panels(edge_m: float, cp_offset_b_m=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Six (P=6, 7) panels of a cube of edge ``edge_m``.

    ``cp_offset_b_m`` is the cube's geometric centre relative to the centre of mass (body frame, m),
    i.e. minus the centre-of-mass offset; face k's centre of pressure is n_k edge/2 + cp_offset.
    """
    if not edge_m > 0.0:
        raise ValueError(f"edge_m={edge_m}: expected > 0")
    offset = _f64(cp_offset_b_m, (3,), "cp_offset_b_m")
    panels = np.zeros((6, 7))
    for k, (axis, sign) in enumerate([(0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)]):
        panels[k, axis] = sign
        panels[k, 3] = edge_m**2
        panels[k, 4:7] = offset
        panels[k, 4 + axis] += sign * edge_m / 2.0
    return panels


# ------------------------------------------------------------------------------ kernels


@numba.njit(cache=True)
def _rotate(C, x, y, z, k):
    return C[k, 0] * x + C[k, 1] * y + C[k, 2] * z


@numba.njit(cache=True)
def _gravity_gradient(C_bi, rx, ry, rz, inertia_b):
    r = np.sqrt(rx * rx + ry * ry + rz * rz)
    ox = _rotate(C_bi, rx, ry, rz, 0) / r
    oy = _rotate(C_bi, rx, ry, rz, 1) / r
    oz = _rotate(C_bi, rx, ry, rz, 2) / r
    ix = inertia_b[0, 0] * ox + inertia_b[0, 1] * oy + inertia_b[0, 2] * oz
    iy = inertia_b[1, 0] * ox + inertia_b[1, 1] * oy + inertia_b[1, 2] * oz
    iz = inertia_b[2, 0] * ox + inertia_b[2, 1] * oy + inertia_b[2, 2] * oz
    k = 3.0 * MU_EARTH_M3_S2 / (r * r * r)
    return k * (oy * iz - oz * iy), k * (oz * ix - ox * iz), k * (ox * iy - oy * ix)


@numba.njit(cache=True)
def gravity_gradient_into(C_bi, r_i_m, inertia_b, out):
    """tau_gg (3,) N m into ``out``: 3 mu / r^3 o_b x (I o_b)."""
    out[0], out[1], out[2] = _gravity_gradient(C_bi, r_i_m[0], r_i_m[1], r_i_m[2], inertia_b)


@numba.njit(cache=True, inline="always")
def _panel_moment(panels, k, fx, fy, fz):
    """c_k x F for the force F acting at panel k's centre of pressure c_k."""
    cx, cy, cz = panels[k, 4], panels[k, 5], panels[k, 6]
    return cy * fz - cz * fy, cz * fx - cx * fz, cx * fy - cy * fx


@numba.njit(cache=True)
def _aero(C_bi, vx_i, vy_i, vz_i, rho, panels, cd):
    vx = _rotate(C_bi, vx_i, vy_i, vz_i, 0)
    vy = _rotate(C_bi, vx_i, vy_i, vz_i, 1)
    vz = _rotate(C_bi, vx_i, vy_i, vz_i, 2)
    tx = 0.0
    ty = 0.0
    tz = 0.0
    speed = np.sqrt(vx * vx + vy * vy + vz * vz)
    if speed == 0.0 or rho == 0.0:
        return tx, ty, tz
    ux, uy, uz = vx / speed, vy / speed, vz / speed
    q = 0.5 * rho * cd * speed * speed
    for k in range(panels.shape[0]):
        cos_a = panels[k, 0] * ux + panels[k, 1] * uy + panels[k, 2] * uz
        if cos_a > 0.0:
            f = -q * panels[k, 3] * cos_a
            mx, my, mz = _panel_moment(panels, k, f * ux, f * uy, f * uz)
            tx += mx
            ty += my
            tz += mz
    return tx, ty, tz


@numba.njit(cache=True)
def aero_torque_into(C_bi, v_rel_i_m_s, rho_kg_m3, panels, drag_coefficient, out):
    """tau_aero (3,) N m into ``out``; v_rel_i_m_s is the velocity relative to the atmosphere."""
    out[0], out[1], out[2] = _aero(C_bi, v_rel_i_m_s[0], v_rel_i_m_s[1], v_rel_i_m_s[2], rho_kg_m3, panels,
                                   drag_coefficient)


@numba.njit(cache=True)
def _srp(C_bi, sx_i, sy_i, sz_i, distance_m, nu, panels, rs, rd):
    tx = 0.0
    ty = 0.0
    tz = 0.0
    if nu <= 0.0:
        return tx, ty, tz
    sx = _rotate(C_bi, sx_i, sy_i, sz_i, 0)
    sy = _rotate(C_bi, sx_i, sy_i, sz_i, 1)
    sz = _rotate(C_bi, sx_i, sy_i, sz_i, 2)
    norm = np.sqrt(sx * sx + sy * sy + sz * sz)
    sx, sy, sz = sx / norm, sy / norm, sz / norm
    au_d = AU_M / distance_m
    p = SOLAR_IRRADIANCE_W_M2 / SPEED_OF_LIGHT_M_S * au_d * au_d * nu
    for k in range(panels.shape[0]):
        nx, ny, nz = panels[k, 0], panels[k, 1], panels[k, 2]
        cos_t = nx * sx + ny * sy + nz * sz
        if cos_t > 0.0:
            a = -p * panels[k, 3] * cos_t
            g_s = a * (1.0 - rs)
            g_n = a * 2.0 * (rs * cos_t + rd / 3.0)
            mx, my, mz = _panel_moment(panels, k, g_s * sx + g_n * nx, g_s * sy + g_n * ny, g_s * sz + g_n * nz)
            tx += mx
            ty += my
            tz += mz
    return tx, ty, tz


@numba.njit(cache=True)
def srp_torque_into(C_bi, sun_i, sun_distance_m, sunlit_fraction, panels, reflect_specular, reflect_diffuse, out):
    """tau_srp (3,) N m into ``out``; sun_i is the (geocentric) unit vector to the sun, inertial."""
    out[0], out[1], out[2] = _srp(C_bi, sun_i[0], sun_i[1], sun_i[2], sun_distance_m, sunlit_fraction, panels,
                                  reflect_specular, reflect_diffuse)


@numba.njit(cache=True)
def _magnetic(C_bi, bx_i, by_i, bz_i, m):
    bx = _rotate(C_bi, bx_i, by_i, bz_i, 0)
    by = _rotate(C_bi, bx_i, by_i, bz_i, 1)
    bz = _rotate(C_bi, bx_i, by_i, bz_i, 2)
    return m[1] * bz - m[2] * by, m[2] * bx - m[0] * bz, m[0] * by - m[1] * bx


@numba.njit(cache=True)
def magnetic_dipole_torque_into(C_bi, b_i_t, dipole_b_a_m2, out):
    """tau_mag = m_b x (C_bi B_i) (3,) N m into ``out``."""
    out[0], out[1], out[2] = _magnetic(C_bi, b_i_t[0], b_i_t[1], b_i_t[2], dipole_b_a_m2)


@numba.njit(cache=True)
def disturbance_torques_into(C_bi, r_i_m, v_i_m_s, b_i_t, sun_i, sun_distance_m, sunlit_fraction,
                             rho_kg_m3, params, out):
    """All four torques into ``out`` (4, 3): rows gravity gradient, aero, SRP, magnetic (N m).

    A row is zero when its enable flag in ``params`` is 0. Sum the rows for the total torque.
    """
    for i in range(4):
        for j in range(3):
            out[i, j] = 0.0
    if params.enable_gravity_gradient != 0.0:
        out[0, 0], out[0, 1], out[0, 2] = _gravity_gradient(C_bi, r_i_m[0], r_i_m[1], r_i_m[2],
                                                            params.inertia_b_kg_m2)
    if params.enable_aero != 0.0:
        # v_rel = v - omega_E x r, omega_E along the inertial z axis
        vx = v_i_m_s[0] + EARTH_ROTATION_RAD_S * r_i_m[1]
        vy = v_i_m_s[1] - EARTH_ROTATION_RAD_S * r_i_m[0]
        vz = v_i_m_s[2]
        out[1, 0], out[1, 1], out[1, 2] = _aero(C_bi, vx, vy, vz, rho_kg_m3, params.panels,
                                                params.drag_coefficient)
    if params.enable_srp != 0.0:
        out[2, 0], out[2, 1], out[2, 2] = _srp(C_bi, sun_i[0], sun_i[1], sun_i[2], sun_distance_m,
                                               sunlit_fraction, params.panels, params.reflect_specular,
                                               params.reflect_diffuse)
    if params.enable_magnetic != 0.0:
        out[3, 0], out[3, 1], out[3, 2] = _magnetic(C_bi, b_i_t[0], b_i_t[1], b_i_t[2], params.dipole_b_a_m2)
