"""Plots of a run: the evidence of each requirement (from its description), and the standard
run plots (environment, sensors, estimation). ``path`` may be a file name or a binary stream."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402

from adcs.core.signals import Signals  # noqa: E402
from adcs.core.units import from_si  # noqa: E402
from verify.verdicts import Verdict  # noqa: E402
from verify.windows import intervals  # noqa: E402

#: how a signal's SI unit is shown on a plot axis
DISPLAY_UNIT = {"rad": "deg", "rad/s": "deg/s", "N m": "mN m", "N m s": "mN m s", "T": "uT"}
COLOURS = {"pass": "tab:green", "fail": "tab:red", "untested": "tab:orange", "error": "tab:purple"}


def save_png(fig, path, *, dpi: int) -> None:
    """Write ``fig`` to ``path`` (a file name or a binary stream) as a PNG at ``dpi``, and close it.
    A constrained-layout figure is laid out once, at that dpi, and then saved as laid out:
    ``savefig`` would lay it out twice (a draw to lay it out, then the rendering draw, which
    lays it out again), the larger part of a run's figure time."""
    engine = fig.get_layout_engine()
    if engine is not None:
        fig.set_dpi(dpi)
        engine.execute(fig)
        fig.set_layout_engine(None)  # (None, not "none": savefig's layout draw runs for any engine)
    fig.savefig(path, dpi=dpi, format="png")
    plt.close(fig)


def vertical_lines(ax, xs, *, label: str | None = None, **style) -> None:
    """A vertical line across ``ax`` at each x (data units), as one collection: hundreds of
    ``axvline`` artists cost more to draw than the rest of a figure."""
    if len(xs):
        ax.vlines(xs, 0.0, 1.0, transform=ax.get_xaxis_transform(), label=label, **style)


def vertical_spans(ax, spans, *, label: str | None = None, **style) -> None:
    """A band across ``ax`` over each (start, end) in data units, as one collection (the
    ``axvspan`` of many spans at once); x limits take the spans in, y limits stay."""
    if not len(spans):
        return
    ax.add_collection(PolyCollection([[(a, 0.0), (a, 1.0), (b, 1.0), (b, 0.0)] for a, b in spans],
                                     transform=ax.get_xaxis_transform(), label=label, **style), autolim=False)
    ax.update_datalim([(min(a for a, _ in spans), 0.0), (max(b for _, b in spans), 0.0)], updatey=False)
    ax.autoscale_view(scaley=False)


def plot_requirement(v: Verdict, signals: Signals, path, *, scenario_name: str) -> None:
    """The evidence of verdict ``v`` (of member ``v.member``) from its description alone
    (verify.evaluate puts it in ``v.evidence``, the metric its ``overlays``): the signal the
    metric saw over time, the scope shaded and the judged segment darker, eclipses, trigger
    events, the limit (a level of the signal), the metric's bound or bands, deadlines, spans and
    per-event markers, the worst point annotated; a histogram of per-event values beside it."""
    ev = v.evidence
    per_event = ev.get("per_event", [])
    wide = len(per_event) >= 3
    fig = plt.figure(figsize=(12 if wide else 9.5, 5.2), layout="constrained")
    grid = fig.add_gridspec(1, 2 if wide else 1, width_ratios=[3, 1] if wide else [1])
    ax = fig.add_subplot(grid[0, 0])
    title = f"{scenario_name} - {v.id}: {v.verdict.upper()}"
    if v.value is not None:
        title += f"  (value {v.value:.4g} {v.unit}, limit {v.comparison} {v.limit:.4g} {v.unit}, margin {v.margin:+.3g} {v.unit})"
    if signals.n_members > 1 or v.member:
        title += f"  member {v.member}"
    ax.set_title(title, fontsize=9.5, color=COLOURS[v.verdict])
    fig.suptitle(f"{v.text}\n{v.statement}", fontsize=8.5, style="italic")
    if "series_si" not in ev:
        ax.text(0.5, 0.5, v.note or "no signal", ha="center", va="center", transform=ax.transAxes, wrap=True)
        ax.set_axis_off()
        save_png(fig, path, dpi=110)
        return
    t = signals.t_s
    unit = _display_unit(v, ev)
    y = from_si(np.asarray(ev["series_si"], dtype=float), unit)
    _draw_signal_and_scope(ax, v, signals, y, unit)
    _draw_overlays(ax, v, ev, unit)
    _frame(ax, t, y, ev, unit)
    if ev.get("overlays", {}).get("bands") and y.ndim == 1:
        _band_inset(ax, t, y, ev["overlays"], unit)
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=7, ncol=5, frameon=False)
    if wide:
        _per_event_histogram(fig.add_subplot(grid[0, 1]), v, per_event)
    save_png(fig, path, dpi=110)


