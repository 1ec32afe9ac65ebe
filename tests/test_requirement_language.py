"""The requirement language on synthetic signals: each metric against hand-computed values, the
edge cases (empty window, one sample, NaN gaps, an event at the last sample), scopes, orbits,
response windows, budgets, the rtamt oracle for the window constructs, and properties."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from adcs.core.signals import Channel, Event, Signals
from verify.evaluate import evaluate
from verify.requirements import Requirement, statement

DEG = np.pi / 180.0


def req(metric, limit=(1.0, "rad"), **extra):
    return Requirement.model_validate({
        "id": "R", "text": "t", "applies_to": ["S"], "signal": "x", "metric": metric,
        "limit": {"value": limit[0], "unit": limit[1]} if isinstance(limit, tuple) else limit, **extra,
    })


def signals(x, events=(), dt=1.0, unit="rad", **channels):
    x = np.asarray(x, dtype=float)
    t = np.arange(x.shape[0]) * dt
    ch = {"x": Channel(x[None], unit, "-", "")}
    ch |= {name: Channel(np.asarray(v, dtype=float)[None], u, "-", "") for name, (v, u) in channels.items()}
    return Signals(t_s=t, channels=ch, events=list(events), provenance={})


# --- metrics against hand-computed values -------------------------------------------------------
def test_percentile_mean_min_rms_by_hand():
    x = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    s = signals(x)
    assert evaluate(req({"type": "percentile", "q": 50}, (10, "rad")), s).value == 3.0
    assert evaluate(req({"type": "percentile", "q": 75}, (10, "rad")), s).value == 4.0
    assert evaluate(req("mean", (10, "rad")), s).value == 4.0
    assert evaluate(req("min", (0.5, "rad"), comparison=">="), s).margin == 0.5
    assert evaluate(req("rms", (10, "rad")), s).value == pytest.approx(np.sqrt(130 / 5))


def test_vector_signals_use_the_norm_or_the_largest_component_or_one_component():
    x = np.array([[3.0, -4.0, 0.0], [0.0, 0.0, 1.0]])
    s = signals(x)
    assert evaluate(req("max", (10, "rad")), s).value == 5.0
    assert evaluate(req("max", (10, "rad"), reduce="max_abs"), s).value == 4.0
    assert evaluate(req("max", (10, "rad"), component=2), s).value == 1.0


def test_fraction_within_of_time_and_of_events():
    x = np.array([0.0, 0.5, 2.0, 3.0, 0.1, 0.2, 5.0, 0.0])
    frac = {"type": "fraction_within", "bound": {"value": 1.0, "unit": "rad"}}
    v = evaluate(req(frac, (50, "%"), comparison=">="), signals(x))
    assert v.value == pytest.approx(62.5) and v.unit == "%" and v.margin == pytest.approx(12.5)
    events = [Event("fire", 2.0), Event("fire", 4.0), Event("fire", 7.0)]  # values 2.0, 0.1, 0.0
    v = evaluate(req(frac, (0.5, "1"), comparison=">=", trigger={"upon": "fire"}), signals(x, events))
    assert v.value == pytest.approx(2 / 3)


def test_at_events_takes_the_first_sample_at_or_after_each_event_including_the_last_sample():
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    events = [Event("fire", 0.5), Event("fire", 4.0)]  # -> samples 1 (1.0) and 4 (4.0, the last)
    v = evaluate(req({"type": "at_events", "reduce": "rms"}, (5, "rad"), trigger={"upon": "fire"}), signals(x, events))
    assert v.value == pytest.approx(np.sqrt((1 + 16) / 2))
    v = evaluate(req({"type": "at_events", "reduce": "max"}, (5, "rad"), trigger={"upon": "fire"}), signals(x, events))
    assert v.value == 4.0 and v.evidence["worst_time_s"] == 4.0


def test_a_trigger_that_never_fires_is_untested_with_the_reason():
    v = evaluate(req({"type": "at_events"}, (5, "rad"), trigger={"upon": "fire"}), signals(np.zeros(5)))
    assert v.verdict == "untested" and "no fire event" in v.note and v.value is None


def test_lock_duration_is_the_longest_run_within_the_bound():
    x = np.r_[np.zeros(11), 1.0, np.zeros(21), 1.0]  # runs of 11 samples (10 s) and 21 samples (20 s)
    lock = {"type": "lock_duration", "bound": {"value": 0.5, "unit": "rad"}}
    v = evaluate(req(lock, (15, "s"), comparison=">="), signals(x))
    assert v.value == 20.0 and v.margin == 5.0
    assert evaluate(req(lock, (0.5, "min"), comparison=">="), signals(x)).verdict == "fail"


def test_stability_peak_to_peak_and_std_over_a_sliding_interval():
    # a ramp of 1 rad/s: any 10 s interval spans 10 rad peak to peak; std of 11 evenly spaced samples
    x = np.arange(50.0)
    ptp = evaluate(req({"type": "stability", "interval": {"value": 10, "unit": "s"}}, (20, "rad")), signals(x))
    assert ptp.value == 10.0
    std = evaluate(req({"type": "stability", "measure": "std", "interval": {"value": 10, "unit": "s"}}, (20, "rad")), signals(x))
    assert std.value == pytest.approx(np.std(np.arange(11.0)))
    # a step inside one interval: its size; vector: the largest component's
    step = np.zeros((40, 3))
    step[20:, 1] = 2.0
    v = evaluate(req({"type": "stability", "interval": {"value": 5, "unit": "s"}}, (20, "rad")), signals(step))
    assert v.value == 2.0 and 15.0 <= v.evidence["worst_time_s"] <= 19.0


def test_stability_needs_an_interval_wholly_inside_the_window():
    x = np.arange(20.0)
    v = evaluate(req({"type": "stability", "interval": {"value": 30, "unit": "s"}}, (20, "rad")), signals(x))
    assert v.verdict == "untested" and "shorter than the stability interval" in v.note


# --- edge cases ---------------------------------------------------------------------------------
def test_an_empty_window_is_untested_never_pass():
    v = evaluate(req("max", scope={"from_s": 100}), signals(np.zeros(10)))
    assert v.verdict == "untested" and v.margin is None


def test_a_single_sample_window():
    v = evaluate(req("max", (1.0, "rad"), scope={"from_s": 3, "to_s": 3}), signals(np.array([9.0, 9, 9, 0.25, 9])))
    assert v.verdict == "pass" and v.value == 0.25


def test_nan_gaps_are_not_samples_and_are_noted():
    x = np.array([0.1, np.nan, np.nan, 0.3, 0.2])
    v = evaluate(req("max"), signals(x))
    assert v.value == 0.3 and "2 sample(s)" in v.note
    only_gaps = evaluate(req("max", scope={"from_s": 1, "to_s": 2}), signals(x))
    assert only_gaps.verdict == "untested" and "gap" in only_gaps.note


def test_a_diverged_run_is_error():
    q = np.tile([0.0, 0, 0, 1], (5, 1))
    q[3] = np.nan
    v = evaluate(req("max"), signals(np.zeros(5), q_bi=(q, "1")))
    assert v.verdict == "error" and "diverged" in v.note


# --- scopes, orbits, response windows, budgets ---------------------------------------------------
def test_while_conditions_select_their_samples():
    x = np.array([5.0, 5.0, 1.0, 2.0, 5.0])
    sun = np.array([1.0, 1.0, 0.0, 0.5, 1.0])
    s = signals(x, sunlit_fraction=(sun, "1"))
    assert evaluate(req("max", (10, "rad"), scope={"while": ["umbra"]}), s).value == 1.0
    assert evaluate(req("max", (10, "rad"), scope={"while": ["eclipse"]}), s).value == 2.0
    assert evaluate(req("max", (10, "rad"), scope={"while": ["penumbra"]}), s).value == 2.0


def test_observing_and_after_an_event():
    x = np.arange(20.0)
    events = [Event("observation_start", 5.0), Event("observation_end", 9.0), Event("mode_active", 12.0)]
    s = signals(x, events)
    assert evaluate(req("max", (100, "rad"), scope={"while": ["observing"]}), s).value == 8.0
    assert evaluate(req("min", (0, "rad"), comparison=">=", scope={"after": {"event": "mode_active"}}), s).value == 12.0
    delayed = {"after": {"event": "mode_active", "delay": {"value": 3, "unit": "s"}}}
    assert evaluate(req("min", (0, "rad"), comparison=">=", scope=delayed), s).value == 15.0


def _circular_orbit(n, dt, radius_m=7.0e6):
    mu = 398600.8e9
    w = np.sqrt(mu / radius_m**3)
    t = np.arange(n) * dt
    r = radius_m * np.stack([np.cos(w * t), np.sin(w * t), 0 * t], axis=1)
    v = radius_m * w * np.stack([-np.sin(w * t), np.cos(w * t), 0 * t], axis=1)
    return r, v, 2 * np.pi / w


def test_per_orbit_judges_each_complete_orbit_and_the_worst_is_the_value():
    r, v, period = _circular_orbit(14000, 1.0)  # 2.4 orbits of 5828 s
    x = np.zeros(14000)
    x[100] = 0.3  # orbit 0
    x[7000] = 0.7  # orbit 1
    x[13000] = 5.0  # the incomplete third orbit: not judged
    s = signals(x, r_i=(r, "m"), v_i=(v, "m/s"))
    verdict = evaluate(req("max", (1.0, "rad"), scope={"per_orbit": True}), s)
    assert verdict.value == 0.7 and verdict.verdict == "pass" and "worst of 2 orbits" in verdict.note
    assert len(verdict.evidence["segments"]) == 2
    assert verdict.evidence["segments"][1][0][0] == pytest.approx(np.ceil(period), abs=1)


def test_a_run_shorter_than_an_orbit_is_untested_per_orbit():
    r, v, _ = _circular_orbit(1000, 1.0)
    s = signals(np.zeros(1000), r_i=(r, "m"), v_i=(v, "m/s"))
    verdict = evaluate(req("max", scope={"per_orbit": True}), s)
    assert verdict.verdict == "untested" and "no complete orbit" in verdict.note


def test_response_windows_after_each_trigger_and_one_cut_by_the_run_end():
    x = np.zeros(100)
    x[15] = 2.0  # inside the window of the event at 10 (10 + 2 .. 10 + 12)
    x[45] = 9.0  # outside any window (after 40: 42 .. 52 -> no; 45 is inside!)
    events = [Event("go", 10.0), Event("go", 40.0), Event("go", 95.0)]
    spec = req("max", (5, "rad"), trigger={"upon": "go", "after": {"value": 2, "unit": "s"}, "for": {"value": 10, "unit": "s"}})
    v = evaluate(spec, signals(x, events))
    assert v.value == 9.0 and v.verdict == "fail"
    assert "ran past the run's end" in v.note and "95" in v.note


def test_a_time_budget_is_measured_from_the_run():
    r, v, period = _circular_orbit(12000, 1.0)
    sun = np.ones(12000)
    sun[1000:3000] = 0.0  # a 2000 s eclipse: 2000 samples of 1 s (no eclipse events: from the samples)
    events = [Event("observation_start", 4000.0), Event("observation_end", 4900.0), Event("target_change", 100.0, {"x": 1.0})]
    x = np.r_[np.ones(101), np.exp(-np.arange(11899) / 50.0)]
    s = signals(x, events, r_i=(r, "m"), v_i=(v, "m/s"), sunlit_fraction=(sun, "1"))
    budget = {"from": "orbit_period", "minus": ["longest_eclipse", "observation_duration"], "unit": "min"}
    settle = {"type": "settling_time", "band": {"value": 0.01, "unit": "rad"}}
    verdict = evaluate(req(settle, budget, trigger={"upon": "target_change"}), s)
    expected_min = (period - 2000.0 - 900.0) / 60.0
    assert verdict.limit == pytest.approx(expected_min, abs=1e-6)
    assert verdict.value == pytest.approx(np.ceil(50 * np.log(100)) / 60.0, abs=1 / 60)


def test_a_time_budget_of_an_observation_that_never_comes_is_untested_not_a_crash():
    """A run cut before its first observation: AC.13's trigger never fires and its budget (less the
    observation's duration) cannot be measured; the verdict is untested, its limit unknown."""
    r, v, _ = _circular_orbit(6000, 1.0)
    s = signals(np.zeros(6000), [Event("target_change", 100.0, {"x": 1.0})], r_i=(r, "m"), v_i=(v, "m/s"),
                sunlit_fraction=(np.ones(6000), "1"))
    budget = {"from": "orbit_period", "minus": ["observation_duration"], "unit": "min"}
    settle = {"type": "settling_time", "band": {"value": 0.01, "unit": "rad"}}
    verdict = evaluate(req(settle, budget, trigger={"upon": "observation_start"}), s)
    assert verdict.verdict == "untested" and "observation_start never occurs" in verdict.note
    assert np.isnan(verdict.limit) and verdict.value is None and verdict.margin is None
    fired = evaluate(req(settle, budget, trigger={"upon": "target_change"}), s)  # the trigger fires: the limit is missing
    assert fired.verdict == "error" and "observation duration" in fired.note


