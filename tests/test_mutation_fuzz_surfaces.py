"""Property: no mutation of the newer surfaces breaks the contract.

The surfaces: dispersions, every construct of the requirement language, the flight-software
sections (estimator, noise conditions, cascade order, modes, target law, controller design)
and the campaign and gate options. Each example applies one to three mutations, each of one
named kind (KINDS), to a short full-model CanX-4&5 campaign (ATO, 40 s, two members) and a
requirement file that uses every metric. The CLI (in this process) must then end with exit
0, 1 or 2, never 3; print no traceback; give every exit-2 line as ``adcs-verify: error:
file:line:column: field: message`` (an option's as ``adcs-verify: error: --option ...``);
and on exit 2 leave ``--out`` as it was (and not create it when it did not exist). A
non-finite number put in a file is always exit 2. Derandomised, so CI sees the same examples.
"""

import contextlib
import copy
import io
import math
import re
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

import verify.distributed
import verify.report.figures
from verify.cli import main

ROOT = Path(__file__).resolve().parents[1]
FILE_LINE = re.compile(r"^adcs-verify: error: .+:\d+:\d+: \S+: .+")
OPTION_LINE = re.compile(r"^adcs-verify: error: (argument )?--[a-z-]+")
NUMBERS = [math.inf, -math.inf, math.nan, -1.0, 0.0, 0, 1e300, -1e300, 1e-300, 2**64, 0.5, 3, "text", None, True, [1, 2]]
UNITS = ["%", "deg", "arcsec", "rad", "s", "min", "rpm", "deg/s", "uT", "mN m", "1", "furlong", "", 5, None]
SENSORS = ["gyro", "magnetometer", "sun_sensors", "star_tracker", "thermometer", "", 3]
PATHS = ["spacecraft.inertia_kg_m2", "spacecraft.inertia_kg_m2[0][0]", "spacecraft.inertia_kg_m2[3][3]",
         "spacecraft.wheels[*].viscous_damping_n_m_s", "spacecraft.wheels[0].viscous_damping_n_m_s",
         "spacecraft.wheels[0].torque_loop_settling_s", "spacecraft.wheels[9].max_torque_mn_m",
         "spacecraft.sensors.magnetometer.misalignment_deg", "spacecraft.sensors.magnetometer.bias_ut",
         "spacecraft.sensors.magnetometer.misalignment_deg[1]", "initial.rate_deg_s", "initial.rate_deg_s[2]",
         "simulation.duration_s", "simulation.step_s", "spacecraft.name", "spacecraft..mass_kg", "[0]", "", "nope.nothing"]
METRIC_TYPES = ["max", "min", "mean", "rms", "percentile", "fraction_within", "at_events", "settling_time",
                "lock_duration", "stability", "median", 4]
EVENTS = ["target_change", "thruster_firing", "mode_active", "eclipse_exit", "observation_start", "sunrise", ""]
CONDITIONS = ["sunlit", "eclipse", "umbra", "observing", "mode_detumble", "mode_active", "daylight"]
QUANTITIES = [{"value": v, "unit": u} for v, u in [(5, "deg"), (5, "s"), (2, "min"), (-3, "s"), (0, "s"), (1, "uT"),
                                                     (math.nan, "s"), (10, "furlong"), (1, "%")]] + [7, "5 s", {"value": 1}]
SCHEDULER_TIMEOUT_S = 0.5  # an unreachable scheduler is refused within this (the real default is stated in verify.distributed)


