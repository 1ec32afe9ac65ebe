"""scripts/ac17_sensitivity.py's variants of canx45_source: each is the source's set-up with only
the swept settings changed, and the guidance it builds carries them (adjustment sizes scaled per
phase, times shifted, the wheels' torque lag on or off)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml

from adcs.fly.build import build
from adcs.fly.run import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SPEC = importlib.util.spec_from_file_location("ac17_sensitivity", ROOT / "scripts" / "ac17_sensitivity.py")
ac17 = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(ac17)


def _built(tmp_path: Path, scale: float, shift_s: float, lag: bool):
    data = yaml.safe_load(ac17.SCENARIO.read_text())
    path = tmp_path / "variant.yaml"
    path.write_text(yaml.safe_dump(ac17.variant(data, scale, shift_s, lag, 300.0), sort_keys=False))
    return build(load_scenario(path), ac17.SCENARIO.parent)


def _adjustment_angles(schedule) -> np.ndarray:
    """The angle of each adjustment row from the vector in force before it (N, rows)."""
    t = schedule.thrust_i[0]
    rows = np.nonzero(schedule.row_kind >= 1)[0]
    return np.arccos(np.clip(np.sum(t[rows] * t[rows - 1], axis=1), -1.0, 1.0))


@pytest.mark.parametrize("scale, shift_s, lag", [(0.5, -2.0, True), (2.0, 0.5, False)])
def test_a_variant_changes_only_the_swept_settings(tmp_path, scale, shift_s, lag):
    """Same seed, same draws: every adjustment's angle is scale times today's (its Rayleigh size
    is the scale times the preset's), each arrives shift_s later in its cycle, and the wheels'
    lag is on or off; the plant is the source's."""
    built, nominal = _built(tmp_path, scale, shift_s, lag), _built(tmp_path, 1.0, 0.0, True)
    s, n = built.guidance.thrust, nominal.guidance.thrust
    np.testing.assert_allclose(_adjustment_angles(s), scale * _adjustment_angles(n), rtol=1e-6)
    np.testing.assert_allclose(s.times_s[s.row_kind >= 1], n.times_s[n.row_kind >= 1] + shift_s, rtol=0, atol=1e-9)
    assert _adjustment_angles(n).max() > np.radians(0.5)
    assert built.inputs.drive.lag_on.min() == built.inputs.drive.lag_on.max() == (1.0 if lag else 0.0)
    np.testing.assert_array_equal(built.inputs.plant.inertia_b, nominal.inputs.plant.inertia_b)


def test_the_sweep_holds_today_and_each_timing_with_and_without_the_lag():
    cases = ac17.cases()
    assert {(c["scale"], c["shift_s"]) for c in cases} >= {(1.0, 0.0), (0.0, 0.0), (2.0, 0.0), (1.0, -4.0), (1.0, 0.5)}
    assert all(sum(1 for d in cases if (d["scale"], d["shift_s"]) == (c["scale"], c["shift_s"])) == 2 for c in cases)
    assert ac17.TODAY_TIMES_S == (55.0, 57.0, 59.0)