def test_statements_read_as_structured_sentences():
    spec = req("rms", (0.5, "deg"), scope={"while": ["observing"], "per_orbit": True})
    assert statement(spec) == "while observing, in each orbit, the RMS of |x| <= 0.5 deg"


# --- the rtamt oracle for the window constructs ---------------------------------------------------
rtamt = pytest.importorskip("rtamt")


def _rtamt(formula, x):
    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("x", "float")
    spec.spec = formula
    spec.parse()
    return np.array([v for _, v in spec.evaluate({"time": list(range(x.size)), "x": list(map(float, x))})])


@pytest.mark.parametrize("seed", range(4))
def test_a_bounded_scope_is_rtamts_always_and_eventually_including_the_run_edges(seed):
    rng = np.random.default_rng(seed)
    x = np.abs(rng.normal(size=60))
    for a, b in [(0, 59), (10, 30), (40, 59), (55, 80)]:  # the last runs past the end
        scope = {"from_s": a, "to_s": b}
        always = evaluate(req("max", (1.5, "rad"), scope=scope), signals(x))
        assert always.margin == pytest.approx(_rtamt(f"always[{a},{b}](x <= 1.5)", x)[0], abs=1e-12)
        eventually = evaluate(req("max", (1.5, "rad"), comparison=">=", scope=scope), signals(x))
        assert eventually.margin == pytest.approx(_rtamt(f"eventually[{a},{b}](x >= 1.5)", x)[0], abs=1e-12)


