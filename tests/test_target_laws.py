"""Tests of the target laws (adcs.fsw.target_laws) and the target stage (adcs.fsw.guidance).

Geometry of the CanX-4&5 control law (GNB ADCS reference section 6): body +X on the thrust
vector T, body +Y as close to the zenith r as any rotation about +X allows. The closed form of
that minimum, independent of the module: with unit r and T, every unit Y perpendicular to T has
Y . r <= |r_perp| = |T x r|, so the smallest angle is atan2(|T . r|, |T x r|), reached by
Y = r_perp / |r_perp|. A dense scan of rolls about +X confirms it on every example.

Tolerances: the modified heuristic is a handful of products, sums and one atan2 each of O(1)
numbers, so its +X and +Y land within a few eps (2.2e-16) of the exact directions at every
geometry; the required 1e-9 rad leaves six orders of margin while a wrong sign or axis is O(1).
The original heuristic divides by eta (Grubin) and takes arccos near +-1, so it is held to the
same 1e-9 rad only where it is well defined: |eta| >= 1e-5 and sin(phi) >= 1e-5 (its errors
there are ~eps / eta and ~eps / sin(phi), about 1e-11); the tests below then measure how it
degrades past that.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from adcs.core.attitude import attitude_angle_between, quat_from_axis_angle, quat_to_matrix, rotate
from adcs.fsw.guidance import (
    LAW_LVLH,
    LAW_QUATERNION,
    LAW_THRUST_MODIFIED,
    LAW_THRUST_ORIGINAL,
    LvlhLawConfig,
    TargetParams,
    ThrustVectorLawConfig,
    quaternion_schedule,
    target_law_from_config,
    target_law_problems,
    targets_along,
    targets_from_config,
)
from adcs.fsw.target_laws import (
    AXIS_NAMES,
    lvlh_frame_matrix,
    lvlh_target_sequence,
    thrust_target_modified,
    thrust_target_original,
    thrust_target_sequence,
)

GEOMETRY_TOL_RAD = 1e-9  # the brief's accuracy of +X on T and of the +Y-to-zenith angle
WELL_DEFINED = 1e-5  # |eta| and sin(phi) above which the original heuristic is held to that accuracy
X_I = np.array([1.0, 0.0, 0.0])
MU_EARTH_M3_S2 = 3.986004418e14


def _angle(u, v):
    u, v = np.asarray(u, float), np.asarray(v, float)
    return float(np.arctan2(np.linalg.norm(np.cross(u, v)), u @ v))


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _min_y_angle(thrust, zenith):
    """Closed form: the smallest angle between a unit vector perpendicular to T and r."""
    t, r = _unit(thrust), _unit(zenith)
    return math.atan2(abs(t @ r), np.linalg.norm(np.cross(t, r)))


def _body_axes_inertial(q_ti):
    """Rows: the target frame's x, y, z axes in inertial (rows of C_ti)."""
    return quat_to_matrix(q_ti)


# ---------------------------------------------------------------------------------------------
# Strategies: generic directions, and directions near a given one (near-parallel cases).
# ---------------------------------------------------------------------------------------------

_component = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False, allow_infinity=False)


@st.composite
def directions(draw):
    v = np.array([draw(_component) for _ in range(3)])
    assume(np.linalg.norm(v) > 0.1)
    return v / np.linalg.norm(v)


@st.composite
def near(draw, base):
    """base turned by 10^U(-12, -1) rad about a random axis perpendicular to it."""
    base = np.asarray(base, float)
    other = draw(directions())
    axis = np.cross(base, other)
    assume(np.linalg.norm(axis) > 1e-3)
    angle = 10.0 ** draw(st.floats(min_value=-12.0, max_value=-1.0))
    return rotate(quat_to_matrix(quat_from_axis_angle(axis, -angle)), base)  # active turn by +angle


