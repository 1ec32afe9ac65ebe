"""Attitude algebra: quaternions q = [e1 e2 e3 eta] (scalar last) and rotation matrices.

Conventions (GNB ADCS reference, conventions and section 6; Hughes, *Spacecraft Attitude
Dynamics*, ch. 2). A quaternion q_ba represents C_ba, the matrix that expresses in frame b a
vector given in frame a (v_b = C_ba v_a):

    C(q) = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x                          (reference section 6)

The product is defined so that rotations compose left to right like their matrices,
C(p (x) q) = C(p) C(q) (Wertz 12-15, the source's eq. 3.14):

    p (x) q = [ p_eta q_e + q_eta p_e - p_e x q_e ;  p_eta q_eta - p_e . q_e ]

Kinematics of q_bi for the body rate omega_b (of b relative to i, in b):

    de/dt = 1/2 (e^x + eta 1) omega_b,   deta/dt = -1/2 e . omega_b

Every operation exists once, as a numba ``*_into(..., out)`` kernel on single 1-D/2-D arrays
that allocates nothing, so the simulation kernel calls it per substep. The public functions
without ``_into`` are the batched front door: inputs broadcast over leading axes,
``(..., 4)`` quaternions, ``(..., 3)`` vectors, ``(..., 3, 3)`` matrices.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "quat_multiply",
    "quat_conjugate",
    "quat_normalize",
    "quat_to_matrix",
    "matrix_to_quat_grubin",
    "matrix_to_quat_shepperd",
    "quat_from_axis_angle",
    "quat_to_axis_angle",
    "rotation_vector_matrix",
    "error_quaternion",
    "principal_angle",
    "attitude_angle_between",
    "axis_angle_between",
    "rotate",
    "quat_rate",
    "cross_matrix",
]


# ---------------------------------------------------------------------------------------------
# Kernels: one member, allocation-free, called from the simulation loop.
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def quat_multiply_into(p, q, out):
    """out = p (x) q with C(p (x) q) = C(p) C(q); ``out`` may not alias ``p`` or ``q``."""
    out[0] = p[3] * q[0] + q[3] * p[0] - (p[1] * q[2] - p[2] * q[1])
    out[1] = p[3] * q[1] + q[3] * p[1] - (p[2] * q[0] - p[0] * q[2])
    out[2] = p[3] * q[2] + q[3] * p[2] - (p[0] * q[1] - p[1] * q[0])
    out[3] = p[3] * q[3] - (p[0] * q[0] + p[1] * q[1] + p[2] * q[2])


@njit(cache=True)
def quat_conjugate_into(q, out):
    """out = q^-1 = [-e, eta] for a unit quaternion (C(q^-1) = C(q)^T)."""
    out[0] = -q[0]
    out[1] = -q[1]
    out[2] = -q[2]
    out[3] = q[3]


@njit(cache=True)
def quat_normalize_into(q, out):
    """out = q / |q|."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for k in range(4):
        out[k] = q[k] / n


@njit(cache=True)
def quat_to_matrix_into(q, out):
    """out = C(q) = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x."""
    e1, e2, e3, eta = q[0], q[1], q[2], q[3]
    d = eta * eta - (e1 * e1 + e2 * e2 + e3 * e3)
    out[0, 0] = d + 2.0 * e1 * e1
    out[0, 1] = 2.0 * (e1 * e2 + eta * e3)
    out[0, 2] = 2.0 * (e1 * e3 - eta * e2)
    out[1, 0] = 2.0 * (e2 * e1 - eta * e3)
    out[1, 1] = d + 2.0 * e2 * e2
    out[1, 2] = 2.0 * (e2 * e3 + eta * e1)
    out[2, 0] = 2.0 * (e3 * e1 + eta * e2)
    out[2, 1] = 2.0 * (e3 * e2 - eta * e1)
    out[2, 2] = d + 2.0 * e3 * e3