# --- properties -----------------------------------------------------------------------------------
samples = st.lists(st.floats(0.0, 10.0, allow_nan=False), min_size=2, max_size=60).map(np.array)
monotone_metrics = ["max", "rms", "mean", {"type": "percentile", "q": 90}]


@given(x=samples, k=st.floats(0.0, 1.0), limit=st.floats(0.1, 10.0), metric=st.sampled_from(monotone_metrics))
@settings(max_examples=150, deadline=None)
def test_shrinking_the_error_never_turns_a_pass_into_a_fail(x, k, limit, metric):
    spec = req(metric, (limit, "rad"))
    if evaluate(spec, signals(x)).verdict == "pass":
        assert evaluate(spec, signals(k * x)).verdict == "pass"


@given(x=samples, k=st.floats(0.0, 1.0), bound=st.floats(0.1, 10.0))
@settings(max_examples=100, deadline=None)
def test_shrinking_the_error_never_shortens_a_lock_or_lowers_a_fraction_within(x, k, bound):
    lock = req({"type": "lock_duration", "bound": {"value": bound, "unit": "rad"}}, (1, "s"), comparison=">=")
    frac = req({"type": "fraction_within", "bound": {"value": bound, "unit": "rad"}}, (0.5, "1"), comparison=">=")
    for spec in (lock, frac):
        assert evaluate(spec, signals(k * x)).value >= evaluate(spec, signals(x)).value


