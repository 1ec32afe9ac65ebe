"""The flight software knows only what it is told (the truth/belief principle).

The simulator owns the truth; the flight software's own inputs are its tables, designs and
models: the estimator (its inertia and wheel models, noise, first estimate), the controller
design, the guidance targets, the momentum law, the mode schedule, and the believed_* tables
of the sensors' calibration. Property: moving any truth parameter of a bundled scenario as a
dispersed member would (every number under ``spacecraft`` and ``initial`` but the beliefs)
changes no bit of any of those inputs; and a stated belief changes nothing but them.
"""

import functools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from adcs.core.loader import ConfigError, load_yaml, validate
from adcs.fly.build import build
from adcs.scenario.dispersions import leaves, path_text, rebuild, with_values
from adcs.scenario.schema import Scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("canx45_ato.yaml", "brite_observe.yaml")
#: FlightInputs fields that are the flight software's own: its models, designs, schedules and its
#: conversions of the sensors' raw outputs (the believed calibration tables, adcs.fsw.measurement)
FSW_FIELDS = ("estimator", "targets", "controller", "momentum_law", "modes", "gyro_calibration",
              "magnetometer_calibration", "sun_calibration", "ephemeris")


def truth_paths(node, prefix: tuple) -> list[tuple]:
    """Every number, vector or matrix below ``node`` but beliefs and names."""
    if isinstance(node, dict):
        return [p for k, v in node.items() if not str(k).startswith("believed_") and k != "name"
                for p in truth_paths(v, (*prefix, k))]
    if isinstance(node, (list, tuple)) and node and leaves(list(node)) is None:
        return [p for i, v in enumerate(node) for p in truth_paths(v, (*prefix, i))]
    return [prefix] if leaves(node) is not None else []


def _load(name: str):
    path = ROOT / "scenarios" / name
    raw, marks = load_yaml(path)
    scenario = validate(Scenario, raw, marks, path)
    tree = scenario.model_dump(exclude={"dispersions"})
    return path, raw, marks, scenario, [p for root in ("spacecraft", "initial") for p in truth_paths(tree[root], (root,))]


LOADED = {name: _load(name) for name in SCENARIOS}


def flight_software_inputs(inputs) -> list[tuple[str, np.ndarray]]:
    """(name, array) of every flight-software input of a build, flattened."""
    out = []
    for field in FSW_FIELDS:
        out += _flatten(field, getattr(inputs, field))
    return out


def _flatten(name, x):
    if isinstance(x, tuple) and hasattr(x, "_fields"):
        return [item for f, v in zip(x._fields, x) for item in _flatten(f"{name}.{f}", v)]
    return [(name, np.asarray(x))]


def moved(name: str, path: tuple, step: float):
    """The member scenario with the truth at ``path`` moved by ``step`` (relative; absolute where
    the value is 0), or None when the schema refuses the moved value (not a possible member)."""
    file, raw, marks, scenario, _ = LOADED[name]
    value = scenario.model_dump()
    for part in path:
        value = value[part]
    flat = np.array([v * (1.0 + step) if v else step for v in leaves(value)])
    if "q" in str(path[-1]).split("_") or path[-1] == "quaternion":  # a unit quaternion stays one
        flat = flat / np.linalg.norm(flat)
    data = with_values(raw, {path_text(path): rebuild(value, [float(v) for v in flat])})
    data.pop("dispersions", None)
    try:
        return validate(Scenario, data, marks, file)
    except ConfigError:
        return None


@functools.lru_cache(maxsize=None)
def _nominal_inputs(name: str) -> list[tuple[str, np.ndarray]]:
    file, _, _, nominal, _ = LOADED[name]
    return flight_software_inputs(build(nominal, file.parent, members=[nominal]).inputs)


def _differing(name: str, member, as_nominal: bool = False) -> list[str]:
    """Flight-software inputs that differ from the nominal's when ``member`` flies as a member
    of the nominal's batch (a dispersed truth), or, ``as_nominal``, as a scenario of its own (a
    belief is the nominal scenario's: dispersions never move one)."""
    file, _, _, nominal, _ = LOADED[name]
    a = _nominal_inputs(name)
    b = flight_software_inputs(build(member if as_nominal else nominal, file.parent, members=[member]).inputs)
    return [n for (n, x), (_, y) in zip(a, b) if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True)]


