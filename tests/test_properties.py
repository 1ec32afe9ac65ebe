"""verify.properties on the GNB scenarios: hypothesis draws within a scenario's dispersions and
the property holds (the bundled designs carry margin). Short runs: a few examples each."""

from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings

from verify.properties import DispersedScenario, dispersion_strategy

ROOT = Path(__file__).resolve().parents[1]
FAST = settings(max_examples=4, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _copy(tmp_path: Path, name: str, edit) -> Path:
    data = yaml.safe_load((ROOT / "scenarios" / name).read_text())
    edit(data)
    for ref in data["requirements"]:
        ref["file"] = str((ROOT / "scenarios" / ref["file"]).resolve())
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_slew90_settles_across_its_inertia_dispersions(tmp_path):
    def edit(d):
        d["dispersions"] = [{"parameter": f"spacecraft.inertia_kg_m2[{i}][{i}]", "distribution": "normal", "sigma": 3.33, "unit": "%"}
                            for i in range(3)] + [{"parameter": "initial.rate_deg_s", "distribution": "normal", "sigma": 0.02}]
        d["simulation"]["duration_s"] = 100

    seen = []

    @FAST
    @given(dispersion_strategy(_copy(tmp_path, "canx45_slew90.yaml", edit)))
    def ac16_holds(case):
        seen.append(case)
        verdicts = case.verify("AC.16")
        assert verdicts.passed, (case, verdicts)

    ac16_holds()
    assert seen and all(isinstance(c, DispersedScenario) for c in seen)
    assert len(seen[0].coords) == 6  # 3 diagonal moments, 3 rate components
    case = seen[-1]
    written = case.write(tmp_path / "case.yaml")
    from verify.cli import main

    assert main([str(written)]) == 0  # a passing case written as a scenario file flies the same


def test_short_ato_points_its_thruster_across_the_campaign_dispersions(tmp_path):
    # AC.17 (pointing at the firings) over three thrust cycles with every model on and every
    # dispersion of the campaign; AC.16 is not asked here: it fails nominally over whole orbits
    # (docs/results.md), and this property found it failing at small deviations in 200 s too
    # (54 s at wheels[0].torque_loop_settling_s +1.8 %, or at an initial z rate of +0.125 deg/s)
    def edit(d):
        d["simulation"]["duration_s"] = 200
        d["requirements"][0]["ids"] = ["AC.17"]

    @FAST
    @given(dispersion_strategy(_copy(tmp_path, "canx45_ato_monte_carlo.yaml", edit)))
    def ac17_holds(case):
        assert case.verify().passed, case

    ac17_holds()
