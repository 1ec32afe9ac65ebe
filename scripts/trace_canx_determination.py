"""docs/canx_determination_trace.md: why the tool's CanX-4&5 reference set-up determines the
attitude to 0.44-0.91 deg RMS per axis where the source reports "no better than about 2.3 deg"
(issue 21; GNB ADCS reference section 11). A study, not a fix: nothing under adcs/ or verify/
changes, and the reference scenario is not tuned.

Each variant is scenarios/reference/canx45_source.yaml (the source's set-up) with one candidate
cause changed, or a few combined (:data:`VARIANTS`: name, what it changes, the change as a
function of the scenario's data). It is written as a temporary YAML file and flown as a batch of
``--members`` members (default 8; members 0-3 are docs/validation.md's four) with the reference's seed and its dispersions (each member its
own +-1 deg magnetometer residual and its own noise: member m draws the same in every variant,
so variants differ by their settings, not by their draws), for the scenario's first
``--duration`` seconds (default all 11,700 s: two orbits, both eclipses, PCO, reconfiguration
and ATO). Reported per variant, from ``determination_error_b`` (docs/signals.md: the rotation
vector from the estimated to the true attitude, body axes): the RMS of each body axis over the
run per member (the range over members; SRC.CANX.DET.X/Y/Z's measure), the per-axis RMS in
eclipse (sunlit_fraction < 1, verify.windows' "eclipse") and in sunlight (members pooled), and
the largest per-axis error in eclipse (SRC.CANX.DET.ECLIPSE's measure).

The results accumulate in docs/figures/validation/canx_determination_trace.json (one flight at a
time: ``--only NAME ...`` flies those variants and keeps the others' rows), from which the doc
and docs/figures/validation/canx_determination_trace.png are rendered.

Run: PYTHONPATH=. .venv/bin/python scripts/trace_canx_determination.py [--only NAME ...] [--render]
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from adcs.core.loader import load_yaml  # noqa: E402
from adcs.fly.build import build  # noqa: E402
from adcs.fly.run import load_scenario, run_scenario  # noqa: E402
from verify.campaign import draws_of  # noqa: E402

SCENARIO = ROOT / "scenarios" / "reference" / "canx45_source.yaml"
DOC = ROOT / "docs" / "canx_determination_trace.md"
FIGURES = ROOT / "docs" / "figures" / "validation"
RESULTS = FIGURES / "canx_determination_trace.json"
PLOT = FIGURES / "canx_determination_trace.png"
COMMAND = "PYTHONPATH=. .venv/bin/python scripts/trace_canx_determination.py"
SOURCE_DEG = 2.3  # the source's per-axis RMS, reference section 11
MAG_DISPERSION = "spacecraft.sensors.magnetometer.misalignment_deg"


# --- the candidate causes: each a change of the reference's data ------------------------------


def _estimator(d: dict) -> dict:
    return d["flight_software"]["estimator"]


def _mag_residual(d: dict, **spec) -> None:
    """The magnetometer's misalignment residual drawn with ``spec`` instead of uniform +-1 deg."""
    d["dispersions"] = [x for x in d["dispersions"] if x["parameter"] != MAG_DISPERSION]
    d["dispersions"].append({"parameter": MAG_DISPERSION, **spec})


def _mag_gain_bias(d: dict) -> None:
    """Gains and bias uncalibrated to the same order as the misalignment: the three-point method
    gives misalignment and deviation (reference section 4). ASSUMPTION: +-1 uT bias, +-2 % gain."""
    d["dispersions"] += [{"parameter": "spacecraft.sensors.magnetometer.bias_ut", "distribution": "uniform", "low": -1, "high": 1},
                         {"parameter": "spacecraft.sensors.magnetometer.gain_counts_per_ut", "distribution": "uniform",
                          "low": -2, "high": 2, "unit": "%"}]


