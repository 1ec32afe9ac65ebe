"""Dumping towards an inertial bias (adcs.fsw.momentum, a design option of issue 21 item 4).

Closed forms checked on the kernel function itself:

- towards an inertial bias the dipole is m = k (dh x b) / |b|^2 with dh = h - C_bi(q_est) H_i
  (H_i = h_bias read as an inertial vector, h the tachometer momentum): at q = [0, 0, 0, 1] the
  cross-product law's own bits, elsewhere the bias turned into the body by the estimate;
- with the default body-frame bias the dipole does not read the attitude at all;

and, on flights of the ATO guidance (scenarios/canx45_ato*.yaml), that the option drives the
true inertial momentum to H_i and keeps the wheels out of their drop-out band far more of the
time than today's law.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from adcs.core.attitude import quat_from_axis_angle, quat_to_matrix
from adcs.fly.run import load_scenario, run_scenario
from adcs.fsw.momentum import LAW_DUMPING, MomentumLawParams, momentum_law_into
from verify.report.findings import drop_out_dwell

ROOT = Path(__file__).resolve().parents[1]
J_ROTOR = 5.16e-5  # kg m^2 (reference section 5)
K, BIAS = 0.002, 25.0
B_B = np.array([2e-5, -1e-5, 3e-5])
SPEEDS = np.array([31.0, 12.0, -4.0])


def _params(inertial: bool) -> MomentumLawParams:
    return MomentumLawParams(law=LAW_DUMPING, dumping_gain=K, bdot_gain=0.0, detumble_gain=0.0,
                             rotor_inertia=np.full((1, 3), J_ROTOR), wheel_axes_b=np.eye(3)[None].copy(),
                             h_bias_b=np.full((1, 3), J_ROTOR * BIAS), inertial_bias=inertial)


def _dipole(params, q_bi) -> np.ndarray:
    m = np.zeros(3)
    momentum_law_into(params, False, 0, 0.0, B_B, True, SPEEDS, np.asarray(q_bi, float), np.full(4, -np.inf), m)
    return m


def test_inertial_bias_dipole_is_the_cross_product_law_on_the_bias_turned_into_the_body():
    """m = k (dh x b)/|b|^2, dh = h - C_bi(q) H_i; tau = m x b = -k dh_perp."""
    q = quat_from_axis_angle(np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5]), 0.7)
    dh = J_ROTOR * SPEEDS - quat_to_matrix(q) @ np.full(3, J_ROTOR * BIAS)
    m = _dipole(_params(True), q)
    np.testing.assert_allclose(m, K * np.cross(dh, B_B) / (B_B @ B_B), rtol=1e-12)
    b_hat = B_B / np.linalg.norm(B_B)
    np.testing.assert_allclose(np.cross(m, B_B), -K * (dh - (dh @ b_hat) * b_hat), rtol=1e-9, atol=1e-20)
    identity = [0.0, 0.0, 0.0, 1.0]
    np.testing.assert_array_equal(_dipole(_params(True), identity), _dipole(_params(False), identity))
    assert not np.allclose(m, _dipole(_params(False), q))


def test_body_bias_ignores_the_attitude():
    """The default law: the same bits whatever the estimated attitude."""
    q = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 2.0)
    np.testing.assert_array_equal(_dipole(_params(False), q), _dipole(_params(False), [0.0, 0.0, 0.0, 1.0]))


def _ato_flight(tmp_path: Path, scenario: str, duration_s: float | None):
    data = yaml.safe_load((ROOT / "scenarios" / f"{scenario}.yaml").read_text())
    data["requirements"] = []
    if duration_s is not None:
        data["simulation"]["duration_s"] = duration_s
    path = tmp_path / f"{scenario}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return run_scenario(load_scenario(path), path)


@pytest.fixture(scope="module")
def ato_flights(tmp_path_factory):
    """Today's law and the option on the same ATO guidance, seed and noise, the whole 11,700 s."""
    tmp = tmp_path_factory.mktemp("ato_momentum")
    return {name: _ato_flight(tmp, name, None) for name in ("canx45_ato", "canx45_ato_momentum_option")}


def test_the_option_keeps_the_wheels_out_of_the_drop_out_band_far_more(ato_flights):
    """The dwell in the 10 rad/s band, from the true speeds. Today's law parks a wheel there for
    most of the run. Under the option a wheel's speed is the bias H's component on its axis: in
    the band while the axis is within asin(10 / |H|) of perpendicular to H, for attitudes spread
    over the sphere a fraction 10 / |H| of the time (|H| in rad/s of wheel speed); no wheel may
    dwell more than twice that."""
    dwell = {name: np.array(drop_out_dwell(signals, built.inputs.drive.stiction_speed[0])["fraction"])
             for name, (built, signals) in ato_flights.items()}
    built, _ = ato_flights["canx45_ato_momentum_option"]
    h_rad_s = np.linalg.norm(built.wheel_bias_momentum_b) / J_ROTOR
    assert dwell["canx45_ato"].max() > 0.5
    assert dwell["canx45_ato_momentum_option"].max() < 2 * 10.0 / h_rad_s


def test_the_option_drives_the_inertial_momentum_to_its_bias(ato_flights):
    """The true total momentum h_i (body + wheels) is what the option holds: its RMS distance from
    H_i is a few % of |H_i| (the dumping removes what the disturbances and thruster jolts add),
    where under today's law it swings by about |H_i| (the body-held bias turned with the body)."""
    built, _ = ato_flights["canx45_ato_momentum_option"]
    h_target = built.wheel_bias_momentum_b  # H_i: the bias read as an inertial vector
    error = {name: np.linalg.norm(signals["h_i"][0] - h_target, axis=1) for name, (_, signals) in ato_flights.items()}
    size = np.linalg.norm(h_target)
    assert np.sqrt(np.mean(error["canx45_ato"] ** 2)) > 0.5 * size
    assert np.sqrt(np.mean(error["canx45_ato_momentum_option"] ** 2)) < 0.05 * size
