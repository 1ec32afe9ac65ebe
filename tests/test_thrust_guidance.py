"""Tests of the formation-flying target generator (adcs.fsw.thrust_guidance): cycle timing,
shift and adjustment statistics, determinism per member key and batch independence, firings,
their merge into a torque schedule, and the post-flight thrust events.

Statistical tolerances are 5 standard errors of the sample statistic (a false alarm about once
in 1.7 million runs; the draws are deterministic for the fixed seeds used, so the tests are
reproducible), while a wrong distribution (e.g. degrees taken for radians, a missing
truncation) is off by many more.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import truncnorm

from adcs.core.attitude import quat_from_axis_angle, quat_multiply
from adcs.core.noise import member_keys
from adcs.core.units import DEG, MILLI
from adcs.fsw.guidance import ThrustVectorLawConfig, target_law_from_config, targets_along
from adcs.fsw.thrust_guidance import (
    PHASE_PRESETS,
    PHASES,
    ThrusterFirings,
    ThrustGuidanceConfig,
    add_firings,
    body_x_inertial,
    generate,
    shift_location_deg,
    thrust_events,
    thrust_guidance_from_config,
)

SEED = 20260
Q_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def _angle(u, v):
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1))


def _run(cfg=None, members=range(4), duration_s=65.0 * 50, seed=SEED, start=(1.0, 0.0, 0.0)):
    cfg = ThrustGuidanceConfig() if cfg is None else cfg
    return generate(cfg.settings(), member_keys(seed, members), duration_s, np.asarray(start, float))


def _shifts(schedule, n_adj, start):
    """theta_c (N, C): the angle between each cycle's new vector and the vector in force before it."""
    rows = 1 + n_adj
    new = schedule.thrust_i[:, ::rows]
    first = np.broadcast_to(np.asarray(start, float), new[:, :1].shape)
    before = np.concatenate([first, schedule.thrust_i[:, rows - 1::rows][:, :-1]], axis=1)
    return _angle(new, before)


def test_cycle_timing():
    """A new vector every 65 s from start_time_s, adjustments at 55, 57, 59 s into the cycle,
    a firing at 60 s lasting the preset's 2 s; the cycles are those starting within the run."""
    cfg = ThrustGuidanceConfig(start_time_s=10.0)
    schedule, firings = _run(cfg, duration_s=10.0 + 65.0 * 7 + 1.0)
    n_cycles = 8
    t_c = 10.0 + 65.0 * np.arange(n_cycles)
    expected = (t_c[:, None] + np.array([0.0, 55.0, 57.0, 59.0])[None, :]).reshape(-1)
    np.testing.assert_array_equal(schedule.times_s, expected)
    np.testing.assert_array_equal(schedule.row_kind, np.tile([0, 1, 2, 3], n_cycles))
    np.testing.assert_array_equal(firings.times_s, t_c + 60.0)
    assert np.all(firings.durations_s == 2.0)
    assert schedule.thrust_i.shape == (4, 4 * n_cycles, 3) and firings.torque_b_n_m.shape == (4, n_cycles, 3)
    np.testing.assert_allclose(np.linalg.norm(schedule.thrust_i, axis=-1), 1.0, atol=1e-15)
    # exactly at a cycle boundary the next cycle is not in the run
    schedule, firings = _run(cfg, duration_s=10.0 + 65.0 * 3)
    assert firings.times_s.size == 3


@pytest.mark.parametrize("phase", PHASES)
def test_shift_statistics(phase):
    """Over many cycles the mean shift is the preset's mean (14 deg for PCO, the reference's
    average), every shift lies in the truncation range, and the spread is the truncated
    normal's; adjustments are Rayleigh with mean sigma sqrt(pi/2)."""
    cfg = ThrustGuidanceConfig(phase=phase)
    s = cfg.settings()
    schedule, _ = _run(cfg, members=range(40), duration_s=65.0 * 500)
    theta = _shifts(schedule, 3, [1.0, 0.0, 0.0]) / DEG
    preset = PHASE_PRESETS[phase]
    loc = shift_location_deg(preset["shift_mean_deg"], preset["shift_std_deg"], 0.0, preset["shift_max_deg"])
    dist = truncnorm(-loc / preset["shift_std_deg"], (preset["shift_max_deg"] - loc) / preset["shift_std_deg"],
                     loc=loc, scale=preset["shift_std_deg"])
    assert dist.mean() == pytest.approx(preset["shift_mean_deg"], abs=1e-9)
    se = dist.std() / math.sqrt(theta.size)
    assert abs(theta.mean() - preset["shift_mean_deg"]) < 5.0 * se
    assert abs(theta.std() - dist.std()) < 5.0 * dist.std() / math.sqrt(2.0 * theta.size) * 1.5
    assert theta.min() >= 0.0 and theta.max() <= preset["shift_max_deg"] + 1e-9
    # adjustments: the angle from each vector to the next within a cycle
    t = schedule.thrust_i.reshape(40, -1, 4, 3)
    delta = _angle(t[:, :, 1:], t[:, :, :-1]).reshape(-1) / DEG
    sigma = s.adjustment_std_rad / DEG
    rayleigh_mean, rayleigh_std = sigma * math.sqrt(math.pi / 2.0), sigma * math.sqrt(2.0 - math.pi / 2.0)
    assert abs(delta.mean() - rayleigh_mean) < 5.0 * rayleigh_std / math.sqrt(delta.size)


