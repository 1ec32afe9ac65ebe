"""Monte Carlo campaigns (verify.campaign): dispersions applied and recorded, members that fly
the same in any batch and alone, campaign statistics, fail-closed crashes, resumable chunks."""

import json

import numpy as np
import pytest
import yaml

import verify.campaign as campaign
from adcs.core.units import DEG
from adcs.fly.build import build
from adcs.fly.run import record_to_signals
from adcs.fly.simulation import fly
from verify.cli import main
from verify.plan import prepare
from verify.statistics import clopper_pearson, lower_bound, members_needed


def _mc(root, tmp_path, duration_s=200.0, dispersions=None, ids=("AC.07", "AC.17"), name="canx45_ato_monte_carlo.yaml"):
    data = yaml.safe_load((root / "scenarios" / name).read_text())
    data["simulation"]["duration_s"] = duration_s
    if dispersions is not None:
        data["dispersions"] = dispersions
    data["requirements"] = [{"file": str(root / "requirements" / "canx45.yaml"), "ids": list(ids)}]
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _signals(plan, members, first):
    built = build(plan.scenario, plan.path.parent, batch_size=len(members), first_member=first, seed=plan.seed,
                  members=[plan.draws.scenario(k) for k in members])
    return built, record_to_signals(built, fly(built.inputs), {})


def test_member_k_of_a_campaign_equals_its_single_run_bit_for_bit(root, tmp_path):
    plan = prepare(_mc(root, tmp_path), None, 4)
    _, batch = _signals(plan, range(4), 0)
    _, alone = _signals(plan, [2], 2)
    for name, channel in batch.channels.items():
        k = 2 if channel.values.shape[0] == 4 else 0
        assert np.array_equal(channel.values[k], alone.channels[name].values[0], equal_nan=True), name
    assert not np.array_equal(batch["q_bi"][1], batch["q_bi"][2])  # the members do differ


def test_the_cli_member_option_reproduces_the_campaign_member(root, tmp_path):
    path = _mc(root, tmp_path)
    main([str(path), "--monte-carlo", "3", "--out", str(tmp_path / "mc")])
    main([str(path), "--member", "1", "--out", str(tmp_path / "one")])
    mc = json.loads((tmp_path / "mc" / "results.json").read_text())["runs"][0]
    one = json.loads((tmp_path / "one" / "results.json").read_text())["runs"][0]
    assert one["member"] == 1 and one["member_parameters"][0] == mc["member_parameters"][1]
    for r_mc, r_one in zip(mc["requirements"], one["requirements"]):
        assert r_one["value"] == r_mc["members"][1]["value"], r_mc["id"]
        assert r_one["members"][0]["member"] == 1


def test_dispersed_values_are_recorded_and_are_what_the_simulator_flies(root, tmp_path):
    plan = prepare(_mc(root, tmp_path), None, 3)
    built, _ = _signals(plan, range(3), 0)
    inertia = built.inputs.plant.inertia_b
    for k in range(3):
        values = plan.draws.values(k)
        assert inertia[k, 2, 2] == values["spacecraft.inertia_kg_m2[2][2]"]
        assert inertia[k, 0, 1] == inertia[k, 1, 0] == values["spacecraft.inertia_kg_m2[0][1]"]
        np.testing.assert_array_equal(built.inputs.x0[k, :3], np.array(values["initial.rate_deg_s"]) * DEG)
    assert len({inertia[k, 2, 2] for k in range(3)}) == 3
    # the flight software is designed on the nominal inertia: every member flies the same gains
    assert np.array_equal(built.inputs.controller.k_e[0], built.inputs.controller.k_e[2])


def test_zero_width_dispersions_give_identical_members(root, tmp_path):
    zero = [{"parameter": "spacecraft.inertia_kg_m2[2][2]", "distribution": "normal", "sigma": 0.0, "unit": "%"},
            {"parameter": "initial.rate_deg_s", "distribution": "uniform", "low": 0.0, "high": 0.0}]
    path = _mc(root, tmp_path, 60.0, zero, name="canx45_slew90.yaml", ids=("AC.16",))
    plan = prepare(path, None, 3)
    _, signals = _signals(plan, range(3), 0)
    nominal = plan.scenario
    for k in range(3):
        assert plan.draws.values(k)["spacecraft.inertia_kg_m2[2][2]"] == nominal.spacecraft.inertia_kg_m2[2][2]
    # this scenario flies without sensor noise: identical parameters, identical members
    for name, channel in signals.channels.items():
        assert all(np.array_equal(channel.values[0], channel.values[k], equal_nan=True) for k in range(channel.values.shape[0])), name