@st.composite
def thrust_and_zenith(draw):
    """T generic or near +-x_i; r generic or near +-T (including the exact T, -T)."""
    kind_t = draw(st.sampled_from(["generic", "near_x", "near_minus_x"]))
    t = {"generic": lambda: draw(directions()), "near_x": lambda: draw(near(X_I)),
         "near_minus_x": lambda: draw(near(-X_I))}[kind_t]()
    kind_r = draw(st.sampled_from(["generic", "generic", "near_t", "near_minus_t", "exact_t"]))
    r = {"generic": lambda: draw(directions()), "near_t": lambda: draw(near(t)),
         "near_minus_t": lambda: draw(near(-t)), "exact_t": lambda: t.copy()}[kind_r]()
    scale = draw(st.sampled_from([1.0, 7.0e6]))  # the laws take any length of r (a position)
    return t, r * scale


# ---------------------------------------------------------------------------------------------
# Geometry of the control law.
# ---------------------------------------------------------------------------------------------


def _check_geometry(q, thrust, zenith):
    axes = _body_axes_inertial(q)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    assert _angle(axes[0], thrust) <= GEOMETRY_TOL_RAD
    y_angle = _angle(axes[1], zenith)
    assert abs(y_angle - _min_y_angle(thrust, zenith)) <= GEOMETRY_TOL_RAD
    # a dense scan of rolls about +X finds nothing closer to the zenith
    beta = np.linspace(-np.pi, np.pi, 3601)
    rolled_y = np.cos(beta)[:, None] * axes[1] + np.sin(beta)[:, None] * axes[2]
    r = _unit(zenith)
    scan = np.arctan2(np.linalg.norm(np.cross(rolled_y, r), axis=1), rolled_y @ r)
    assert y_angle <= scan.min() + GEOMETRY_TOL_RAD


@settings(max_examples=400, deadline=None)
@given(thrust_and_zenith())
def test_modified_heuristic_geometry(case):
    """+X on T to 1e-9 rad and +Y at the closed-form minimum angle to the zenith, at every
    geometry, near-parallel and near-antiparallel T vs r and T vs x_i included."""
    thrust, zenith = case
    _check_geometry(thrust_target_modified(thrust, zenith), thrust, zenith)


@settings(max_examples=400, deadline=None)
@given(thrust_and_zenith())
def test_original_heuristic_geometry_where_well_defined(case):
    thrust, zenith = case
    q = thrust_target_original(thrust, zenith)
    assume(np.all(np.isfinite(q)) and abs(q[3]) >= WELL_DEFINED and np.linalg.norm(np.cross(X_I, thrust)) >= WELL_DEFINED)
    _check_geometry(q / np.linalg.norm(q), thrust, zenith)
    # Grubin's eta from sqrt(1 + tr C): a few eps in 1 + tr = 4 eta^2 are a relative error of
    # ~3 eps / (8 eta^2) in eta and in e = (C_jk - C_kj) / (4 eta), so |q| is off by as much
    assert abs(np.linalg.norm(q) - 1.0) <= 1e-15 / q[3] ** 2


@settings(max_examples=400, deadline=None)
@given(thrust_and_zenith())
def test_both_heuristics_give_the_same_rotation(case):
    """Where the original is well defined it gives the modified's rotation, to within a
    quaternion sign. The roll must be well defined too: an error d of the tilt (the original's
    ~eps / min(sin(phi), eta)) turns the roll by ~d / |r_perp|, and with r parallel to T every
    roll is as good (alpha = atan2 of rounding noise), so the comparison asks
    |r_perp| min(sin(phi), |eta|) >= 1e-6 (roll error ~1e-10)."""
    thrust, zenith = case
    q_o = thrust_target_original(thrust, zenith)
    q_m = thrust_target_modified(thrust, zenith)
    sin_phi = np.linalg.norm(np.cross(X_I, thrust))
    assume(np.all(np.isfinite(q_o)) and abs(q_o[3]) >= WELL_DEFINED and sin_phi >= WELL_DEFINED)
    assume(np.linalg.norm(np.cross(thrust, _unit(zenith))) * min(sin_phi, abs(q_o[3])) >= 1e-6)
    assert attitude_angle_between(q_o, q_m) <= GEOMETRY_TOL_RAD
    q_o = q_o / np.linalg.norm(q_o)  # Grubin's |q| is off by ~eps / eta^2 (see above)
    assert min(np.abs(q_o - q_m).max(), np.abs(q_o + q_m).max()) <= GEOMETRY_TOL_RAD


