"""Global sensitivity analysis (verify.sensitivity) on a planted case: a 90 deg slew about the
principal axis y, where AC.16's settling time depends on I_yy alone (no products of inertia, the
x and z wheels unbiased: no gyroscopic coupling, so I_xx, I_zz and the x wheel's friction move
nothing; the truth estimator: no noise reaches the control). Sobol ranks I_yy first with ST
near 1 and the others at 0, Morris agrees, the budget bounds the flights, the seed fixes the
indices, and bad input is exit 2 with nothing written."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import verify.campaign
from verify.cli import main
from verify.sensitivity import MIN_BASE, base_sample, explained_by_dispersions, flights

ROOT = Path(__file__).resolve().parents[1]
IYY = "spacecraft.inertia_kg_m2[1][1]"


def _scenario(tmp: Path, dispersions: list[dict] | None, name: str = "planted.yaml") -> Path:
    """canx45_slew90 made a single-axis problem (module docstring), flown at 10 Hz for 60 s."""
    d = yaml.safe_load((ROOT / "scenarios" / "canx45_slew90.yaml").read_text())
    d["spacecraft"]["inertia_kg_m2"] = [[0.047, 0.0, 0.0], [0.0, 0.052, 0.0], [0.0, 0.0, 0.043]]
    d["spacecraft"]["wheels"][0]["bias_speed_rad_s"] = 0.0
    d["spacecraft"]["wheels"][2]["bias_speed_rad_s"] = 0.0
    d["targets"][0]["attitude"]["axis"] = [0, 1, 0]
    d["flight_software"]["control_period_s"] = 0.1
    d["simulation"]["duration_s"] = 60
    d["requirements"][0]["file"] = str(ROOT / "requirements" / "canx45.yaml")
    if dispersions is not None:
        d["dispersions"] = dispersions
    path = tmp / name
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


PLANTED = [{"parameter": f"spacecraft.inertia_kg_m2[{i}][{i}]", "distribution": "uniform", "low": -15, "high": 15, "unit": "%"}
           for i in range(3)] + [
    {"parameter": "spacecraft.wheels[0].viscous_damping_n_m_s", "distribution": "uniform", "low": -50, "high": 50, "unit": "%"}]


@pytest.fixture(scope="module")
def planted(tmp_path_factory):
    return _scenario(tmp_path_factory.mktemp("sensitivity"), PLANTED)


@pytest.fixture
def counted(monkeypatch):
    """The members every fly_scenarios call flies, counted."""
    flown = []
    real = verify.campaign.fly_scenarios

    def counting(plan, members, lo, hi, seed, **kw):
        flown.append(hi - lo)
        return real(plan, members, lo, hi, seed, **kw)

    monkeypatch.setattr(verify.campaign, "fly_scenarios", counting)
    return flown


def _run(scenario: Path, out: Path, *extra: str) -> dict:
    assert main(["sensitivity", str(scenario), "--requirement", "AC.16", "--out", str(out), *extra]) == 0
    return json.loads((out / "sensitivity.json").read_text())


@pytest.fixture(scope="module")
def sobol(planted, tmp_path_factory):
    out = tmp_path_factory.mktemp("sobol")
    return out, _run(planted, out, "--budget", "400")


def test_sobol_ranks_the_one_parameter_that_matters_first(sobol, capsys):
    out, doc = sobol
    assert set(doc) == {"requirement", "method", "samples", "base_samples", "seed", "parameters", "explained_by_dispersions"}
    assert (doc["requirement"], doc["method"], doc["seed"], doc["base_samples"]) == ("AC.16", "sobol", 1, 32)
    first, *others = doc["parameters"]
    assert first["parameter"] == IYY and first["ST"] >= 0.8, first
    assert all(p["ST"] <= 0.1 for p in others), others
    assert all(p["mu_star"] is None and p["sigma"] is None and p["ST_conf"] is not None for p in doc["parameters"])
    assert doc["explained_by_dispersions"] == pytest.approx(1.0)  # the truth estimator: no noise reaches the slew
    assert (out / "sensitivity_AC.16.png").read_bytes().startswith(b"\x89PNG")
    print(f"planted sobol: {first['parameter']} ST {first['ST']:.3f} +- {first['ST_conf']:.3f} S1 {first['S1']:.3f}; "
          f"others ST {[round(p['ST'], 4) for p in others]}", file=__import__("sys").stderr)


def test_morris_agrees_on_the_ranking(planted, sobol, tmp_path, counted):
    _, s = sobol
    m = _run(planted, tmp_path, "--method", "morris", "--budget", "200")
    assert m["method"] == "morris" and m["samples"] == sum(counted) == 200 and m["base_samples"] == 20
    assert all(p["ST"] is None and p["S1"] is None for p in m["parameters"])
    first, *others = m["parameters"]
    assert first["parameter"] == s["parameters"][0]["parameter"] == IYY and first["mu_star"] > 1.0  # s of settling time
    assert all(p["mu_star"] <= 0.1 * first["mu_star"] for p in others)
    assert {p["parameter"] for p in others} == {p["parameter"] for p in s["parameters"][1:]}


def test_the_budget_bounds_the_flights(planted, tmp_path, counted, capsys):
    doc = _run(planted, tmp_path, "--budget", "191")  # 2 x 8 x 6 = 96 fit; 2 x 16 x 6 = 192 do not
    assert doc["base_samples"] == 8 and doc["samples"] == sum(counted) == 96
    assert "base sample N = 8" in capsys.readouterr().out
    for method in ("sobol", "morris"):
        for dim in range(1, 16):
            for budget in range(1, 3000, 7):
                n = base_sample(method, dim, budget)
                if n is None:
                    assert budget < flights(method, dim, MIN_BASE[method])
                    continue
                assert n >= MIN_BASE[method] and flights(method, dim, n) <= budget
                bigger = 2 * n if method == "sobol" else n + 1
                assert flights(method, dim, bigger) > budget
                assert method == "morris" or n & (n - 1) == 0


def test_the_same_seed_gives_the_same_indices(planted, tmp_path):
    a = _run(planted, tmp_path / "a", "--budget", "96", "--seed", "7")
    b = _run(planted, tmp_path / "b", "--budget", "96", "--seed", "7")
    c = _run(planted, tmp_path / "c", "--budget", "96", "--seed", "8")
    assert a == b and a["seed"] == 7
    assert c["parameters"][0]["S1"] != a["parameters"][0]["S1"]  # another design and bootstrap


def test_the_noise_share_estimator():
    rng = np.random.default_rng(0)
    g = rng.uniform(-1, 1, 4000)  # the parameters' part, variance 1/3
    noise = 0.5  # noise variance 1/4: explained 1/3 / (1/3 + 1/4) = 4/7
    fixed, own = g + rng.normal(0, noise, g.size), g + rng.normal(0, noise, g.size)
    assert explained_by_dispersions(fixed, own) == pytest.approx(4 / 7, abs=0.03)
    assert explained_by_dispersions(g, g) == 1.0 and explained_by_dispersions(g * 0, g * 0) is None


def _dispersions_line(path: Path) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if line.startswith("dispersions:"))


@pytest.mark.parametrize("case", ["zero width", "absent", "budget", "morris budget", "requirement"])
def test_bad_input_is_exit_2_at_the_line_and_writes_nothing(planted, tmp_path, capsys, case):
    scenario, extra = planted, ["--budget", "400"]
    if case == "zero width":
        scenario = _scenario(tmp_path, [e | {"low": 0, "high": 0} for e in PLANTED], "zero.yaml")
        expected = f"{scenario}:{_dispersions_line(scenario)}:1: dispersions: every dispersion has zero width"
    elif case == "absent":
        scenario = _scenario(tmp_path, None, "none.yaml")
        expected = f"{scenario}:1:1: dispersions: the scenario has no dispersions"
    elif case == "budget":
        extra, expected = ["--budget", "95"], "--budget=95: too small for sobol over 4 dispersed parameters: at least 96 flights"
    elif case == "morris budget":
        extra = ["--budget", "39", "--method", "morris"]
        expected = "--budget=39: too small for morris over 4 dispersed parameters: at least 40 flights"
    else:
        extra, expected = ["--budget", "400"], "--requirement AC.99: not among the requirements"
    out = tmp_path / "out"
    rid = "AC.99" if case == "requirement" else "AC.16"
    assert main(["sensitivity", str(scenario), "--requirement", rid, "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("adcs-verify: error: ") and expected in err and err.count("\n") == 1, err
    assert "Traceback" not in err and not out.exists()


def test_an_invalid_design_point_is_exit_2_at_its_dispersion(tmp_path, capsys):
    bad = [PLANTED[1] | {"low": -20, "high": 90}]  # I_yy > I_xx + I_zz above +73 % (the probe, +55 %, is valid)
    scenario = _scenario(tmp_path, bad, "bad.yaml")
    out = tmp_path / "out"
    assert main(["sensitivity", str(scenario), "--requirement", "AC.16", "--budget", "96", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    line = _dispersions_line(scenario) + 1
    assert f"{scenario}:{line}:" in err and "a design point's values give an invalid scenario" in err and not out.exists(), err


def test_a_campaign_gives_each_dispersed_numbers_rank_correlation(planted, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([str(planted), "--monte-carlo", "40", "--out", str(out), "--report", str(tmp_path / "r.html")]) == 0
    mc = json.loads((out / "results.json").read_text())["runs"][0]["requirements"][0]["monte_carlo"]
    names = [c["parameter"] for c in mc["spearman"]]
    assert sorted(names) == sorted(e["parameter"] for e in PLANTED)
    first = mc["spearman"][0]
    assert first["parameter"] == IYY and first["rho"] > 0.9 and first["p_value"] < 1e-6, mc["spearman"]
    assert all(c["p_value"] > 1e-3 for c in mc["spearman"][1:]), mc["spearman"]  # chance correlations only
    assert f"AC.16 rank correlation (Spearman): {IYY} +{first['rho']:.2f}" in capsys.readouterr().out
    assert "rank correlation with the value (Spearman rho, p-value)" in (tmp_path / "r.html").read_text()
