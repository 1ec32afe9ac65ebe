"""docs/ac17_sensitivity.md: how AC.17's thruster error at firing depends on the assumed target
adjustments (adcs/fsw/thrust_guidance.py) and on the wheels' torque lag (issue 21 item 5).

The source gives the adjustments' count (three, after 55 s) but neither their sizes nor their
times (reference section 11); the tool assumes a Rayleigh size of scale adjustment_std_deg per
phase (PCO 1.0 deg, reconfiguration 2.0, ATO 0.5) arriving at 55, 57 and 59 s, the thrusters
firing at 60 s. The source saw the pointing improve by about 1 deg without the wheels' lag. This
script flies scenarios/reference/canx45_source.yaml (the source's set-up) with

- the adjustment sizes scaled by 0, 0.25, 0.5, 1 and 2 (every phase's adjustment_std_deg), and
- the 55/57/59 s schedule shifted by -4, -2, 0 and +0.5 s (the firing stays at 60 s; +0.5 s is
  the latest the 59 s adjustment can move before the firing),

each with and without the torque lag (``torque_loop_settling_s: null``). Each timing's cases fly
as the members of one batch (a batch shares its schedule times), every case with the same four
noise draws (members 0-3: a case's difference from another is the settings', not the noise's)
and the nominal magnetometer calibration (no dispersion drawn). Each flight is the scenario's
first ``--duration`` seconds (default all 11,700 s: PCO, reconfiguration and ATO, 180 firings;
the kernel flies the 48 members in seconds). The firings' error (verify.report.findings,
AC.17's measure) gives the mean and std over the four draws' firings, the fraction within
5 deg, and the lag's effect on the mean per draw (paired: same noise with and without). Writes the table and docs/figures/validation/ac17_sensitivity.png.

Run: .venv/bin/python scripts/ac17_sensitivity.py [--duration 3900]
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from adcs.fly.build import build  # noqa: E402
from adcs.fly.run import load_scenario, run_scenario  # noqa: E402
from adcs.fsw.thrust_guidance import PHASE_PRESETS, ThrustGuidanceConfig  # noqa: E402
from verify.report.findings import findings  # noqa: E402

SCENARIO = ROOT / "scenarios" / "reference" / "canx45_source.yaml"
DOC = ROOT / "docs" / "ac17_sensitivity.md"
PLOT = ROOT / "docs" / "figures" / "validation" / "ac17_sensitivity.png"
COMMAND = ".venv/bin/python scripts/ac17_sensitivity.py"
SCALES = (0.0, 0.25, 0.5, 1.0, 2.0)
SHIFTS_S = (-4.0, -2.0, 0.0, 0.5)
NOISES = 4  # noise draws (members 0..3) per case
TODAY_TIMES_S = ThrustGuidanceConfig.model_fields["adjustment_times_s"].default


def variant(data: dict, scale: float, shift_s: float, lag: bool, duration_s: float) -> dict:
    """canx45_source's data with every phase's adjustment size scaled, the adjustment times
    shifted, the wheels' torque lag on or off, no requirements, ``duration_s`` long."""
    d = copy.deepcopy(data)
    d["requirements"], d["simulation"]["duration_s"] = [], duration_s
    d.pop("dispersions", None)
    for phase in d["flight_software"]["target_law"]["generator"]:
        phase["adjustment_std_deg"] = scale * PHASE_PRESETS[phase["phase"]]["adjustment_std_deg"]
        phase["adjustment_times_s"] = [t + shift_s for t in TODAY_TIMES_S]
    if not lag:
        for wheel in d["spacecraft"]["wheels"]:
            wheel["torque_loop_settling_s"] = None
    return d


def cases() -> list[dict]:
    """The sweep: sizes at today's timing, timings at today's size; each with and without lag."""
    grid = [(s, 0.0) for s in SCALES] + [(1.0, t) for t in SHIFTS_S if t != 0.0]
    return [{"scale": s, "shift_s": t, "lag": lag} for s, t in grid for lag in (True, False)]


def fly_sweep(duration_s: float) -> list[dict]:
    """Each timing's cases as the members of one batch (schedule times are shared by a batch),
    member 0's noise for all; each case's firing statistics."""
    data = yaml.safe_load(SCENARIO.read_text())
    todo = cases()
    for shift in sorted({c["shift_s"] for c in todo}):
        group = [c for c in todo if c["shift_s"] == shift]
        _fly_group(data, group, duration_s)
    return todo