@given(x=st.lists(st.floats(0.0, 0.9), min_size=5, max_size=60).map(np.array), data=st.data())
@settings(max_examples=150, deadline=None)
def test_a_violation_inside_the_window_of_a_max_metric_fails_it(x, data):
    a = data.draw(st.integers(0, x.size - 1))
    b = data.draw(st.integers(a, x.size - 1))
    spec = req("max", (1.0, "rad"), scope={"from_s": a, "to_s": b})
    assert evaluate(spec, signals(x)).verdict == "pass"
    where = data.draw(st.integers(a, b))
    y = x.copy()
    y[where] = data.draw(st.floats(1.0 + 1e-9, 100.0))
    assert evaluate(spec, signals(y)).verdict == "fail"


@given(x=samples, l1=st.floats(0.0, 20.0), l2=st.floats(0.0, 20.0), metric=st.sampled_from(monotone_metrics),
       comparison=st.sampled_from(["<=", ">="]))
@settings(max_examples=150, deadline=None)
def test_margins_are_monotone_in_the_limit(x, l1, l2, metric, comparison):
    lo, hi = sorted((l1, l2))
    m_lo = evaluate(req(metric, (lo, "rad"), comparison=comparison), signals(x)).margin
    m_hi = evaluate(req(metric, (hi, "rad"), comparison=comparison), signals(x)).margin
    assert (m_hi >= m_lo) if comparison == "<=" else (m_hi <= m_lo)