def _sun_truth(gap_mm: float, origin_px: tuple[float, float]):
    def change(d: dict) -> None:
        """An FSS calibration residual the flight software does not know: the true gap ``gap_mm``
        against the believed 1.0 mm (the reference: 0.9-1.1 mm by datasheet, the calibrated value at
        the low end, section 4) and the origin ``origin_px`` off the believed centre, on every face
        (one pixel near boresight: 0.37 deg)."""
        fine = d["spacecraft"]["sensors"]["sun_sensors"].setdefault("fine", {})
        fine |= {"gap_mm": gap_mm, "origin_offset_px": list(origin_px), "believed_gap_mm": 1.0,
                 "believed_origin_offset_px": [0.0, 0.0]}
    return change


def _mag_believed_ideal(d: dict) -> None:
    """The flight software believes an ideal magnetometer (no misalignment, no bias) while the truth
    keeps the preset's 0.5 deg / ~1 uT plus the +-1 deg residual: an uncalibrated sensor."""
    mag = d["spacecraft"]["sensors"]["magnetometer"]
    for key in ("believed_misalignment_deg", "believed_bias_ut"):
        mag.pop(key, None)


def _no_sun(d: dict) -> None:
    """The source's tuning variant "ignoring the sun sensors" (reference section 8): the tool's filter
    uses every fitted sensor, so the sun sensors are not fitted (nothing else reads them)."""
    d["spacecraft"]["sensors"].pop("sun_sensors")
    _estimator(d)["cascade_order"] = ["magnetometer", "gyro"]


def _no_bias_states(d: dict) -> None:
    est = _estimator(d)
    est.pop("gyro_power_cycle_s", None)
    est["estimate_gyro_bias"] = False


def _datasheet_gyro(d: dict) -> None:
    """The ADIS16251's datasheet bias figures (in-run 0.016, on-off 0.018 deg/s) instead of the
    source's measured 0.07 / 0.025 (reference section 4)."""
    d["spacecraft"]["sensors"]["gyro"] |= {"in_run_bias_std_deg_s": 0.016, "on_off_bias_std_deg_s": 0.018}


def _gyro_r_at_bias(d: dict) -> None:
    """A [omega; q] filter tuned to distrust the gyros by their bias: R of the gyro 0.07 deg/s
    (the source's in-run bias, reference section 4) instead of its noise."""
    _estimator(d).setdefault("measurement_sigma", {})["gyro_deg_s"] = 0.07


def _ephemeris(d: dict) -> None:
    """An on-board orbit from a 3-day-old element set and an 8-degree field (no GPS position)."""
    d["flight_software"]["ephemeris"] |= {"tle_age_days": 3.0, "field_max_degree": 8}


def _tight_r(d: dict) -> None:
    """R from the sensors' noise alone: magnetometer 0.1 deg (one count in 20-45 uT), FSS 0.11 deg
    (a 0.37 deg pixel's quantisation, 0.37/sqrt(12)), gyro 0.0064 deg/s (reference section 4)."""
    _estimator(d)["measurement_sigma"] = {"gyro_deg_s": 0.0064, "magnetometer_deg": 0.1, "sun_sensors_deg": 0.11}


def _large_q(factor: float):
    def change(d: dict) -> None:
        """The torque process noise ``factor`` x the default 0.05 mN m."""
        _estimator(d)["process_noise"] = {"torque_mn_m": 0.05 * factor}
    return change


def _gyro_first(d: dict) -> None:
    """The source's tuning variant "reordering the cascade" (reference section 8): the gyro first."""
    _estimator(d)["cascade_order"] = ["gyro", "magnetometer", "sun_sensors"]


def _eclipse_noise(d: dict) -> None:
    """The source's tuning variant "noise switched by which sensors are on" (reference section 8): with the
    sun sensors dark, the magnetometer's R 2 deg and the torque process noise 10x."""
    _estimator(d)["noise_conditions"] = [{"sensors_off": ["sun_sensors"], "measurement_sigma": {"magnetometer_deg": 2.0},
                                          "process_noise": {"torque_mn_m": 0.5}}]