def _fly_group(data: dict, group: list[dict], duration_s: float) -> None:
    """Fly ``group`` (one timing) as one batch, each case with NOISES noise draws (the same
    draws for every case), and add each case's firing statistics to it: mean and std over all
    its draws' firings, the fraction within 5 deg, and each draw's mean (``draw_means_deg``)."""
    with tempfile.TemporaryDirectory() as tmp:
        scenarios = []
        for k, case in enumerate(group):
            path = Path(tmp) / f"case{k}.yaml"
            path.write_text(yaml.safe_dump(variant(data, case["scale"], case["shift_s"], case["lag"], duration_s), sort_keys=False))
            scenarios += [load_scenario(path)] * NOISES
        started = time.perf_counter()
        built = build(scenarios[0], SCENARIO.parent, batch_size=len(scenarios), members=scenarios,
                      member_ids=list(range(NOISES)) * len(group))
        _, signals = run_scenario(scenarios[0], Path(tmp) / "case0.yaml", built=built)
        print(f"flew {len(scenarios)} members x {duration_s:g} s in {time.perf_counter() - started:.0f} s wall")
    for k, case in enumerate(group):
        draws = [findings(signals, member=k * NOISES + m)["firings"] for m in range(NOISES)]
        means = np.degrees([f["mean_rad"] for f in draws])
        second = np.array([f["std_rad"] ** 2 + f["mean_rad"] ** 2 for f in draws]) * np.degrees(1.0) ** 2  # E[x^2], deg^2
        case |= {"count": sum(f["count"] for f in draws), "mean_deg": float(means.mean()),
                 "std_deg": float(np.sqrt(second.mean() - means.mean() ** 2)), "draw_means_deg": means.tolist(),
                 "within_5deg_pct": 100.0 * float(np.mean([f["fraction_within_5deg"] for f in draws]))}


def _pair(rows: list[dict], scale: float, shift_s: float) -> tuple[dict, dict]:
    lag, nolag = (next(r for r in rows if r["scale"] == scale and r["shift_s"] == shift_s and r["lag"] == on) for on in (True, False))
    return lag, nolag


def render(rows: list[dict], duration_s: float) -> str:
    """The Markdown table (one row per setting: with lag, without, the lag's effect) and the answer."""
    lines = ["# AC.17's sensitivity to the assumed target adjustments and to the wheels' torque lag", "",
             f"Generated by `{COMMAND} --duration {duration_s:g}` (issue 21 item 5); see the script's docstring for the set-up.",
             "", f"scenarios/reference/canx45_source.yaml (the source's set-up, reference section 11), its first {duration_s:g} s "
             "(11,700 s: the PCO, reconfiguration and ATO phases), the nominal magnetometer calibration, every variant with the "
             "same four noise draws (members 0-3). The thruster error at firing is AC.17's measure. Sizes: every phase's "
             "adjustment_std_deg times the scale (today: PCO 1.0, reconfiguration 2.0, ATO 0.5 deg); timing: the 55/57/59 s "
             "adjustments shifted, the firing at 60 s.", "",
             "| scale | shift [s] | firings (all draws) | with lag: mean / std [deg] | within 5 deg [%] | no lag: mean / std [deg] "
             "| within 5 deg [%] | lag's effect on the mean [deg]: mean (draws' range) |",
             "|---|---|---|---|---|---|---|---|"]
    for scale, shift in [(s, 0.0) for s in SCALES] + [(1.0, t) for t in SHIFTS_S if t != 0.0]:
        lag, nolag = _pair(rows, scale, shift)
        effect = np.array(lag["draw_means_deg"]) - np.array(nolag["draw_means_deg"])
        lines.append(f"| {scale:g} | {shift:+g} | {lag['count']} | {lag['mean_deg']:.2f} / {lag['std_deg']:.2f} | "
                     f"{lag['within_5deg_pct']:.1f} | {nolag['mean_deg']:.2f} / {nolag['std_deg']:.2f} | {nolag['within_5deg_pct']:.1f} | "
                     f"{effect.mean():+.2f} ({effect.min():+.2f} to {effect.max():+.2f}) |")
    lines += ["", "![AC.17 sensitivity](figures/validation/ac17_sensitivity.png)", ""]
    return "\n".join(lines)


