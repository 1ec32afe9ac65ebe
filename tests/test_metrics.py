"""Metrics and verdict rules against closed forms."""

import numpy as np
import pytest

from adcs.core.signals import Channel, Event, Signals
from verify import metrics
from verify.evaluate import evaluate
from verify.requirements import Requirement
from verify.verdicts import compare


def test_settling_time_of_an_exponential_matches_tau_ln_50():
    # x = exp(-t / tau) enters the 2 % band at tau ln 50 and stays: 10 ln 50 = 39.12 s,
    # resolved to the next 1 s sample (40 s).
    t = np.arange(0.0, 200.0, 1.0)
    result = metrics.settling_time(t, np.exp(-t / 10.0), 0.0, 199.0, 0.02)
    assert result.settled
    assert result.time_s == np.ceil(10.0 * np.log(50.0))


def test_settling_ignores_an_early_entry_that_leaves_the_band_again():
    # a damped oscillation crosses zero early; the settling time is the last exit
    t = np.arange(0.0, 300.0, 0.5)
    x = np.exp(-t / 30.0) * np.cos(0.3 * t)
    result = metrics.settling_time(t, x, 0.0, t[-1], 0.02)
    last_out = t[np.nonzero(np.abs(x) > 0.02)[0][-1]]
    assert result.time_s == last_out + 0.5
    assert result.time_s > 30.0 * np.log(50.0) - 20.0  # not the first zero crossing (~5 s)


def test_not_settled_when_the_last_sample_is_outside_the_band():
    t = np.arange(0.0, 10.0)
    assert not metrics.settling_time(t, np.ones_like(t), 0.0, 9.0, 0.02).settled


def test_rms_and_max_of_a_sine():
    t = np.linspace(0.0, 100.0, 100001)
    x = 3.0 * np.sin(2 * np.pi * t / 10.0)
    signals = Signals(t_s=t, channels={"err": Channel(x[None], "rad", "-", "")}, events=[], provenance={})
    of = lambda metric: evaluate(Requirement.model_validate(  # noqa: E731
        {"id": "R", "text": "", "applies_to": ["S"], "signal": "err", "metric": metric, "limit": {"value": 10, "unit": "rad"}}), signals)
    assert of("rms").value == pytest.approx(3.0 / np.sqrt(2.0), rel=1e-4)
    assert of("max").value == pytest.approx(3.0, rel=1e-6)
    assert of("mean").value == pytest.approx(6.0 / np.pi, rel=1e-4)  # mean of |sin| = 2 / pi


@pytest.mark.parametrize(
    "value, comparison, verdict, margin",
    [(42.0, "<=", "pass", 8.0), (50.0, "<=", "pass", 0.0), (50.0, "<", "fail", 0.0), (55.0, "<=", "fail", -5.0), (3.0, ">=", "fail", -2.0)],
)
def test_compare_gives_signed_margins(value, comparison, verdict, margin):
    assert compare(value, comparison, 50.0 if comparison != ">=" else 5.0) == (verdict, margin)


def _signals(x, events):
    t = np.arange(x.size, dtype=float)
    return Signals(t_s=t, channels={"err": Channel(x[None], "rad", "-", "")}, events=events, provenance={})


def _settling(limit_s=50.0):
    return Requirement.model_validate({
        "id": "R", "text": "", "applies_to": ["S"], "signal": "err", "trigger": {"upon": "target_change"},
        "metric": {"type": "settling_time", "band_fraction": 0.02}, "limit": {"value": limit_s, "unit": "s"},
    })


def test_settling_requirement_without_trigger_is_untested_not_pass():
    v = evaluate(_settling(), _signals(np.zeros(100), []))
    assert v.verdict == "untested" and v.value is None


def test_settling_requirement_on_missing_signal_is_error():
    req = _settling().model_copy(update={"signal": "nope"})
    v = evaluate(req, _signals(np.zeros(100), [Event("target_change", 10.0, {"nope": 1.0})]))
    assert v.verdict == "error" and "nope" in v.note


def test_run_too_short_to_decide_is_untested_and_a_long_unsettled_run_fails():
    x = np.ones(30)  # never settles
    short = evaluate(_settling(50.0), _signals(x, [Event("target_change", 0.0, {"err": 1.0})]))
    assert short.verdict == "untested"
    x = np.ones(100)
    long = evaluate(_settling(50.0), _signals(x, [Event("target_change", 0.0, {"err": 1.0})]))
    assert long.verdict == "fail" and long.value == 99.0 and "lower bound" in long.note


def _decays(t0_s, n, tau=5.0):
    """exp(-(t - t0) / tau) from each start, restarted at every start."""
    t = np.arange(n, dtype=float)
    x = np.zeros(n)
    for start, end in zip(t0_s, list(t0_s[1:]) + [n]):
        x[start:end] = np.exp(-(t[start:end] - start) / tau)
    return x


def test_a_window_ends_before_the_next_command_change_of_any_kind():
    """Settling is judged up to the sample before the next step of the signal: a target change
    at 0 settles (5 ln 50 = 19.6 s -> 20 s) before an adjustment at 40 s, which is not a trigger
    and does not count as leaving the band; the next change at 80 s is judged on its own."""
    x = _decays([0, 40, 80], 200)
    events = [Event("target_change", 0.0, {"err": 1.0}), Event("target_adjustment", 40.0, {"err": 1.0}),
              Event("target_change", 80.0, {"err": 1.0})]
    v = evaluate(_settling(50.0), _signals(x, events))
    assert v.verdict == "pass" and v.value == 20.0 and v.evidence["overlays"]["windows"][0] == (0.0, 40.0 - 1e-6)


def test_a_change_cut_short_by_the_run_end_is_left_out_not_untested():
    x = _decays([0, 100], 110)  # the second change has 10 s, not enough to settle or fail
    events = [Event("target_change", 0.0, {"err": 1.0}), Event("target_change", 100.0, {"err": 1.0})]
    v = evaluate(_settling(50.0), _signals(x, events))
    assert v.verdict == "pass" and v.value == 20.0 and "1 of 2" in v.note
    only_cut = evaluate(_settling(50.0), _signals(x, events[1:]))
    assert only_cut.verdict == "untested"


def test_infinite_signal_is_error():
    x = np.zeros(100)
    x[50] = np.inf
    v = evaluate(_settling(), _signals(x, [Event("target_change", 0.0, {"err": 1.0})]))
    assert v.verdict == "error"


def test_window_metric_converts_units_and_outside_window_is_untested():
    x = np.full(100, np.deg2rad(2.0))
    req = Requirement.model_validate({
        "id": "R", "text": "", "applies_to": ["S"], "metric": "max", "signal": "err", "limit": {"value": 5.0, "unit": "deg"},
        "scope": {"from_s": 10.0},
    })
    v = evaluate(req, _signals(x, []))
    assert v.verdict == "pass" and v.value == pytest.approx(2.0) and v.margin == pytest.approx(3.0)
    assert v.margin_normalised == pytest.approx(0.6)
    late = Requirement.model_validate(req.model_dump(by_alias=True) | {"scope": {"from_s": 500.0}})
    assert evaluate(late, _signals(x, [])).verdict == "untested"