@njit(cache=True, error_model="numpy")  # IEEE x/0 -> inf, 0/0 -> nan (documented), not ZeroDivisionError
def matrix_to_quat_grubin_into(C, out):
    """Grubin extraction (reference section 6, step 5), the branch eta >= 0:

        eta = 1/2 sqrt(1 + C11 + C22 + C33),
        e1 = (C23 - C32) / (4 eta),  e2 = (C31 - C13) / (4 eta),  e3 = (C12 - C21) / (4 eta).

    It divides by eta and so loses accuracy as the rotation approaches 180 deg (eta -> 0);
    at exactly 180 deg it returns non-finite values. Kept because the control-law study
    reproduces that failure.
    """
    eta = 0.5 * math.sqrt(max(1.0 + C[0, 0] + C[1, 1] + C[2, 2], 0.0))
    out[0] = (C[1, 2] - C[2, 1]) / (4.0 * eta)
    out[1] = (C[2, 0] - C[0, 2]) / (4.0 * eta)
    out[2] = (C[0, 1] - C[1, 0]) / (4.0 * eta)
    out[3] = eta


@njit(cache=True)
def matrix_to_quat_shepperd_into(C, out):
    """Shepperd's method (J. Guid. Control 1, 1978): extract the largest of
    4 eta^2 = 1 + tr C and 4 e_k^2 = 1 + 2 C_kk - tr C first, then the others from the
    off-diagonal sums/differences; accurate at every rotation angle. Result has eta >= 0."""
    tr = C[0, 0] + C[1, 1] + C[2, 2]
    if tr >= C[0, 0] and tr >= C[1, 1] and tr >= C[2, 2]:
        s = 2.0 * math.sqrt(1.0 + tr)  # s = 4 eta
        out[3] = 0.25 * s
        out[0] = (C[1, 2] - C[2, 1]) / s
        out[1] = (C[2, 0] - C[0, 2]) / s
        out[2] = (C[0, 1] - C[1, 0]) / s
    elif C[0, 0] >= C[1, 1] and C[0, 0] >= C[2, 2]:
        s = 2.0 * math.sqrt(1.0 + 2.0 * C[0, 0] - tr)  # s = 4 e1
        out[0] = 0.25 * s
        out[1] = (C[0, 1] + C[1, 0]) / s
        out[2] = (C[0, 2] + C[2, 0]) / s
        out[3] = (C[1, 2] - C[2, 1]) / s
    elif C[1, 1] >= C[2, 2]:
        s = 2.0 * math.sqrt(1.0 + 2.0 * C[1, 1] - tr)  # s = 4 e2
        out[1] = 0.25 * s
        out[0] = (C[0, 1] + C[1, 0]) / s
        out[2] = (C[1, 2] + C[2, 1]) / s
        out[3] = (C[2, 0] - C[0, 2]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + 2.0 * C[2, 2] - tr)  # s = 4 e3
        out[2] = 0.25 * s
        out[0] = (C[0, 2] + C[2, 0]) / s
        out[1] = (C[1, 2] + C[2, 1]) / s
        out[3] = (C[0, 1] - C[1, 0]) / s
    if out[3] < 0.0:
        for k in range(4):
            out[k] = -out[k]


@njit(cache=True)
def quat_from_axis_angle_into(axis, angle_rad, out):
    """out = [a sin(theta/2), cos(theta/2)] for the unit axis a (normalised here)."""
    n = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    s = math.sin(0.5 * angle_rad) / n
    out[0] = axis[0] * s
    out[1] = axis[1] * s
    out[2] = axis[2] * s
    out[3] = math.cos(0.5 * angle_rad)


@njit(cache=True)
def error_quaternion_into(q_bi, q_ti, out):
    """Attitude error q_bt = q_bi (x) q_ti^-1, so C(q_bt) = C_bi C_ti^T, sign chosen eta >= 0.

    For small errors e_bt ~ theta/2 about the axis that turns the target frame into the body
    frame, and u_b = -(Kd omega_b + Kp e_bt) drives it to zero. The source's eq. 3.9 gives
    rows 1-3 of q_ti (x) q_bi^-1 (the same rotation reversed, = -e_bt) and a fourth row with
    the wrong sign on q4 qt4 (the reference flags it: "check the sign of the last row").
    """
    out[0] = q_ti[3] * q_bi[0] - q_bi[3] * q_ti[0] + (q_bi[1] * q_ti[2] - q_bi[2] * q_ti[1])
    out[1] = q_ti[3] * q_bi[1] - q_bi[3] * q_ti[1] + (q_bi[2] * q_ti[0] - q_bi[0] * q_ti[2])
    out[2] = q_ti[3] * q_bi[2] - q_bi[3] * q_ti[2] + (q_bi[0] * q_ti[1] - q_bi[1] * q_ti[0])
    out[3] = q_bi[3] * q_ti[3] + q_bi[0] * q_ti[0] + q_bi[1] * q_ti[1] + q_bi[2] * q_ti[2]
    if out[3] < 0.0:
        for k in range(4):
            out[k] = -out[k]