@settings(max_examples=2, deadline=None, derandomize=True, database=None)
@given(step=st.sampled_from([0.05, -0.03, 0.2]) | st.floats(0.01, 0.3))
@pytest.mark.parametrize("name", SCENARIOS)
def test_no_truth_parameter_reaches_the_flight_software(name, step):
    """Every truth path of the scenario, moved by ``step``: no flight-software input changes."""
    leaks, flown = {}, 0
    for path in LOADED[name][4]:
        member = moved(name, path, step)
        if member is None:
            continue
        flown += 1
        differing = _differing(name, member)
        if differing:
            leaks[path_text(path)] = differing
    assert flown >= 0.8 * len(LOADED[name][4]), f"only {flown} of {len(LOADED[name][4])} truth paths could be moved"
    assert not leaks, f"truth reaches the flight software: {leaks}"


@pytest.mark.parametrize("sensor, belief, table", [
    ("magnetometer", {"believed_misalignment_deg": [1.0, 0.0, 0.0]}, "magnetometer_calibration.misalignment_inv"),
    ("magnetometer", {"believed_bias_ut": [0.0, 2.0, 0.0]}, "magnetometer_calibration.bias_t"),
    ("magnetometer", {"believed_gain_counts_per_ut": [21.0, 20.0, 10.0]}, "magnetometer_calibration.gain_counts_per_t"),
    ("gyro", {"believed_scale_factor_error": [0.01, 0.0, -0.01]}, "gyro_calibration.scale_factor"),
    ("sun_sensors.fine", {"believed_gap_mm": 0.95}, "sun_calibration.gap_m"),
])
def test_a_stated_belief_changes_the_flight_softwares_tables_and_nothing_of_the_truth(sensor, belief, table):
    file, raw, marks, nominal, _ = LOADED["canx45_ato.yaml"]
    data = with_values(raw, {f"spacecraft.sensors.{sensor}.{k}": v for k, v in belief.items()})
    stated = validate(Scenario, data, marks, file)
    assert _differing("canx45_ato.yaml", stated, as_nominal=True) == [table]
    assert _differing("canx45_ato.yaml", stated) == []  # a member's belief is not flown: the nominal's is
    truth = build(nominal, file.parent).inputs
    other = build(stated, file.parent).inputs
    for field in ("plant", "drive", "gyro", "magnetometer", "star_tracker", "sun_sensors", "magnetorquers", "x0"):
        for (n, x), (_, y) in zip(_flatten(field, getattr(truth, field)), _flatten(field, getattr(other, field))):
            assert np.array_equal(x, y), n


def test_a_true_error_with_no_stated_belief_is_an_assumption_in_the_report(tmp_path):
    """The bundled ATO scenario with its stated magnetometer calibration removed: the report's
    parameter table marks the misalignment and bias as assumptions flown uncalibrated."""
    from verify.report.parameters import effective_parameters

    file, raw, marks, _, _ = LOADED["canx45_ato.yaml"]
    data = with_values(raw, {})
    data["spacecraft"]["sensors"]["magnetometer"] = {"preset": "gnb_magnetometer"}
    path = tmp_path / "uncalibrated.yaml"
    import yaml

    path.write_text(yaml.safe_dump(data, sort_keys=False))
    scenario = validate(Scenario, data, marks, path)
    rows = {r["path"]: r for r in effective_parameters(scenario, path)}
    for key in ("misalignment_deg", "bias_ut"):
        row = rows[f"spacecraft.sensors.magnetometer.{key}"]
        assert row["assumption"] and f"flies uncalibrated: no believed_{key} is stated" in row["comment"], row
    stated = {r["path"]: r for r in effective_parameters(LOADED["canx45_ato.yaml"][3], file)}
    assert "flies uncalibrated" not in stated["spacecraft.sensors.magnetometer.misalignment_deg"]["comment"]
    assert "flies uncalibrated" in stated["spacecraft.sensors.gyro.scale_factor_error"]["comment"]


def test_without_gyros_the_filter_has_no_bias_states_by_default():
    """BRITE flies no gyros: with estimate_gyro_bias left at its default the filter carries no
    bias states (nothing to estimate); stated true, the scenario is refused at the key."""
    file, raw, marks, _, _ = LOADED["brite_observe.yaml"]
    data = with_values(raw, {})
    data["flight_software"]["estimator"].pop("estimate_gyro_bias")
    estimator = build(validate(Scenario, data, marks, file), file.parent).inputs.estimator
    assert not estimator.bias_on and not estimator.p0[0, 6:, 6:].any()
    data["flight_software"]["estimator"]["estimate_gyro_bias"] = True
    with pytest.raises(ConfigError, match="estimate_gyro_bias.*'gyro' is not fitted"):
        validate(Scenario, data, marks, file)