def _base():
    scenario = yaml.safe_load((ROOT / "scenarios" / "canx45_ato.yaml").read_text())
    scenario["simulation"]["duration_s"] = 40.0
    scenario["requirements"] = [{"file": "../requirements/lang.yaml"}]
    scenario["flight_software"]["estimator"]["cascade_order"] = ["magnetometer", "sun_sensors", "gyro"]
    scenario["flight_software"]["estimator"]["noise_conditions"] = [{"sensors_off": ["sun_sensors"]}]
    scenario["flight_software"]["modes"] = [{"time_s": 0, "mode": "passive"}, {"time_s": 10, "mode": "active"}]
    scenario["dispersions"] = [
        {"parameter": "spacecraft.inertia_kg_m2[0][0]", "distribution": "normal", "sigma": 3, "unit": "%"},
        {"parameter": ["spacecraft.inertia_kg_m2[0][1]", "spacecraft.inertia_kg_m2[1][0]"], "distribution": "truncated_normal",
         "sigma": 0.0005, "low": -0.0015, "high": 0.0015},
        {"parameter": "spacecraft.wheels[*].viscous_damping_n_m_s", "distribution": "uniform", "low": -50, "high": 50, "unit": "%"},
        {"parameter": "spacecraft.sensors.magnetometer.misalignment_deg", "distribution": "normal", "sigma": 1800, "unit": "arcsec"},
        {"parameter": "initial.rate_deg_s", "distribution": "normal", "sigma": 0.05, "per_element": False},
    ]
    requirement = {"applies_to": ["CanX-4&5"], "text": "fuzz", "signal": "determination_error", "comparison": "<=",
                   "limit": {"value": 10, "unit": "deg"}}
    requirements = [requirement | {"id": "R.rms", "metric": "rms", "scope": {"while": ["sunlit"], "from_s": 5, "to_s": 35}},
                    requirement | {"id": "R.pct", "metric": {"type": "percentile", "q": 95},
                                   "scope": {"after": {"event": "mode_active", "delay": {"value": 2, "unit": "s"}}}},
                    requirement | {"id": "R.frac", "metric": {"type": "fraction_within", "bound": {"value": 5, "unit": "deg"}},
                                   "comparison": ">=", "limit": {"value": 50, "unit": "%"}, "probability": 0.5, "confidence": 0.5},
                    requirement | {"id": "R.lock", "metric": {"type": "lock_duration", "bound": {"value": 20, "unit": "deg"}},
                                   "comparison": ">=", "limit": {"value": 1, "unit": "s"}},
                    requirement | {"id": "R.stab", "metric": {"type": "stability", "interval": {"value": 5, "unit": "s"}},
                                   "reduce": "max_abs", "signal": "omega_b", "limit": {"value": 1, "unit": "deg/s"}},
                    requirement | {"id": "R.settle", "signal": "pointing_error_thruster", "trigger": {"upon": "target_change"},
                                   "metric": {"type": "settling_time", "band": {"value": 5, "unit": "deg"},
                                              "window": {"value": 30, "unit": "s"}}, "limit": {"value": 50, "unit": "s"}},
                    requirement | {"id": "R.max", "metric": "max", "trigger": {"upon": "mode_active", "for": {"value": 20, "unit": "s"}},
                                   "component": None}]
    return {"scenario": scenario, "requirements": {"requirements": requirements}}


BASE = _base()


def _pick(draw, tree, path):
    """A random entry of the list at ``path`` (None if empty or absent)."""
    node = tree
    for part in path:
        node = node.get(part) if isinstance(node, dict) else None
    return draw(st.sampled_from(node)) if isinstance(node, list) and node else None


def _set(draw, entry, keys, values):
    if isinstance(entry, dict):
        entry[draw(st.sampled_from(keys))] = draw(st.sampled_from(values))


def disp_number(draw, t):
    _set(draw, _pick(draw, t["scenario"], ["dispersions"]), ["sigma", "low", "high", "mean"], NUMBERS)


def disp_distribution(draw, t):
    _set(draw, _pick(draw, t["scenario"], ["dispersions"]), ["distribution"], ["normal", "uniform", "truncated_normal", "lognormal", 3])


def disp_unit(draw, t):
    _set(draw, _pick(draw, t["scenario"], ["dispersions"]), ["unit"], UNITS)


def disp_path(draw, t):
    _set(draw, _pick(draw, t["scenario"], ["dispersions"]), ["parameter"], PATHS + [[]])


def disp_shared(draw, t):
    """A new shared draw over two paths (of any units and shapes)."""
    paths = [draw(st.sampled_from(PATHS[:12])), draw(st.sampled_from(PATHS[:12]))]
    t["scenario"]["dispersions"].append({"parameter": paths, "distribution": "uniform", "low": -1, "high": 1,
                                         "unit": draw(st.sampled_from(UNITS[:9]))})


def disp_per_element(draw, t):
    _set(draw, _pick(draw, t["scenario"], ["dispersions"]), ["per_element"], [True, False, "yes", 2, None])


def disp_delete_key(draw, t):
    entry = _pick(draw, t["scenario"], ["dispersions"])
    if entry:
        del entry[draw(st.sampled_from(sorted(entry)))]


def disp_repeat(draw, t):
    entry = _pick(draw, t["scenario"], ["dispersions"])
    if entry:
        t["scenario"]["dispersions"].append(copy.deepcopy(entry))


def _requirement(draw, t):
    return _pick(draw, t["requirements"], ["requirements"])


