"""Mission checks against expectations known without the tool's output:

- the eclipse spans against the orbit geometry (a cylindrical shadow: in shadow when
  r . s < 0 and |r - (r . s) s| < R_E; its duration on a near-circular orbit
  2 arccos(sqrt(1 - (R_E / r)^2) / cos beta) / n, beta the sun's angle to the orbit plane;
  Vallado, 4th ed., sec. 5.3);
- the number, timing and torque of the thruster firings against the guidance's cycle (a firing
  at t_c + firing_time_s of every cycle t_c = c cycle_s, for firing_duration_s) and what they do
  to the inertial momentum;
- the determination error against the filter's own covariance (consistency, not a number).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from adcs.fly.run import load_scenario, run_scenario
from test_flight_physics import momentum_change_i, torque_integral_i

ROOT = Path(__file__).resolve().parents[1]
R_EARTH_M = 6378137.0  # WGS-84 equatorial radius
MU_M3_S2 = 3.986004418e14


def fly(tmp_path: Path, name: str, edit) -> tuple:
    data = yaml.safe_load((ROOT / "scenarios" / name).read_text())
    data["requirements"] = []
    edit(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return run_scenario(load_scenario(path), path)


def quiet(d):
    """Truth estimator, no sensors, magnetorquers or disturbance torques."""
    d["flight_software"]["estimator"] = "truth"
    d["spacecraft"]["sensors"] = {}
    d["spacecraft"].pop("magnetorquers", None)
    d["flight_software"].pop("magnetorquer_law", None)
    for torque in d["environment"]["disturbances"].values():
        torque["enabled"] = False


# --- eclipses ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def orbit(tmp_path_factory):
    """One orbit of the disturbed-orbit scenario with the cylindrical shadow, quiet."""
    def edit(d):
        quiet(d)
        d["environment"]["shadow"] = {"model": "cylindrical"}
    return fly(tmp_path_factory.mktemp("orbit"), "canx45_disturbed_orbit.yaml", edit)[1]


def test_shadow_is_the_cylinder_behind_the_earth(orbit):
    """sunlit_fraction = 0 exactly where r . s < 0 and the distance from the Earth-sun line < R_E."""
    r_i, sun_i = orbit["r_i"][0], orbit["sun_i"][0]
    along = np.einsum("ti,ti->t", r_i, sun_i)
    perp = np.linalg.norm(r_i - along[:, None] * sun_i, axis=1)
    in_shadow = (along < 0) & (perp < R_EARTH_M)
    assert 0.2 < in_shadow.mean() < 0.45  # CanX-2's orbit: about a third of it in eclipse
    np.testing.assert_array_equal(orbit["sunlit_fraction"][0] == 0.0, in_shadow)


def test_eclipse_events_span_the_geometric_eclipse(orbit):
    """One eclipse_entry/eclipse_exit pair at the first shadowed and first sunlit sample after the
    crossings of the shadow cylinder (found here by interpolating perp - R_E), and its length the
    closed form 2 arccos(sqrt(1 - (R_E/r)^2) / cos beta) / n to 1 %."""
    t, r_i, v_i, sun_i = orbit.t_s, orbit["r_i"][0], orbit["v_i"][0], orbit["sun_i"][0]
    along = np.einsum("ti,ti->t", r_i, sun_i)
    g = np.where(along < 0, np.linalg.norm(r_i - along[:, None] * sun_i, axis=1) - R_EARTH_M, np.inf)
    (enter,), (leave,) = np.nonzero((g[:-1] >= 0) & (g[1:] < 0))[0], np.nonzero((g[:-1] < 0) & (g[1:] >= 0))[0]
    entries = [e.time_s for e in orbit.events if e.kind == "eclipse_entry"]
    exits = [e.time_s for e in orbit.events if e.kind == "eclipse_exit"]
    assert entries == [t[enter + 1]] and exits == [t[leave + 1]]
    h_i = np.cross(r_i, v_i).mean(axis=0)
    beta = np.arcsin(np.mean(sun_i @ (h_i / np.linalg.norm(h_i))))
    r = np.linalg.norm(r_i, axis=1)[enter:leave + 1].mean()
    a = 1.0 / np.mean(2.0 / np.linalg.norm(r_i, axis=1) - np.einsum("ti,ti->t", v_i, v_i) / MU_M3_S2)
    duration = 2.0 * np.arccos(np.sqrt(1.0 - (R_EARTH_M / r) ** 2) / np.cos(beta)) / np.sqrt(MU_M3_S2 / a**3)
    assert exits[0] - entries[0] == pytest.approx(duration, rel=0.01)


# --- thruster firings against the guidance's cycle --------------------------------------------

AXIS = np.array([0.0, 0.6, 0.8])
FIRING = {"cycle_s": 65.0, "firing_time_s": 60.0, "firing_duration_s": 3.0, "firing_torque_mn_m": 0.05}


@pytest.fixture(scope="module")
def thrust_run(tmp_path_factory):
    """The ATO scenario for 400 s, quiet, its firing torque along a fixed body axis."""
    def edit(d):
        quiet(d)
        d["flight_software"]["target_law"]["generator"] |= FIRING | {"torque_direction": "fixed", "torque_axis_b": AXIS.tolist()}
        d["simulation"]["duration_s"] = 400.0
    return fly(tmp_path_factory.mktemp("thrust"), "canx45_ato.yaml", edit)[1]


def firing_times(duration_s: float) -> np.ndarray:
    """t_c + firing_time_s for every cycle c with a firing inside the run: 60, 125, ..., 385 s."""
    cycles = np.arange(int(duration_s // FIRING["cycle_s"]) + 1)
    times = cycles * FIRING["cycle_s"] + FIRING["firing_time_s"]
    return times[times <= duration_s]


def test_thruster_firings_follow_the_guidance_cycle(thrust_run):
    """Six firings (60 + 65 c s, c = 0..5), each a torque of 0.05 mN m along the fixed axis for
    3 s and none between them; a new thrust vector (target_change) at each cycle start."""
    s = thrust_run
    expected = firing_times(400.0)
    assert expected.tolist() == [60.0, 125.0, 190.0, 255.0, 320.0, 385.0]
    assert [e.time_s for e in s.events if e.kind == "thruster_firing"] == expected.tolist()
    changes = sorted({e.time_s for e in s.events if e.kind == "target_change"})
    assert changes == (np.arange(7) * FIRING["cycle_s"]).tolist()
    burning = np.any((s.t_s[:, None] >= expected) & (s.t_s[:, None] < expected + FIRING["firing_duration_s"]), axis=1)
    torque = np.where(burning[:, None], FIRING["firing_torque_mn_m"] * 1e-3 * AXIS / np.linalg.norm(AXIS), 0.0)
    np.testing.assert_allclose(thrust_run["ext_torque_b"][0], torque, rtol=1e-12, atol=0)


def test_each_firing_changes_the_inertial_momentum_by_its_impulse(thrust_run):
    """h_i jumps by int C_ib tau_fire dt over each firing (3 s x 0.05 mN m = 1.5e-4 N m s) and
    is constant between them: to 1e-6 of the six impulses (measured 2.6e-11 N m s, RK4's and
    the 1 s quadrature's error while the guidance slews the body between firings)."""
    s = thrust_run
    expected = torque_integral_i(s, s["ext_torque_b"][0])
    impulse = FIRING["firing_duration_s"] * FIRING["firing_torque_mn_m"] * 1e-3
    after_first = expected[int(63.0)]
    assert np.linalg.norm(after_first) == pytest.approx(impulse, rel=1e-3)
    np.testing.assert_allclose(momentum_change_i(s), expected, rtol=0, atol=1e-6 * impulse * 6)


# --- determination error against the filter's covariance --------------------------------------

@pytest.fixture(scope="module")
def ekf_run(tmp_path_factory):
    """The disturbed-orbit scenario (EKF on gyros, magnetometer, sun sensors) for 1500 s."""
    def edit(d):
        d["simulation"]["duration_s"] = 1500.0
    return fly(tmp_path_factory.mktemp("ekf"), "canx45_disturbed_orbit.yaml", edit)[1]


def test_determination_error_is_consistent_with_the_filters_covariance(ekf_run):
    """After 300 s of convergence, per body axis: the RMS of the attitude error d_theta_j is at
    most twice the RMS of the filter's own sigma_j = sqrt(P_jj) (not overconfident) and at least
    a quarter of it (the covariance still describes the error), and at least 95 % of the
    samples lie within 3 sigma_j (a Gaussian: 99.7 %). Measured ratios 0.46, 0.42, 0.99: the
    filter is conservative about x and y. A filter that is lost or overconfident fails this,
    whatever the size of its error."""
    s = ekf_run
    settled = s.t_s >= 300.0
    error = s["determination_error_b"][0][settled]
    sigma = np.sqrt(s["covariance_diag"][0][settled][:, 3:6])
    ratio = np.sqrt(np.mean(error**2, axis=0)) / np.sqrt(np.mean(sigma**2, axis=0))
    assert np.all((0.25 < ratio) & (ratio < 2.0)), ratio
    assert np.all(np.mean(np.abs(error) <= 3.0 * sigma, axis=0) >= 0.95)
    np.testing.assert_allclose(s["determination_error"][0], np.linalg.norm(s["determination_error_b"][0], axis=1),
                               rtol=1e-6, atol=1e-12)
