"""Reproduce the source's redundant-calibration study (GNB ADCS reference section 4, after Graven et al.).

Per trial: 400 readings from the project's own magnetometer model (adcs.sensors.magnetometer,
driven by adcs.calibration.bench) with its default truth (gains 20, 20, 10 counts/uT,
misalignment 0.5, -0.5, 0.5 deg, bias 1, -1, 0.5 uT, 1 count noise), the field in random
directions with |B| uniform in 20-45 uT (the orbit's range) and only |B| given to the fit.
The guess that seeds the many-point fit is the truth with every parameter (each gain, each
misalignment component, each bias) scaled by 1 + p u, u uniform in [-1, 1], for guess errors
p of 0 to 100 %; 10 trials per level. Reported per level: the misalignment error after the fit
(the angle of A_fit A_true^T), the largest gain error (%) and the largest bias error (uT), mean
and maximum over the trials. Writes docs/figures/magnetometer_study.png and prints a Markdown
table (docs/calibration.md quotes it). Run: .venv/bin/python scripts/magnetometer_study.py
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from adcs.calibration import bench, magnetometer as mm  # noqa: E402
from adcs.calibration.result import NotConverged  # noqa: E402
from adcs.core.units import DEG  # noqa: E402
from adcs.sensors.magnetometer import MagnetometerConfig  # noqa: E402

LEVELS_PCT = (0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
TRIALS, READINGS = 10, 400
UT = 1e-6
FIGURE = Path(__file__).resolve().parent.parent / "docs" / "figures" / "magnetometer_study.png"


def angle_deg(theta_a_rad, theta_b_rad) -> float:
    """The rotation angle of A(theta_a) A(theta_b)^T."""
    c = mm.rotation_of(theta_a_rad) @ mm.rotation_of(theta_b_rad).T
    return float(np.degrees(np.arccos(np.clip((np.trace(c) - 1.0) / 2.0, -1.0, 1.0))))


def trial(rng, level: float, seed: int, truth: MagnetometerConfig) -> tuple[float, float, float, float]:
    """(guess's misalignment error deg, fit's misalignment error deg, max gain error %, max bias error uT);
    NaN for a trial whose fit was refused (a mirror solution or no convergence)."""
    d = rng.standard_normal((READINGS, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    field = rng.uniform(20.0, 45.0, READINGS) * UT
    counts = bench.magnetometer_counts(truth, d * field[:, None], seed=seed)
    true = mm.MagnetometerEstimate(np.array(truth.gain_counts_per_ut) / UT, np.array(truth.misalignment_deg) * DEG,
                                   np.array(truth.bias_ut) * UT)
    guess = mm.MagnetometerEstimate(*(p * (1.0 + level * rng.uniform(-1.0, 1.0, 3)) for p in true))
    try:
        fit = mm.many_point(counts, field, guess, seed_name=f"{100 * level:g} % guess", seed_sigma_deg=[0.0] * 3)
    except NotConverged:
        return angle_deg(guess.theta_rad, true.theta_rad), np.nan, np.nan, np.nan
    gain_pct = 100.0 * np.max(np.abs(np.array(fit.values["believed_gain_counts_per_ut"]) / truth.gain_counts_per_ut - 1.0))
    bias_ut = float(np.max(np.abs(np.subtract(fit.values["believed_bias_ut"], truth.bias_ut))))
    return (angle_deg(guess.theta_rad, true.theta_rad),
            angle_deg(np.array(fit.values["believed_misalignment_deg"]) * DEG, true.theta_rad), gain_pct, bias_ut)


def main() -> None:
    truth = MagnetometerConfig(preset="gnb_magnetometer")
    rng = np.random.default_rng(1999)
    results = {level: np.array([trial(rng, level / 100.0, 1000 * int(level) + k, truth) for k in range(TRIALS)])
               for level in LEVELS_PCT}
    print("| guess error | fits refused | misalignment error of the guess, mean (deg) | after the fit, mean / max (deg) | "
          "largest gain error, mean / max (%) | largest bias error, mean / max (uT) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for level, r in results.items():
        ok = r[np.isfinite(r[:, 1])]
        print(f"| {level:g} % | {TRIALS - len(ok)} of {TRIALS} | {r[:, 0].mean():.4f} | {ok[:, 1].mean():.4f} / "
              f"{ok[:, 1].max():.4f} | {ok[:, 2].mean():.4f} / {ok[:, 2].max():.4f} | {ok[:, 3].mean():.4f} / {ok[:, 3].max():.4f} |")
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), dpi=110)
    for level, r in results.items():
        axes[0].plot(r[:, 0], r[:, 1], "o", markersize=4, label=f"{level:g} %")
        axes[1].plot(np.full(TRIALS, level), r[:, 2], "o", markersize=4, color="C0")
        axes[2].plot(np.full(TRIALS, level), r[:, 3], "o", markersize=4, color="C1")
    top = max(r[:, 0].max() for r in results.values())
    axes[0].plot([0, top], [0, top], "k--", linewidth=0.8, label="no better than the guess")
    axes[0].axhline(0.1, color="r", linewidth=0.8, label="0.1 deg (the literature)")
    axes[0].set(xlabel="misalignment error of the guess (deg)", ylabel="misalignment error after the fit (deg)",
                title="misalignment: not observable from |B|")
    axes[1].axhline(0.1, color="r", linewidth=0.8)
    axes[1].set(xscale="symlog", xlabel="guess error (%)", ylabel="largest gain error after the fit (%)",
                title="gains (0.1 % line in red)")
    axes[2].set(xscale="symlog", xlabel="guess error (%)", ylabel="largest bias error after the fit (uT)", title="bias")
    for ax in axes[1:]:
        ax.set_xlim(0.0, 150.0)
    axes[0].legend(fontsize=7, ncol=2)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"Many-point (magnitude-only) calibration: {READINGS} readings per trial, {TRIALS} trials per guess error")
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE)


if __name__ == "__main__":
    main()
