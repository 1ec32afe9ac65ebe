"""Magnetometer calibration: gains G, misalignment A and bias D of M = G A (b_s + D) + w.

The reading model is adcs.sensors.magnetometer's (GNB ADCS reference section 4): b_s the field
in the nominal sensor axes, A = C(theta) a small rotation (rows: the true sensor axes), D in uT.
Three methods (reference section 4, "Calibration methods in the source"):

- :func:`three_point`: three orthogonal readings per plane in a known constant field (+i, +j, -i
  for the plane of axes i, j about k). To first order in theta (second-order terms theta D / |B|
  dropped): g_i = (m_i(+i) - m_i(-i)) / 2B, D_i = (m_i(+i) + m_i(-i)) / 2 g_i,
  A_ij = (m_i(+j) / g_i - D_i) / B; axis j's gain, bias and A_ji from the same three readings;
  theta_k = (A_ij - A_ji) / 2 (A ~ I - theta^x). Each gain and bias is found twice (two planes)
  and averaged. Observes everything, limited by how well the rig knows the field's direction.
- :func:`many_point` (after Graven et al.): readings in many attitudes with only |B| known;
  minimises sum_k (|N G^-1 M_k - D'|^2 - |B_k|^2)^2 / |B|^4 with scipy.optimize.least_squares
  over G, D' and the non-orthogonal part N = I + S (S symmetric, zero diagonal). |A^-1 v| = |v|
  for a rotation A, so a magnitude-only fit CANNOT OBSERVE the rotation: the rotation is held at
  the seed's (D = R_seed^T D'), and the result is no better than the seed there (the source's
  remark on seeding from three-point values). Nor can it see an axis's sign (g_i -> -g_i with
  D'_i -> -D'_i leaves |b| unchanged): a fit that ends at a negative gain is refused. It sees the gains (absolute scale only through
  the stated |B|), the bias and any non-orthogonality (zero in this project's model: a check).
- :func:`vector_fit`: the field vector known (a rig): least squares of the counts residual
  M - G A (b_s + D) over all nine parameters, seeded by the linear solution M = K b + k.

Uncertainty: the fits' covariance is s^2 (J^T J)^-1 at the solution (s^2 = residual sum of
squares / degrees of freedom); the three-point's is its estimator's Jacobian (numerical, 1e-3
count steps) applied to the readings' noise s^2 from the vector model's residual at its
solution. Internally SI (counts per tesla, rad, tesla); the Fit carries schema units.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares

from adcs.calibration.result import Fit, NotConverged, flat_names
from adcs.core.attitude import matrix_to_quat_shepperd, quat_from_axis_angle, quat_to_matrix, rotation_vector
from adcs.core.units import DEG, from_si, to_si

__all__ = ["MagnetometerEstimate", "three_point", "many_point", "vector_fit", "model_counts", "rotation_of",
           "NOT_OBSERVABLE", "SECTION"]

SECTION = "spacecraft.sensors.magnetometer"
UT = to_si(1.0, "uT")
NOT_OBSERVABLE = {
    "three-point": ["second-order terms (theta D / |B|, about 3e-4 of the reading) are neglected; the field's direction "
                    "is only as good as the rig's (the source: about +-1 deg, limited by the compass)"],
    "many-point": ["a pure rotation of the sensor axes (|A^-1 v| = |v|): believed_misalignment_deg is the seed's, not fitted",
                   "absolute scale beyond the stated |B|: the gains are only as good as the reference magnitude",
                   "each axis's sign (gain -g with bias -D fits as well): a fit ending at a negative gain is refused"],
    "vector": ["nothing of the model; the result is only as good as the reference field's direction and magnitude"],
}


class MagnetometerEstimate(NamedTuple):
    """SI: gains counts per tesla (3,), misalignment rotation vector rad (3,), bias tesla (3,)."""

    gain_counts_per_t: np.ndarray
    theta_rad: np.ndarray
    bias_t: np.ndarray


def rotation_of(theta_rad: np.ndarray) -> np.ndarray:
    """A = C(theta) (3, 3), as adcs.sensors.magnetometer.misalignment_matrix (radians here)."""
    angle = float(np.linalg.norm(theta_rad))
    return np.eye(3) if angle == 0.0 else quat_to_matrix(quat_from_axis_angle(np.asarray(theta_rad, float), angle))


def rotation_of_matrix(a: np.ndarray) -> np.ndarray:
    """theta (3,) rad of a rotation matrix A = C(theta): the inverse of :func:`rotation_of`."""
    return rotation_vector(matrix_to_quat_shepperd(a))


def model_counts(est: MagnetometerEstimate, b_s_t: np.ndarray) -> np.ndarray:
    """(n, 3) noise-free M = G A (b_s + D)."""
    return (np.asarray(b_s_t) + est.bias_t) @ rotation_of(est.theta_rad).T * est.gain_counts_per_t


# ----------------------------------------------------------------------------- three-point

_AXIS_DIRECTIONS = np.vstack([np.eye(3), -np.eye(3)])  # +x +y +z -x -y -z


def orientation_means(counts: np.ndarray, ref_s_t: np.ndarray, lines: np.ndarray, *, tolerance_deg: float = 5.0):
    """(6, 3) mean counts and (6, 3) mean field per principal direction +x +y +z -x -y -z; ValueError
    (with the file line) for a reading whose field is not along an axis, or a direction not read."""
    unit = ref_s_t / np.linalg.norm(ref_s_t, axis=1, keepdims=True)
    cosines = unit @ _AXIS_DIRECTIONS.T
    nearest = np.argmax(cosines, axis=1)
    off = np.nonzero(cosines[np.arange(len(unit)), nearest] < np.cos(tolerance_deg * DEG))[0]
    if off.size:
        raise ValueError(f"line {lines[off[0]]}: the three-point method needs the reference field along a sensor axis "
                         f"(within {tolerance_deg:g} deg); this reading's is not")
    missing = [name for d, name in enumerate(("+x", "+y", "+z", "-x", "-y", "-z")) if not np.any(nearest == d)]
    if missing:
        raise ValueError(f"the three-point method needs readings with the field along +x, +y, +z, -x, -y, -z; "
                         f"missing: {', '.join(missing)}")
    m = np.array([counts[nearest == d].mean(axis=0) for d in range(6)])
    b = np.array([ref_s_t[nearest == d].mean(axis=0) for d in range(6)])
    n = np.array([np.sum(nearest == d) for d in range(6)])
    return m, b, n


def three_point_solution(m: np.ndarray, field_t: float) -> MagnetometerEstimate:
    """The small-angle solution (module docstring) from the (6, 3) mean counts per direction."""
    gains, biases, theta = [[], [], []], [[], [], []], np.zeros(3)
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        plus_i, plus_j, minus_i = m[i], m[j], m[i + 3]
        g_i = (plus_i[i] - minus_i[i]) / (2.0 * field_t)
        d_i = (plus_i[i] + minus_i[i]) / (2.0 * g_i)
        a_ij = (plus_j[i] / g_i - d_i) / field_t
        gd_j = 0.5 * (plus_i[j] + minus_i[j])
        g_j = (plus_j[j] - gd_j) / field_t
        a_ji = (plus_i[j] - minus_i[j]) / (2.0 * g_j * field_t)
        gains[i].append(g_i)
        gains[j].append(g_j)
        biases[i].append(d_i)
        biases[j].append(gd_j / g_j)
        theta[k] = 0.5 * (a_ij - a_ji)
    return MagnetometerEstimate(np.array([np.mean(g) for g in gains]), theta, np.array([np.mean(d) for d in biases]))


def three_point(counts: np.ndarray, ref_s_t: np.ndarray, lines: np.ndarray) -> Fit:
    """Three-point calibration from readings with the field along the six axis directions."""
    m, b, n = orientation_means(counts, ref_s_t, lines)
    field_t = float(np.mean(np.linalg.norm(b, axis=1)))
    est = three_point_solution(m, field_t)
    residual = counts - model_counts(est, ref_s_t)
    dof = residual.size - 9
    s2 = float(np.sum(residual ** 2) / dof) if dof > 0 else 1.0
    jac = np.zeros((9, 18))
    for c in range(18):  # the estimator's sensitivity to each mean reading
        step = m.copy()
        step.flat[c] += 1e-3
        jac[:, c] = (_vector(three_point_solution(step, field_t)) - _vector(est)) / 1e-3
    noise = np.repeat(s2 / n, 3)  # variance of each mean reading, counts^2
    cov = (jac * noise) @ jac.T
    residuals = {"counts residual per reading": {"reading": np.arange(len(counts)), **_axes(residual)}}
    return _fit("three-point", est, cov, residuals, [f"{len(counts)} readings in 6 directions, |B| = "
                                                     f"{from_si(field_t, 'uT'):.2f} uT; rms residual {np.sqrt(s2):.2f} counts"])


# ----------------------------------------------------------------------------- vector fit


def linear_seed(counts: np.ndarray, b_s_t: np.ndarray) -> MagnetometerEstimate:
    """Seed from the linear model M = K b + k: G = row norms of K, A the rotation nearest G^-1 K
    (polar decomposition by SVD), D = (G A)^-1 k."""
    design = np.column_stack([b_s_t / UT, np.ones(len(b_s_t))])
    coef, *_ = np.linalg.lstsq(design, counts, rcond=None)
    k_mat = coef[:3].T / UT
    gains = np.linalg.norm(k_mat, axis=1)
    u, _, vt = np.linalg.svd(k_mat / gains[:, None])
    a = u @ vt
    return MagnetometerEstimate(gains, rotation_of_matrix(a), np.linalg.solve(gains[:, None] * a, coef[3]))


def vector_fit(counts: np.ndarray, b_s_t: np.ndarray) -> Fit:
    """Least squares of M - G A (b_s + D) in counts over G, theta, D (module docstring)."""
    seed = linear_seed(counts, b_s_t)
    scale = _scales(seed, float(np.mean(np.linalg.norm(b_s_t, axis=1))))

    def residual(x):
        return (counts - model_counts(_unpack(x, scale), b_s_t)).ravel()

    sol = _solve(residual, _vector(seed) / scale, "vector")
    est = _unpack(sol.x, scale)
    res = residual(sol.x).reshape(-1, 3)
    cov = _covariance(sol, res.size, scale)
    return _fit("vector", est, cov, {"counts residual per reading": {"reading": np.arange(len(counts)), **_axes(res)}},
                [f"{len(counts)} readings, rms residual {np.sqrt(np.mean(res ** 2)):.2f} counts, "
                 f"{sol.nfev} evaluations"])


# ----------------------------------------------------------------------------- many-point


def many_point(counts: np.ndarray, field_t: np.ndarray, seed: MagnetometerEstimate, *, seed_name: str,
               seed_sigma_deg: list[float] | None = None) -> Fit:
    """Magnitude-only fit seeded by ``seed`` (module docstring); the rotation stays the seed's."""
    rot = rotation_of(seed.theta_rad)
    b0 = float(np.mean(field_t))
    scale = np.concatenate([seed.gain_counts_per_t, np.ones(3), np.full(3, b0)])

    def unpack(x):
        g = x[:3] * scale[:3]
        s = np.array([[0.0, x[3], x[4]], [x[3], 0.0, x[5]], [x[4], x[5], 0.0]])
        return g, np.eye(3) + s, x[6:] * b0

    def residual(x):
        g, n_mat, d_rot = unpack(x)
        b = (counts / g) @ n_mat.T - d_rot
        return (np.sum(b * b, axis=1) - field_t ** 2) / b0 ** 2

    x0 = np.concatenate([np.ones(3), np.zeros(3), (rot @ seed.bias_t) / b0])
    sol = _solve(residual, x0, "many-point")
    g, n_mat, d_rot = unpack(sol.x)
    if np.any(g <= 0.0):
        raise NotConverged(f"the many-point fit converged to a mirror solution (gains {np.round(g * UT, 3).tolist()} "
                           "counts/uT: an axis's sign is not observable from |B|); seed it closer to the truth")
    est = MagnetometerEstimate(g, seed.theta_rad, rot.T @ d_rot)
    cov9 = _covariance(sol, len(counts), scale)
    keep = [0, 1, 2, 6, 7, 8]  # gains and bias; the non-orthogonality has no schema key
    cov_gd = cov9[np.ix_(keep, keep)]
    to_d = np.eye(6)
    to_d[3:, 3:] = rot.T  # D = R^T D'
    cov_gd = to_d @ cov_gd @ to_d.T
    skew_deg = np.degrees(sol.x[3:6])
    res = residual(sol.x) * b0 ** 2 / (2.0 * field_t)  # |b| - |B| to first order, tesla
    fit = _fit("many-point", est, cov_gd, {"magnitude residual per reading": {
        "reading": np.arange(len(counts)), "|b| - |B| (uT)": from_si(1.0, "uT") * res}}, [
        f"{len(counts)} readings, rms magnitude residual {from_si(float(np.sqrt(np.mean(res ** 2))), 'uT'):.3f} uT, "
        f"{sol.nfev} evaluations; seeded from {seed_name}",
        f"non-orthogonality found (symmetric off-diagonal of N, deg): {np.round(skew_deg, 4).tolist()} (the model has none)"],
        fitted=("believed_gain_counts_per_ut", "believed_bias_ut"))
    if seed_sigma_deg is not None:  # carried over from the seed, not fitted
        fit.values["believed_misalignment_deg"] = np.degrees(seed.theta_rad).tolist()
        fit.sigma["believed_misalignment_deg"] = list(seed_sigma_deg)
        fit.summary.append("believed_misalignment_deg carried over from the seed (not observable by this method)")
    return fit


