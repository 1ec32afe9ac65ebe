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

    signals = out / "brite_like" / "signals.npz"
    return code, json.loads((out / "results.json").read_text())["runs"][0]["requirements"], np.load(signals), signals


def test_every_brite_requirement_is_measured_and_judged_by_its_comparison(results):
    """Each verdict is pass exactly when value <comparison> limit, its margin the signed distance
    (limit - value for <=, value - limit for >=); exit 0 exactly when all pass."""
    code, reqs, _, _ = results
    assert [r["id"] for r in reqs] == ["AC.10", "AC.11", "AC.12", "AC.13", "DET-BRITE", "DET-BRITE.X", "DET-BRITE.Y",
                                       "DET-BRITE.Z", "DET-BRITE.ECLIPSE"]
    for r in reqs:
        meets = r["value"] <= r["limit"] if r["comparison"] == "<=" else r["value"] >= r["limit"]
        assert r["verdict"] == ("pass" if meets else "fail"), r
        margin = r["limit"] - r["value"] if r["comparison"] == "<=" else r["value"] - r["limit"]
        assert r["margin"] == pytest.approx(margin, rel=1e-9, abs=1e-12), r
    assert code == (0 if all(r["verdict"] == "pass" for r in reqs) else 1)


def test_brite_values_are_the_hand_computed_ones(results):
    """DET-BRITE: RMS of determination_error over the observation [1200, 2100) s (the run has no
    passive mode), arcsec, and per axis; DET-BRITE.ECLIPSE over the eclipse samples; AC.10: RMS of
    the telescope pointing error over the observation, deg; AC.11: the largest peak-to-peak of
    the telescope pointing error over 61 samples (60 s) of the observation; AC.13: the settling
    time into the 0.5 deg band after the slew at 600 s, its window ending at the observation's
    end, min (tests/test_mission_scenarios.py's hand evaluation)."""
    from test_mission_scenarios import rms, settling_by_hand

    _, reqs, npz, _ = results
    r = {req["id"]: req for req in reqs}
    t = npz["t_s"]
    observing = (t >= 1200.0) & (t < 2100.0)
    arcsec = np.deg2rad(1 / 3600)
    assert r["DET-BRITE"]["value"] == pytest.approx(rms(npz["determination_error"][0][observing]) / arcsec, rel=1e-6)
    for k, axis in enumerate("XYZ"):
        by_hand = rms(npz["determination_error_b"][0][observing, k]) / arcsec
        assert r[f"DET-BRITE.{axis}"]["value"] == pytest.approx(by_hand, rel=1e-6)
    eclipse = npz["sunlit_fraction"][0] < 1.0 - 1e-9
    assert r["DET-BRITE.ECLIPSE"]["value"] == pytest.approx(rms(npz["determination_error"][0][eclipse]) / arcsec, rel=1e-6)
    held = npz["pointing_error_telescope"][0][observing]
    ptp = max(np.ptp(held[i:i + 61]) for i in range(held.size - 60))
    assert r["AC.11"]["value"] == pytest.approx(np.rad2deg(ptp) * 60, rel=1e-9)
    assert r["AC.10"]["value"] == pytest.approx(np.rad2deg(rms(npz["pointing_error_telescope"][0][observing])), rel=1e-6)
    from adcs.core.signals import Signals

    signals = Signals.load(results[3])
    worst = settling_by_hand(signals, "pointing_error_telescope", lambda e: np.deg2rad(0.5), np.inf, 60.0 * r["AC.13"]["limit"],
                             until="observation_end")
    assert worst is not None and worst[1] and r["AC.13"]["value"] * 60.0 == pytest.approx(worst[0], abs=1e-9)


def test_ac13_budget_is_the_orbit_less_the_longest_eclipse_and_the_observation(results):
    _, reqs, signals, _ = results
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