@njit(cache=True, inline="always")
def quat_derivative(e1, e2, e3, eta, w1, w2, w3):
    """dq/dt = 1/2 [ (e^x + eta 1) omega_b ; -e . omega_b ] on scalars, as a 4-tuple."""
    return (
        0.5 * (eta * w1 + e2 * w3 - e3 * w2),
        0.5 * (eta * w2 + e3 * w1 - e1 * w3),
        0.5 * (eta * w3 + e1 * w2 - e2 * w1),
        -0.5 * (e1 * w1 + e2 * w2 + e3 * w3),
    )


@njit(cache=True)
def quat_rate_into(q, omega_b, out):
    """out = dq/dt for one member (array form of ``quat_derivative``)."""
    out[0], out[1], out[2], out[3] = quat_derivative(q[0], q[1], q[2], q[3], omega_b[0], omega_b[1], omega_b[2])


@njit(cache=True)
def rotate_into(C, v, out):
    """out = C v for a 3x3 matrix and a 3-vector."""
    for r in range(3):
        out[r] = C[r, 0] * v[0] + C[r, 1] * v[1] + C[r, 2] * v[2]


# ---------------------------------------------------------------------------------------------
# Batched front door.
# ---------------------------------------------------------------------------------------------


# Each front-door function has its own compiled loop over members. A generic loop that takes
# the kernel as an argument (a first-class function type) cannot be cached by numba: its cache
# key embeds the identity of the kernel's dispatcher, which is new in every process, so every
# process compiled it again and added index entries until loading the cache failed
# ("ReferenceError: underlying object has vanished" after ~33 runs).


@njit(cache=True)
def _quat_multiply_loop(p, q, out):
    for n in range(p.shape[0]):
        quat_multiply_into(p[n], q[n], out[n])


@njit(cache=True)
def _quat_conjugate_loop(q, out):
    for n in range(q.shape[0]):
        quat_conjugate_into(q[n], out[n])


@njit(cache=True)
def _quat_normalize_loop(q, out):
    for n in range(q.shape[0]):
        quat_normalize_into(q[n], out[n])


@njit(cache=True)
def _quat_to_matrix_loop(q, out):
    for n in range(q.shape[0]):
        quat_to_matrix_into(q[n], out[n])


@njit(cache=True, error_model="numpy")
def _grubin_loop(C, out):
    for n in range(C.shape[0]):
        matrix_to_quat_grubin_into(C[n], out[n])


@njit(cache=True)
def _shepperd_loop(C, out):
    for n in range(C.shape[0]):
        matrix_to_quat_shepperd_into(C[n], out[n])


@njit(cache=True)
def _axis_angle_loop(axis, angle, out):
    for n in range(axis.shape[0]):
        quat_from_axis_angle_into(axis[n], angle[n, 0], out[n])


@njit(cache=True)
def _error_quaternion_loop(q_bi, q_ti, out):
    for n in range(q_bi.shape[0]):
        error_quaternion_into(q_bi[n], q_ti[n], out[n])


@njit(cache=True)
def _rotate_loop(C, v, out):
    for n in range(C.shape[0]):
        rotate_into(C[n], v[n], out[n])


@njit(cache=True)
def _quat_rate_loop(q, omega_b, out):
    for n in range(q.shape[0]):
        quat_rate_into(q[n], omega_b[n], out[n])


def _apply(loop, inputs, core_ndims, out_core_shape):
    """Broadcast ``inputs`` over their leading axes, run the member ``loop``, restore shape."""
    arrays = [np.asarray(x, dtype=np.float64) for x in inputs]
    lead = np.broadcast_shapes(*(a.shape[: a.ndim - nd] for a, nd in zip(arrays, core_ndims)))
    flat = [
        np.ascontiguousarray(np.broadcast_to(a, lead + a.shape[a.ndim - nd :])).reshape(
            (-1,) + a.shape[a.ndim - nd :]
        )
        for a, nd in zip(arrays, core_ndims)
    ]
    out = np.empty((flat[0].shape[0],) + out_core_shape)
    loop(*flat, out)
    return out.reshape(lead + out_core_shape)


