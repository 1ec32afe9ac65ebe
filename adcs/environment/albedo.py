"""Earth albedo at the spacecraft: the brightest sunlit, visible cells of a gridded Lambertian Earth.

Earth: a sphere, R = 6378.137 km, cut into the cells of a reduced latitude-longitude grid:
latitude bands ``cell_deg`` high (default 5 deg), band j cut into max(3, round(360 cos(lat_j) /
cell_deg)) equal cells, so every cell is about cell_deg square (a regular grid would crowd 72
slivers around each pole and need twice the kept cells there). Cell i has centre direction n_i
and area A_i = R^2 dlon_j (sin lat_hi - sin lat_lo); the areas sum to 4 pi R^2 exactly. Each
cell is a uniform Lambertian reflector of reflectivity rho (default 0.30). Cell i contributes only if it is
sunlit (n_i . s > 0) and sees the spacecraft (n_i . r > R, the spacecraft above its horizon);
its irradiance at the spacecraft, on a surface facing the cell, is

    E_i = rho E_sun A_i cos(theta_sun,i) cos(theta_sat,i) / (pi d_i^2)       W/m^2
    cos(theta_sun,i) = n_i . s,   cos(theta_sat,i) = n_i . (r - R n_i) / d_i,   d_i = |r - R n_i|
    E_sun = 1361 W/m^2 (1 AU / d_sun)^2                           (Kopp & Lean 2011, at 1 AU)
    u_i = (R n_i - r) / d_i                                         spacecraft -> cell, unit

(radiance rho E_sun cos(theta_sun) / pi of a Lambertian surface times the cell's solid angle;
e.g. Wertz, *Spacecraft Attitude Determination and Control*, 1978, sec. 5.3; Bhanderi, "Modeling
Earth albedo for satellites in Earth orbit", AIAA GNC 2005, eq. 6, the same sum over cells).
A sensor of unit normal n sees sum_i E_i max(0, u_i . n). Check: far away at zero phase the sum
tends to (2/3) rho E_sun (R/r)^2, the Lambert sphere's geometric albedo 2/3 rho (tests).

Frame: r_i_m, sun_i (geocentric unit vector) and the output u_i are in one inertial frame (TEME).
The grid is built in that frame directly: with a UNIFORM reflectivity the continuous model is
invariant under the Earth's rotation, so rotating the grid with GMST would change only which
cells the discretisation cuts, not the physics. A reflectivity map (e.g. TOMS) would need the
grid Earth-fixed and rotated with adcs.environment.frames.teme_to_ecef.

Validity and what is left out: no atmosphere, clouds or seasons (one mean reflectivity, the
Bond albedo), no specular glint or forward scattering near the terminator, no Earth
oblateness; the sun is taken at infinity for the cell's illumination (parallax R/d_sun = 4e-5
rad). Each cell is all in or all out by its centre's horizon and terminator tests; the error of
that shrinks with the cell size (about 0.5 % of the total at 5 deg, 615 km, sub-solar; tests).
Units: SI (m, W/m^2); T samples, C cells, M kept cells.

ASSUMPTIONS: cell size 5 deg (1654 cells; a 615 km spacecraft sees at most 76 sunlit ones);
reflectivity 0.30, the Earth's mean Bond albedo; only the ``max_cells`` (default 64) brightest
contributing cells of each sample are kept (zero-padded): over a 615 km polar orbit the loss is
at most 0.2 % (0.8 W/m^2) of the total. ``e_total_w_m2`` is the untruncated sum, so the
truncation loss is e_total - e.sum(-1). Cost: about 0.1 s per 5800-sample orbit at 5 deg; the
kept arrays hold 32 max_cells bytes per sample (2 KiB at 64).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["EARTH_RADIUS_M", "SOLAR_IRRADIANCE_W_M2", "AU_M", "AlbedoCells", "earth_grid", "albedo_cells", "no_albedo"]

EARTH_RADIUS_M = 6378137.0
SOLAR_IRRADIANCE_W_M2 = 1361.0  # at 1 AU (Kopp & Lean 2011)
AU_M = 149597870700.0
_CHUNK_ELEMENTS = 1 << 21  # samples x cells per block: bounds the dense temporaries to ~16 MB each


class AlbedoCells(NamedTuple):
    """The albedo of each sample: its brightest cells and the untruncated total."""

    u_i: np.ndarray  # (T, M, 3) unit spacecraft -> cell, inertial; zero where padded
    e_w_m2: np.ndarray  # (T, M) irradiance of each kept cell, descending; zero where padded
    e_total_w_m2: np.ndarray  # (T,) sum over every contributing cell (before truncation)


def earth_grid(cell_deg: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """Cell centre directions n (C, 3) and areas (C,) m^2 of the reduced lat-lon grid (module
    docstring); 180 / cell_deg must be a whole number."""
    n_lat = int(round(180.0 / cell_deg))
    if n_lat < 1 or abs(n_lat * cell_deg - 180.0) > 1e-9:
        raise ValueError(f"cell_deg={cell_deg!r}: 180 deg must be a whole number of cells")
    lat_edges = np.linspace(-0.5 * np.pi, 0.5 * np.pi, n_lat + 1)
    lat = 0.5 * (lat_edges[:-1] + lat_edges[1:])
    n_lon = np.maximum(3, np.rint(2 * n_lat * np.cos(lat))).astype(np.int64)
    lat_c = np.repeat(lat, n_lon)
    lon_c = np.concatenate([(np.arange(k) + 0.5) * (2.0 * np.pi / k) for k in n_lon])
    area = np.repeat(EARTH_RADIUS_M**2 * (2.0 * np.pi / n_lon) * np.diff(np.sin(lat_edges)), n_lon)
    n = np.stack([np.cos(lat_c) * np.cos(lon_c), np.cos(lat_c) * np.sin(lon_c), np.sin(lat_c)], axis=-1)
    return np.ascontiguousarray(n), np.ascontiguousarray(area)


def albedo_cells(r_i_m, sun_i, sun_distance_m, cell_deg: float = 5.0, reflectivity: float = 0.30,
                 max_cells: int = 64) -> AlbedoCells:
    """Albedo cells of every sample (module docstring): inputs (T, 3) m, (T, 3) unit, (T,) m."""
    r = np.asarray(r_i_m, dtype=np.float64).reshape(-1, 3)
    s = np.asarray(sun_i, dtype=np.float64).reshape(-1, 3)
    d_sun = np.asarray(sun_distance_m, dtype=np.float64).reshape(-1)
    if not (r.shape == s.shape and d_sun.shape == r.shape[:1]):
        raise ValueError(f"shapes {r.shape}, {s.shape}, {d_sun.shape}: expected (T, 3), (T, 3), (T,)")
    if max_cells < 1:
        raise ValueError(f"max_cells={max_cells!r}: expected at least 1")
    n, area = earth_grid(cell_deg)
    n_t, m = r.shape[0], int(max_cells)
    u_out = np.zeros((n_t, m, 3))
    e_out = np.zeros((n_t, m))
    total = np.zeros(n_t)
    e_sun = reflectivity * SOLAR_IRRADIANCE_W_M2 * (AU_M / d_sun) ** 2 / np.pi  # rho E_sun / pi
    r2 = np.einsum("ti,ti->t", r, r)
    block = max(1, _CHUNK_ELEMENTS // n.shape[0])
    for a in range(0, n_t, block):
        z = slice(a, min(a + block, n_t))
        n_dot_r = _rows_dot(r[z], n)  # (B, C)
        n_dot_s = _rows_dot(s[z], n)
        tt, cc = np.nonzero((n_dot_r > EARTH_RADIUS_M) & (n_dot_s > 0.0))
        if tt.size == 0:
            continue
        nr = n_dot_r[tt, cc]
        d2 = r2[z][tt] - 2.0 * EARTH_RADIUS_M * nr + EARTH_RADIUS_M**2
        e = e_sun[z][tt] * area[cc] * n_dot_s[tt, cc] * (nr - EARTH_RADIUS_M) / (d2 * np.sqrt(d2))
        total[z] = np.bincount(tt, weights=e, minlength=z.stop - a)
        order = np.lexsort((-e, tt))  # by sample, brightest first
        tt, cc, e, d2 = tt[order], cc[order], e[order], d2[order]
        counts = np.bincount(tt, minlength=z.stop - a)
        rank = np.arange(tt.size) - (np.cumsum(counts) - counts)[tt]
        keep = rank < m
        tt, cc, e, d2, rank = tt[keep], cc[keep], e[keep], d2[keep], rank[keep]
        e_out[a + tt, rank] = e
        u_out[a + tt, rank] = (EARTH_RADIUS_M * n[cc] - r[z][tt]) / np.sqrt(d2)[:, None]
    return AlbedoCells(u_out, e_out, total)


def _rows_dot(a, n):
    """a @ n.T (samples x cells) summed term by term, a_0 n_0 + a_1 n_1 + a_2 n_2: elementwise, so
    each sample's products are bit for bit alike wherever it falls in a block. A BLAS product
    rounds a row by its position in the kernel's blocks (1 ulp), and a run precomputed in
    segments (adcs.fly.segments) would then differ from one precomputed whole."""
    return a[:, 0:1] * n[:, 0] + a[:, 1:2] * n[:, 1] + a[:, 2:3] * n[:, 2]


def no_albedo(n_samples: int, max_cells: int = 1) -> AlbedoCells:
    """Zero albedo of the right shapes (albedo off, or no orbit)."""
    return AlbedoCells(np.zeros((n_samples, max_cells, 3)), np.zeros((n_samples, max_cells)), np.zeros(n_samples))