def _monolithic(d: dict) -> None:
    est = _estimator(d)
    est.pop("cascade_order", None)
    est["update"] = "monolithic"


def _untold_power_cycle(d: dict) -> None:
    """Bias states, but the filter is not told of the gyros' power cycles."""
    _estimator(d).pop("gyro_power_cycle_s", None)


def _attitude_q(deg_per_frame: float):
    def change(d: dict) -> None:
        """The attitude random walk of Q ``deg_per_frame`` (default 0.001 deg): a [omega; q] filter
        that lets the vector sensors pull back the attitude its biased gyros drift by."""
        _estimator(d)["process_noise"] = {"attitude_deg": deg_per_frame}
    return change


def _orbit_raan(shift_deg: float):
    def change(d: dict) -> None:
        """CanX-2's 2024 element set as mean elements (the TLE's: epoch 2024-08-31 21:01:32 UTC,
        a = 6956.2 km from its 14.9639 rev/day, WGS-72) with the ascending node moved by
        ``shift_deg``: another eclipse season of the same orbit."""
        d["environment"]["orbit"] = {"elements": {
            "epoch_utc": "2024-08-31T21:01:32", "semi_major_axis_km": 6956.2, "eccentricity": 0.0014074,
            "inclination_deg": 97.7736, "raan_deg": 208.3416 + shift_deg, "arg_perigee_deg": 84.6385,
            "mean_anomaly_deg": 275.6441}}
    return change


def _orbit_2017(d: dict) -> None:
    d["environment"]["orbit"]["tle_name"] = "CANX-2 (2017"


def _all(*changes):
    def change(d: dict) -> None:
        for c in changes:
            c(d)
    return change


