"""Rate-gyro characterisation (ADIS16251, GNB ADCS reference section 4, "Rate gyros").

- :func:`static_statistics`: from a static record (no rotation), per axis the bias (mean) and
  the noise (standard deviation), the white noise corrected for the output's quantisation
  (sigma_w^2 = s_d^2 / 2 - lsb^2 / 12, s_d^2 the variance of successive differences, which the
  rare on-off bias steps barely touch; lsb^2 / 12 the uniform rounding error; for white noise
  Var(s_d^2 / 2) = 3 s_t^4 / n (successive differences share a sample), so pooled over the three
  axes the estimate's 1-sigma is s_t^2 / (2 sigma_w sqrt(n)), s_t^2 = s_d^2 / 2), and the overlapping Allan deviation
  (allantools.oadev, octave-spaced tau). Read off it (IEEE Std 952-1997, annex C): the angle
  random walk N = sigma(tau) sqrt(tau) read at tau = 1 s on the tau^-1/2 slope (at the shortest tau
  when that is longer; at longer tau the rare on-off bias steps already lift sigma), and
  the bias instability min sigma(tau) / 0.664 at the flat bottom, sqrt(2 ln 2 / pi) = 0.664.
  The schema's ``noise_std_deg_s`` (one figure for the three axes) is the axes' rms white noise.
- :func:`filter_table`: every (N, ts) setting of the on-chip Bartlett filter with its response
  |H(f)| = [sin(pi N f ts) / (N sin(pi f ts))]^2 (adcs.sensors.gyro.bartlett_response), its
  cut-off fc (half power, |H(fc)|^2 = 1/2, found by scipy.optimize.brentq), its group delay
  (N - 1) ts and its effective resolution rho = nu sqrt(fc) / s in LSB (nu the noise density,
  s the sensitivity).
- :func:`scale_factor_fit`: rate-table data, per axis the straight line reading = (1 + k) rate + b
  by least squares (numpy.polyfit with its covariance); readings within one LSB of the range
  (saturated) are left out. The schema's ``scale_factor_error`` is k.
"""

from __future__ import annotations

import allantools
import numpy as np
from scipy.optimize import brentq

from adcs.calibration.result import Fit, NotConverged, flat_names
from adcs.core.units import DEG
from adcs.sensors.gyro import SAMPLE_STEP_MS, GyroConfig, bartlett_group_delay_s, bartlett_response

__all__ = ["static_statistics", "filter_table", "scale_factor_fit", "SECTION", "BIAS_INSTABILITY_FACTOR"]

SECTION = "spacecraft.sensors.gyro"
BIAS_INSTABILITY_FACTOR = 0.664  # sqrt(2 ln 2 / pi), IEEE Std 952-1997 annex C
LSB_DEG_S = GyroConfig.model_fields["lsb_deg_s"].default
RANGE_DEG_S = GyroConfig.model_fields["range_deg_s"].default


def static_statistics(t_s: np.ndarray, rate_rad_s: np.ndarray, *, lsb_rad_s: float = LSB_DEG_S * DEG) -> Fit:
    """Bias, noise and Allan deviation of a static record, (n,) times and (n, 3) rates."""
    dt = np.diff(t_s)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * np.mean(dt):
        raise NotConverged("the Allan deviation needs evenly spaced, ascending t_s")
    fs = 1.0 / float(np.mean(dt))
    n = len(t_s)
    bias = rate_rad_s.mean(axis=0)
    var = rate_rad_s.var(axis=0, ddof=1)
    total_var = np.diff(rate_rad_s, axis=0).var(axis=0, ddof=1) / 2.0
    white_var = total_var - lsb_rad_s ** 2 / 12.0
    if np.any(white_var <= 0):
        raise NotConverged("the readings' spread is below the quantisation's: no white noise to measure")
    white = np.sqrt(white_var)
    noise = float(np.sqrt(np.mean(white_var)))
    sigma_noise = float(np.mean(total_var)) / np.sqrt(n) / (2.0 * noise)  # module docstring, three axes pooled
    allan, arw, instability = {}, [], []
    for i, axis in enumerate("xyz"):
        taus, adev, _, _ = allantools.oadev(rate_rad_s[:, i] / DEG, rate=fs, data_type="freq", taus="octave")
        allan[axis] = (taus, adev)
        at = int(np.argmin(np.abs(taus - max(1.0, taus[0]))))
        arw.append(float(adev[at] * np.sqrt(taus[at])))
        instability.append(float(np.min(adev)) / BIAS_INSTABILITY_FACTOR)
    values = {"noise_std_deg_s": noise / DEG}
    sigma = {"noise_std_deg_s": sigma_noise / DEG}
    summary = [f"{n} readings at {fs:g} Hz ({n / fs / 3600:.2f} h)",
               f"bias per axis {np.round(bias / DEG, 5).tolist()} deg/s (+- {np.round(np.sqrt(var / n) / DEG, 5).tolist()} "
               "if white); on a constant in-run bias only one draw per axis: its spread is not estimable from one run",
               f"standard deviation per axis {np.round(np.sqrt(var) / DEG, 5).tolist()} deg/s (bias steps included); white "
               f"noise from successive differences less the quantisation {np.round(white / DEG, 5).tolist()} deg/s",
               f"angle random walk per axis {np.round(arw, 5).tolist()} deg/sqrt(s) = "
               f"{np.round(np.array(arw) * 60.0, 4).tolist()} deg/sqrt(h)",
               f"bias instability per axis {np.round(instability, 5).tolist()} deg/s (min Allan deviation / 0.664)"]
    residuals = {"Allan deviation": {"tau (s)": allan["x"][0], **{f"{a} (deg/s)": allan[a][1] for a in "xyz"}},
                 "static readings less their mean": {"t (s)": t_s, **{f"{a} (deg/s)": (rate_rad_s[:, i] - bias[i]) / DEG
                                                                       for i, a in enumerate("xyz")}}}
    return Fit("gyro", "static statistics + Allan deviation", SECTION, values, sigma, flat_names(values),
               np.array([[sigma_noise ** 2 / DEG ** 2]]), ["the in-run and on-off bias spreads (one draw per axis and run)"],
               residuals, summary)


