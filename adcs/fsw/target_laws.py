"""Target laws of the flight software: the target attitude q_ti from a thrust vector and the
zenith (the CanX-4&5 control law, both of its heuristics), and from the orbit (LVLH pointing).

Conventions (adcs.core.attitude): q = [e1 e2 e3 eta], q_ti represents C_ti (v_t = C_ti v_i, inertial
-> target), C(q) = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x, C(p (x) q) = C(p) C(q). The target
frame t is where the body frame b should be: body +X on the thrust vector means C_ti^T x = T.

CanX-4&5 control law (GNB ADCS reference section 6). Goal 1: body +X along the unit thrust
vector T (inertial). Goal 2: rotate about +X so that the angle between body +Y (GPS antenna) and
the zenith r (unit position vector) is minimal. The rotation that meets both is unique whenever r
is not parallel to T: +Y is the unit component of r perpendicular to T, and in target axes
r_t = [r.T, |r_perp|, 0]. Both heuristics reach it in two steps through an intermediate frame m:

    a   = x_i x T / |x_i x T|,   phi = angle(x_i, T)               (x_i = [1 0 0], inertial)
    C_mi = cos(phi) 1 + (1 - cos(phi)) a a^T - sin(phi) a^x         (= C(q_mi), q_mi = [a sin(phi/2), cos(phi/2)])
    alpha = atan2(r_m3, r_m2),   r_m = C_mi r
    C_tm = [[1, 0, 0], [0, cos(alpha), sin(alpha)], [0, -sin(alpha), cos(alpha)]]   (= C(q_tm))
    C_ti = C_tm C_mi

Sign convention of the reference's C_mi, checked: it is this project's C(q) of the quaternion
[a sin(phi/2), cos(phi/2)], a passive rotation (v_m = C_mi v_i): the m frame is the inertial
frame turned by phi about a, and since turning x_i by phi about a = x_i x T/|..| brings it onto
T, the first row of C_mi (the m frame's x axis in inertial) is T, i.e. C_mi T = x. C_tm turns
about that x axis, so it keeps x on T, and alpha = atan2(r_m3, r_m2) makes r_t3 = 0 and
r_t2 = |r_perp| >= 0: +Y as close to zenith as possible. Both heuristics therefore compute the
same rotation; they differ in how the quaternion is obtained:

(a) original (the reference's first implementation): build C_ti as above, phi = arccos(x_i . T),
    and extract the quaternion by Grubin's formula with the sign eta = +1/2 sqrt(1 + tr C_ti)
    (adcs.core.attitude.matrix_to_quat_grubin_into). Its failure modes are kept on purpose, they are
    what the study is about: eta = cos(alpha/2) cos(phi/2) (a is perpendicular to x, so the
    cross term of q_tm (x) q_mi vanishes) goes to 0 where the target is a rotation by 180 deg,
    that is T -> -x_i (phi -> pi) or the zenith -> -Y_m (alpha -> +-pi); there the vector part
    (C_jk - C_kj)/(4 eta) loses accuracy as eps/eta and is non-finite at eta = 0 (exactly
    T = -x_i, or alpha = pi); and because Grubin always returns eta >= 0, the quaternion jumps to
    its negative whenever a smooth motion of T and r carries the rotation through 180 deg (alpha
    crosses the atan2 branch cut at +-pi as r drifts, or T passes near -x_i). arccos also
    loses half the digits of phi near 0 and pi (error ~ eps / sin(phi)).
(b) modified (the reference's fix): q_mi from a and phi directly (adcs.core.attitude.
    quat_from_axis_angle_into), r_m = C(q_mi) r, q_tm = [sin(alpha/2), 0, 0, cos(alpha/2)],
    q_t = q_tm (x) q_mi (reference eq. 3.14 after Wertz; adcs.core.attitude.quat_multiply_into), then
    sign continuity: if two or more components of q_t differ in sign (product < 0; a zero
    differs from nothing) from the previous target, q_t is negated (the same rotation). phi is
    computed here as atan2(|x_i x T|, x_i . T), equal to arccos(x_i . T) in exact arithmetic and
    accurate to eps at every angle (arccos would put +X off T by ~1e-8 rad at phi = 1e-8).
    The continuity rule is the reference's; its limits are stated in ``sign_continuity_into``.

Degenerate cases (documented choices, the same in both heuristics):
- T parallel or antiparallel to x_i (|x_i x T| = 0 exactly, a undefined): a = z_i = [0 0 1].
  For T = +x_i phi = 0 and a is immaterial; for T = -x_i the rotation by pi about z_i takes x_i
  onto T, and any axis perpendicular to x_i would do: the final C_ti is the same (it is unique,
  see above), only the quaternion's path through the decomposition differs. The original then
  has eta = 0 exactly and returns a non-finite quaternion (its failure, kept).
- r parallel to T (or r = 0, e.g. free space): alpha = atan2(0, 0) = 0, no roll from m.
- T need not be of unit length (normalised here); T = 0 gives non-finite values.

LVLH pointing (not from the reference): the orbit frame o of adcs.environment.frames, rows of
C_oi: o3 = -r/|r| (nadir), o2 = -(r x v)/|r x v| (negative orbit normal), o1 = o2 x o3 (along
track, the velocity direction on a circular orbit). The target frame is C_ti = C_to C_oi with a
constant signed permutation C_to (:func:`lvlh_frame_matrix`): a named body axis p to nadir
(or to zenith) and a named body axis s along track. Its rate relative to inertial is
omega_oi = (r x v) / |r|^2 (exact for the direction of r; the slow turning of the orbit plane
under perturbations is left out), in target axes omega_t_t = C_ti omega_oi. The quaternion is
extracted by Shepperd's method and kept continuous with the previous target by the dot product
(negated when q . q_prev < 0).

Every kernel works on one member's 1-D/2-D arrays and allocates nothing; the frame loop calls
them through adcs.fsw.guidance.target_into once per frame (inline="always"). The functions
without ``_into`` are the batched front door, for tests and post-flight analysis.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from adcs.core.attitude import (
    matrix_to_quat_grubin_into,
    matrix_to_quat_shepperd_into,
    quat_from_axis_angle_into,
    quat_multiply_into,
    quat_to_matrix_into,
)

__all__ = [
    "HEURISTICS",
    "AXIS_NAMES",
    "thrust_workspace",
    "thrust_target_original_into",
    "thrust_target_modified_into",
    "sign_continuity_into",
    "lvlh_target_into",
    "lvlh_frame_matrix",
    "thrust_target_original",
    "thrust_target_modified",
    "thrust_target_sequence",
    "lvlh_target_sequence",
]

#: the two heuristics of reference section 6, by name
HEURISTICS = ("original", "modified")

#: body axes by name (LVLH pointing)
AXIS_NAMES = {"+x": (1, 0), "-x": (-1, 0), "+y": (1, 1), "-y": (-1, 1), "+z": (1, 2), "-z": (-1, 2)}


# ---------------------------------------------------------------------------------------------
# Kernels: one member, allocation-free.
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def thrust_workspace():
    """Scratch arrays of the thrust-vector laws: (C (3, 3), q_mi (4,), q_tm (4,), axis (3,))."""
    return np.zeros((3, 3)), np.zeros(4), np.zeros(4), np.zeros(3)


@njit(cache=True, inline="always")
def _thrust_axis(thrust_i):
    """Unit T, the axis a = x_i x T / |x_i x T| (z_i when T is parallel to x_i) and
    (sin phi, cos phi) = (|x_i x T|, x_i . T) of the unit T, as scalars."""
    n = math.sqrt(thrust_i[0] * thrust_i[0] + thrust_i[1] * thrust_i[1] + thrust_i[2] * thrust_i[2])
    t0, t1, t2 = thrust_i[0] / n, thrust_i[1] / n, thrust_i[2] / n
    s = math.hypot(t1, t2)  # |x_i x T| = |[0, -T3, T2]|, no underflow for tiny components
    if s == 0.0:
        return 0.0, 0.0, 1.0, 0.0, t0  # degenerate: a = z_i (module docstring)
    return 0.0, -t2 / s, t1 / s, s, t0


@njit(cache=True, inline="always")
def thrust_target_original_into(thrust_i, zenith_i, c_ti, q_ti):
    """The original heuristic (module docstring (a)): C_ti into ``c_ti`` (3, 3), its Grubin
    quaternion (eta >= 0, non-finite at eta = 0) into ``q_ti``. No sign continuity."""
    a0, a1, a2, _, cos_t = _thrust_axis(thrust_i)
    phi = math.acos(min(max(cos_t, -1.0), 1.0))  # the reference's arccos (clipped to its domain)
    cp = math.cos(phi)
    sp = math.sin(phi)
    vp = 1.0 - cp
    # C_mi = cos(phi) 1 + (1 - cos(phi)) a a^T - sin(phi) a^x,  a^x = [[0,-a2,a1],[a2,0,-a0],[-a1,a0,0]]
    c_ti[0, 0] = cp + vp * a0 * a0
    c_ti[0, 1] = vp * a0 * a1 + sp * a2
    c_ti[0, 2] = vp * a0 * a2 - sp * a1
    c_ti[1, 0] = vp * a1 * a0 - sp * a2
    c_ti[1, 1] = cp + vp * a1 * a1
    c_ti[1, 2] = vp * a1 * a2 + sp * a0
    c_ti[2, 0] = vp * a2 * a0 + sp * a1
    c_ti[2, 1] = vp * a2 * a1 - sp * a0
    c_ti[2, 2] = cp + vp * a2 * a2
    r_m2 = c_ti[1, 0] * zenith_i[0] + c_ti[1, 1] * zenith_i[1] + c_ti[1, 2] * zenith_i[2]
    r_m3 = c_ti[2, 0] * zenith_i[0] + c_ti[2, 1] * zenith_i[1] + c_ti[2, 2] * zenith_i[2]
    alpha = math.atan2(r_m3, r_m2)
    ca = math.cos(alpha)
    sa = math.sin(alpha)
    # C_ti = C_tm C_mi: rows 2 and 3 turn about x by alpha, row 1 (= T) stays
    for j in range(3):
        m2 = c_ti[1, j]
        m3 = c_ti[2, j]
        c_ti[1, j] = ca * m2 + sa * m3
        c_ti[2, j] = -sa * m2 + ca * m3
    matrix_to_quat_grubin_into(c_ti, q_ti)


@njit(cache=True, inline="always")
def sign_continuity_into(q_prev, q):
    """The reference's sign continuity (section 6, modified heuristic, step 7): negate ``q`` in
    place when two or more of its components differ in sign from ``q_prev`` (product < 0).
    Returns True when it negated.

    Limits of the rule (tests/test_target_laws.py): a component that is exactly zero differs
    from nothing, so a jump to -q of a quaternion with only one non-zero component besides a
    near-zero eta (a pure rotation about x_i near 180 deg, i.e. T exactly on x_i) is not
    caught; and two components that legitimately cross zero in the same frame (e.g. T passing
    through x_i) trigger a negation that is itself a jump to -q. ``q . q_prev < 0`` would catch
    exactly the jumps; the rule is kept as the reference gives it.
    """
    n_differ = 0
    for r in range(4):
        if q[r] * q_prev[r] < 0.0:
            n_differ += 1
    if n_differ >= 2:
        for r in range(4):
            q[r] = -q[r]
        return True
    return False


@njit(cache=True, inline="always")
def thrust_target_modified_into(thrust_i, zenith_i, q_prev, c_mi, q_mi, q_tm, axis, q_ti):
    """The modified heuristic (module docstring (b)) into ``q_ti``, sign-continuous with
    ``q_prev`` (which must not alias ``q_ti``); ``c_mi``, ``q_mi``, ``q_tm``, ``axis`` are
    scratch (:func:`thrust_workspace`) and hold C_mi, q_mi, q_tm and a on return."""
    a0, a1, a2, sin_t, cos_t = _thrust_axis(thrust_i)
    axis[0], axis[1], axis[2] = a0, a1, a2
    quat_from_axis_angle_into(axis, math.atan2(sin_t, cos_t), q_mi)
    quat_to_matrix_into(q_mi, c_mi)  # C_mi = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x (reference step 3)
    r_m2 = c_mi[1, 0] * zenith_i[0] + c_mi[1, 1] * zenith_i[1] + c_mi[1, 2] * zenith_i[2]
    r_m3 = c_mi[2, 0] * zenith_i[0] + c_mi[2, 1] * zenith_i[1] + c_mi[2, 2] * zenith_i[2]
    alpha = math.atan2(r_m3, r_m2)
    q_tm[0] = math.sin(0.5 * alpha)
    q_tm[1] = 0.0
    q_tm[2] = 0.0
    q_tm[3] = math.cos(0.5 * alpha)
    quat_multiply_into(q_tm, q_mi, q_ti)
    sign_continuity_into(q_prev, q_ti)


@njit(cache=True, inline="always")
def lvlh_target_into(c_to, r_i, v_i, q_prev, c_ti, q_ti, omega_t_t):
    """LVLH pointing (module docstring): C_ti = C_to C_oi into ``c_ti``, its quaternion into
    ``q_ti`` (continuous with ``q_prev`` by the dot product; no aliasing), the frame's rate
    relative to inertial in target axes into ``omega_t_t``. Needs r and r x v non-zero."""
    rn = math.sqrt(r_i[0] * r_i[0] + r_i[1] * r_i[1] + r_i[2] * r_i[2])
    h0 = r_i[1] * v_i[2] - r_i[2] * v_i[1]
    h1 = r_i[2] * v_i[0] - r_i[0] * v_i[2]
    h2 = r_i[0] * v_i[1] - r_i[1] * v_i[0]
    hn = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
    o30, o31, o32 = -r_i[0] / rn, -r_i[1] / rn, -r_i[2] / rn  # nadir
    o20, o21, o22 = -h0 / hn, -h1 / hn, -h2 / hn  # negative orbit normal
    o10 = o21 * o32 - o22 * o31  # o1 = o2 x o3, along track
    o11 = o22 * o30 - o20 * o32
    o12 = o20 * o31 - o21 * o30
    for i in range(3):
        c_ti[i, 0] = c_to[i, 0] * o10 + c_to[i, 1] * o20 + c_to[i, 2] * o30
        c_ti[i, 1] = c_to[i, 0] * o11 + c_to[i, 1] * o21 + c_to[i, 2] * o31
        c_ti[i, 2] = c_to[i, 0] * o12 + c_to[i, 1] * o22 + c_to[i, 2] * o32
    matrix_to_quat_shepperd_into(c_ti, q_ti)
    if q_ti[0] * q_prev[0] + q_ti[1] * q_prev[1] + q_ti[2] * q_prev[2] + q_ti[3] * q_prev[3] < 0.0:
        for r in range(4):
            q_ti[r] = -q_ti[r]
    r2 = rn * rn
    w0, w1, w2 = h0 / r2, h1 / r2, h2 / r2  # omega_oi in inertial axes
    for i in range(3):
        omega_t_t[i] = c_ti[i, 0] * w0 + c_ti[i, 1] * w1 + c_ti[i, 2] * w2


# ---------------------------------------------------------------------------------------------
# Configuration helpers.
# ---------------------------------------------------------------------------------------------


def _axis_vector(name: str) -> np.ndarray:
    sign, index = AXIS_NAMES[name]
    v = np.zeros(3)
    v[index] = sign
    return v


def lvlh_frame_matrix(pointing: str, pointing_axis: str, along_track_axis: str) -> np.ndarray:
    """C_to (3, 3) of LVLH pointing: body axis ``pointing_axis`` (a name of AXIS_NAMES) to nadir
    (``pointing`` "nadir") or zenith ("zenith"), ``along_track_axis`` (perpendicular to it)
    along o1. The third target axis p x s goes along sigma o2 (sigma = +1 nadir, -1 zenith), so
    the frame is right-handed: C_to = sigma p e3^T + s e1^T + sigma (p x s) e2^T. Nadir
    pointing with +z to nadir and +x along track gives C_to = 1 (the body on the orbit frame)."""
    if pointing not in ("nadir", "zenith"):
        raise ValueError(f"pointing={pointing!r} must be 'nadir' or 'zenith'")
    for name, value in (("pointing_axis", pointing_axis), ("along_track_axis", along_track_axis)):
        if value not in AXIS_NAMES:
            raise ValueError(f"{name}={value!r} must be one of {sorted(AXIS_NAMES)}")
    p, s = _axis_vector(pointing_axis), _axis_vector(along_track_axis)
    if abs(p @ s) > 0.0:
        raise ValueError(f"along_track_axis={along_track_axis!r} must be perpendicular to pointing_axis={pointing_axis!r}")
    sigma = 1.0 if pointing == "nadir" else -1.0
    e1, e2, e3 = np.eye(3)
    return sigma * np.outer(p, e3) + np.outer(s, e1) + sigma * np.outer(np.cross(p, s), e2)


# ---------------------------------------------------------------------------------------------
# Batched front door (tests, post-flight analysis).
# ---------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _original_loop(thrust_i, zenith_i, out):
    c = np.empty((3, 3))
    for n in range(thrust_i.shape[0]):
        thrust_target_original_into(thrust_i[n], zenith_i[n], c, out[n])


@njit(cache=True, error_model="numpy")
def _modified_loop(thrust_i, zenith_i, q_prev, out):
    c, q_mi, q_tm, axis = thrust_workspace()
    for n in range(thrust_i.shape[0]):
        thrust_target_modified_into(thrust_i[n], zenith_i[n], q_prev[n], c, q_mi, q_tm, axis, out[n])


@njit(cache=True, error_model="numpy")
def _sequence_loop(law_modified, thrust_i, zenith_i, q_first, out):
    c, q_mi, q_tm, axis = thrust_workspace()
    q_prev = q_first.copy()
    for k in range(thrust_i.shape[0]):
        if law_modified:
            thrust_target_modified_into(thrust_i[k], zenith_i[k], q_prev, c, q_mi, q_tm, axis, out[k])
        else:
            thrust_target_original_into(thrust_i[k], zenith_i[k], c, out[k])
        q_prev[:] = out[k]


@njit(cache=True, error_model="numpy")
def _lvlh_sequence_loop(c_to, r_i, v_i, q_first, out_q, out_w):
    c = np.empty((3, 3))
    q_prev = q_first.copy()
    for k in range(r_i.shape[0]):
        lvlh_target_into(c_to, r_i[k], v_i[k], q_prev, c, out_q[k], out_w[k])
        q_prev[:] = out_q[k]


def _vectors(*arrays):
    arrays = [np.asarray(a, dtype=np.float64) for a in arrays]
    lead = np.broadcast_shapes(*(a.shape[:-1] for a in arrays))
    flat = [np.ascontiguousarray(np.broadcast_to(a, lead + a.shape[-1:])).reshape(-1, a.shape[-1]) for a in arrays]
    return lead, flat


def thrust_target_original(thrust_i, zenith_i) -> np.ndarray:
    """q_ti of the original heuristic (Grubin, eta >= 0), batched: (..., 3), (..., 3) -> (..., 4)."""
    lead, (t, r) = _vectors(thrust_i, zenith_i)
    out = np.empty((t.shape[0], 4))
    _original_loop(t, r, out)
    return out.reshape(lead + (4,))


def thrust_target_modified(thrust_i, zenith_i, q_prev=(0.0, 0.0, 0.0, 1.0)) -> np.ndarray:
    """q_ti of the modified heuristic, each sign-continuous with its own ``q_prev``, batched."""
    lead, (t, r, p) = _vectors(thrust_i, zenith_i, q_prev)
    out = np.empty((t.shape[0], 4))
    _modified_loop(t, r, p, out)
    return out.reshape(lead + (4,))


def thrust_target_sequence(thrust_i, zenith_i, *, heuristic: str, q_first=(0.0, 0.0, 0.0, 1.0)) -> np.ndarray:
    """(T, 4) targets of one member over a sequence of frames (T, 3) of thrust vector and
    zenith, as the frame loop computes them: the modified heuristic's sign continuity runs
    from ``q_first`` (the held attitude) through the sequence."""
    if heuristic not in HEURISTICS:
        raise ValueError(f"heuristic={heuristic!r} must be one of {HEURISTICS}")
    t = np.ascontiguousarray(thrust_i, dtype=np.float64).reshape(-1, 3)
    r = np.ascontiguousarray(np.broadcast_to(np.asarray(zenith_i, dtype=np.float64), t.shape))
    out = np.empty((t.shape[0], 4))
    _sequence_loop(heuristic == "modified", t, r, np.asarray(q_first, dtype=np.float64), out)
    return out


def lvlh_target_sequence(c_to, r_i, v_i, *, q_first=(0.0, 0.0, 0.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """(q_ti (T, 4), omega_t_t (T, 3)) of LVLH pointing along an orbit r_i, v_i (T, 3)."""
    r = np.ascontiguousarray(r_i, dtype=np.float64).reshape(-1, 3)
    v = np.ascontiguousarray(v_i, dtype=np.float64).reshape(-1, 3)
    q, w = np.empty((r.shape[0], 4)), np.empty((r.shape[0], 3))
    _lvlh_sequence_loop(np.ascontiguousarray(c_to, dtype=np.float64), r, v, np.asarray(q_first, dtype=np.float64), q, w)
    return q, w