#: (name, what it changes, change of the data)
VARIANTS = [
    ("reference", "canx45_source.yaml as bundled: +-1 deg uniform misalignment residual, bias states", lambda d: None),
    ("mag_normal_1", "misalignment residual 1-sigma normal 1 deg per axis (not uniform +-1)",
     lambda d: _mag_residual(d, distribution="normal", mean=0, sigma=1)),
    ("mag_uniform_3", "misalignment residual uniform +-3 deg per axis (3x the source's bound)",
     lambda d: _mag_residual(d, distribution="uniform", low=-3, high=3)),
    ("mag_gain_bias", "+-1 deg misalignment and +-1 uT bias, +-2 % gain residuals", _mag_gain_bias),
    ("mag_believed_ideal", "magnetometer uncalibrated: the FSW believes no misalignment, no bias", _mag_believed_ideal),
    ("sun_residual", "FSS gap 0.9 mm (believed 1.0), origin 2 px off on every face", _sun_truth(0.9, (2.0, -2.0))),
    ("sun_gap", "FSS gap 0.9 mm (believed 1.0) only", _sun_truth(0.9, (0.0, 0.0))),
    ("sun_origin", "FSS origin 2 px (0.74 deg) off only", _sun_truth(1.0, (2.0, -2.0))),
    ("sun_residual_small", "FSS gap 0.97 mm (believed 1.0), origin 0.5 px off", _sun_truth(0.97, (0.5, -0.5))),
    ("ephemeris", "on-board orbit from a 3-day-old TLE, field degree 8", _ephemeris),
    ("r_sensor_noise", "R from sensor noise: mag 0.1 deg, FSS 0.11 deg, gyro 0.0064 deg/s", _tight_r),
    ("q_torque_x10", "torque process noise 0.5 mN m (10x)", _large_q(10.0)),
    ("q_torque_x100", "torque process noise 5 mN m (100x)", _large_q(100.0)),
    ("no_sun_sensors", "EKF ignores the sun sensors (cascade [magnetometer, gyro])", _no_sun),
    ("monolithic", "one stacked update instead of the cascade", _monolithic),
    ("cascade_gyro_first", "cascade order [gyro, magnetometer, sun_sensors]", _gyro_first),
    ("eclipse_noise", "with the sun sensors dark: magnetometer R 2 deg, torque Q 10x", _eclipse_noise),
    ("untold_power_cycle", "bias states, filter not told of the 3000 s power cycles", _untold_power_cycle),
    ("nobias_datasheet", "no bias states, gyro biases at the datasheet's 0.016/0.018 deg/s", _all(_no_bias_states, _datasheet_gyro)),
    ("nobias_gyro_r", "no bias states, gyro R at the bias size 0.07 deg/s", _all(_no_bias_states, _gyro_r_at_bias)),
    ("nobias_gyro_r_q10", "nobias_gyro_r + torque process noise x10", _all(_no_bias_states, _gyro_r_at_bias, _large_q(10.0))),
    ("nobias_q_att", "no bias states, attitude process noise 0.07 deg per frame (the bias's drift)",
     _all(_no_bias_states, _attitude_q(0.07))),
    ("nobias_q_att_big", "no bias states, attitude process noise 0.3 deg per frame", _all(_no_bias_states, _attitude_q(0.3))),
    ("nobias_datasheet_q_att", "nobias_datasheet + attitude process noise 0.02 deg per frame",
     _all(_no_bias_states, _datasheet_gyro, _attitude_q(0.02))),
    ("nobias_datasheet_q_att_big", "nobias_datasheet + attitude process noise 0.1 deg per frame",
     _all(_no_bias_states, _datasheet_gyro, _attitude_q(0.1))),
    ("orbit_elements", "the 2024 set as mean elements (the check of the two below)", _orbit_raan(0.0)),
    ("orbit_raan_p45", "the 2024 set's node moved by +45 deg", _orbit_raan(45.0)),
    ("orbit_raan_m45", "the 2024 set's node moved by -45 deg", _orbit_raan(-45.0)),
    ("orbit_2017", "CanX-2's 2017 element set (beta 67 deg, no eclipse)", _orbit_2017),
    ("combined_small", "mag gain/bias + the small FSS residual (gap 0.97 mm, 0.5 px)",
     _all(_mag_gain_bias, _sun_truth(0.97, (0.5, -0.5)))),
    ("combined_cal", "mag gain/bias + FSS residual + aged ephemeris", _all(_mag_gain_bias, _sun_truth(0.9, (2.0, -2.0)), _ephemeris)),
    ("combined_cal_r", "combined_cal + R from sensor noise", _all(_mag_gain_bias, _sun_truth(0.9, (2.0, -2.0)), _ephemeris, _tight_r)),
    ("combined_cal_3deg", "combined_cal with the misalignment residual +-3 deg",
     _all(_mag_gain_bias, _sun_truth(0.9, (2.0, -2.0)), _ephemeris, lambda d: _mag_residual(d, distribution="uniform", low=-3, high=3))),
]


# --- flying and measuring ----------------------------------------------------------------------


def variant_data(change, duration_s: float) -> dict:
    """The reference's data with ``change`` applied, no requirements, ``duration_s`` long."""
    d = yaml.safe_load(SCENARIO.read_text())
    d["requirements"], d["simulation"]["duration_s"] = [], duration_s
    change(d)
    return d


def fly(data: dict, n_members: int):
    """Fly ``data`` as a campaign's first ``n_members`` members (their dispersions drawn as
    ``--monte-carlo`` draws them, verify.campaign); the signals."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "variant.yaml"
        path.write_text(yaml.safe_dump(copy.deepcopy(data), sort_keys=False))
        scenario = load_scenario(path)
        raw, marks = load_yaml(path)
        draws = draws_of(path, raw, marks, scenario, scenario.simulation.seed)
        members = [draws.scenario(m) for m in range(n_members)]
        built = build(scenario, path.parent, batch_size=n_members, members=members)
        return run_scenario(scenario, path, built=built)[1]


def measure(signals) -> dict:
    """Per-axis RMS over the run per member, per-axis RMS in eclipse and sunlight (members
    pooled), the largest per-axis error in eclipse, in degrees; the eclipse's share of the run."""
    err = np.degrees(signals["determination_error_b"])  # (N, T, 3)
    eclipse = signals["sunlit_fraction"][0] < 1.0 - 1e-9
    rms = np.sqrt(np.mean(err ** 2, axis=1))  # (N, 3)

    def pooled(mask):
        return np.sqrt(np.mean(err[:, mask, :] ** 2, axis=(0, 1))).tolist() if mask.any() else [float("nan")] * 3

    return {"rms_members_deg": rms.tolist(), "eclipse_rms_deg": pooled(eclipse), "sunlit_rms_deg": pooled(~eclipse),
            "eclipse_max_deg": float(np.abs(err[:, eclipse, :]).max()) if eclipse.any() else float("nan"),
            "eclipse_fraction": float(eclipse.mean()),
            "t_s": signals.t_s[::10].tolist(), "total_err_deg_member0": np.linalg.norm(err[0, ::10, :], axis=1).tolist(),
            "eclipse_mask": eclipse[::10].astype(int).tolist()}