def cutoff_hz(n: int, ts_s: float) -> float:
    """Half-power frequency of the Bartlett response, below the first null 1 / (n ts)."""
    return brentq(lambda f: bartlett_response(f, n, ts_s) ** 2 - 0.5, 1e-9, 1.0 / (n * ts_s))


def filter_table(*, noise_density_deg_s_rthz: float = 0.056, sensitivity_deg_s: float = LSB_DEG_S,
                 loop_hz: float = 1.0) -> list[dict]:
    """Every (N, ts) setting: N, ts, fc, delay, |H(loop)|, rho (LSB and deg/s), passes the loop (fc >= loop)."""
    rows = []
    for m in range(1, 8):
        n = 2 ** m
        for steps in range(2, 7):
            ts = steps * SAMPLE_STEP_MS * 1e-3
            fc = cutoff_hz(n, ts)
            rho = noise_density_deg_s_rthz * np.sqrt(fc) / sensitivity_deg_s
            rows.append({"bartlett_n": n, "sample_time_ms": round(ts * 1e3, 6), "cutoff_hz": round(fc, 4),
                         "delay_s": round(bartlett_group_delay_s(n, ts), 5),
                         "gain_at_loop": round(float(bartlett_response(loop_hz, n, ts)), 5),
                         "resolution_lsb": round(float(rho), 3), "resolution_deg_s": round(float(rho * sensitivity_deg_s), 5),
                         "passes_loop": bool(fc >= loop_hz)})
    return rows


def scale_factor_fit(table_rate_rad_s: np.ndarray, axis: np.ndarray, rate_rad_s: np.ndarray, *,
                     range_rad_s: float = RANGE_DEG_S * DEG, lsb_rad_s: float = LSB_DEG_S * DEG) -> Fit:
    """Per-axis scale factor from rate-table rows: the table's rate about axis 0/1/2, the readings (n, 3)."""
    k, sig, res_all, summary = np.zeros(3), np.zeros(3), {}, []
    for i, name in enumerate("xyz"):
        on = (axis == i) & (np.abs(rate_rad_s[:, i]) < range_rad_s - lsb_rad_s)
        if np.unique(table_rate_rad_s[on]).size < 3:
            raise NotConverged(f"axis {name}: fewer than 3 distinct unsaturated table rates; no scale factor")
        coef, cov = np.polyfit(table_rate_rad_s[on], rate_rad_s[on, i], 1, cov=True)
        k[i], sig[i] = coef[0] - 1.0, np.sqrt(cov[0, 0])
        res_all[f"{name} (deg/s)"] = (rate_rad_s[on, i] - np.polyval(coef, table_rate_rad_s[on])) / DEG
        res_all[f"{name} table (deg/s)"] = table_rate_rad_s[on] / DEG
        summary.append(f"axis {name}: {np.sum(on)} readings, k = {k[i]:.6f} +- {sig[i]:.6f}, offset "
                       f"{coef[1] / DEG:.5f} deg/s, {np.sum(axis == i) - np.sum(on)} saturated left out")
    values = {"scale_factor_error": k.tolist()}
    residuals = {f"rate-table residual, axis {a}": {"table rate (deg/s)": res_all[f"{a} table (deg/s)"],
                                                    "residual (deg/s)": res_all[f"{a} (deg/s)"]} for a in "xyz"}
    return Fit("gyro-scale", "rate-table straight line", SECTION, values, {"scale_factor_error": sig.tolist()},
               flat_names(values), np.diag(sig ** 2), ["nothing of the gain; the table's rate is taken as exact"],
               residuals, summary)