def test_the_longest_eclipse_comes_from_the_eclipse_events_when_there_are_some():
    from verify.windows import longest_eclipse_s

    sun = np.ones(100)
    sun[20:40] = 0.0
    events = [Event("eclipse_entry", 19.6), Event("eclipse_exit", 39.9), Event("eclipse_entry", 70.0), Event("eclipse_exit", 75.0)]
    assert longest_eclipse_s(signals(np.zeros(100), events, sunlit_fraction=(sun, "1"))) == pytest.approx(20.3)
    assert longest_eclipse_s(signals(np.zeros(100), sunlit_fraction=(sun, "1"))) == 20.0  # samples: 20 of 1 s


def test_a_settling_window_bounds_how_long_the_band_must_hold():
    """Settled at 20 s, then a brief excursion at 150 s: without a window the settling ends
    after the excursion; with a 100 s window the excursion is outside the judged span."""
    t = np.arange(300.0)
    x = np.exp(-t / 5.0)
    x[150] = 0.5
    events = [Event("target_change", 0.0, {"x": 1.0})]
    settle = {"type": "settling_time", "band_fraction": 0.02}
    unbounded = evaluate(req(settle, (50, "s"), trigger={"upon": "target_change"}), signals(x, events))
    bounded = evaluate(req(settle | {"window": {"value": 100, "unit": "s"}}, (50, "s"), trigger={"upon": "target_change"}),
                       signals(x, events))
    assert unbounded.value == 151.0 and unbounded.verdict == "fail"
    assert bounded.value == 20.0 and bounded.verdict == "pass"