# ----------------------------------------------------------------------------- shared


def _vector(est: MagnetometerEstimate) -> np.ndarray:
    return np.concatenate([est.gain_counts_per_t, est.theta_rad, est.bias_t])


def _scales(est: MagnetometerEstimate, field_t: float) -> np.ndarray:
    """Parameter scales making the solver's unknowns of order one: the seed gains, 1 rad, |B|."""
    return np.concatenate([est.gain_counts_per_t, np.ones(3), np.full(3, field_t)])


def _unpack(x: np.ndarray, scale: np.ndarray) -> MagnetometerEstimate:
    v = x * scale
    return MagnetometerEstimate(v[:3], v[3:6], v[6:])


def _solve(residual, x0: np.ndarray, method: str):
    sol = least_squares(residual, x0, method="lm", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000)
    if not sol.success or not np.all(np.isfinite(sol.x)):
        raise NotConverged(f"the {method} fit did not converge: {sol.message}")
    return sol


def _covariance(sol, n_residuals: int, scale: np.ndarray) -> np.ndarray:
    """s^2 (J^T J)^-1 in SI (the solver's unknowns times ``scale``)."""
    dof = n_residuals - len(sol.x)
    if dof <= 0:
        raise NotConverged(f"{n_residuals} residuals for {len(sol.x)} unknowns: no degrees of freedom left")
    s2 = 2.0 * sol.cost / dof
    jtj = sol.jac.T @ sol.jac
    if np.linalg.cond(jtj) > 1e14:
        raise NotConverged("the fit's normal matrix is singular: the readings do not observe every parameter "
                           "(too few attitudes?)")
    return s2 * np.linalg.inv(jtj) * np.outer(scale, scale)