def _draw_signal_and_scope(ax, v: Verdict, signals: Signals, y: np.ndarray, unit: str) -> None:
    """The signal the metric saw, the scope shaded (unless the whole run), the worst segment
    darker, and the eclipses."""
    ev, t = v.evidence, signals.t_s
    if y.ndim == 1:
        ax.plot(t, y, color="tab:blue", lw=1.2, label=f"{v.signal} [{unit}]")
    else:
        for j in range(y.shape[1]):
            ax.plot(t, y[:, j], lw=1.0, label=f"{v.signal}[{j}] [{unit}]")
    ax.set_ylabel(f"{v.signal} [{unit}]")
    scope = ev.get("scope", [])
    if scope != [(float(t[0]), float(t[-1]))]:  # shade the scope unless it is the whole run
        vertical_spans(ax, scope, color="tab:blue", alpha=0.08, zorder=0, lw=0, label="scope")
    worst_seg = ev.get("worst_segment")
    segments = ev.get("segments", [])
    if worst_seg is not None and len(segments) > 1:
        vertical_spans(ax, segments[worst_seg], color="tab:blue", alpha=0.18, zorder=0, lw=0, label="worst segment")
    if "sunlit_fraction" in signals:
        shade_eclipses(ax, t, signals["sunlit_fraction"][0])


def _draw_overlays(ax, v: Verdict, ev: dict, unit: str) -> None:
    """Triggers, the limit as a level, the metric's bound, bands, deadlines, spans, per-event
    markers and marks, and the worst point annotated."""
    o = ev.get("overlays", {})
    triggers = ev.get("triggers", [])
    framed = len(o.get("windows", [])) > 3  # the axes will frame one window (_frame)
    if len(triggers) <= 40 or framed:  # more across the whole run would hide the signal
        vertical_lines(ax, triggers, color="k", lw=0.6, ls=":", label="trigger")
    if ev.get("level") and ev.get("metric_unit") == "signal":
        ax.axhline(from_si(ev["limit_si"], unit), color="tab:red", ls="--", lw=1.2, label=f"limit {v.limit:.4g} {v.unit}")
    if "bound" in o:
        ax.axhline(from_si(o["bound"], unit), color="tab:green", ls="--", lw=1.2, label=f"bound {from_si(o['bound'], unit):.3g} {unit}")
    for i, (band, a, b) in enumerate(o.get("bands", [])):
        ax.hlines(from_si(band, unit), a, b, colors="tab:green", linestyles="--", label="settling band" if i == 0 else None)
    vertical_lines(ax, [deadline for _, deadline in o.get("deadlines", [])], color="tab:red", lw=0.9, ls="--",
                   label=f"limit ({v.limit:.4g} {v.unit} after trigger)")
    spans = o.get("spans", [])
    vertical_spans(ax, [(a, b) for a, b, _ in spans], color="tab:orange", alpha=0.25, lw=0, label=spans[0][2] if spans else None)
    if o.get("markers"):
        mt, mv = zip(*o["markers"])
        ax.plot(mt, from_si(np.array(mv), unit), "o", ms=3.5, color="tab:red", label="value at each event")
    for tm, label in o.get("marks", []):
        ax.axvline(tm, color="tab:green", lw=1.1, label=label)
    worst_t = ev.get("worst_time_s")
    if worst_t is not None and "worst_value_si" in ev and not o.get("marks"):
        wy = from_si(ev["worst_value_si"], unit)
        ax.annotate(f"worst: {wy:.3g} {unit} at t = {worst_t:g} s", (worst_t, wy), xytext=(10, 14), textcoords="offset points",
                    fontsize=8, arrowprops={"arrowstyle": "->", "lw": 0.8})
        ax.plot([worst_t], [wy], "*", ms=10, color="tab:red")


