"""The findings of a run (verify.report.findings) on signals with known answers."""

import numpy as np
import pytest

from adcs.core.signals import Channel, Event, Signals
from verify.report.findings import findings, findings_text


def _signals(t, q_ti, q_bt, extra=None, events=()):
    channels = {
        "q_ti": Channel(q_ti[None], "1", "inertial->target", ""),
        "q_bt": Channel(q_bt[None], "1", "target->body", ""),
        "attitude_error": Channel((2 * np.arccos(np.clip(np.abs(q_bt[:, 3]), 0, 1)))[None], "rad", "-", ""),
    }
    channels |= extra or {}
    return Signals(t_s=t, channels=channels, events=list(events), provenance={})


def _about_z(angle):
    angle = np.asarray(angle, dtype=float)
    return np.stack([np.zeros_like(angle), np.zeros_like(angle), np.sin(angle / 2), np.cos(angle / 2)], axis=-1)


def test_sign_flips_and_error_quaternion_jumps_are_counted_outside_commanded_changes():
    t = np.arange(100.0)
    q_ti = _about_z(np.full(t.size, 0.3))
    q_ti[40:60] *= -1  # the same attitude written with the other sign: flips at 40 and 60
    q_bt = _about_z(np.full(t.size, 0.01))
    q_bt[40:60] *= -1  # as_computed: the error flips with it (eta < 0 for 20 frames)
    q_bt[80:] = _about_z(0.5)  # a commanded change at 80: a jump by design, not counted
    found = findings(_signals(t, q_ti, q_bt, events=[Event("target_change", 80.0, {"attitude_error": 0.49})]))
    assert found["target"]["sign_flips"] == 2 and found["target"]["sign_flip_times_s"] == [40.0, 60.0]
    assert found["target"]["max_error_quaternion_jump"] == pytest.approx(2.0, abs=1e-3)
    assert found["target"]["error_quaternion_jumps_over_0.5"] == 2
    assert found["target"]["frames_error_eta_negative"] == 20
    assert "sign flips: 2" in findings_text(found)


def test_overshoot_and_settling_of_a_second_order_slew_match_the_closed_forms():
    """theta(t) = step (1 - y(t)), y the unit step response of zeta = 0.5, wn = 0.2 rad/s:
    overshoot exp(-zeta pi / sqrt(1 - zeta^2)) = 16.3 %."""
    zeta, wn, step = 0.5, 0.2, np.radians(40.0)
    t = np.arange(0.0, 300.0, 0.1)
    wd = wn * np.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    q_bt = _about_z(step * (1 - y))
    found = findings(_signals(t, _about_z(np.zeros(t.size)), q_bt, events=[Event("target_change", 0.0, {"attitude_error": step})]))
    (slew,) = found["slews"]
    assert slew["overshoot_fraction"] == pytest.approx(np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)), rel=1e-3)
    envelope = np.log(50 / np.sqrt(1 - zeta**2)) / (zeta * wn)  # last exit of the 2 % band is before this
    assert slew["settled"] and 0.5 * envelope < slew["settling_time_s"] <= envelope + 0.1


def test_determination_rms_split_by_sunlight():
    t = np.arange(10.0)
    err = np.array([1.0] * 5 + [3.0] * 5)
    lit = np.array([1.0] * 5 + [0.0] * 5)
    extra = {"determination_error": Channel(err[None], "rad", "-", ""), "nees": Channel(np.ones((1, 10)), "1", "-", ""),
             "sunlit_fraction": Channel(lit[None], "1", "-", "")}
    q = _about_z(np.zeros(10))
    d = findings(_signals(t, q, q, extra))["determination"]
    assert d["rms_sunlit_rad"] == 1.0 and d["rms_eclipse_rad"] == 3.0 and d["rms_rad"] == pytest.approx(np.sqrt(5.0))


def test_drop_out_dwell_is_the_fraction_of_samples_below_each_wheels_stiction_speed():
    """|Omega| < the band, per wheel: a wheel swept linearly through zero from -20 to +20 rad/s
    spends 10/40 of the run inside +-5 rad/s and 20/40 inside +-10; a wheel at 25 rad/s none."""
    t = np.linspace(0.0, 400.0, 40001)
    speed = np.stack([np.linspace(-20.0, 20.0, t.size), np.full(t.size, 25.0), np.linspace(-20.0, 20.0, t.size)], axis=1)
    q = _about_z(np.zeros(t.size))
    extra = {"wheel_speed": Channel(speed[None], "rad/s", "wheel axes", "")}
    found = findings(_signals(t, q, q, extra), drop_out_speed_rad_s=[5.0, 10.0, 10.0])
    np.testing.assert_allclose(found["wheel_drop_out"]["fraction"], [0.25, 0.0, 0.5], atol=1e-4)
    assert "wheel drop-out dwell" in findings_text(found)
    assert "wheel_drop_out" not in findings(_signals(t, q, q, extra))  # no band given: no dwell
    assert "wheel_drop_out" not in findings(_signals(t, q, q, extra), drop_out_speed_rad_s=[0.0, 0.0, 0.0])