# --- an OR of conditions and windows that end at an event ----------------------------------------
def test_any_of_holds_where_either_condition_holds_and_and_still_narrows():
    """while [(observing or eclipse)]: the union of the two windows; with a plain condition beside
    it, both entries must hold (the entries are and-ed, the any_of's conditions or-ed)."""
    x = np.arange(20.0)
    sun = np.ones(20)
    sun[14:17] = 0.0  # eclipse at 14..16
    events = [Event("observation_start", 5.0), Event("observation_end", 9.0)]  # observing at 5..8
    s = signals(x, events, sunlit_fraction=(sun, "1"))
    either = req("max", (100, "rad"), scope={"while": [{"any_of": ["observing", "eclipse"]}]})
    v = evaluate(either, s)
    assert v.value == 16.0 and v.evidence["scope"] == [(5.0, 8.0), (14.0, 16.0)]
    both = req("max", (100, "rad"), scope={"while": [{"any_of": ["observing", "eclipse"]}, "sunlit"]})
    assert evaluate(both, s).evidence["scope"] == [(5.0, 8.0)]
    assert statement(either) == "while (observing or eclipse), the maximum of |x| <= 100 rad"


def test_a_window_until_an_event_ends_just_before_it_and_runs_to_the_end_without_one():
    """upon observation_start until observation_end: one window per observation, [start, end);
    an observation the run ends in runs to the run's end, with a note (not left out: its samples
    are the observation's)."""
    x = np.zeros(40)
    x[8] = 3.0   # inside the first observation [5, 9)
    x[9] = 50.0  # the end's own sample: not in the window
    x[35] = 7.0  # inside the last observation, which never ends
    events = [Event("observation_start", 5.0), Event("observation_end", 9.0), Event("observation_start", 30.0)]
    spec = req("max", (5, "rad"), trigger={"upon": "observation_start", "until": "observation_end"})
    v = evaluate(spec, signals(x, events))
    assert v.value == 7.0 and v.evidence["segments"] == [[(5.0, 8.0)], [(30.0, 39.0)]]
    assert "met no later observation_end and ran to the run's end (at 30 s)" in v.note
    assert statement(spec) == "upon each observation_start, until the next observation_end, the maximum of |x| <= 5 rad"


def test_a_settling_window_until_an_event_stops_judging_at_that_event():
    """AC.13's form: settled at 20 s; an excursion at 150 s after the observation ended at 100 s is
    outside the judged span (without 'until' it is the settling time)."""
    t = np.arange(300.0)
    x = np.exp(-t / 5.0)
    x[150] = 0.5
    events = [Event("target_change", 0.0, {"x": 1.0}), Event("observation_end", 100.0)]
    settle = {"type": "settling_time", "band": {"value": 0.02, "unit": "rad"}}
    plain = evaluate(req(settle, (50, "s"), trigger={"upon": "target_change"}), signals(x, events))
    until = evaluate(req(settle, (50, "s"), trigger={"upon": "target_change", "until": "observation_end"}), signals(x, events))
    assert plain.value == 151.0 and plain.verdict == "fail"
    assert until.value == 20.0 and until.verdict == "pass"
    assert until.evidence["overlays"]["windows"] == [(0.0, pytest.approx(100.0 - 1e-6))]


@pytest.mark.parametrize("extra, field, words", [
    ({"metric": "max", "trigger": {"upon": "go", "for": {"value": 5, "unit": "s"}, "until": "stop"}}, "until", "give one, not both"),
    ({"metric": "at_events", "trigger": {"upon": "go", "until": "stop"}}, "until", "applies to settling_time"),
    ({"metric": "max", "scope": {"while": [{"any_of": ["observing", "daylight"]}]}}, "any_of", "unknown condition 'daylight'"),
    ({"metric": "max", "scope": {"while": [{"any_of": ["observing"]}]}}, "any_of", "at least 2"),
])
def test_bad_any_of_and_until_are_refused_at_their_field(extra, field, words):
    from pydantic import ValidationError

    metric = extra.pop("metric")
    with pytest.raises(ValidationError) as err:
        req(metric, (5, "rad"), **extra)
    text = str(err.value)
    assert field in text and words in text, text
