"""The BRITE requirement set on a real flight: one orbit of the disturbed-orbit scenario renamed
BRITE, with a telescope axis, a slew and a scheduled 15 min observation. Every requirement gets a
measured verdict (none error or untested), and AC.13's budget is the run's own orbit and eclipse."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from verify.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("brite")
    data = yaml.safe_load((ROOT / "scenarios" / "canx45_disturbed_orbit.yaml").read_text())
    data["spacecraft"]["name"] = "BRITE"
    data["body_axes"] = {"telescope": [0.0, 0.0, 1.0]}
    data["observations"] = [{"start_s": 1200.0, "duration_s": 900.0}]  # after the slew at 600 s, before the eclipse
    data["requirements"] = [{"file": str(ROOT / "requirements" / "brite.yaml")}]
    path = tmp / "brite_like.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp / "out"
    code = main([str(path), "--out", str(out)])
    import json

    return code, json.loads((out / "results.json").read_text())["runs"][0]["requirements"], np.load(out / "brite_like" / "signals.npz")


def test_every_brite_requirement_is_measured(results):
    code, reqs, _ = results
    assert [r["id"] for r in reqs] == ["AC.10", "AC.11", "AC.12", "AC.13", "DET-BRITE"]
    for r in reqs:
        assert r["verdict"] in ("pass", "fail") and r["value"] is not None and r["margin"] is not None, r
    assert code == (0 if all(r["verdict"] == "pass" for r in reqs) else 1)


def test_ac13_budget_is_the_orbit_less_the_longest_eclipse_and_the_observation(results):
    _, reqs, signals = results
    ac13 = next(r for r in reqs if r["id"] == "AC.13")
    mu = 398600.8e9
    r, v = np.linalg.norm(signals["r_i"][0], axis=-1), np.linalg.norm(signals["v_i"][0], axis=-1)
    period = 2 * np.pi * np.sqrt((1 / np.mean(2 / r - v * v / mu)) ** 3 / mu)
    sunlit = signals["sunlit_fraction"][0]
    t = signals["t_s"]
    eclipse = t[sunlit < 1 - 1e-9]
    # one eclipse in the orbit: its span is the longest (within a frame of the precise events)
    expected = (period - (eclipse[-1] - eclipse[0]) - 900.0) / 60.0
    assert ac13["unit"] == "min" and ac13["limit"] == pytest.approx(expected, abs=2 / 60)
    assert 40 < ac13["limit"] < 70  # CanX-2's orbit: about 96 - 35 - 15 min