def quat_multiply(p, q):
    """p (x) q, batched; C(p (x) q) = C(p) C(q)."""
    return _apply(_quat_multiply_loop, (p, q), (1, 1), (4,))


def quat_conjugate(q):
    """q^-1 = [-e, eta], batched."""
    return _apply(_quat_conjugate_loop, (q,), (1,), (4,))


def quat_normalize(q):
    """q / |q|, batched."""
    return _apply(_quat_normalize_loop, (q,), (1,), (4,))


def quat_to_matrix(q):
    """C(q), batched: (..., 4) -> (..., 3, 3)."""
    return _apply(_quat_to_matrix_loop, (q,), (1,), (3, 3))


def matrix_to_quat_grubin(C):
    """Grubin extraction (fails near 180 deg), batched: (..., 3, 3) -> (..., 4)."""
    return _apply(_grubin_loop, (C,), (2,), (4,))


def matrix_to_quat_shepperd(C):
    """Shepperd's method (robust at every angle), batched: (..., 3, 3) -> (..., 4)."""
    return _apply(_shepperd_loop, (C,), (2,), (4,))


def quat_from_axis_angle(axis, angle_rad):
    """Quaternion of the rotation by ``angle_rad`` about ``axis`` (normalised), batched."""
    axis = np.asarray(axis, dtype=np.float64)
    angle = np.asarray(angle_rad, dtype=np.float64)[..., None]
    return _apply(_axis_angle_loop, (axis, angle), (1, 1), (4,))


def quat_to_axis_angle(q):
    """(axis (..., 3), angle_rad (...)) of q, angle in [0, pi]; axis is x for a zero rotation."""
    q = np.asarray(q, dtype=np.float64)
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    e = q[..., :3]
    ne = np.linalg.norm(e, axis=-1)
    angle = 2.0 * np.arctan2(ne, q[..., 3])
    safe = np.where(ne[..., None] > 0.0, e / np.where(ne > 0.0, ne, 1.0)[..., None], [1.0, 0.0, 0.0])
    return safe, angle


def rotation_vector_matrix(theta_rad):
    """C (3, 3) of the rotation by the rotation vector theta (rad): the passive rotation about
    theta / |theta| by |theta|; identity for theta = 0."""
    theta = np.asarray(theta_rad, dtype=np.float64)
    angle = float(np.linalg.norm(theta))
    if angle == 0.0:
        return np.eye(3)
    return quat_to_matrix(quat_from_axis_angle(theta, angle))


def rotation_vector(q):
    """Rotation vector (rad) of q, batched: the principal axis times the principal angle."""
    axis, angle = quat_to_axis_angle(q)
    return axis * angle[..., None]


def error_quaternion(q_bi, q_ti):
    """q_bt = q_bi (x) q_ti^-1 with eta >= 0, batched."""
    return _apply(_error_quaternion_loop, (q_bi, q_ti), (1, 1), (4,))


def principal_angle(q):
    """Principal rotation angle (rad, in [0, pi]) of q, batched: 2 atan2(|e|, |eta|)."""
    q = np.asarray(q, dtype=np.float64)
    return 2.0 * np.arctan2(np.linalg.norm(q[..., :3], axis=-1), np.abs(q[..., 3]))


def attitude_angle_between(q_a, q_b):
    """Principal angle (rad, in [0, pi]) of the rotation between two attitudes, batched."""
    return principal_angle(error_quaternion(q_a, q_b))


def axis_angle_between(u, v):
    """Angle (rad, in [0, pi]) between two vectors, batched: atan2(|u x v|, u . v)."""
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1))


def rotate(C, v):
    """C v, batched: (..., 3, 3) and (..., 3) -> (..., 3)."""
    return _apply(_rotate_loop, (C, v), (2, 1), (3,))


def quat_rate(q, omega_b):
    """dq/dt for body rate omega_b, batched."""
    return _apply(_quat_rate_loop, (q, omega_b), (1, 1), (4,))


def cross_matrix(a):
    """a^x with a^x b = a x b, batched: (..., 3) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=np.float64)
    z = np.zeros(a.shape[:-1])
    return np.stack(
        [
            np.stack([z, -a[..., 2], a[..., 1]], axis=-1),
            np.stack([a[..., 2], z, -a[..., 0]], axis=-1),
            np.stack([-a[..., 1], a[..., 0], z], axis=-1),
        ],
        axis=-2,
    )