def _frame(ax, t: np.ndarray, y: np.ndarray, ev: dict, unit: str) -> None:
    """The axes' limits: the worst of many windows, else the run, with a narrower scope's values
    (and a short scope's span) framed."""
    o = ev.get("overlays", {})
    scope = ev.get("scope", [])
    windows = o.get("windows", [])
    worst_t = ev.get("worst_time_s")
    if len(windows) > 3 and worst_t is not None:
        # many triggers: frame the worst (a guidance sequence of 90 slews is unreadable whole)
        a, b = next((w for w in windows if w[0] == worst_t), windows[0])
        lo, hi = max(float(t[0]), a - 0.3 * (b - a)), b
        ax.set_xlim(lo, hi)
        shown = (t >= lo) & (t <= hi)
        if y.ndim == 1 and shown.any():
            ax.set_ylim(0, float(np.nanmax(y[shown])) * 1.1 or 1.0)
        ax.text(0.99, 0.02, f"the worst of {len(windows)} windows (trigger at t = {a:g} s)", ha="right", va="bottom",
                transform=ax.transAxes, fontsize=8, color="0.3")
        return
    ax.set_xlim(t[0], t[-1])
    inside = np.zeros(t.size, dtype=bool)
    for a, b in scope:
        inside |= (t >= a) & (t <= b)
    if scope != [(float(t[0]), float(t[-1]))] and inside.any():
        # a narrower scope: frame the values it judged (a slew outside it would flatten them)
        levels = [from_si(ev["limit_si"], unit)] if ev.get("level") and ev.get("metric_unit") == "signal" else []
        levels += [from_si(o["bound"], unit)] if "bound" in o else []
        lo, hi = np.nanmin(y[inside]), np.nanmax(y[inside])
        lo, hi = min([lo] + levels), max([hi] + levels)
        pad = 0.1 * (hi - lo) or 1.0
        ax.set_ylim(lo - pad, hi + pad)
        a, b = scope[0][0], scope[-1][1]
        if b - a < 0.5 * (t[-1] - t[0]):  # a short scope: frame it, with some context either side
            ax.set_xlim(max(float(t[0]), a - 0.15 * (b - a)), min(float(t[-1]), b + 0.15 * (b - a)))


def _band_inset(ax, t: np.ndarray, y: np.ndarray, o: dict, unit: str) -> None:
    """A zoom on the settling bands, with the deadlines."""
    band_top = from_si(max(b for b, _, _ in o["bands"]), unit)
    inset = ax.inset_axes([0.55, 0.4, 0.42, 0.33])
    inset.plot(t, y, color="tab:blue", lw=1.0)
    for band, a, b in o["bands"]:
        inset.hlines(from_si(band, unit), a, b, colors="tab:green", linestyles="--")
    vertical_lines(inset, [deadline for _, deadline in o.get("deadlines", [])], color="tab:red", lw=0.8, ls="--")
    inset.set_ylim(0, 3 * band_top)
    inset.set_xlim(*ax.get_xlim())
    inset.set_title("zoom on the band", fontsize=7)
    inset.tick_params(labelsize=7)


