"""Fine sun sensor calibration: the origin below the pinhole and the pinhole gap (reference section 4).

Pixel model (adcs.sensors.sun_sensors): the spot's pixel centre, in pixels from the detector's
centre, is P = O - (h / p) [s_x, s_y] / s_z, so only the ratio h / p is observable from pixels:
the gap is found in pixels and scaled by the pixel pitch the flight software believes (stated,
not fitted). The bench data follow the source's pattern: the light swept -45..45 deg in 1 deg
steps at boresight rotations in 5 deg steps (adcs.calibration.bench.sun_sensor_sweep).

- Origin: at a fixed sweep angle alpha, turning the sensor about its boresight moves the spot
  on a conic about O; :func:`fit_ellipse` (Fitzgibbon, Pilu & Fisher, "Direct least square
  fitting of ellipses", IEEE PAMI 21(5), 1999, in the numerically stable form of Halir &
  Flusser 1998) gives its centre. Written here because no maintained numpy/scipy routine fits
  a conic under the ellipse constraint 4ac - b^2 = 1 (skimage.measure.EllipseModel would add a
  dependency for 30 lines). Every sweep angle (|alpha| >= 5 deg) read at every rotation on both
  sides is a ring; their centres are averaged by inverse variance (each from 200 bootstrap
  resamples of its ring), the variance scaled by the rings' reduced chi-square when above one
  (the pixel quantisation is not independent between rings). VALID only if the rotation is
  about the boresight: a boresight tilted by eps from the rotation axis moves every centre by
  about h eps / p (the source's method has the same limit).
- Gap: each edge-of-field reading (the largest |sweep| read at each rotation and side) gives
  h_k = |P_k - O| / tan|alpha_k|. A tilt of the rig's sweep (its zero and its plane, which the
  rig does not know) changes the true angle by a term of opposite sign on opposite sides of the
  detector, to first order linear in the spot's position: h_k = h + g . (P_k - O). The least-
  squares plane's height at the origin is the gap h (numpy.linalg.lstsq; 1-sigma from
  s^2 (X^T X)^-1); one side's estimates alone carry the tilt (tests).
"""

from __future__ import annotations

import numpy as np

from adcs.calibration.result import Fit, NotConverged, flat_names

__all__ = ["fit_ellipse", "ellipse_centre", "calibrate_fss", "SECTION", "NOT_OBSERVABLE"]

SECTION = "spacecraft.sensors.sun_sensors.fine"
NOT_OBSERVABLE = ["the gap and the pixel pitch separately: pixels give only h / p, so believed_gap_mm is scaled by the "
                  "stated believed_pixel_pitch_um (not fitted)"]
BOOTSTRAP = 200