def test_pco_mean_and_custom_distribution():
    """The configured figures replace the preset's; a zero spread gives the mean every cycle."""
    cfg = ThrustGuidanceConfig(shift_mean_deg=17.5, shift_std_deg=0.0, shift_max_deg=20.0)
    schedule, _ = _run(cfg, duration_s=65.0 * 30)
    np.testing.assert_allclose(_shifts(schedule, 3, [1.0, 0.0, 0.0]), 17.5 * DEG, atol=1e-12)
    assert ThrustGuidanceConfig().settings().shift_mean_rad == pytest.approx(14.0 * DEG)


def test_shift_direction_is_uniform_around_the_previous_vector():
    """Many members from the same start: the first shift's direction w = (T_1 - cos(theta) T_0)
    / sin(theta) is perpendicular to T_0 and uniform on the circle (its mean vector ~ 0; the
    mean of a uniform unit vector on a circle has std 1/sqrt(2 n) per component)."""
    n = 4000
    start = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    schedule, _ = _run(members=range(n), duration_s=1.0, start=start)
    t1 = schedule.thrust_i[:, 0]
    cos_t = t1 @ start
    w = (t1 - cos_t[:, None] * start) / np.sqrt(1.0 - cos_t**2)[:, None]
    np.testing.assert_allclose(w @ start, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), 1.0, atol=1e-12)
    assert np.linalg.norm(w.mean(axis=0)) < 5.0 / math.sqrt(2 * n)
    # and not concentrated on an axis: the second moment in the plane is isotropic
    p1 = np.cross(start, [1.0, 0.0, 0.0])
    p1 /= np.linalg.norm(p1)
    assert abs(np.mean((w @ p1) ** 2) - 0.5) < 5.0 * math.sqrt(0.125 / n)


def test_determinism_and_batch_independence():
    """The same seed gives the same schedule and firings; member k of a batch draws what its
    single run draws; another seed or member draws differently."""
    a_sched, a_fire = _run(members=range(5))
    b_sched, b_fire = _run(members=range(5))
    np.testing.assert_array_equal(a_sched.thrust_i, b_sched.thrust_i)
    np.testing.assert_array_equal(a_fire.torque_b_n_m, b_fire.torque_b_n_m)
    one_sched, one_fire = _run(members=[3])
    np.testing.assert_array_equal(one_sched.thrust_i[0], a_sched.thrust_i[3])
    np.testing.assert_array_equal(one_fire.torque_b_n_m[0], a_fire.torque_b_n_m[3])
    np.testing.assert_array_equal(one_sched.times_s, a_sched.times_s)
    other_seed, _ = _run(members=[3], seed=SEED + 1)
    assert np.abs(other_seed.thrust_i - one_sched.thrust_i).max() > 0.01
    assert np.abs(a_sched.thrust_i[2] - a_sched.thrust_i[3]).max() > 0.01
    # a longer run extends the same sequence (draws are keyed by cycle, not by run length)
    long_sched, long_fire = _run(members=range(5), duration_s=65.0 * 80)
    np.testing.assert_array_equal(long_sched.thrust_i[:, : a_sched.times_s.size], a_sched.thrust_i)
    np.testing.assert_array_equal(long_fire.torque_b_n_m[:, : a_fire.times_s.size], a_fire.torque_b_n_m)
    # changing the number of adjustments does not move the shifts' draws
    fewer = ThrustGuidanceConfig(adjustment_times_s=(55.0,), adjustment_std_deg=0.0)
    f_sched, _ = _run(fewer, members=range(5))
    none = ThrustGuidanceConfig(adjustment_times_s=(55.0, 57.0, 59.0), adjustment_std_deg=0.0)
    n_sched, _ = _run(none, members=range(5))
    np.testing.assert_allclose(f_sched.thrust_i[:, ::2], n_sched.thrust_i[:, ::4], atol=1e-14)