def test_degenerate_thrust_along_inertial_x():
    """T = +x_i: no tilt, only the roll; T = -x_i: a turn by pi about z_i then the roll (the
    documented choice). The modified heuristic is exact in both; the original is non-finite at
    T = -x_i (eta = 0 exactly: its failure, kept)."""
    zenith = _unit([0.3, -0.4, 0.8])
    for thrust in (X_I, -X_I):
        _check_geometry(thrust_target_modified(thrust, zenith), thrust, zenith)
    _check_geometry(thrust_target_original(X_I, zenith), X_I, zenith)
    assert not np.all(np.isfinite(thrust_target_original(-X_I, zenith)))
    # zenith along T (or no zenith, free space): alpha = atan2(0, 0) = 0, +X still on T
    for zenith in (X_I, np.zeros(3)):
        q = thrust_target_modified(X_I, zenith)
        np.testing.assert_array_equal(q, [0.0, 0.0, 0.0, 1.0])


def test_original_heuristic_degrades_as_eta_goes_to_zero():
    """Grubin's extraction near a 180 deg target (here T = x_i, zenith at alpha = pi - d from
    +Y_m, so eta = cos(alpha / 2) = sin(d / 2)): |q| - 1 grows like eps / (4 eta^2), and once
    1 + tr C rounds to 0 (d below ~1e-8) the quaternion is non-finite. The modified heuristic is
    a unit quaternion at every d."""
    norm_error = {}
    for d in (1e-2, 1e-4, 1e-6, 1e-7, 1e-8, 0.0):
        zenith = np.array([0.0, math.cos(math.pi - d), math.sin(math.pi - d)])
        q_o = thrust_target_original(X_I, zenith)
        q_m = thrust_target_modified(X_I, zenith)
        assert abs(np.linalg.norm(q_m) - 1.0) < 1e-15
        norm_error[d] = abs(np.linalg.norm(q_o) - 1.0) if np.all(np.isfinite(q_o)) else math.inf
    assert norm_error[1e-2] < 1e-12
    assert 1e-7 < norm_error[1e-6] < 1e-3  # measured 4.4e-5
    assert 1e-4 < norm_error[1e-7] < 1e-1  # measured 6.0e-3
    assert norm_error[1e-8] == math.inf and norm_error[0.0] == math.inf


# ---------------------------------------------------------------------------------------------
# Sign continuity along smooth geometry.
# ---------------------------------------------------------------------------------------------


def _smooth_path(seed, n_frames=3000, max_thrust_rate=2e-3, zenith_rate=1.1e-3):
    """T turning at a constant rate about a random axis, r turning at about the orbit rate about
    a random orbit normal; 1 s frames."""
    rng = np.random.default_rng(seed)
    t = np.arange(float(n_frames))
    t0, w_t, normal = (_unit(rng.normal(size=3)) for _ in range(3))
    rate = rng.uniform(0.0, max_thrust_rate)
    r0 = _unit(np.cross(normal, rng.normal(size=3)))
    thrust = rotate(quat_to_matrix(quat_from_axis_angle(w_t, -rate * t)), t0)
    zenith = rotate(quat_to_matrix(quat_from_axis_angle(normal, -zenith_rate * t)), r0)
    return thrust, zenith


def _sign_jumps(q):
    """Frames k where q[k + 1] is on the other side of the sphere from q[k] (q[k] . q[k+1] < 0)."""
    return np.nonzero(np.sum(q[1:] * q[:-1], axis=1) < 0.0)[0]