def fit_ellipse(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Conic coefficients [a, b, c, d, e, f] of a x^2 + b xy + c y^2 + d x + e y + f = 0 under
    4ac - b^2 = 1 (Halir & Flusser's reduced eigenproblem); ValueError if no ellipse fits."""
    d1 = np.column_stack([x * x, x * y, y * y])
    d2 = np.column_stack([x, y, np.ones_like(x)])
    s1, s2, s3 = d1.T @ d1, d1.T @ d2, d2.T @ d2
    t = -np.linalg.solve(s3, s2.T)
    m = s1 + s2 @ t
    m = np.array([m[2] / 2.0, -m[1], m[0] / 2.0])  # C1^-1 M, C1 the constraint 4ac - b^2
    values, vectors = np.linalg.eig(m)
    vectors = np.real(vectors)
    cond = 4.0 * vectors[0] * vectors[2] - vectors[1] ** 2
    ok = np.nonzero(cond > 0)[0]
    if ok.size != 1:
        raise ValueError("the points fit no ellipse")
    a1 = vectors[:, ok[0]]
    return np.concatenate([a1, t @ a1])


def ellipse_centre(coef: np.ndarray) -> np.ndarray:
    """(x0, y0) of the conic: the point where its gradient vanishes."""
    a, b, c, d, e, _ = coef
    den = b * b - 4.0 * a * c
    return np.array([(2.0 * c * d - b * e) / den, (2.0 * a * e - b * d) / den])


def _ring_centre(x: np.ndarray, y: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Centre of one ring and its bootstrap covariance."""
    centre = ellipse_centre(fit_ellipse(x, y))
    draws = []
    for _ in range(BOOTSTRAP):
        k = rng.integers(0, len(x), len(x))
        try:
            draws.append(ellipse_centre(fit_ellipse(x[k], y[k])))
        except (ValueError, np.linalg.LinAlgError):
            continue
    if len(draws) < BOOTSTRAP // 2:
        raise NotConverged("the ellipse fit fails on most bootstrap resamples: the ring is too short or too noisy")
    return centre, np.cov(np.array(draws).T)


MIN_RING_RAD = np.radians(5.0)  # smaller rings are a few pixels across: too coarse for a centre


def complete_rings(rotation_rad: np.ndarray, sweep_rad: np.ndarray) -> list[float]:
    """The sweep angles (signed, |sweep| >= 5 deg) read at every boresight rotation on both sides."""
    rotations = np.unique(rotation_rad)
    rings = []
    for level in np.unique(np.abs(sweep_rad)):
        if level < MIN_RING_RAD - 1e-12:
            continue
        sides = [side * level for side in (1.0, -1.0)]
        if all(np.isin(rotations, rotation_rad[sweep_rad == a]).all() for a in sides):
            rings += sides
    if not rings:
        raise NotConverged("no sweep angle was read at every boresight rotation on both sides: no ring for the origin")
    return rings


def _centres(spot_px, sweep_rad, rings, rng):
    centres, covs = [], []
    for alpha in rings:
        on = sweep_rad == alpha
        try:
            c, cov = _ring_centre(spot_px[on, 0], spot_px[on, 1], rng)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise NotConverged(f"the ellipse fit of the ring at sweep {np.degrees(alpha):+g} deg failed: {exc}") from None
        centres.append(c)
        covs.append(cov)
    return np.array(centres), np.array(covs)


def _gap_plane(spot_px, sweep_rad, edge, origin):
    """(coef [h, g_x, g_y] px, covariance, residuals) of the plane through the edge gap estimates."""
    offset = spot_px[edge] - origin
    h_k = np.linalg.norm(offset, axis=1) / np.tan(np.abs(sweep_rad[edge]))
    design = np.column_stack([np.ones(len(h_k)), offset])
    coef, *_ = np.linalg.lstsq(design, h_k, rcond=None)
    res = h_k - design @ coef
    dof = len(h_k) - 3
    if dof <= 0:
        raise NotConverged(f"{len(h_k)} edge-of-field readings: the gap plane needs at least 4")
    return coef, float(res @ res / dof) * np.linalg.inv(design.T @ design), res


def _origin(centres, covs):
    """Inverse-variance mean of the ring centres, its covariance and the reduced chi-square."""
    info = np.linalg.inv(covs)
    cov = np.linalg.inv(info.sum(axis=0))
    origin = cov @ np.einsum("kij,kj->i", info, centres)
    d = centres - origin
    chi2 = float(np.einsum("ki,kij,kj->", d, info, d)) / max(2 * len(centres) - 2, 1)
    return origin, cov * max(chi2, 1.0), chi2


def calibrate_fss(rotation_rad, sweep_rad, pixel, *, pixels_per_axis: int, pixel_pitch_um: float, seed: int = 0) -> Fit:
    """Origin and gap from the sweep readings (module docstring): boresight rotation and sweep
    angles (rad) and ``pixel`` (n, 2) integer indices of each reading."""
    rotation_rad, sweep_rad = np.asarray(rotation_rad, float), np.asarray(sweep_rad, float)
    spot_px = np.asarray(pixel, float) + 0.5 - 0.5 * pixels_per_axis  # pixel centres from the detector centre
    rings = complete_rings(rotation_rad, sweep_rad)
    origin, cov_origin, chi2 = _origin(*_centres(spot_px, sweep_rad, rings, np.random.default_rng(seed)))
    edge = edge_of_field(rotation_rad, sweep_rad)
    coef, cov_plane, res = _gap_plane(spot_px, sweep_rad, edge, origin)
    mm_per_px = pixel_pitch_um * 1e-3
    values = {"believed_origin_offset_px": origin.tolist(), "believed_gap_mm": float(coef[0] * mm_per_px),
              "believed_pixel_pitch_um": float(pixel_pitch_um)}
    cov = np.zeros((4, 4))
    cov[:2, :2] = cov_origin
    cov[2, 2] = cov_plane[0, 0] * mm_per_px ** 2
    sigma = {"believed_origin_offset_px": np.sqrt(np.diag(cov_origin)).tolist(), "believed_gap_mm": float(np.sqrt(cov[2, 2])),
             "believed_pixel_pitch_um": 0.0}
    rings_deg = np.degrees(np.abs(rings))
    summary = [f"origin from {len(rings)} rings (sweep +-{min(rings_deg):.4g}..{max(rings_deg):.4g} deg, every "
               f"rotation read); ring-centre reduced chi-square {chi2:.2f}",
               f"gap from {len(edge)} edge-of-field readings: h/p = {coef[0]:.3f} px, plane slope "
               f"{np.round(coef[1:], 5).tolist()} px/px, rms {np.sqrt(np.mean(res ** 2)):.3f} px",
               f"believed_pixel_pitch_um = {pixel_pitch_um:g} is stated, not fitted (it scales the gap)"]
    plus = sweep_rad[edge] > 0
    residuals = {"gap estimates at the edge of the field less the plane": {
        "rotation (deg)": np.degrees(rotation_rad[edge]), "+sweep side (px)": np.where(plus, res, np.nan),
        "-sweep side (px)": np.where(plus, np.nan, res)}}
    return Fit("sun-sensor", "ellipse + gap plane", SECTION, values, sigma, flat_names(values), cov, list(NOT_OBSERVABLE),
               residuals, summary)


def edge_of_field(rotation_rad: np.ndarray, sweep_rad: np.ndarray) -> np.ndarray:
    """Indices of the largest |sweep| read at each rotation on each side."""
    picks = []
    for psi in np.unique(rotation_rad):
        for side in (1.0, -1.0):
            k = np.nonzero((rotation_rad == psi) & (np.sign(sweep_rad) == side))[0]
            if k.size:
                picks.append(k[np.argmax(np.abs(sweep_rad[k]))])
    return np.array(picks, dtype=int)