#: SI -> schema unit per parameter block: gains counts/T -> counts/uT, rad -> deg, T -> uT
_TO_SCHEMA = {"believed_gain_counts_per_ut": UT, "believed_misalignment_deg": 1.0 / DEG, "believed_bias_ut": 1.0 / UT}
_BLOCK = {"believed_gain_counts_per_ut": 0, "believed_misalignment_deg": 1, "believed_bias_ut": 2}


def _fit(method: str, est: MagnetometerEstimate, cov_si: np.ndarray, residuals: dict, summary: list[str],
         fitted=tuple(_TO_SCHEMA)) -> Fit:
    values = {key: (np.asarray(est[_BLOCK[key]]) * _TO_SCHEMA[key]).tolist() for key in fitted}
    factors = np.concatenate([np.full(3, _TO_SCHEMA[key]) for key in fitted])
    cov = cov_si * np.outer(factors, factors)
    sd = np.sqrt(np.diag(cov))
    sigma = {key: sd[3 * i:3 * i + 3].tolist() for i, key in enumerate(fitted)}
    return Fit("magnetometer", method, SECTION, values, sigma, flat_names(values), cov, list(NOT_OBSERVABLE[method]),
               residuals, summary)


def _axes(residual: np.ndarray) -> dict[str, np.ndarray]:
    return {f"{axis} (counts)": residual[:, i] for i, axis in enumerate("xyz")}