def req_metric_type(draw, t):
    req = _requirement(draw, t)
    req["metric"] = {"type": draw(st.sampled_from(METRIC_TYPES))} if draw(st.booleans()) else draw(st.sampled_from(METRIC_TYPES))


def req_metric_parameter(draw, t):
    req = _requirement(draw, t)
    if isinstance(req["metric"], dict):
        key = draw(st.sampled_from(["q", "bound", "band", "band_fraction", "window", "interval", "measure", "reduce"]))
        req["metric"][key] = draw(st.sampled_from(QUANTITIES + NUMBERS + ["peak_to_peak", "std", "max"]))


def req_scope(draw, t):
    scope = _requirement(draw, t).setdefault("scope", {})
    key = draw(st.sampled_from(["while", "after", "from_s", "to_s", "per_orbit"]))
    scope[key] = draw({"while": st.lists(st.sampled_from(CONDITIONS), max_size=3),
                       "after": st.fixed_dictionaries({"event": st.sampled_from(EVENTS), "delay": st.sampled_from(QUANTITIES)}),
                       "from_s": st.sampled_from(NUMBERS + [100, 30]), "to_s": st.sampled_from(NUMBERS + [2, 100]),
                       "per_orbit": st.sampled_from([True, "no", 1])}[key])


def req_trigger(draw, t):
    req = _requirement(draw, t)
    req["trigger"] = {"upon": draw(st.sampled_from(EVENTS))} | {
        k: draw(st.sampled_from(QUANTITIES)) for k in draw(st.lists(st.sampled_from(["after", "for"]), max_size=2, unique=True))}


def req_limit(draw, t):
    req = _requirement(draw, t)
    req["limit"] = draw(st.sampled_from(QUANTITIES + [{"from": "orbit_period", "minus": ["longest_eclipse"]},
                                                      {"from": "orbit_period", "minus": ["sunshine"]}, {"from": "now"}]))


def req_criterion(draw, t):
    _set(draw, _requirement(draw, t), ["probability", "confidence"], [0.0, 1.0, 0.99, 1.5, -0.1] + NUMBERS)


def req_signal(draw, t):
    _set(draw, _requirement(draw, t), ["signal", "component", "reduce", "comparison"],
         ["omega_b", "wheel_speed", "pointing_error_nose", "no_such_signal", "==", ">", 7, -1, 2, "max_abs"])


def req_repeat_selection(draw, t):
    """Select again, from a second entry, a requirement the first selects."""
    rid = _requirement(draw, t)["id"]
    t["scenario"]["requirements"].append({"file": "../requirements/lang.yaml", "ids": [rid]})


def fsw_cascade(draw, t):
    t["scenario"]["flight_software"]["estimator"]["cascade_order"] = draw(st.lists(st.sampled_from(SENSORS), max_size=4))


def fsw_noise_conditions(draw, t):
    condition = {"sensors_off": draw(st.lists(st.sampled_from(SENSORS), max_size=3))}
    if draw(st.booleans()):
        condition["measurement_sigma"] = {draw(st.sampled_from(["magnetometer_ut", "sun_sensors_deg", "gyro_deg_s", "x"])):
                                          draw(st.sampled_from(NUMBERS))}
    t["scenario"]["flight_software"]["estimator"]["noise_conditions"] = [condition]


def fsw_modes(draw, t):
    rows = t["scenario"]["flight_software"]["modes"]
    _set(draw, draw(st.sampled_from(rows)), ["time_s", "mode"], NUMBERS + ["detumble", "passive", "active", "safe", 30])


def _numbers_under(tree, prefix=()):
    if isinstance(tree, dict):
        return [p for k, v in tree.items() for p in _numbers_under(v, (*prefix, k))]
    if isinstance(tree, list):
        return [p for i, v in enumerate(tree) for p in _numbers_under(v, (*prefix, i))]
    return [prefix] if isinstance(tree, (int, float)) and not isinstance(tree, bool) else []


def _number_in(section):
    def kind(draw, t):
        node = t["scenario"]["flight_software"][section]
        found = _numbers_under(node)
        if found:
            *parent, last = draw(st.sampled_from(found))
            for part in parent:
                node = node[part]
            node[last] = draw(st.sampled_from(NUMBERS))
    kind.__name__ = f"fsw_{section}_number"
    return kind


def opt_campaign(draw, t):
    option = draw(st.sampled_from(["--monte-carlo", "--seed", "--member", "--workers"]))
    value = draw(st.sampled_from(["0", "-1", "1", "2", "100001", "x", "1e3", str(2**64), "2.5"]))
    if option == "--workers" and value in ("1", "2"):
        value = "0"  # a real local cluster is tests/test_distributed_campaign.py's
    t["options"][option] = value


