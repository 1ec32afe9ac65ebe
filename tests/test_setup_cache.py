"""The set-up cache's entries for an orbit and a guidance schedule (adcs.core.derived_cache): the
geomagnetic field along the orbit (adcs.environment.magfield) and a single run's thrust-guidance
shift angles (adcs.fsw.thrust_guidance) load bit for bit what was computed, are keyed by every
bit of their inputs, a batch's angles are not kept, and a warm build of canx45_ato imports
neither ppigrf (with pandas) nor scipy.stats. (The controller designs' entries: test_design.py;
a streamed run's segments adding none: test_long_run.py.)"""

import subprocess
import sys
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pytest

from adcs.core import derived_cache
from adcs.core.noise import member_keys
from adcs.environment import magfield
from adcs.fsw import thrust_guidance
from adcs.fsw.thrust_guidance import ThrustGuidanceConfig, generate

ROOT = Path(__file__).resolve().parents[1]
DATE = datetime(2026, 6, 1)


def uncached(call):
    """call() with no set-up cache at all."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(derived_cache, "cache_dir", lambda: None)
        return call()


def counted(monkeypatch, module, name) -> list:
    """Record each call of module.name (still made)."""
    calls, real = [], getattr(module, name)
    monkeypatch.setattr(module, name, lambda *a: calls.append(a) or real(*a))
    return calls


def entries(directory: Path, kind: str) -> int:
    return len(list(directory.glob(f"{kind}-*.pickle")))


def orbit_points(n: int = 400) -> np.ndarray:
    """Earth-fixed points (n, 3) m on a 7,000 km circle inclined 98 deg."""
    u = np.linspace(0.0, 2 * np.pi, n)
    inc = np.radians(98.0)
    return 7.0e6 * np.stack([np.cos(u), np.sin(u) * np.cos(inc), np.sin(u) * np.sin(inc)], axis=-1)


def test_the_field_from_the_cache_is_ppigrfs_bit_for_bit_and_keyed_by_every_bit(setup_cache, monkeypatch):
    r_e_m = orbit_points()
    direct = uncached(lambda: magfield.igrf_ecef_t(r_e_m, DATE))
    stored = magfield.igrf_ecef_t(r_e_m, DATE)
    assert entries(setup_cache, "igrf") == 1
    calls = counted(monkeypatch, magfield, "_igrf_ecef_t")
    loaded = magfield.igrf_ecef_t(r_e_m, DATE)
    assert calls == []  # loaded, not evaluated
    for got in (stored, loaded):
        assert got.dtype == direct.dtype and got.tobytes() == direct.tobytes()
    magnitude_t = np.linalg.norm(direct, axis=-1)
    assert 1.5e-5 < magnitude_t.min() < magnitude_t.max() < 6e-5  # 620 km up: a field, not zeros
    nudged = r_e_m.copy()
    nudged[7, 2] = np.nextafter(nudged[7, 2], np.inf)
    for points, date, degree in ((nudged, DATE, 13), (r_e_m, DATE + timedelta(days=1), 13), (r_e_m, DATE, 8)):
        magfield.igrf_ecef_t(points, date, max_degree=degree)
    assert len(calls) == 3 and entries(setup_cache, "igrf") == 4  # each its own field


def test_a_single_runs_shift_angles_load_bit_for_bit_and_a_batchs_are_not_kept(setup_cache, monkeypatch):
    settings = ThrustGuidanceConfig(phase="ato").settings()
    start = np.array([1.0, 0.0, 0.0])
    one = lambda s=settings, members=(0,): generate(s, member_keys(7, list(members)), 65.0 * 40, start)  # noqa: E731
    direct, _ = uncached(one)
    stored, _ = one()
    assert entries(setup_cache, "shift_angles") == 1
    calls = counted(monkeypatch, thrust_guidance, "_truncated_normal_angles")
    loaded, _ = one()
    assert calls == []
    for got in (stored, loaded):
        assert got.thrust_i.tobytes() == direct.thrust_i.tobytes()
    batch, _ = one(members=(0, 1, 2))  # a batch's draws: computed, never kept
    assert len(calls) == 1 and entries(setup_cache, "shift_angles") == 1
    assert batch.thrust_i[:1].tobytes() == direct.thrust_i.tobytes()  # member 0 of the batch = its single run
    nudged = type(settings)(**{**vars(settings), "shift_mean_rad": np.nextafter(settings.shift_mean_rad, np.inf)})
    one(nudged)
    assert len(calls) == 2 and entries(setup_cache, "shift_angles") == 2


def test_a_warm_build_of_the_ato_scenario_imports_neither_ppigrf_nor_scipy_stats():
    """The point of the two entries: ppigrf brings pandas (0.2 s) and evaluates the field for
    0.5 s per two orbits; scipy.stats takes 0.5 s to import. A cold build computes both (and
    imports them); the same build in a fresh process loads both."""
    path = ROOT / "scenarios" / "canx45_ato.yaml"
    code = (
        "import sys; from pathlib import Path; from adcs.fly.build import build; "
        "from adcs.core.loader import load_model; from adcs.scenario.schema import Scenario; "
        "p = Path(sys.argv[1]); build(load_model(p, Scenario), p.parent); "
        "print(sorted(m for m in ('ppigrf', 'pandas', 'scipy.stats') if m in sys.modules))"
    )
    runs = [subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, cwd=ROOT,
                           timeout=300) for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], runs[-1].stderr[-2000:]
    assert runs[1].stdout.split("\n")[-2] == "[]"