def test_firing_torques():
    """Random: magnitude 0.05 mN m, perpendicular to body +X, uniform in direction; fixed: the
    configured body axis every time."""
    _, firings = _run(members=range(200), duration_s=65.0 * 20)
    tau = firings.torque_b_n_m.reshape(-1, 3)
    np.testing.assert_allclose(np.linalg.norm(tau, axis=1), 0.05 * MILLI, rtol=1e-12)
    np.testing.assert_array_equal(tau[:, 0], 0.0)
    assert np.linalg.norm(tau.mean(axis=0)) / (0.05 * MILLI) < 5.0 / math.sqrt(2 * tau.shape[0])
    cfg = ThrustGuidanceConfig(torque_direction="fixed", torque_axis_b=(0.0, 3.0, 4.0), firing_torque_mn_m=0.2,
                               phase="reconfiguration")
    _, firings = _run(cfg, duration_s=65.0 * 3)
    np.testing.assert_allclose(firings.torque_b_n_m, np.broadcast_to([0.0, 0.12e-3, 0.16e-3], (4, 3, 3)), rtol=1e-12)
    assert np.all(firings.durations_s == PHASE_PRESETS["reconfiguration"]["firing_duration_s"])


def test_first_shift_starts_from_the_initial_body_axis():
    """Without initial_thrust_i the first shift turns the body +X of the initial attitude."""
    q0 = quat_from_axis_angle([0.2, 0.9, -0.4], 1.3)
    x0 = body_x_inertial(q0)
    cfg = ThrustGuidanceConfig(shift_std_deg=0.0)
    schedule, _ = thrust_guidance_from_config(cfg, member_keys(SEED, [0, 1]), 65.0, q0)
    np.testing.assert_allclose(_angle(schedule.thrust_i[:, 0], x0), 14.0 * DEG, atol=1e-12)
    cfg = ThrustGuidanceConfig(shift_std_deg=0.0, initial_thrust_i=(0.0, 0.0, -2.0))
    schedule, _ = thrust_guidance_from_config(cfg, member_keys(SEED, [0, 1]), 65.0, q0)
    np.testing.assert_allclose(_angle(schedule.thrust_i[:, 0], [0.0, 0.0, -1.0]), 14.0 * DEG, atol=1e-12)
    # body_x_inertial is the first row of C(q)
    np.testing.assert_allclose(body_x_inertial(Q_IDENTITY), [1.0, 0.0, 0.0])