@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_modified_heuristic_never_jumps_sign_on_smooth_geometry(seed):
    """Random smooth T and r: the modified target never jumps to -q between frames and turns
    by no more than the geometry does. The reference's rule compares component signs, so it
    needs no two components of the target to cross zero within the same frame: the property
    is asserted where the second-smallest |component| stays above three frames' change (the
    paths where it does not are the rule's limits, tested below)."""
    thrust, zenith = _smooth_path(seed)
    q = thrust_target_sequence(thrust, zenith, heuristic="modified", q_first=[0.0, 0.0, 0.0, 1.0])
    step = np.abs(np.diff(q, axis=0)).max()
    second_smallest = np.sort(np.abs(q), axis=1)[:, 1].min()
    assume(second_smallest > 3.0 * step)
    flown = q[1:]  # from the first target on (the step from the held identity is a slew, not a frame)
    assert _sign_jumps(flown).size == 0
    # |q(k+1) - q(k)| = 2 sin(theta/4) <= theta/2 for the rotation theta between frames: no jump
    rotation = attitude_angle_between(flown[1:], flown[:-1])
    assert np.all(np.linalg.norm(np.diff(flown, axis=0), axis=1) <= 0.5 * rotation + 1e-12)


def test_original_heuristic_jumps_sign_on_smooth_geometry():
    """Finding: the original heuristic's quaternion jumps to its negative on smooth geometry.
    Grubin returns eta >= 0, and eta = cos(alpha/2) cos(phi/2) passes through 0 whenever the
    target passes through a 180 deg rotation (alpha crosses its atan2 branch cut at +-pi as the
    zenith drifts). Over 100 random 6000 s paths (zenith at the orbit rate, T slowly turning)
    it jumps 1.5 times per path on average (456 jumps over 300 paths when measured), the
    modified heuristic never. The rotation itself is continuous: only the sign jumps."""
    jumps_original = jumps_modified = 0
    for seed in range(100):
        thrust, zenith = _smooth_path(seed, n_frames=6000)
        q_o = thrust_target_sequence(thrust, zenith, heuristic="original")
        q_m = thrust_target_sequence(thrust, zenith, heuristic="modified")
        k = _sign_jumps(q_o)
        jumps_original += k.size
        jumps_modified += _sign_jumps(q_m).size
        if k.size:
            # the same rotations as the modified heuristic's, which stays on its side of the sphere
            assert np.all(attitude_angle_between(q_o[k + 1], q_m[k + 1]) < GEOMETRY_TOL_RAD)
            assert np.all(np.sum(q_m[k] * q_m[k + 1], axis=1) > 0.0)
            assert np.all(np.abs(q_o[k, 3]) < 0.05)  # at eta ~ 0: a target near 180 deg
    assert jumps_original >= 50
    assert jumps_modified == 0


def test_sign_jump_at_the_roll_branch_cut():
    """The jump in its simplest form: fixed T, zenith turning about T through the -Y_m side."""
    t = np.arange(0.0, 6000.0)
    thrust = _unit([0.6, 0.5, -0.3])
    zenith = rotate(quat_to_matrix(quat_from_axis_angle(thrust, -1.1e-3 * t)), _unit(np.cross(thrust, [0, 0, 1.0])))
    q_o = thrust_target_sequence(np.broadcast_to(thrust, zenith.shape), zenith, heuristic="original")
    q_m = thrust_target_sequence(np.broadcast_to(thrust, zenith.shape), zenith, heuristic="modified")
    assert _sign_jumps(q_o).size >= 1
    assert _sign_jumps(q_m).size == 0


def test_continuity_rule_limit_single_component():
    """Finding (the reference's rule, kept as given): with T exactly on x_i the target is a pure
    roll [sin(alpha/2), 0, 0, cos(alpha/2)]; at the branch cut only e1 changes sign (e2 = e3 =
    0 exactly, eta ~ +0 on both sides), so 'two or more components' misses the jump."""
    t = np.arange(0.0, 6000.0)
    zenith = np.stack([0.0 * t, np.cos(1.1e-3 * t), np.sin(1.1e-3 * t)], axis=1)
    q_m = thrust_target_sequence(np.broadcast_to(X_I, zenith.shape), zenith, heuristic="modified")
    assert _sign_jumps(q_m).size == 1