def run(names: list[str], duration_s: float, n_members: int) -> None:
    """Fly the named variants one at a time and store their rows in RESULTS."""
    rows = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    for name, what, change in VARIANTS:
        if names and name not in names:
            continue
        started = time.perf_counter()
        try:
            row = measure(fly(variant_data(change, duration_s), n_members))
        except Exception as exc:  # a variant the tool refuses is reported, not hidden
            row = {"error": f"{type(exc).__name__}: {exc}"}
        rows[name] = row | {"what": what, "duration_s": duration_s, "members": n_members}
        print(f"{name}: {time.perf_counter() - started:.0f} s wall; "
              + (row.get("error") or "rms " + " ".join(f"{lo:.2f}-{hi:.2f}" for lo, hi in _ranges(row))), flush=True)
        FIGURES.mkdir(parents=True, exist_ok=True)
        RESULTS.write_text(json.dumps(rows))


def _ranges(row: dict) -> list[tuple[float, float]]:
    rms = np.array(row["rms_members_deg"])
    return list(zip(rms.min(axis=0), rms.max(axis=0)))


# --- the doc -----------------------------------------------------------------------------------


def table(rows: dict) -> list[str]:
    """One row per variant; "in band": how many (member, axis) RMS lie within the source's 2.3 deg +-25 %
    (SRC.CANX.DET's band), and how many lie above it."""
    lines = ["| variant | what it changes | RMS per axis over the run, x / y / z [deg] (members' range) | in band / above "
             "(of members x 3) | eclipse RMS x / y / z [deg] | sunlit RMS x / y / z [deg] | max in eclipse [deg] |",
             "|---|---|---|---|---|---|---|"]
    for name, what, _ in VARIANTS:
        row = rows.get(name)
        if row is None:
            lines.append(f"| {name} | {what} | not flown | | | | |")
        elif "error" in row:
            lines.append(f"| {name} | {what} | refused: {row['error']} | | | | |")
        else:
            per_axis = " / ".join(f"{lo:.2f}-{hi:.2f}" for lo, hi in _ranges(row))
            ecl = " / ".join(f"{v:.2f}" for v in row["eclipse_rms_deg"])
            sun = " / ".join(f"{v:.2f}" for v in row["sunlit_rms_deg"])
            rms = np.array(row["rms_members_deg"])
            inside = int(np.sum(np.abs(rms - SOURCE_DEG) <= 0.25 * SOURCE_DEG))
            above = int(np.sum(rms > 1.25 * SOURCE_DEG))
            lines.append(f"| {name} | {what} | {per_axis} | {inside} / {above} of {rms.size} | {ecl} | {sun} | "
                         f"{row['eclipse_max_deg']:.2f} |")
    return lines


#: the variants whose member-0 history the plot's lower panel shows
HISTORIES = ("reference", "sun_gap", "mag_believed_ideal", "combined_cal", "nobias_datasheet_q_att")


