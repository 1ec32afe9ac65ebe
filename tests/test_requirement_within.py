"""comparison: within (a published figure with a tolerance band, scenarios/reference/results.yaml):
the margin is the robustness tolerance - |value - limit| on both sides of the band, the
tolerance is checked at its own field, and at_events' std is the events' population std."""

import numpy as np
import pytest

from adcs.core.signals import Event
from tests.test_requirement_language import req, signals
from verify.evaluate import evaluate
from verify.requirements import Requirement, statement

WITHIN = {"comparison": "within", "tolerance": {"value": 0.5, "unit": "rad"}}


@pytest.mark.parametrize("level, verdict, margin", [(2.0, "pass", 0.5), (2.4, "pass", 0.1), (1.6, "pass", 0.1),
                                                    (2.7, "fail", -0.2), (1.2, "fail", -0.3)])
def test_within_passes_inside_the_band_on_both_sides_and_fails_outside(level, verdict, margin):
    v = evaluate(req("mean", (2.0, "rad"), **WITHIN), signals(np.full(5, level)))
    assert v.verdict == verdict and v.margin == pytest.approx(margin)


def test_the_tolerance_may_be_stated_in_another_unit_of_the_limits_quantity():
    r = req("mean", (1.0, "deg"), comparison="within", tolerance={"value": 30, "unit": "arcmin"})
    assert evaluate(r, signals(np.full(4, 1.4 * np.pi / 180))).verdict == "pass"
    assert evaluate(r, signals(np.full(4, 1.6 * np.pi / 180))).margin == pytest.approx(-0.1)
    assert statement(r) == "the mean of |x| within 30 arcmin of 1 deg"
    assert evaluate(r, signals(np.full(4, 0.0))).comparison == "within 30 arcmin of"


@pytest.mark.parametrize("extra, field, words", [
    ({"comparison": "within"}, "comparison", "needs a tolerance"),
    ({"tolerance": {"value": 1, "unit": "rad"}}, "tolerance", "applies to comparison 'within'"),
    ({"comparison": "within", "tolerance": {"value": 1, "unit": "s"}}, "tolerance", "does not measure"),
    ({"comparison": "within", "tolerance": {"value": 0, "unit": "rad"}}, "tolerance", "must be positive"),
])
def test_a_bad_tolerance_is_refused_at_its_field(extra, field, words):
    with pytest.raises(Exception) as info:
        req("mean", (1.0, "rad"), **extra)
    assert words in str(info.value) and field in str(info.value)


def test_within_refuses_a_time_budget():
    with pytest.raises(Exception, match="not a time budget"):
        Requirement.model_validate({
            "id": "R", "text": "t", "applies_to": ["S"], "signal": "x", "trigger": {"upon": "c"},
            "metric": {"type": "settling_time", "band_fraction": 0.02}, **WITHIN,
            "limit": {"from": "orbit_period", "minus": ["longest_eclipse"], "unit": "min"}})


def test_at_events_std_is_the_population_std_of_the_event_values():
    x = np.array([0.0, 1.0, 0.0, 3.0, 0.0, 5.0])
    events = [Event("fire", 1.0), Event("fire", 3.0), Event("fire", 5.0)]  # values 1, 3, 5
    v = evaluate(req({"type": "at_events", "reduce": "std"}, (10, "rad"), trigger={"upon": "fire"}), signals(x, events))
    assert v.value == pytest.approx(np.sqrt(8 / 3))