def opt_scheduler(draw, t):
    t["options"]["--scheduler"] = draw(st.sampled_from(["tcp://127.0.0.1:1", "nonsense", "", "127.0.0.1:1"]))


def opt_gate(draw, t):
    text = draw(st.sampled_from(['{"runs": [', "[]", '{"runs": 3}', '{"format": "x", "runs": []}', '{"runs": [{"name": 1}]}',
                                 "", "\x00"]))
    t["files"]["baseline.json"] = text
    t["options"]["--baseline"] = "{where}/baseline.json"
    if text == "" and draw(st.booleans()):
        t["options"]["--update-baseline"] = None


def opt_tolerances(draw, t):
    t["files"]["tolerances.yaml"] = draw(st.sampled_from(["signals: 3", "margins: {AC.07: -1}", ": :", "[]", "x: 1"]))
    t["options"]["--tolerances"] = "{where}/tolerances.yaml"


KINDS = [disp_number, disp_distribution, disp_unit, disp_path, disp_shared, disp_per_element, disp_delete_key, disp_repeat,
         req_metric_type, req_metric_parameter, req_scope, req_trigger, req_limit, req_criterion, req_signal,
         req_repeat_selection, fsw_cascade, fsw_noise_conditions, fsw_modes, _number_in("estimator"),
         _number_in("target_law"), _number_in("controller"), opt_campaign, opt_scheduler, opt_gate, opt_tolerances]


def _non_finite(tree) -> bool:
    if isinstance(tree, float):
        return not math.isfinite(tree)
    children = tree.values() if isinstance(tree, dict) else tree if isinstance(tree, list) else ()
    return any(_non_finite(c) for c in children)


@st.composite
def mutated(draw):
    t = copy.deepcopy(BASE) | {"options": {"--monte-carlo": "2"}, "files": {}}
    kinds = draw(st.lists(st.sampled_from(KINDS), min_size=1, max_size=3))
    for kind in kinds:
        kind(draw, t)
    return t, [k.__name__ for k in kinds]


def check_contract(code, err, out: Path, out_existed: bool, non_finite: bool, kinds: list[str]):
    why = f"{err}\n(mutations: {', '.join(kinds)})"
    assert code in (0, 1, 2), why
    assert "Traceback" not in err, why
    if non_finite:
        assert code == 2, f"a non-finite number in a file was accepted (exit {code})\n{why}"
    if code == 2:
        lines = [line for line in err.splitlines() if line.strip() and not line.startswith(("usage:", "       adcs-verify"))]
        assert lines and all(FILE_LINE.match(line) or OPTION_LINE.match(line) for line in lines), why
        if out_existed:
            assert sorted(p.name for p in out.iterdir()) == ["results.json"], why
            assert (out / "results.json").read_text() == "previous results", why
        else:
            assert not out.exists(), f"exit 2 created --out\n{why}"


@settings(max_examples=250, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=mutated(), out_existed=st.booleans())
def test_mutations_of_the_newer_surfaces_keep_the_contract(case, out_existed, tmp_path_factory, monkeypatch):
    t, kinds = case
    monkeypatch.setattr(verify.distributed, "CONNECT_TIMEOUT_S", SCHEDULER_TIMEOUT_S)
    for plots in ("run_figures", "campaign_figures"):  # an accepted run's 19 plots (10 s) are not this test's subject
        monkeypatch.setattr(verify.report.figures, plots, lambda *args, **kwargs: {})
    where = tmp_path_factory.mktemp("s")
    (where / "scenarios").mkdir()
    (where / "requirements").mkdir()
    (where / "requirements" / "lang.yaml").write_text(yaml.safe_dump(t["requirements"], sort_keys=False))
    scenario = where / "scenarios" / "ato.yaml"
    scenario.write_text(yaml.safe_dump(t["scenario"], sort_keys=False))
    for name, text in t["files"].items():
        (where / name).write_text(text)
    out = where / "out"
    if out_existed:
        out.mkdir()
        (out / "results.json").write_text("previous results")
    options = [o.format(where=where) for option, value in t["options"].items() for o in [option, value] if o is not None]
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main([str(scenario), "--out", str(out), *options])
        except SystemExit as usage:
            code = usage.code
    non_finite = _non_finite(t["scenario"]) or _non_finite(t["requirements"])
    check_contract(code, err.getvalue(), out, out_existed, non_finite, kinds)