def plot(rows: list[dict]) -> None:
    """Mean (+- std) firing error against the adjustment scale and against the timing shift, lag
    on and off; and the lag's effect on the mean against the scale beside the source's ~1 deg."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, key, pick, label in ((axes[0], "scale", lambda r: r["shift_s"] == 0.0, "adjustment size (x today's)"),
                                 (axes[1], "shift_s", lambda r: r["scale"] == 1.0, "adjustment times shifted [s] (firing at 60 s)")):
        for lag, colour in ((True, "C0"), (False, "C1")):
            sel = sorted((r for r in rows if pick(r) and r["lag"] == lag), key=lambda r: r[key])
            x = np.array([r[key] for r in sel]) + (0.0 if lag else 0.02 * (1 if key == "scale" else 5))
            ax.errorbar(x, [r["mean_deg"] for r in sel], yerr=[r["std_deg"] for r in sel], marker="o", capsize=3, color=colour,
                        label="with the wheels' torque lag" if lag else "without it")
        ax.axhline(5.0, color="0.5", lw=0.8, ls="--")
        ax.set_xlabel(label)
        ax.set_ylabel("thruster error at firing: mean +- std [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend()
    effects = [np.array(_pair(rows, s, 0.0)[0]["draw_means_deg"]) - np.array(_pair(rows, s, 0.0)[1]["draw_means_deg"]) for s in SCALES]
    mean = np.array([e.mean() for e in effects])
    axes[2].errorbar(SCALES, mean, yerr=[mean - [e.min() for e in effects], [e.max() for e in effects] - mean], marker="o",
                     capsize=3, color="C2", label="tool: mean of the 4 paired draws (their range)")
    axes[2].axhspan(0.75, 1.25, color="C3", alpha=0.15, label="the source: about 1 deg (+-25 %)")
    axes[2].axhline(0.0, color="0.5", lw=0.8)
    axes[2].set_xlabel("adjustment size (x today's)")
    axes[2].set_ylabel("mean firing error: with lag - without [deg]")
    axes[2].legend(loc="upper left")
    axes[2].grid(alpha=0.3)
    fig.suptitle("AC.17 (canx45_source, 180 firings x 4 draws): the assumed adjustments against the wheels' lag")
    fig.tight_layout()
    PLOT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(PLOT, dpi=100)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=11700.0, help="seconds of canx45_source to fly (default: all of it)")
    args = parser.parse_args(argv)
    rows = fly_sweep(args.duration)
    plot(rows)
    DOC.write_text(render(rows, args.duration) + answer(rows))
    print(f"wrote {DOC.relative_to(ROOT)} and {PLOT.relative_to(ROOT)}")
    return 0


def answer(rows: list[dict]) -> str:
    """The lag question from the rows: the lag's effect on the mean at each size (today's
    timing), over the noise draws (their mean and range: each draw is paired, same noise)."""
    parts, near = [], []
    for s in SCALES:
        lag, nolag = _pair(rows, s, 0.0)
        effect = np.array(lag["draw_means_deg"]) - np.array(nolag["draw_means_deg"])
        parts.append(f"{effect.mean():+.2f} deg at scale {s:g} (draws {effect.min():+.2f} to {effect.max():+.2f})")
        if 0.75 <= effect.mean() <= 1.25:
            near.append(s)
    verdict = (f"within the source's ~1 deg (+-25 %) at scale {', '.join(f'{s:g}' for s in near)}" if near
               else "nowhere near the source's ~1 deg (+-25 %) at any of these sizes")
    today = [_pair(rows, s, 0.0)[0]["mean_deg"] for s in SCALES]
    effects_today = _pair(rows, 1.0, 0.0)
    share = (effects_today[0]["mean_deg"] - effects_today[1]["mean_deg"]) / effects_today[0]["mean_deg"]
    lag_everywhere = [r["mean_deg"] - n["mean_deg"] for r, n in (_pair(rows, c["scale"], c["shift_s"]) for c in rows if c["lag"])]
    settling_s = yaml.safe_load(SCENARIO.read_text())["flight_software"]["controller"]["settling_time_s"]
    reproduced = any(0.75 <= e <= 1.25 for e in lag_everywhere)
    slope, intercept = np.polyfit(SCALES, today, 1)
    early, late = (_pair(rows, 1.0, t)[0]["mean_deg"] for t in (min(SHIFTS_S), 0.0))
    return ("\n## Does removing the lag improve the pointing by about 1 deg?\n\n"
            f"Removing the wheels' torque lag changes the mean firing error by {'; '.join(parts)} "
            f"(positive: better without the lag): {verdict}.\n\n"
            "What sets the error instead: with the lag, the mean grows in proportion to the adjustment size "
            f"({intercept:.2f} deg + {slope:.2f} deg per unit of today's size, least squares over the five sizes), and with "
            f"today's size it falls from {late:.2f} to {early:.2f} deg when the adjustments come {-min(SHIFTS_S):g} s earlier. "
            f"The error at firing is the part of the last adjustments the attitude loop has not yet followed (its {settling_s:g} s "
            "design settling time against the 1-5 s between the adjustments and the firing); at today's size and timing the "
            f"wheels' torque loop adds {100 * share:.0f} % of the error. The lag's effect over every size and timing flown: "
            f"{min(lag_everywhere):+.2f} to {max(lag_everywhere):+.2f} deg, "
            + ("within" if reproduced else "never within") + " the source's ~1 deg (+-25 %).\n")

if __name__ == "__main__":
    sys.exit(main())
