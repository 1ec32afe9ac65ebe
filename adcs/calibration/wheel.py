"""Reaction-wheel characterisation (GNB ADCS reference section 5, "Reaction wheels").

Rotor with the motor off (coast-down): J dOmega/dt = -B Omega - T_c sgn Omega, so for Omega > 0

    Omega(t) = (Omega_0 + c) exp(-t / tau) - c,     tau = J / B,  c = T_c / B.

- :func:`coast_down`: (a) the reference's two-point formula B = -J ln(w2 / w1) / (t2 - t1),
  exact for c = 0, taken between the first and last reading of its valid range; (b) the
  least-squares fit of the curve above over (Omega_0, tau, c) (scipy.optimize.curve_fit, its
  covariance scaled by the residual variance), which also gives the Coulomb torque. Both use
  only speeds above the stiction speed (below it the reading drops out, the reference's
  on-off telemetry). The two-point formula's valid range is where the Coulomb term is below
  1 % of the viscous one, Omega >= 100 c (with the fit's c; all of it above stiction when c
  is 0); the fit's is the speeds it was given.
- :func:`torque_linearity`: under a constant torque command the speed is a straight line in
  time; the magnitude of the correlation coefficient |r| of its least-squares line (ideal 1,
  stiction crossing included; its sign is the torque's), its slope and the torque J slope it implies.
- :func:`health_trend`: over a life test's functional tests (maximum speed, B per test), flags
  every test whose maximum speed drops by more than ``speed_drop`` from the median of the tests
  before it while B rises by more than ``damping_rise`` over theirs (the reference's warning of
  a coming failure).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import curve_fit

from adcs.calibration.result import Fit, NotConverged, flat_names
from adcs.core.units import from_si

__all__ = ["coast_down", "torque_linearity", "health_trend", "SECTION"]

SECTION = "spacecraft.wheels[i]"
COULOMB_SHARE = 0.01  # two-point formula valid where T_c <= 1 % of B Omega


def _curve(t, omega0, tau, c):
    return (omega0 + c) * np.exp(-t / tau) - c


def coast_down(t_s: np.ndarray, speed_rad_s: np.ndarray, *, rotor_inertia_kg_m2: float, stiction_speed_rad_s: float) -> Fit:
    """Damping B (and Coulomb torque) of one coast-down (module docstring); speeds of either sign."""
    sign = np.sign(np.median(speed_rad_s))
    w = sign * speed_rad_s
    on = w > stiction_speed_rad_s
    if np.sum(on) < 4:
        raise NotConverged(f"{np.sum(on)} readings above the stiction speed {stiction_speed_rad_s:g} rad/s: "
                           "the coast-down needs at least 4")
    t, w = t_s[on] - t_s[on][0], w[on]
    tau0 = max(-(t[-1] - t[0]) / np.log(w[-1] / w[0]), 1e-3) if w[-1] < w[0] else t[-1]
    try:
        (omega0, tau, c), cov = curve_fit(_curve, t, w, p0=(w[0], tau0, 0.0), maxfev=5000)
    except (RuntimeError, ValueError) as exc:
        raise NotConverged(f"the exponential coast-down fit did not converge: {exc}") from None
    if not np.all(np.isfinite(cov)) or tau <= 0:
        raise NotConverged("the exponential coast-down fit did not converge: its covariance is undefined")
    j = rotor_inertia_kg_m2
    b = j / tau
    sigma_b = j * np.sqrt(cov[1, 1]) / tau ** 2
    tc = c * b
    var_c_b = cov[2, 2] * b ** 2 + c ** 2 * sigma_b ** 2 - 2.0 * c * b * j / tau ** 2 * cov[1, 2]
    valid = w >= max(stiction_speed_rad_s, c / COULOMB_SHARE)
    if np.sum(valid) >= 2:
        k = np.nonzero(valid)[0]
        b2 = -j * np.log(w[k[-1]] / w[k[0]]) / (t[k[-1]] - t[k[0]])
        two_point = (f"two-point B = {b2:.4e} N m s/rad between {w[k[0]]:.1f} and {w[k[-1]]:.1f} rad/s "
                     f"(valid where T_c <= 1 % of B Omega: Omega >= {max(stiction_speed_rad_s, c / COULOMB_SHARE):.1f} rad/s)")
    else:
        two_point = "two-point formula: no speed range where the Coulomb torque is below 1 % of the viscous one"
    values = {"viscous_damping_n_m_s": float(b), "coulomb_friction_mn_m": float(from_si(tc, "mN m"))}
    sigma = {"viscous_damping_n_m_s": float(sigma_b), "coulomb_friction_mn_m": float(from_si(np.sqrt(max(var_c_b, 0.0)), "mN m"))}
    cov_b_tc = np.array([[sigma_b ** 2, 0.0], [0.0, sigma["coulomb_friction_mn_m"] ** 2]])
    res = w - _curve(t, omega0, tau, c)
    summary = [f"least-squares fit over {len(t)} readings, {w.min():.1f} to {w.max():.1f} rad/s: B = {b:.4e} +- {sigma_b:.1e} "
               f"N m s/rad, tau = J / B = {tau:.1f} s, T_c = {values['coulomb_friction_mn_m']:.3e} mN m; rms residual "
               f"{np.sqrt(np.mean(res ** 2)):.3f} rad/s", two_point]
    return Fit("wheel", "coast-down", SECTION, values, sigma, flat_names(values), cov_b_tc,
               ["the rotor inertia: B is J / tau with the stated J"], {"coast-down residual": {"t (s)": t, "residual (rad/s)": res}},
               summary)


def torque_linearity(t_s: np.ndarray, speed_rad_s: np.ndarray, *, rotor_inertia_kg_m2: float) -> Fit:
    """Correlation coefficient of the straight line through speed vs time under a constant torque."""
    if np.ptp(speed_rad_s) == 0.0:
        raise NotConverged("the speed does not change: no line to fit")
    slope, offset = np.polyfit(t_s, speed_rad_s, 1)
    r = abs(float(np.corrcoef(t_s, speed_rad_s)[0, 1]))
    res = speed_rad_s - (slope * t_s + offset)
    torque_mn_m = from_si(rotor_inertia_kg_m2 * slope, "mN m")
    summary = [f"{len(t_s)} readings from {speed_rad_s[0]:.1f} to {speed_rad_s[-1]:.1f} rad/s: correlation |r| = {r:.6f} "
               f"(ideal 1), slope {slope:.4f} rad/s^2, i.e. a delivered torque J slope = {torque_mn_m:.4f} mN m"]
    return Fit("wheel-linearity", "linear speed fit", SECTION, {}, {}, [], np.zeros((0, 0)), [],
               {"speed less its straight line": {"t (s)": t_s, "residual (rad/s)": res}}, summary)


def health_trend(test: np.ndarray, max_speed_rad_s: np.ndarray, damping_n_m_s: np.ndarray, *,
                 speed_drop: float = 0.05, damping_rise: float = 0.2) -> tuple[Fit, list[int]]:
    """(Fit with the summary, the flagged test numbers) over the tests in the given order."""
    flagged, summary = [], []
    for k in range(1, len(test)):
        speed_ref, b_ref = np.median(max_speed_rad_s[:k]), np.median(damping_n_m_s[:k])
        drop = 1.0 - max_speed_rad_s[k] / speed_ref
        rise = damping_n_m_s[k] / b_ref - 1.0
        if drop > speed_drop and rise > damping_rise:
            flagged.append(int(test[k]))
            summary.append(f"test {int(test[k])}: maximum speed down {100 * drop:.1f} % and B up {100 * rise:.1f} % on the "
                           "tests before it: WARNING of a coming failure")
    summary.insert(0, f"{len(test)} tests; flag: maximum speed down > {100 * speed_drop:g} % together with B up > "
                      f"{100 * damping_rise:g} % (each against the median of the tests before); flagged: {flagged or 'none'}")
    fit = Fit("wheel-health", "health trend", SECTION, {}, {}, [], np.zeros((0, 0)), [],
              {"life test, each metric over the first test's": {"test": test.astype(float),
                                                                "max speed / first": max_speed_rad_s / max_speed_rad_s[0],
                                                                "B / first": damping_n_m_s / damping_n_m_s[0]}},
              summary)
    return fit, flagged