def test_continuity_rule_limit_two_zero_crossings_in_one_frame():
    """Finding: when T passes within one frame's motion of x_i (here 1e-4 rad from it, moving
    1e-3 rad per frame), e2 and e3 of the target cross zero in the same frame; the rule reads
    that as a sign jump and negates, which is itself the jump. 1e-3 rad off x_i it does not."""
    t = np.arange(0.0, 6000.0)
    theta = 1e-3 * (t - 3000.5)
    zenith = np.broadcast_to(_unit([0.3, -0.5, 0.8]), (t.size, 3))
    for miss, expected in ((0.0, 1), (1e-4, 1), (1e-3, 0)):
        thrust = _unit(np.stack([np.cos(theta), np.sin(theta), np.full(t.size, miss)], axis=1))
        q_m = thrust_target_sequence(thrust, zenith, heuristic="modified")
        assert _sign_jumps(q_m).size == expected, miss
        q_o = thrust_target_sequence(thrust, zenith, heuristic="original")
        assert _sign_jumps(q_o).size == 0  # eta stays far from 0 here: the original is fine


# ---------------------------------------------------------------------------------------------
# LVLH pointing.
# ---------------------------------------------------------------------------------------------


def _circular_orbit(inclination, raan, radius_m=7.0e6, n_frames=6000):
    """Analytic circular orbit: r, v (T, 3) and the mean motion."""
    n = math.sqrt(MU_EARTH_M3_S2 / radius_m**3)
    t = np.arange(float(n_frames))
    p = np.array([math.cos(raan), math.sin(raan), 0.0])
    q = np.array([-math.sin(raan) * math.cos(inclination), math.cos(raan) * math.cos(inclination), math.sin(inclination)])
    u = n * t
    r = radius_m * (np.cos(u)[:, None] * p + np.sin(u)[:, None] * q)
    v = radius_m * n * (-np.sin(u)[:, None] * p + np.cos(u)[:, None] * q)
    return t, r, v, n


_AXES = sorted(AXIS_NAMES)


@settings(max_examples=40, deadline=None)
@given(
    st.sampled_from(["nadir", "zenith"]),
    st.sampled_from(_AXES),
    st.sampled_from(_AXES),
    st.floats(min_value=0.0, max_value=math.pi),
    st.floats(min_value=0.0, max_value=2 * math.pi),
)
def test_lvlh_pointing(pointing, pointing_axis, along_track_axis, inclination, raan):
    """The pointing axis on -r (nadir) or +r (zenith), the along-track axis on v (circular
    orbit), a rate equal to the orbital rate about the orbit normal, consistent with the change
    of C_ti between frames (dC_ti/dt = -omega_t^x C_ti), and no sign jump over the orbit."""
    assume(AXIS_NAMES[pointing_axis][1] != AXIS_NAMES[along_track_axis][1])
    t, r, v, n = _circular_orbit(inclination, raan)
    c_to = lvlh_frame_matrix(pointing, pointing_axis, along_track_axis)
    q, omega_t = lvlh_target_sequence(c_to, r, v)
    c_ti = quat_to_matrix(q)
    sign, index = AXIS_NAMES[pointing_axis]
    p_i = sign * c_ti[:, index]  # C_ti^T p: the pointing axis in inertial
    sign_s, index_s = AXIS_NAMES[along_track_axis]
    s_i = sign_s * c_ti[:, index_s]
    toward = -_unit(r) if pointing == "nadir" else _unit(r)
    assert np.abs(p_i - toward).max() < 1e-12
    assert np.abs(s_i - _unit(v)).max() < 1e-12
    np.testing.assert_allclose(np.linalg.norm(omega_t, axis=1), n, rtol=1e-12)
    normal_t = rotate(c_ti, np.broadcast_to(_unit(np.cross(r[0], v[0])), r.shape))
    assert np.abs(omega_t - n * normal_t).max() < 1e-12 * n
    # kinematics: C(k+1) C(k)^T ~ 1 - omega^x dt at the midpoint
    d = np.einsum("kij,klj->kil", c_ti[1:], c_ti[:-1])
    w_fd = np.stack([d[:, 1, 2] - d[:, 2, 1], d[:, 2, 0] - d[:, 0, 2], d[:, 0, 1] - d[:, 1, 0]], axis=1) / 2.0
    w_mid = 0.5 * (omega_t[1:] + omega_t[:-1])
    assert np.abs(w_fd - w_mid).max() < 1e-6 * n  # sin(theta) for theta: (n dt)^2 / 6 = 2e-7 relative
    assert _sign_jumps(q).size == 0