@pytest.mark.parametrize("k, n, lo, hi", [
    # exact 95 % intervals as published: 81/263 and 15/148 in Newcombe, Stat. Med. 17 (1998) 857, table II
    # ("exact" method); 5/10 as R's binom.test(5, 10); 0/10 and 10/10 in closed form, 1 - 0.025^(1/10)
    (0, 10, 0.0, 0.3085),
    (5, 10, 0.1871, 0.8129),
    (10, 10, 0.6915, 1.0),
    (81, 263, 0.2527, 0.3676),
    (15, 148, 0.0578, 0.1617),
])
def test_clopper_pearson_against_published_values(k, n, lo, hi):
    got = clopper_pearson(k, n)
    assert got == pytest.approx((lo, hi), abs=5e-5)


def test_the_statistical_criterion_needs_enough_passing_members():
    assert members_needed(0.99, 0.95) == 299
    assert lower_bound(299, 299, 0.95) >= 0.99 > lower_bound(298, 298, 0.95)
    assert lower_bound(0, 5, 0.95) == 0.0


def test_a_statistical_requirement_is_judged_on_the_campaign(root, tmp_path):
    """AC.17 at probability 0.5, confidence 0.9, over 4 members, with limits every member meets
    (180 deg) and none meets (1e-9 deg). By hand, the one-sided Clopper-Pearson bound of k = n
    passes solves p^n = 1 - c: 0.1^(1/4) = 0.5623 >= 0.5, a pass; of k = 0 it is 0, a fail."""
    reqs = yaml.safe_load((root / "requirements" / "canx45.yaml").read_text())
    ac17 = next(r for r in reqs["requirements"] if r["id"] == "AC.17")
    every = ac17 | {"id": "AC.17-P", "probability": 0.5, "confidence": 0.9, "limit": {"value": 180, "unit": "deg"}}
    none = every | {"id": "AC.17-Q", "limit": {"value": 1e-9, "unit": "deg"}}
    (tmp_path / "reqs.yaml").write_text(yaml.safe_dump({"requirements": [every, none]}))
    path = _mc(root, tmp_path, 200.0)
    data = yaml.safe_load(path.read_text())
    data["requirements"] = [{"file": str(tmp_path / "reqs.yaml")}]
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    code = main([str(path), "--monte-carlo", "4", "--out", str(out)])
    passing, failing = json.loads((out / "results.json").read_text())["runs"][0]["requirements"]
    assert passing["monte_carlo"]["passed"] == 4 and failing["monte_carlo"]["passed"] == 0
    assert passing["value"] == pytest.approx(0.1 ** 0.25, rel=1e-9) and passing["limit"] == 0.5
    assert passing["monte_carlo"]["criterion"]["lower_bound"] == pytest.approx(0.1 ** 0.25, rel=1e-9)
    assert passing["verdict"] == "pass" and failing["verdict"] == "fail" and failing["value"] == 0.0
    assert code == 1  # one requirement fails
    assert "with probability >= 0.5 at 90 % confidence" in passing["statement"]


def test_the_one_sided_bound_is_the_root_of_the_binomial_tail():
    """lower_bound(k, n, c) = p with P(X >= k | n, p) = 1 - c (Clopper-Pearson one-sided), here
    solved by bisection on the binomial sum: k = 3 of 4 at 90 % gives 0.3205 (< 0.5, a fail)."""
    from math import comb

    def tail(p, k, n):
        return sum(comb(n, j) * p**j * (1 - p) ** (n - j) for j in range(k, n + 1))

    for k, n, c in ((3, 4, 0.9), (7, 10, 0.95), (299, 299, 0.95), (1, 20, 0.9)):
        lo, hi = 0.0, 1.0
        for _ in range(100):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if tail(mid, k, n) < 1 - c else (lo, mid)
        assert lower_bound(k, n, c) == pytest.approx(lo, abs=1e-9), (k, n, c)
    assert lower_bound(3, 4, 0.9) == pytest.approx(0.32046, abs=1e-5)


def test_a_crashing_member_is_an_error_with_its_seed_and_the_rest_complete(root, tmp_path, monkeypatch, capsys):
    real = campaign.run_scenario
    from adcs.core.noise import member_keys

    bad_key = member_keys(1, [2])[0]

    def flaky(scenario, path, *, built):
        if bad_key in built.inputs.member_keys:
            raise FloatingPointError("planted crash")
        return real(scenario, path, built=built)

    monkeypatch.setattr(campaign, "run_scenario", flaky)
    out = tmp_path / "out"
    code = main([str(_mc(root, tmp_path, 100.0)), "--monte-carlo", "4", "--out", str(out)])
    assert code == 1
    run = json.loads((out / "results.json").read_text())["runs"][0]
    for r in run["requirements"]:
        verdicts = [m["verdict"] for m in r["members"]]
        assert verdicts[2] == "error" and "error" not in verdicts[:2] + verdicts[3:]
        assert "planted crash" in r["members"][2]["note"] and "--member 2" in r["members"][2]["note"]
        assert r["monte_carlo"]["errors"][0]["member"] == 2
        assert r["verdict"] != "pass"


