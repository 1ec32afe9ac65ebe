"""The mission scenarios, shortened to a few hundred seconds, fly with every model on, and each
verdict is the one the run's own signals give when its requirement's sentence is evaluated here
by hand (not by verify.metrics):

- RMS of a signal over the run (AC.07), while observing (AC.10), while observing or passive
  (DET-BRITE, total and per axis) or in eclipse (DET-BRITE.ECLIPSE);
- the RMS of the thruster pointing error at the first sample at or after each firing (AC.17);
- a settling time (AC.16.G, AC.13): after each target change, the first sample from which the error
  stays within the band up to the end of its window (the next command change of the signal or,
  for AC.13, the next observation_end, the window length, or the run's end); a window that closes unsettled before the limit is left out,
  one that closes unsettled after it is a failing lower bound;
- a per-orbit requirement in a run shorter than an orbit (AC.12) is untested, with its reason.
The verdict is then pass exactly when the value meets the limit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from adcs.core.signals import Signals
from verify.cli import main

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ["canx45_pco.yaml", "canx45_reconfig.yaml", "canx45_ato.yaml", "canx45_ato_canx2.yaml", "canx45_mission.yaml",
            "brite_passive.yaml", "brite_observe.yaml"]
UNIT = {"deg": np.pi / 180, "arcsec": np.pi / 180 / 3600, "arcmin": np.pi / 180 / 60, "s": 1.0, "min": 60.0}
COMMAND_CHANGES = ("target_change", "target_adjustment")


def rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def settling_by_hand(signals: Signals, signal: str, band_of, window_s: float, limit_s: float, until: str | None = None):
    """(worst settling time s, settled) over the judged target changes, None if none is judged;
    ``until``: an event kind that also closes each window (AC.13's observation_end)."""
    t, x = signals.t_s, np.abs(signals[signal][0])
    changes = sorted(e.time_s for e in signals.events if (e.kind in COMMAND_CHANGES and signal in e.steps) or e.kind == until)
    worst = None
    for event in (e for e in signals.events if e.kind == "target_change"):
        later = [c for c in changes if c > event.time_s]
        end = min([window_s + event.time_s, t[-1]] + [c - 1e-9 for c in later[:1]])
        inside = (t >= event.time_s) & (t <= end)
        tw, xw = t[inside], x[inside]
        out = np.nonzero(xw > band_of(event))[0]
        if out.size == 0 or out[-1] < xw.size - 1:
            value, settled = (0.0 if out.size == 0 else tw[out[-1] + 1] - event.time_s), True
        elif tw[-1] - event.time_s < limit_s:
            continue  # cut short before it settled or the limit elapsed: left out
        else:
            value, settled = tw[-1] - event.time_s, False
        if worst is None or value > worst[0]:
            worst = (value, settled)
    return worst


def expected_value(req: dict, data: dict, signals: Signals):
    """The requirement's value in its unit, by hand (module docstring); None when untested."""
    t, unit = signals.t_s, UNIT[req["unit"]]
    if req["id"] == "AC.07":
        return rms(signals["determination_error"][0]) / unit
    if req["id"].startswith("DET-BRITE"):
        window = acquisition(t, data) if req["id"] != "DET-BRITE.ECLIPSE" else signals["sunlit_fraction"][0] < 1.0 - 1e-9
        axis = {"DET-BRITE.X": 0, "DET-BRITE.Y": 1, "DET-BRITE.Z": 2}.get(req["id"])
        error = signals["determination_error"][0] if axis is None else signals["determination_error_b"][0][:, axis]
        return rms(error[window]) / unit if window.any() else None
    if req["id"] == "AC.17":
        firings = [e.time_s for e in signals.events if e.kind == "thruster_firing"]
        at = [np.searchsorted(t, f - 1e-9) for f in firings]
        return rms(signals["pointing_error_thruster"][0][at]) / unit if at else None
    if req["id"] == "AC.10":
        observing = observing_mask(t, data)
        return rms(signals["pointing_error_telescope"][0][observing]) / unit if observing.any() else None
    raise KeyError(req["id"])


def observing_mask(t, data: dict) -> np.ndarray:
    """The scheduled observations' samples, [start, start + duration)."""
    observing = np.zeros(t.size, bool)
    for obs in data.get("observations", []):
        observing |= (t >= obs["start_s"]) & (t < obs["start_s"] + obs["duration_s"])
    return observing


def acquisition(t, data: dict) -> np.ndarray:
    """DET-BRITE's window: observing, or in the passive mode (the scenario's mode schedule, each
    entry in force until the next)."""
    passive = np.zeros(t.size, bool)
    modes = data["flight_software"].get("modes", [])
    for k, entry in enumerate(modes):
        end = modes[k + 1]["time_s"] if k + 1 < len(modes) else np.inf
        passive |= (entry["mode"] == "passive") & (t >= entry["time_s"]) & (t < end)
    return observing_mask(t, data) | passive


@pytest.fixture(scope="module", params=MISSIONS)
def mission(request, tmp_path_factory):
    name = request.param
    tmp = tmp_path_factory.mktemp(name.removesuffix(".yaml"))
    data = yaml.safe_load((ROOT / "scenarios" / name).read_text())
    if name.startswith("canx45"):
        data["simulation"]["duration_s"] = 400.0
    else:  # BRITE: past its first observation (or 2400 s without one)
        first = min(((o["start_s"] + o["duration_s"]) for o in data.get("observations", [])), default=2340.0)
        data["simulation"]["duration_s"] = first + 60.0
    for ref in data["requirements"]:
        ref["file"] = str(ROOT / "requirements" / Path(ref["file"]).name)
    path = tmp / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    code = main([str(path), "--out", str(tmp / "out")])
    results = json.loads((tmp / "out" / "results.json").read_text())["runs"][0]["requirements"]
    signals = Signals.load(tmp / "out" / path.stem / "signals.npz")
    return name, data, code, {r["id"]: r for r in results}, signals


def test_the_exit_code_is_the_conjunction_of_the_verdicts(mission):
    """Exit 0 exactly when every requirement passes, else 1; none is an error."""
    _, _, code, reqs, _ = mission
    assert reqs and all(r["verdict"] != "error" for r in reqs.values()), reqs
    assert code == (0 if all(r["verdict"] == "pass" for r in reqs.values()) else 1)


def test_rms_and_at_event_verdicts_are_the_hand_computed_ones(mission):
    """AC.07, DET-BRITE, AC.17, AC.10: the value computed here from the signals, to 1e-6; pass
    exactly when it is <= the limit."""
    _, data, _, reqs, signals = mission
    checked = [r for r in reqs.values() if r["id"] in ("AC.07", "AC.17", "AC.10") or r["id"].startswith("DET-BRITE")]
    assert checked
    for r in checked:
        value = expected_value(r, data, signals)
        if value is None:
            assert r["verdict"] == "untested" and r["note"], r
            continue
        assert r["value"] == pytest.approx(value, rel=1e-6, abs=1e-12), r["id"]
        assert r["verdict"] == ("pass" if value <= r["limit"] else "fail"), r


def test_settling_verdicts_are_the_hand_computed_ones(mission):
    """AC.16.G (band 5 deg, 150 s windows, limit 50 s) and AC.13 (band 0.5 deg, each window ending
    at the next observation_end, its limit from the orbit): the worst judged settling time
    computed here, to the 1 s grid."""
    _, _, _, reqs, signals = mission
    for rid, band_of, window_s, until in (("AC.16.G", lambda e: 5.0 * UNIT["deg"], 150.0, None),
                                          ("AC.13", lambda e: 0.5 * UNIT["deg"], np.inf, "observation_end")):
        if rid not in reqs:
            continue
        r = reqs[rid]
        signal = "pointing_error_thruster" if rid == "AC.16.G" else "pointing_error_telescope"
        worst = settling_by_hand(signals, signal, band_of, window_s, r["limit"] * UNIT[r["unit"]], until)
        assert worst is not None or rid != "AC.16.G"  # the first thrust cycles' slews are judged
        if worst is None:
            assert r["verdict"] == "untested" and r["note"], r
            continue
        value_s, settled = worst
        assert r["value"] * UNIT[r["unit"]] == pytest.approx(value_s, abs=1e-9), (rid, r["note"])
        assert r["verdict"] == ("pass" if settled and value_s <= r["limit"] * UNIT[r["unit"]] else "fail"), r


def test_a_per_orbit_requirement_in_a_run_shorter_than_an_orbit_is_untested(mission):
    """AC.12 (per orbit) over 2400 s of a 97 min orbit: no whole orbit, so untested with a reason."""
    _, _, _, reqs, _ = mission
    if "AC.12" in reqs:
        assert reqs["AC.12"]["verdict"] == "untested" and "orbit" in reqs["AC.12"]["note"], reqs["AC.12"]
    assert set(reqs) <= {"AC.07", "AC.16.G", "AC.17", "AC.10", "AC.11", "AC.12", "AC.13", "DET-BRITE", "DET-BRITE.X",
                         "DET-BRITE.Y", "DET-BRITE.Z", "DET-BRITE.ECLIPSE"}