def _per_event_histogram(hx, v: Verdict, per_event: list) -> None:
    """The per-event values against the limit."""
    values = from_si(np.array([val for _, val in per_event]), v.unit)
    hx.hist(values, bins=min(30, max(5, len(values) // 3)), color="tab:blue", alpha=0.8)
    hx.axvline(v.limit, color="tab:red", ls="--", label=f"limit {v.limit:.4g} {v.unit}")
    hx.set_xlabel(f"per event [{v.unit}]")
    hx.set_ylabel("events")
    hx.set_title(f"{len(values)} events", fontsize=9)
    hx.legend(fontsize=7)
    hx.grid(True, alpha=0.3)


def _display_unit(v: Verdict, ev: dict) -> str:
    """The unit the signal is drawn in: the limit's when the limit is a level of the signal, else
    the metric's bound or band unit, else the usual unit of the signal's quantity."""
    if ev.get("metric_unit") == "signal":
        return v.unit
    return ev.get("bound_unit") or DISPLAY_UNIT.get(ev["signal_unit"], ev["signal_unit"])


def shade_eclipses(ax, t_s, sunlit, *, label=True):
    """Umbra dark, penumbra light, from the sunlit fraction (1 sun, 0 umbra)."""
    dt = float(t_s[1] - t_s[0]) if t_s.size > 1 else 0.0
    for mask, colour, name in ((sunlit < 1e-9, "0.55", "umbra"), ((sunlit > 1e-9) & (sunlit < 1 - 1e-9), "0.8", "penumbra")):
        spans = [(a, min(b + dt, float(t_s[-1]))) for a, b in intervals(t_s, mask)]  # each to the next sample: no gaps
        vertical_spans(ax, spans, color=colour, alpha=0.5, lw=0, zorder=0, label=name if label else None)


def plot_campaign(batch, path, *, scenario_name: str) -> None:
    """A campaign's requirement: the histogram of the members' values, the limit, the worst
    member; the pass fraction with its Clopper-Pearson 95 % interval in the title
    (verify.statistics)."""
    from verify.statistics import clopper_pearson

    members = batch.members
    values = np.array([v.value for v in members if v.value is not None], dtype=float)
    w, first = batch.worst, members[0]
    n, k = len(members), batch.n_passed
    lo, hi = clopper_pearson(k, n)
    fig, ax = plt.subplots(figsize=(8.5, 4.6), layout="constrained")
    if values.size:
        ax.hist(values, bins=min(50, max(10, int(np.sqrt(values.size)) * 2)), color="tab:blue", alpha=0.75,
                label=f"{values.size} members with a value")
    ax.axvline(first.limit, color="k", ls="--", lw=1.2, label=f"limit {first.comparison} {first.limit:.4g} {first.unit}")
    if w.value is not None:
        ax.axvline(w.value, color=COLOURS[w.verdict], lw=1.2, label=f"worst: member {w.member}, {w.value:.4g} {w.unit}")
    lost = n - values.size
    ax.set_xlabel(f"{first.metric} of {first.signal} [{first.unit}]")
    ax.set_ylabel("members")
    ax.set_title(f"{scenario_name} - {first.id}: {batch.verdict.upper()}  {k}/{n} pass "
                 f"({100 * k / n:.1f} %, 95 % interval {100 * lo:.1f}-{100 * hi:.1f} %)"
                 + (f"; {lost} without a value" if lost else ""), fontsize=9.5, color=COLOURS[batch.verdict])
    fig.suptitle(f"{first.text}\n{first.statement}", fontsize=8.5, style="italic")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save_png(fig, path, dpi=110)


def plot_sensitivity(doc: dict, unit: str, *, scenario_name: str) -> bytes:
    """A sensitivity analysis (verify.sensitivity) as PNG bytes: per parameter, ranked top down,
    Sobol's S1 and ST with their bootstrap 95 % intervals, or Morris' mu_star and sigma (in the
    requirement's unit); the share the dispersions explain in the title."""
    import io

    params = doc["parameters"]
    names = [p["parameter"] for p in params]
    sobol = doc["method"] == "sobol"
    bars = ([("S1", "S1_conf", "tab:blue"), ("ST", "ST_conf", "tab:red")] if sobol
            else [("mu_star", None, "tab:blue"), ("sigma", None, "tab:orange")])
    fig, ax = plt.subplots(figsize=(8.5, 1.6 + 0.42 * len(params)), layout="constrained")
    y = np.arange(len(params))
    for j, (key, conf, colour) in enumerate(bars):
        v = np.array([np.nan if p[key] is None else p[key] for p in params], dtype=float)
        err = None if conf is None else np.array([0.0 if p[conf] is None else p[conf] for p in params], dtype=float)
        ax.barh(y + (j - 0.5) * 0.38, v, height=0.38, xerr=err, color=colour, alpha=0.8, capsize=3,
                label=key + (" (95 % interval)" if conf else f" [{unit}]"))
    ax.set_yticks(y, names, fontsize=8)
    ax.invert_yaxis()
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("Sobol index (share of the variance)" if sobol else f"elementary effect [{unit}]")
    e = doc["explained_by_dispersions"]
    share = "the value does not vary" if e is None else f"{100 * e:.1f} % of the variance from the dispersions, {100 * (1 - e):.1f} % noise"
    ax.set_title(f"{scenario_name} - {doc['requirement']}: {doc['method']}, {doc['samples']} flights (base sample "
                 f"{doc['base_samples']})\n{share}", fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    buffer = io.BytesIO()
    save_png(fig, buffer, dpi=110)
    return buffer.getvalue()


def plot_environment(signals: Signals, path: Path, *, scenario_name: str, member: int = 0) -> Path:
    """Disturbance torque magnitudes over the run with eclipses shaded; field, altitude and
    ground track below. Needs the environment channels (a scenario with an orbit)."""
    t = signals.t_s
    sunlit = signals["sunlit_fraction"][0]
    fig = plt.figure(figsize=(11, 8.5), layout="constrained")
    grid = fig.add_gridspec(3, 2, height_ratios=[1.4, 1, 1.1])
    ax = fig.add_subplot(grid[0, :])
    for name, colour in (("gravity_gradient", "tab:blue"), ("aero", "tab:orange"), ("srp", "tab:green"), ("magnetic", "tab:red")):
        mag = np.linalg.norm(signals[f"torque_{name}_b"][member], axis=-1)
        if np.any(mag > 0):
            ax.semilogy(t, mag * 1e6, color=colour, lw=1.2, label=f"{name.replace('_', ' ')} (max {mag.max() * 1e6:.3g} uN m)")
    shade_eclipses(ax, t, sunlit)
    ax.set_ylabel("|torque| [uN m]")
    ax.set_title(f"{scenario_name}: disturbance torques in the body frame (eclipses shaded)", fontsize=10)
    ax.legend(loc="lower right", fontsize=8, ncol=3)
    ax.grid(True, which="both", alpha=0.3)
    ax.set_xlim(t[0], t[-1])

    ax_b = fig.add_subplot(grid[1, :], sharex=ax)
    ax_b.plot(t, np.linalg.norm(signals["b_i"][0], axis=-1) * 1e6, color="tab:purple", lw=1.2, label="|B| IGRF-14")
    ax_b.set_ylabel("|B| [uT]")
    ax_alt = ax_b.twinx()
    ax_alt.plot(t, signals["altitude"][0] / 1e3, color="0.3", lw=1.0, ls="--", label="altitude")
    ax_alt.set_ylabel("altitude [km]")
    shade_eclipses(ax_b, t, sunlit, label=False)
    ax_b.set_xlabel("time [s]")
    ax_b.grid(True, alpha=0.3)
    lines = ax_b.get_legend_handles_labels()[0] + ax_alt.get_legend_handles_labels()[0]
    ax_b.legend(lines, [l.get_label() for l in lines], loc="upper right", fontsize=8)

    ax_g = fig.add_subplot(grid[2, 0])
    lat, lon = np.rad2deg(signals["latitude"][0]), np.rad2deg(signals["longitude"][0])
    # one RGBA row per sample (matplotlib would parse a colour name per sample: a second per orbit)
    ax_g.scatter(lon, lat, c=np.where((sunlit > 0.5)[:, None], to_rgba("gold"), to_rgba("midnightblue")), s=2)
    ax_g.set_xlim(-180, 180)
    ax_g.set_ylim(-90, 90)
    ax_g.set_xlabel("longitude [deg]")
    ax_g.set_ylabel("latitude [deg]")
    ax_g.set_title("ground track (gold: sunlit, blue: eclipse)", fontsize=9)
    ax_g.grid(True, alpha=0.3)

    ax_p = fig.add_subplot(grid[2, 1])
    for name, style in (("thruster", "tab:blue"), ("gps_antenna", "tab:gray")):
        key = f"pointing_error_{name}"
        if key in signals:
            ax_p.semilogy(t, np.maximum(np.rad2deg(signals[key][member]), 1e-6), color=style, lw=1.0, label=key)
    shade_eclipses(ax_p, t, sunlit, label=False)
    ax_p.set_xlabel("time [s]")
    ax_p.set_ylabel("pointing error [deg]")
    ax_p.set_title("pointing errors", fontsize=9)
    ax_p.grid(True, which="both", alpha=0.3)
    if ax_p.get_legend_handles_labels()[0]:
        ax_p.legend(fontsize=8)
    save_png(fig, path, dpi=100)
    return path


def _angle_deg(u, v):
    """Angle (deg) between row vectors."""
    return np.rad2deg(np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1)))


def _sensor_panels(signals: Signals, member: int):
    """(title, y label, [(label, values with NaN where invalid)]) for each fitted sensor or actuator."""
    panels = []
    valid = lambda name: signals[name][member] > 0  # noqa: E731
    if "omega_b_meas" in signals:
        err = np.rad2deg(signals["omega_b_meas"][member] - signals["omega_b_true"][member])
        bias = np.rad2deg(signals["gyro_bias_b"][member])
        panels.append(("gyros: reading - truth, and the true bias", "deg/s",
                       [(f"error {a}", err[:, i]) for i, a in enumerate("xyz")] + [(f"bias {a}", bias[:, i]) for i, a in enumerate("xyz")]))
    if "b_b_meas" in signals:
        ok = valid("mag_valid")
        err = np.where(ok[:, None], 1e6 * (signals["b_b_meas"][member] - signals["b_b_true"][member]), np.nan)
        panels.append(("magnetometer: processed field - truth (gaps: radios on)", "uT",
                       [(f"error {a}", err[:, i]) for i, a in enumerate("xyz")]))
    if "q_bi_meas" in signals:
        err = np.where(valid("st_valid"), np.rad2deg(signals["st_error"][member]) * 3600.0, np.nan)
        panels.append(("star tracker: attitude error (gaps: excluded)", "arcsec", [("error", err)]))
    if "sun_b_meas" in signals:
        ok = valid("sun_meas_valid")
        err = np.where(ok, _angle_deg(signals["sun_b_meas"][member], signals["sun_b_true"][member]), np.nan)
        sunlit = signals["sunlit_fraction"][0] > 0.5
        wrong = np.where((signals["css_selection_correct"][member] > 0) | ~sunlit, np.nan, 0.0)
        panels.append(("sun sensors: FSS vector error (gaps: eclipse or out of view; marks: in sunlight the CSS chose another face)",
                       "deg", [("FSS error", err), ("wrong CSS selection", wrong)]))
    speed, meas = signals["wheel_speed"][member], signals["wheel_speed_meas"][member]
    panels.append(("wheels: true speed (lines) and tachometer (dots)", "rad/s",
                   [(f"wheel {i + 1}", speed[:, i]) for i in range(speed.shape[1])]
                   + [(f"tach {i + 1}", meas[:, i]) for i in range(meas.shape[1])]))
    if "dipole_b" in signals:
        dipole = signals["dipole_b"][member]
        panels.append(("magnetorquers: dipole", "A m^2", [(f"m {a}", dipole[:, i]) for i, a in enumerate("xyz")]))
    return panels


def plot_sensors(signals: Signals, path: Path, *, scenario_name: str, member: int = 0) -> Path:
    """One panel per fitted sensor (its reading against its truth), the wheels and the
    magnetorquers, eclipses shaded where there is an orbit."""
    panels = _sensor_panels(signals, member)
    t = signals.t_s
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, 2.3 * len(panels) + 0.6), sharex=True, layout="constrained", squeeze=False)
    for ax, (title, unit, series) in zip(axes[:, 0], panels):
        for label, values in series:
            dots = label.startswith(("tach", "wrong", "bias"))
            if label.startswith("wrong"):
                ax.plot(t, values, "v", color="tab:red", ms=3, label=label)
            elif dots:
                ax.plot(t, values, ".", ms=1.5, label=label)
            else:
                ax.plot(t, values, lw=0.8, label=label)
        if "sunlit_fraction" in signals:
            shade_eclipses(ax, t, signals["sunlit_fraction"][0], label=False)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(f"[{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=6, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 0].set_xlim(t[0], t[-1])
    fig.suptitle(f"{scenario_name}: sensors and actuators (member {member})", fontsize=10)
    save_png(fig, path, dpi=100)
    return path


def onboard_errors(signals: Signals) -> list[tuple[str, np.ndarray]]:
    """(label, values) of the on-board models' errors against the truth (adcs.fsw.ephemeris):
    the field |b_onboard - b| in nT and its direction in arcsec, the sun direction in arcsec, the
    position |r_onboard - r| in km; empty without an orbit."""
    if "b_i_onboard" not in signals:
        return []
    b_ob, b = signals["b_i_onboard"][0], signals["b_i"][0]
    return [("field |db| [nT]", 1e9 * np.linalg.norm(b_ob - b, axis=-1)),
            ("field direction [arcsec]", 3600.0 * _angle_deg(b_ob, b)),
            ("sun direction [arcsec]", 3600.0 * _angle_deg(signals["sun_i_onboard"][0], signals["sun_i"][0])),
            ("position |dr| [km]", 1e-3 * np.linalg.norm(signals["r_i_onboard"][0] - signals["r_i"][0], axis=-1))]


def _draw_onboard_errors(ax, t, signals: Signals) -> None:
    errors = onboard_errors(signals)
    for label, values in errors:
        ax.semilogy(t, np.maximum(values, 1e-3), lw=0.8, label=label)
    if not errors:
        ax.text(0.5, 0.5, "no orbit: no on-board ephemeris", ha="center", va="center", transform=ax.transAxes,
                fontsize=9, color="0.3")
    ax.set_title("the flight software's on-board models against the truth (the filter's references)", fontsize=9)


def plot_estimation(signals: Signals, path: Path, *, scenario_name: str, member: int = 0) -> Path:
    """The EKF against the truth: attitude error per body axis with the filter's 3-sigma bounds,
    the gyro-bias error with its bounds, NEES against its chi-square 99 % band, the sensors the
    filter used, and the errors of its on-board field, sun and orbit; eclipses shaded."""
    from scipy import stats

    t = signals.t_s
    err_b = np.degrees(signals["determination_error_b"][member])
    sigma = np.degrees(np.sqrt(signals["covariance_diag"][member]))
    bias_err = np.degrees(signals["gyro_bias_b"][member] - signals["gyro_bias_est"][member]) if "gyro_bias_b" in signals else None
    nees = signals["nees"][member]
    n_states = 9 if np.any(sigma[:, 6:] > 0) else 6
    fig, axes = plt.subplots(5, 1, figsize=(11, 12), sharex=True, layout="constrained")
    for j, colour in enumerate(("tab:blue", "tab:orange", "tab:green")):
        axes[0].plot(t, err_b[:, j], lw=0.8, color=colour, label=f"{'xyz'[j]} error")
        axes[0].fill_between(t, -3 * sigma[:, 3 + j], 3 * sigma[:, 3 + j], color=colour, alpha=0.12, lw=0)
    axes[0].plot(t, np.degrees(signals["determination_error"][member]), lw=1.0, color="k", label="angle")
    axes[0].set_ylabel("[deg]")
    axes[0].set_title("determination error (true minus estimated attitude, body axes) and 3-sigma of the filter", fontsize=9)
    if bias_err is not None:
        for j, colour in enumerate(("tab:blue", "tab:orange", "tab:green")):
            axes[1].plot(t, bias_err[:, j], lw=0.8, color=colour, label=f"{'xyz'[j]}")
            axes[1].fill_between(t, -3 * sigma[:, 6 + j], 3 * sigma[:, 6 + j], color=colour, alpha=0.12, lw=0)
    else:
        axes[1].text(0.5, 0.5, "no gyros fitted: the filter has no bias states", ha="center", va="center",
                     transform=axes[1].transAxes, fontsize=9, color="0.3")
    axes[1].set_ylabel("[deg/s]")
    axes[1].set_title("gyro-bias error and 3-sigma", fontsize=9)
    lo, hi = stats.chi2.ppf([0.005, 0.995], n_states)
    axes[2].semilogy(t, np.maximum(nees, 1e-3), ".", ms=1.5, color="tab:blue", label="NEES")
    axes[2].axhspan(lo, hi, color="tab:green", alpha=0.12, label=f"chi-square {n_states} dof, 99 %")
    axes[2].set_title("normalised estimation error squared", fontsize=9)
    used = signals["sensors_used"][member].astype(int)
    for bit, name in enumerate(("gyro", "magnetometer", "sun sensors", "star tracker")):
        on = (used >> bit) & 1
        if on.any():
            axes[3].plot(t[on == 1], np.full(int(on.sum()), bit), "|", ms=6, label=name)
    axes[3].set_yticks(range(4), ["gyro", "magnetometer", "sun sensors", "star tracker"])
    axes[3].set_title("sensors the filter used", fontsize=9)
    _draw_onboard_errors(axes[4], t, signals)
    for ax in axes:
        if "sunlit_fraction" in signals:
            shade_eclipses(ax, t, signals["sunlit_fraction"][0], label=False)
        ax.grid(True, alpha=0.3)
        if ax is not axes[3] and ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, ncol=5, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(t[0], t[-1])
    fig.suptitle(f"{scenario_name}: attitude determination (member {member})", fontsize=10)
    save_png(fig, path, dpi=100)
    return path