def test_lvlh_frame_matrix_identity_and_errors():
    np.testing.assert_array_equal(lvlh_frame_matrix("nadir", "+z", "+x"), np.eye(3))
    for p in _AXES:
        for s in _AXES:
            if AXIS_NAMES[p][1] != AXIS_NAMES[s][1]:
                for pointing in ("nadir", "zenith"):
                    c = lvlh_frame_matrix(pointing, p, s)
                    np.testing.assert_allclose(c @ c.T, np.eye(3), atol=0)
                    assert np.linalg.det(c) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="perpendicular"):
        lvlh_frame_matrix("nadir", "+z", "-z")
    with pytest.raises(ValueError, match="pointing"):
        lvlh_frame_matrix("sideways", "+z", "+x")


# ---------------------------------------------------------------------------------------------
# The target stage: dispatch, holding, rates, configuration.
# ---------------------------------------------------------------------------------------------

Q_HOLD = _unit([0.1, -0.2, 0.3, 0.9])


def _orbit_samples(n_frames=400):
    t, r, v, _ = _circular_orbit(0.9, 0.4, n_frames=n_frames)
    return t, r, v


def test_quaternion_schedule_unchanged():
    """Before the first row the held attitude, then each row from its time: the values are
    copied, bit for bit, and the rate is zero."""
    rows = _unit(np.random.default_rng(3).normal(size=(3, 4)))
    params = quaternion_schedule([10.0, 20.0, 35.5], rows[None])
    assert params.law == LAW_QUATERNION
    t, r, v = _orbit_samples(60)
    q, w = targets_along(params, t, r, v, Q_HOLD)
    expected = np.where((t < 10.0)[:, None], Q_HOLD, np.where((t < 20.0)[:, None], rows[0],
                        np.where((t < 35.5)[:, None], rows[1], rows[2])))
    np.testing.assert_array_equal(q, expected)
    np.testing.assert_array_equal(w, 0.0)
    # an empty schedule holds the initial attitude for ever
    held = targets_from_config([], Q_HOLD, 2)
    q, _ = targets_along(held, t, r, v, Q_HOLD, member=1)
    np.testing.assert_array_equal(q, np.broadcast_to(Q_HOLD, q.shape))


