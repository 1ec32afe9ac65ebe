"""The bundled one-orbit scenario with every disturbance torque on, flown through the CLI."""

import numpy as np
import pytest

from adcs.core.attitude import quat_to_matrix
from adcs.core.signals import Signals
from verify.cli import main

MU_EARTH_M3_S2 = 3.986004418e14


@pytest.fixture(scope="module")
def orbit_run(tmp_path_factory):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = tmp_path_factory.mktemp("orbit")
    code = main([str(root / "scenarios" / "canx45_disturbed_orbit.yaml"), "--out", str(out)])
    return code, out / "canx45_disturbed_orbit"


def test_runs_passes_and_plots_the_environment(orbit_run):
    code, run_dir = orbit_run
    assert code == 0
    assert (run_dir / "environment.png").stat().st_size > 50_000


def test_each_torque_acts_and_srp_vanishes_in_umbra(orbit_run):
    signals = Signals.load(orbit_run[1] / "signals.npz")
    sunlit = signals["sunlit_fraction"][0]
    assert (sunlit == 0).any() and (sunlit == 1).any()  # the orbit has an eclipse
    for name in ("gravity_gradient", "aero", "srp", "magnetic"):
        assert np.linalg.norm(signals[f"torque_{name}_b"][0], axis=-1).max() > 0, name
    srp = np.linalg.norm(signals["torque_srp_b"][0], axis=-1)
    assert np.all(srp[sunlit == 0] == 0) and np.all(srp[sunlit == 1] > 0)
    assert [e.kind for e in signals.events if e.kind.startswith("eclipse")][:2] == ["eclipse_entry", "eclipse_exit"]


def test_recorded_gravity_gradient_matches_the_closed_form(orbit_run):
    # tau = 3 mu / r^3 o_b x (I o_b), o_b = C_bi r_i / |r| (Hughes ch. 8), from the recorded
    # attitude and orbit at the frame starts, where the kernel evaluated it.
    signals = Signals.load(orbit_run[1] / "signals.npz")
    inertia = np.array([[0.0470, 0.0012, -0.0008], [0.0012, 0.0520, 0.0015], [-0.0008, 0.0015, 0.0430]])
    r_i = signals["r_i"][0]
    o_b = np.einsum("tij,tj->ti", quat_to_matrix(signals["q_bi"][0]), r_i / np.linalg.norm(r_i, axis=1, keepdims=True))
    r = np.linalg.norm(r_i, axis=1)
    expected = 3 * MU_EARTH_M3_S2 / r[:, None] ** 3 * np.cross(o_b, o_b @ inertia.T)
    np.testing.assert_allclose(signals["torque_gravity_gradient_b"][0], expected, rtol=1e-9, atol=1e-15)


def test_body_field_is_the_rotated_inertial_field(orbit_run):
    signals = Signals.load(orbit_run[1] / "signals.npz")
    b_b = np.einsum("tij,tj->ti", quat_to_matrix(signals["q_bi"][0]), signals["b_i"][0])
    np.testing.assert_allclose(signals["b_b"][0], b_b, rtol=1e-9, atol=1e-15)
    field_ut = np.linalg.norm(signals["b_i"][0], axis=1) * 1e6
    assert 16 < field_ut.min() and field_ut.max() < 52  # LEO at 580-615 km