def plot(rows: dict) -> None:
    """Top: per-axis RMS (members' mean, range as bars) of every variant beside the source's
    2.3 deg. Bottom: member 0's total determination error against time for :data:`HISTORIES`,
    eclipses shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    flown = [(n, rows[n]) for n, _, _ in VARIANTS if n in rows and "error" not in rows[n]]
    fig, (ax, hist) = plt.subplots(2, 1, figsize=(13, 9))
    for k, colour in enumerate(("C0", "C1", "C2")):
        for i, (_, row) in enumerate(flown):
            rms = np.array(row["rms_members_deg"])[:, k]
            ax.errorbar(i + 0.2 * (k - 1), rms.mean(), yerr=[[rms.mean() - rms.min()], [rms.max() - rms.mean()]], marker="o",
                        color=colour, capsize=2, label="xyz"[k] + " axis" if i == 0 else None)
    ax.axhspan(SOURCE_DEG * 0.75, SOURCE_DEG * 1.25, color="C3", alpha=0.15, label="the source: about 2.3 deg (+-25 %)")
    ax.set_xticks(range(len(flown)), [n for n, _ in flown], rotation=40, ha="right")
    ax.set_yscale("log")
    ax.set_ylabel("RMS per axis over the run [deg]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ref = rows["reference"]
    t_h = np.array(ref["t_s"]) / 3600.0
    hist.fill_between(t_h, 0, 1, where=np.array(ref["eclipse_mask"]) > 0, color="0.85", transform=hist.get_xaxis_transform(),
                      label="eclipse")
    for name in HISTORIES:
        if name in rows and "error" not in rows[name]:
            hist.plot(np.array(rows[name]["t_s"]) / 3600.0, rows[name]["total_err_deg_member0"], lw=0.8, label=name)
    hist.set_yscale("log")
    hist.set_xlabel("time [h]")
    hist.set_ylabel("member 0: total determination error [deg]")
    hist.grid(alpha=0.3, which="both")
    hist.legend(fontsize=8, ncol=3)
    fig.suptitle("canx45_source variants: one candidate cause at a time (members' mean, bars: their range)")
    fig.tight_layout()
    fig.savefig(PLOT, dpi=100)


def render(rows: dict, conclusion: str) -> str:
    durations = sorted({(r["duration_s"], r["members"]) for r in rows.values()})
    runs = ", ".join(f"{d:g} s x {m} members" for d, m in durations)
    return "\n".join(["# CanX-4&5 determination: tracing the difference from the source (issue 21)", "",
                      f"Generated by `{COMMAND}` (the variants flown one after another in one process; `--only NAME ...` "
                      "re-flies some, `--render` only re-renders); see the script's docstring for the set-up. The conclusion "
                      "below the table is docs/canx_determination_trace_conclusion.md, written from these rows. Nothing "
                      "under adcs/ or verify/ changed; the reference scenario is not tuned.", "",
                      f"Runs: {runs}, the reference's seed and dispersions (member m draws the same residual and noise in "
                      "every variant). RMS over the run per member (SRC.CANX.DET.X/Y/Z's measure), the range over the "
                      "members; eclipse and sunlit RMS with the members pooled; max in eclipse: the largest per-axis error "
                      "(SRC.CANX.DET.ECLIPSE's measure). The source: no better than about 2.3 deg RMS per axis.", "",
                      *table(rows), "", "![variants](figures/validation/canx_determination_trace.png)", "", conclusion, ""])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=[], help="variants to fly (default: all)")
    parser.add_argument("--duration", type=float, default=11700.0)
    parser.add_argument("--members", type=int, default=8, help="members 0-3 are docs/validation.md's")
    parser.add_argument("--render", action="store_true", help="only render the doc and plot from the stored rows")
    args = parser.parse_args(argv)
    if not args.render:
        run(args.only, args.duration, args.members)
    rows = json.loads(RESULTS.read_text())
    plot(rows)
    conclusion_file = ROOT / "docs" / "canx_determination_trace_conclusion.md"
    DOC.write_text(render(rows, conclusion_file.read_text() if conclusion_file.exists() else ""))
    print(f"wrote {DOC.relative_to(ROOT)}, {PLOT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