@pytest.mark.parametrize("heuristic, code", [("original", LAW_THRUST_ORIGINAL), ("modified", LAW_THRUST_MODIFIED)])
def test_thrust_law_through_the_stage(heuristic, code):
    """The stage holds before the first row, then gives the heuristic's target for the thrust
    vector in force with the zenith from r_i, chained from the held attitude; rate zero."""
    cfg = ThrustVectorLawConfig(type="thrust_vector", heuristic=heuristic, schedule=[
        {"time_s": 5.0, "thrust_i": [0.0, 1.0, 0.2]}, {"time_s": 100.0, "thrust_i": [-0.3, 0.2, 0.9]}])
    t, r, v = _orbit_samples()
    built = target_law_from_config(cfg, [], Q_HOLD, 2, t_s=t, r_i_m=r, v_i_m_s=v)
    assert built.params.law == code and built.firings.times_s.size == 0
    q, w = targets_along(built.params, t, r, v, Q_HOLD, member=1)
    np.testing.assert_array_equal(q[t < 5.0], np.broadcast_to(Q_HOLD, q[t < 5.0].shape))
    thrust = np.where((t < 100.0)[:, None], _unit([0.0, 1.0, 0.2]), _unit([-0.3, 0.2, 0.9]))
    later = t >= 5.0
    expected = thrust_target_sequence(thrust[later], r[later], heuristic=heuristic, q_first=Q_HOLD)
    np.testing.assert_allclose(q[later], expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(w, 0.0)
    # the rows' q_ti are the targets at their first frames (for target-change events)
    for j, t_row in enumerate(built.params.times):
        k = int(np.searchsorted(t, t_row))
        assert attitude_angle_between(built.params.q_ti[1, j], q[k]) < 1e-12


def test_lvlh_law_through_the_stage():
    cfg = LvlhLawConfig(type="lvlh", pointing="zenith", pointing_axis="+y", along_track_axis="+x", start_time_s=30.0)
    t, r, v = _orbit_samples()
    built = target_law_from_config(cfg, [], Q_HOLD, 1)
    assert built.params.law == LAW_LVLH
    q, w = targets_along(built.params, t, r, v, Q_HOLD)
    before = t < 30.0
    np.testing.assert_array_equal(q[before], np.broadcast_to(Q_HOLD, q[before].shape))
    np.testing.assert_array_equal(w[before], 0.0)
    q_ref, w_ref = lvlh_target_sequence(lvlh_frame_matrix("zenith", "+y", "+x"), r[~before], v[~before], q_first=Q_HOLD)
    np.testing.assert_allclose(q[~before], q_ref, atol=1e-15)
    np.testing.assert_allclose(w[~before], w_ref, atol=1e-18)
    y_i = quat_to_matrix(q[~before])[:, 1]
    assert np.abs(y_i - _unit(r[~before])).max() < 1e-12  # GPS antenna on the zenith


def test_target_law_configuration():
    with pytest.raises(ValueError, match="exactly one"):
        ThrustVectorLawConfig(type="thrust_vector")
    with pytest.raises(ValueError, match="exactly one"):
        ThrustVectorLawConfig(type="thrust_vector", schedule=[{"time_s": 0, "thrust_i": [1, 0, 0]}], generator={})
    with pytest.raises(ValueError, match="ascending"):
        ThrustVectorLawConfig(type="thrust_vector", schedule=[{"time_s": 5, "thrust_i": [1, 0, 0]},
                                                              {"time_s": 5, "thrust_i": [0, 1, 0]}])
    with pytest.raises(ValueError, match="non-zero"):
        ThrustVectorLawConfig(type="thrust_vector", schedule=[{"time_s": 0, "thrust_i": [0, 0, 0]}])
    with pytest.raises(ValueError, match="perpendicular"):
        LvlhLawConfig(type="lvlh", pointing="nadir", pointing_axis="+z", along_track_axis="-z")
    with pytest.raises(ValueError, match="extra|not permitted"):
        LvlhLawConfig(type="lvlh", pointing="nadir", pointing_axes="+z")
    law = LvlhLawConfig(type="lvlh", pointing="nadir")
    assert target_law_problems(None, n_targets=3, has_environment=False) == []
    problems = target_law_problems(law, n_targets=2, has_environment=False)
    assert len(problems) == 2 and "targets" in problems[0] and "environment" in problems[1]
    assert target_law_problems(law, n_targets=0, has_environment=True) == []


def test_params_have_one_kernel_type():
    """Every law's TargetParams has the same field kinds and array ranks (one compilation)."""
    t, r, v = _orbit_samples(10)
    built = [
        targets_from_config([], Q_HOLD, 2),
        target_law_from_config(LvlhLawConfig(type="lvlh", pointing="nadir"), [], Q_HOLD, 2).params,
        target_law_from_config(ThrustVectorLawConfig(type="thrust_vector", schedule=[{"time_s": 0, "thrust_i": [0, 0, 1]}]),
                               [], Q_HOLD, 2).params,
    ]
    for p in built:
        assert isinstance(p, TargetParams) and isinstance(p.law, int)
        assert [a.ndim for a in p[1:]] == [1, 3, 3, 3]
        assert all(a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable for a in p[1:])
        assert p.q_ti.shape[0] == p.thrust_i.shape[0] == p.lvlh_c_to.shape[0] == 2