def test_configuration_errors():
    with pytest.raises(ValueError, match="strictly between"):
        ThrustGuidanceConfig(shift_mean_deg=35.0)
    with pytest.raises(ValueError, match="within the cycle"):
        ThrustGuidanceConfig(adjustment_times_s=(55.0, 66.0))
    with pytest.raises(ValueError, match="ascending"):
        ThrustGuidanceConfig(adjustment_times_s=(57.0, 55.0))
    with pytest.raises(ValueError, match="end within the cycle"):
        ThrustGuidanceConfig(firing_time_s=64.0)  # 2 s firing past the 65 s cycle
    with pytest.raises(ValueError, match="non-zero"):
        ThrustGuidanceConfig(torque_axis_b=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        ThrustGuidanceConfig(phase="docking")
    for phase in PHASES:  # every preset is valid as it stands
        assert ThrustGuidanceConfig(phase=phase).settings().phase == phase
    # the schema documents every field
    for name, field in ThrustGuidanceConfig.model_fields.items():
        assert field.description, name


# ---------------------------------------------------------------------------------------------
# Merging the firings into the external-torque schedule.
# ---------------------------------------------------------------------------------------------


def _piecewise(times, values, t):
    """Value in force at t (adcs.core.schedule semantics: last row with time <= t + 1e-9; zero before)."""
    i = np.searchsorted(times, t + 1e-9, side="right") - 1
    return np.where((i >= 0)[None, :, None], values[:, np.maximum(i, 0)], 0.0)


def test_add_firings():
    base_times = np.array([0.0, 61.0, 100.0])
    base = np.random.default_rng(1).normal(size=(2, 3, 3)) * 1e-4
    firings = ThrusterFirings(np.array([60.0, 61.5, 125.0]), np.random.default_rng(2).normal(size=(2, 3, 3)) * 1e-5, np.full(3, 2.0))
    times, merged = add_firings(base_times, base, firings)
    assert np.all(np.diff(times) > 0)
    t = np.arange(0.0, 140.0, 0.1)
    burning = (firings.times_s[None, :] <= t[:, None] + 1e-9) & (t[:, None] + 1e-9 < firings.times_s[None, :] + 2.0)
    expected = _piecewise(base_times, base, t) + np.einsum("tf,nfk->ntk", burning.astype(float), firings.torque_b_n_m)
    np.testing.assert_allclose(_piecewise(times, merged, t), expected, rtol=0, atol=1e-18)
    # the empty external schedule of adcs.environment.stage (one zero row at 0) plus the firings
    times, merged = add_firings([0.0], np.zeros((2, 1, 3)), firings)
    pulses = np.einsum("tf,nfk->ntk", burning.astype(float), firings.torque_b_n_m)
    np.testing.assert_allclose(_piecewise(times, merged, t), pulses, atol=1e-18)
    assert merged.flags.c_contiguous and times.flags.c_contiguous


# ---------------------------------------------------------------------------------------------
# Post-flight events.
# ---------------------------------------------------------------------------------------------


def _circular_orbit(n_frames):
    t = np.arange(float(n_frames))
    n = 1.07e-3
    r = 7e6 * np.stack([np.cos(n * t), 0.6 * np.sin(n * t), 0.8 * np.sin(n * t)], axis=1)
    v = 7e6 * n * np.stack([-np.sin(n * t), 0.6 * np.cos(n * t), 0.8 * np.cos(n * t)], axis=1)
    return t, r, v


def test_thrust_events_perfect_tracking_and_known_offset():
    """Flying exactly the target law's attitude gives zero pointing error at every firing;
    turning the body by a known angle about an axis perpendicular to +X gives that angle."""
    law = ThrustVectorLawConfig(type="thrust_vector", generator={})
    t, r, v = _circular_orbit(65 * 6 + 1)
    keys = member_keys(SEED, range(2))
    built = target_law_from_config(law, [], Q_IDENTITY, 2, member_keys=keys, duration_s=t[-1])
    q = np.stack([targets_along(built.params, t, r, v, Q_IDENTITY, member=b)[0] for b in range(2)])
    events = thrust_events(t, built.firings, built.params.times, built.params.thrust_i, q)
    assert [len(e) for e in events] == [6, 6]
    for b in range(2):
        for f, event in enumerate(events[b]):
            assert event.time_s == 60.0 + 65.0 * f
            assert event.pointing_error_rad < 1e-12
            row = np.searchsorted(built.params.times, event.time_s, side="right") - 1
            np.testing.assert_allclose(event.thrust_i, built.params.thrust_i[b, row], rtol=0, atol=1e-15)
    # a body turned by 3 deg about its +Z (perpendicular to +X) from the target: q_bi = q_bt (x) q_ti
    q_off = quat_multiply(quat_from_axis_angle([0.0, 0.0, 1.0], 3.0 * DEG), q)
    events = thrust_events(t, built.firings, built.params.times, built.params.thrust_i, q_off)
    for event in events[0] + events[1]:
        assert event.pointing_error_rad == pytest.approx(3.0 * DEG, abs=1e-12)
        assert abs(np.linalg.norm(event.body_x_i) - 1.0) < 1e-12


def test_thrust_events_between_samples_and_outside_the_run():
    """A firing between grid samples interpolates the body axis; firings outside the recorded
    grid give no event; a firing before the first thrust row has no commanded vector (NaN)."""
    t = np.array([0.0, 1.0, 2.0])
    angles = np.array([0.0, 0.02, 0.04])  # body turning about +Z at 0.02 rad/s
    q = quat_from_axis_angle([0.0, 0.0, 1.0], -angles)[None]  # C_bi for the body turned by +angle
    firings = ThrusterFirings(np.array([0.5, 1.25, 5.0]), np.zeros((1, 3, 3)), np.ones(3))
    thrust_times = np.array([1.0])
    thrust = np.array([[[1.0, 0.0, 0.0]]])
    events = thrust_events(t, firings, thrust_times, thrust, q)[0]
    assert [e.time_s for e in events] == [0.5, 1.25]
    assert np.all(np.isnan(events[0].thrust_i)) and math.isnan(events[0].pointing_error_rad)
    # the interpolated axis at 1.25 s lies between the samples' axes, 0.025 rad from +X to 1e-6
    assert events[1].pointing_error_rad == pytest.approx(0.025, abs=1e-6)


def test_sign_jumps_over_the_operating_profile():
    """Finding, on the PCO profile flown by the target law along a circular sun-synchronous-like
    orbit (7000 km, 98 deg; 4 members, 6 h): the original heuristic's target jumps to -q many
    times, at the thrust-vector steps and during the drift between them; the modified one never
    between steps (the zenith drifts 0.06 deg per frame), but its component-sign rule misfires
    at some steps: a 14 deg step changes the components by ~0.1, and where two small components
    cross zero in that one step the rule negates a target that had not flipped (measured over
    20 members and a day: original 86 jumps per member-day, 71 of them at steps; modified 8.5,
    all but 0.05 at steps). Neither matters to this project's controller, whose error
    quaternion takes eta >= 0 (adcs.core.attitude.error_quaternion_into)."""
    mu, radius = 3.986004418e14, 7.0e6
    n = math.sqrt(mu / radius**3)
    t = np.arange(0.0, 6 * 3600.0)
    inc = math.radians(98.0)
    p, q = np.array([1.0, 0.0, 0.0]), np.array([0.0, math.cos(inc), math.sin(inc)])
    r = radius * (np.cos(n * t)[:, None] * p + np.sin(n * t)[:, None] * q)
    v = radius * n * (-np.sin(n * t)[:, None] * p + np.cos(n * t)[:, None] * q)
    keys = member_keys(7, range(4))
    counts = {}
    for heuristic in ("original", "modified"):
        law = ThrustVectorLawConfig(type="thrust_vector", heuristic=heuristic, generator={})
        built = target_law_from_config(law, [], Q_IDENTITY, 4, member_keys=keys, duration_s=t[-1])
        step_frames = set(np.round(built.params.times).astype(int).tolist())
        at_steps = between = 0
        for b in range(4):
            q_ti, _ = targets_along(built.params, t, r, v, Q_IDENTITY, member=b)
            assert np.all(np.isfinite(q_ti))
            jumps = np.nonzero(np.sum(q_ti[1:] * q_ti[:-1], axis=1) < 0.0)[0] + 1
            at = sum(int(k) in step_frames for k in jumps)
            at_steps += at
            between += jumps.size - at
        counts[heuristic] = (at_steps, between)
    assert counts["original"][0] >= 20 and counts["original"][1] >= 3
    assert counts["modified"][1] == 0
    assert 0 < counts["modified"][0] < counts["original"][0] / 3


def test_mission_phases_run_back_to_back_continuing_the_thrust_vector_and_the_draws():
    """Phases in one run: each flies its whole cycles up to the next phase's start, the next
    continues from its last thrust vector, and the draws of a later phase are its own (the cycle
    count continues), equal to those of the same cycles in a one-phase run."""
    from adcs.fsw.thrust_guidance import generate_phases

    keys = member_keys(SEED, range(3))
    pco = ThrustGuidanceConfig(phase="pco").settings()
    ato = ThrustGuidanceConfig(phase="ato", start_time_s=65.0 * 10 + 20.0).settings()  # 20 s past a cycle: not whole
    schedule, firings = generate_phases([pco, ato], keys, 65.0 * 10 + 20.0 + 65.0 * 5, np.array([1.0, 0.0, 0.0]))
    assert firings.times_s.size == 10 + 5 and np.all(np.diff(firings.times_s) > 0)
    assert np.all(firings.durations_s[:10] == 2.0) and np.all(firings.durations_s[10:] == 1.0)  # each phase's own burn
    alone, alone_firings = generate(pco, keys, 65.0 * 10, np.array([1.0, 0.0, 0.0]))
    assert np.array_equal(schedule.thrust_i[:, :alone.times_s.size], alone.thrust_i)  # the PCO part unchanged
    # the ATO part starts from the PCO part's last vector; its first shift is an ATO-sized turn
    first_ato = alone.times_s.size
    shift = np.degrees(np.arccos(np.clip(np.sum(schedule.thrust_i[:, first_ato] * alone.thrust_i[:, -1], axis=-1), -1, 1)))
    assert np.all(shift <= 20.0 + 1e-9) and schedule.times_s[first_ato] == 65.0 * 10 + 20.0
    # the torque draws of cycle 10 onward are cycle 10's, not cycle 0's again
    assert not np.allclose(firings.torque_b_n_m[:, 10], alone_firings.torque_b_n_m[:, 0])
