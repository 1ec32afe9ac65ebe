"""Dispersions drawn without flying (adcs.scenario.dispersions): a shared draw moves every path
from its own nominal in its own unit; overlapping and unit-inconsistent paths are refused."""

import numpy as np
import pytest

from adcs.core.loader import FieldError
from adcs.scenario.dispersions import UniformDispersion, member_values, parameters

NOMINAL = {"wheels": [{"damping_n_m_s": 1.0e-7, "settling_s": 7.0, "lag_s": 2.0, "offset_deg": 0.5, "offset_arcsec": 30.0}],
           "inertia_kg_m2": [[0.1, 0.01], [0.01, 0.2]]}


def _spec(parameter, **kw):
    return UniformDispersion(parameter=parameter, distribution="uniform", **({"low": -10.0, "high": 10.0} | kw))


def test_a_shared_relative_draw_moves_each_path_from_its_own_nominal_by_the_same_fraction():
    """value_j = nominal_j (1 + d/100) with one d for every tied path."""
    params = parameters([_spec(["wheels[0].damping_n_m_s", "wheels[0].settling_s"], unit="%")], NOMINAL)
    for member in range(5):
        v = member_values(params, seed=3, member=member)
        fraction = v["wheels[0].damping_n_m_s"] / 1.0e-7
        assert v["wheels[0].settling_s"] == pytest.approx(7.0 * fraction, rel=1e-12)
        assert 0.9 <= fraction <= 1.1


def test_a_shared_absolute_draw_in_a_stated_unit_is_converted_into_each_paths_key_unit():
    """d = 0.01 deg is 0.01 added to a _deg key and 36 added to an _arcsec key."""
    params = parameters([_spec(["wheels[0].offset_deg", "wheels[0].offset_arcsec"], unit="deg", low=0.01, high=0.01)], NOMINAL)
    v = member_values(params, seed=0, member=0)
    assert v["wheels[0].offset_deg"] == pytest.approx(0.51, abs=1e-12)
    assert v["wheels[0].offset_arcsec"] == pytest.approx(30.0 + 36.0, abs=1e-9)


def test_a_shared_draw_in_the_keys_own_unit_over_paths_of_different_units_is_refused():
    with pytest.raises(FieldError) as err:
        parameters([_spec(["wheels[0].offset_deg", "wheels[0].offset_arcsec"])], NOMINAL)
    assert err.value.loc == ("dispersions", 0, "unit") and "different units" in str(err.value)


def test_a_shared_draw_whose_unit_cannot_measure_every_path_is_refused_naming_that_path():
    with pytest.raises(FieldError) as err:
        parameters([_spec(["wheels[0].settling_s", "wheels[0].offset_deg"], unit="s")], NOMINAL)
    assert "does not measure wheels[0].offset_deg" in str(err.value)


@pytest.mark.parametrize("first, second", [
    ("inertia_kg_m2", "inertia_kg_m2[0][1]"), ("inertia_kg_m2[1]", "inertia_kg_m2"), ("wheels[*].lag_s", "wheels[0].lag_s")])
def test_a_path_that_overlaps_another_dispersion_is_refused(first, second):
    with pytest.raises(FieldError) as err:
        parameters([_spec(first, unit="%"), _spec(second, unit="%")], NOMINAL)
    assert err.value.loc[:2] == ("dispersions", 1) and "dispersions[0]" in str(err.value)


def test_one_shared_draw_equals_the_draw_of_its_first_path_alone():
    """Tying a second path to a draw leaves the first path's values as they were (same stream)."""
    alone = parameters([_spec("wheels[0].settling_s", unit="%")], NOMINAL)
    tied = parameters([_spec(["wheels[0].settling_s", "wheels[0].lag_s"], unit="%")], NOMINAL)
    a = [member_values(alone, 1, m)["wheels[0].settling_s"] for m in range(8)]
    t = [member_values(tied, 1, m)["wheels[0].settling_s"] for m in range(8)]
    assert a == t and np.ptp(a) > 0


@pytest.mark.parametrize("path, reason", [
    ("wheels[5].lag_s", "wheels[5] is not there (the list has 1 entry)"),
    ("wheels[0].nothing_s", "wheels[0].nothing_s is not there"),
    ("sensor.noise_arcsec", "sensor is not in this scenario"),
    ("inertia_kg_m2[0][0].x", "inertia_kg_m2[0][0] is not a section with keys"),
])
def test_a_path_the_scenario_does_not_have_is_named_in_words(path, reason):
    with pytest.raises(FieldError) as err:
        parameters([_spec(path)], NOMINAL | {"sensor": None})
    assert reason in str(err.value) and "object" not in str(err.value)
