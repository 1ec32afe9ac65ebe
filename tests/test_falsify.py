"""Falsification (verify.falsify) on a planted violation: AC.16 fails only when the inertia about
the slew axis exceeds about +8 %; the search finds it within the budget, shrinks it to that one
parameter near its threshold, and the written counterexample reproduces it through main()."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from verify.campaign import fly_scenarios
from verify.cli import main
from verify.plan import prepare

ROOT = Path(__file__).resolve().parents[1]
IYY = "spacecraft.inertia_kg_m2[1][1]"
STEP = 0.25  # % of the calibration sweep


def _planted_scenario(tmp: Path, limit_s: float) -> Path:
    """canx45_slew90 made a single-axis problem: a 90 deg slew about the principal axis y (no
    products of inertia, the x and z wheels unbiased: no gyroscopic coupling, so the x and z
    inertias and the x wheel's friction change nothing), the 2 % settling time sampled every
    0.1 s, AC.16's limit set to ``limit_s``; dispersions on the diagonal (+-15 %) and the x
    wheel's friction (+-50 %)."""
    d = yaml.safe_load((ROOT / "scenarios" / "canx45_slew90.yaml").read_text())
    d["spacecraft"]["inertia_kg_m2"] = [[0.047, 0.0, 0.0], [0.0, 0.052, 0.0], [0.0, 0.0, 0.043]]
    d["spacecraft"]["wheels"][0]["bias_speed_rad_s"] = 0.0
    d["spacecraft"]["wheels"][2]["bias_speed_rad_s"] = 0.0
    d["targets"][0]["attitude"]["axis"] = [0, 1, 0]
    d["flight_software"]["control_period_s"] = 0.1
    d["simulation"]["duration_s"] = 80
    d["dispersions"] = [
        {"parameter": f"spacecraft.inertia_kg_m2[{i}][{i}]", "distribution": "uniform", "low": -15, "high": 15, "unit": "%"}
        for i in range(3)
    ] + [{"parameter": "spacecraft.wheels[0].viscous_damping_n_m_s", "distribution": "uniform", "low": -50, "high": 50, "unit": "%"}]
    req = yaml.safe_load((ROOT / "requirements" / "canx45.yaml").read_text())
    for r in req["requirements"]:
        if r["id"] == "AC.16":
            r["limit"]["value"] = float(limit_s)
    (tmp / "requirements").mkdir(exist_ok=True)
    (tmp / "scenarios").mkdir(exist_ok=True)
    (tmp / "requirements" / "canx45.yaml").write_text(yaml.safe_dump(req, sort_keys=False))
    path = tmp / "scenarios" / "planted.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


def _settling(plan, values: list[dict]) -> np.ndarray:
    result = fly_scenarios(plan, [plan.draws.with_values(v) for v in values], 0, len(values), plan.seed)
    return np.array([v.value for v in result.verdicts[0]])


@pytest.fixture(scope="module")
def planted(tmp_path_factory):
    """(scenario path, threshold bracket (lo %, hi %]): calibrated by flying a sweep of I_yy
    and the other parameters at their bounds, the limit set just above the slowest settling
    with I_yy <= +8 %."""
    tmp = tmp_path_factory.mktemp("planted")
    plan = prepare(_planted_scenario(tmp, 50.0))
    p = {q.name: q for q in plan.draws.params}
    fr = np.arange(-15, 15 + 1e-9, STEP)
    t_yy = _settling(plan, [{IYY: p[IYY].nominal * (1 + f / 100)} for f in fr])
    others = [{q.name: q.nominal * (1 + s * q.spec.high / 100)} | ({IYY: p[IYY].nominal * (1 + f / 100)} if f else {})
              for q in plan.draws.params if q.name != IYY for s in (-1, 1) for f in (0.0, 8.0)]
    t_others = _settling(plan, others)
    t_nominal = t_yy[np.isclose(fr, 0.0)][0]
    t_8 = t_yy[np.isclose(fr, 8.0)][0]
    # the x and z inertias and the x wheel's friction change nothing (the slew is about y alone)
    assert np.allclose(t_others, np.tile([t_nominal, t_8], len(t_others) // 2)), t_others
    ok_max = t_yy[fr <= 8.0 + 1e-9].max()
    limit = ok_max + 0.05  # half the 0.1 s sampling: fails iff the settling time is a sample later
    failing = fr[t_yy > limit]
    assert failing.size and failing.min() > 8.0 and np.all(t_yy[fr >= failing.min()] > limit), (fr, t_yy)
    path = _planted_scenario(tmp, limit)
    return path, (failing.min() - STEP, failing.min())


def test_planted_violation_found_shrunk_and_reproduced(planted, tmp_path, capsys):
    scenario, (lo, hi) = planted
    out = tmp_path / "deep" / "out"  # not beside scenarios/: the requirement path must be rewritten
    assert main(["falsify", str(scenario), "--requirement", "AC.16", "--budget", "200", "--out", str(out)]) == 1
    table = capsys.readouterr().out
    assert "parameters off nominal         1 of 4" in table and IYY in table
    report = json.loads((out / "falsify.json").read_text())
    assert report["simulations"] <= 200
    ce = report["counterexample"]
    assert [o["parameter"] for o in ce["off_nominal"]] == [IYY]
    d = ce["off_nominal"][0]["deviation"]
    assert 8.0 < d and lo < d <= hi + 0.1, (d, lo, hi)  # bisected to 0.2 % of the 30 % range
    assert ce["verdict"] == "fail" and ce["reproduced"]
    written = Path(ce["file"])
    text = written.read_text()
    assert text.startswith("# Counterexample to AC.16") and "adcs-verify falsify" in text and "margin" in text
    data = yaml.safe_load(text)
    ref = data["requirements"][0]["file"]
    assert ref != "../requirements/canx45.yaml" and (written.parent / ref).resolve() == (scenario.parent.parent / "requirements" / "canx45.yaml").resolve()
    # the file reproduces the failure, the nominal (a plain run of the dispersed scenario) passes
    assert main([str(written)]) == 1
    assert main([str(scenario)]) == 0
    print(f"planted: {report['simulations']} simulations, deviation {d:.4f} % in ({lo}, {hi}]", file=__import__("sys").stderr)


def test_no_violation_within_the_budget(planted, tmp_path, capsys):
    scenario, _ = planted
    data = yaml.safe_load(scenario.read_text())
    data["dispersions"] = [e for e in data["dispersions"] if "[1][1]" not in e["parameter"]]
    path = scenario.parent / "no_iyy.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    assert main(["falsify", str(path), "--requirement", "AC.16", "--budget", "30", "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "falsify.json").read_text())
    assert report["counterexample"] is None and report["simulations"] <= 30
    assert not list(tmp_path.glob("*counterexample*"))


def test_bad_input(planted, tmp_path, capsys):
    scenario, _ = planted
    assert main(["falsify", str(scenario), "--requirement", "AC.99", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{scenario}:" in err and ": requirements: --requirement AC.99: not among" in err and "AC.16" in err
    bundled = ROOT / "scenarios" / "canx45_slew90.yaml"
    assert main(["falsify", str(bundled), "--requirement", "AC.16", "--out", str(tmp_path)]) == 2
    assert ": dispersions: the scenario has no dispersions" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["falsify", str(scenario), "--requirement", "AC.16", "--budget", "0"])
    assert exc.value.code == 2 and "--budget=0" in capsys.readouterr().err


def test_hypothesis_shrinks_the_planted_violation_to_one_parameter(planted):
    from hypothesis import HealthCheck, given, settings

    from verify.properties import dispersion_strategy

    scenario, (lo, hi) = planted
    failures = []

    @settings(max_examples=25, deadline=None, database=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
    @given(dispersion_strategy(scenario))
    def ac16_holds(case):
        if not case.verify("AC.16").passed:
            failures.append(case)
            raise AssertionError(repr(case))

    with pytest.raises(AssertionError) as exc:
        ac16_holds()
    minimal = failures[-1]  # hypothesis replays the shrunk example last
    assert list(minimal.deviations) == [IYY] and minimal.deviations[IYY] > lo, minimal
    assert "DispersedScenario(planted.yaml: spacecraft.inertia_kg_m2[1][1]=" in str(exc.value)