def test_an_interrupted_campaign_resumes_from_its_saved_chunks(root, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(campaign, "MAX_CHUNK", 2)
    path, out = _mc(root, tmp_path, 100.0), tmp_path / "out"
    flown = []
    real = campaign.fly_scenarios

    def interrupted(plan, members, lo, hi, seed, **kw):
        flown.append(lo)
        if lo == 4 and len(flown) < 4:
            raise KeyboardInterrupt  # the campaign is killed while it flies its third chunk
        return real(plan, members, lo, hi, seed, **kw)

    monkeypatch.setattr(campaign, "fly_scenarios", interrupted)
    with pytest.raises(KeyboardInterrupt):
        main([str(path), "--monte-carlo", "6", "--out", str(out)])
    assert sorted(p.name for p in (out / "scenario" / "campaign").glob("chunk-*.json")) == [
        "chunk-000000-000002.json", "chunk-000002-000004.json"]
    code = main([str(path), "--monte-carlo", "6", "--out", str(out)])
    assert "resuming: 4 of 6 members already flown" in capsys.readouterr().err
    assert flown[3] == 4 and len(flown) == 5  # only the missing chunk flies again (then the plots' member alone)
    resumed = json.loads((out / "results.json").read_text())["runs"][0]["requirements"]
    monkeypatch.setattr(campaign, "fly_scenarios", real)
    main([str(path), "--monte-carlo", "6", "--out", str(tmp_path / "fresh")])
    fresh = json.loads((tmp_path / "fresh" / "results.json").read_text())["runs"][0]["requirements"]
    assert [r["members"] for r in resumed] == [r["members"] for r in fresh]
    assert code in (0, 1)


@pytest.mark.parametrize("dispersion, message", [
    ({"parameter": "spacecraft.inertia_kg_m2[3][0]", "distribution": "normal", "sigma": 1}, "names no parameter"),
    ({"parameter": "spacecraft.name", "distribution": "normal", "sigma": 1}, "only numbers"),
    ({"parameter": "simulation.duration_s", "distribution": "uniform", "low": 0, "high": 10}, "cannot be dispersed"),
    ({"parameter": "spacecraft.mass_kg", "distribution": "normal", "sigma": 0.1}, "changes nothing the simulator flies"),
    ({"parameter": "initial.rate_deg_s", "distribution": "normal", "sigma": 1, "unit": "s"}, "does not measure"),
    ({"parameter": "spacecraft.inertia_kg_m2[0][0]", "distribution": "uniform", "low": 1, "high": 0}, "is below low"),
    ({"parameter": "spacecraft.inertia_kg_m2[0][0]", "distribution": "uniform", "low": -150, "high": -120, "unit": "%"},
     "member 0's draws (seed 1) give an invalid scenario at spacecraft.inertia_kg_m2[0][0] = -0."),
    ({"parameter": ["spacecraft.wheels[0].viscous_damping_n_m_s", "initial.rate_deg_s[0]"], "distribution": "normal", "sigma": 1},
     "written in different units"),
    ({"parameter": ["spacecraft.inertia_kg_m2", "spacecraft.inertia_kg_m2[1]"], "distribution": "normal", "sigma": 1, "unit": "%"},
     "overlaps"),
])
def test_bad_dispersions_are_exit_2_at_their_line_before_anything_flies(root, tmp_path, capsys, dispersion, message):
    path = _mc(root, tmp_path, 60.0, [dispersion], name="canx45_slew90.yaml", ids=("AC.16",))
    out = tmp_path / "out"
    assert main([str(path), "--monte-carlo", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and f"{path}:" in err and "dispersions[0]" in err, err
    assert not out.exists()


def test_a_campaign_report_has_its_statistics_histograms_and_worst_members(root, tmp_path):
    out, report = tmp_path / "out", tmp_path / "report.html"
    main([str(_mc(root, tmp_path, 100.0)), "--monte-carlo", "12", "--out", str(out), "--report", str(report)])
    html = report.read_text()
    assert html.count("Clopper-Pearson 95 % interval") == 2 and "mc_AC.07.png" in html and "mc_AC.17.png" in html
    assert "The 10 worst of 12 members" in html and "Dispersed parameters of the worst members" in html
    assert (out / "scenario" / "mc_AC.07.png").stat().st_size > 10_000
