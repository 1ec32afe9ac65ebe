"""Findings of a run beyond the requirement matrix: what the flight-software studies look at.

From the recorded signals only (adcs.core.signals), per batch member:
- determination: RMS and maximum of ``determination_error``, in sunlight and in eclipse;
- target continuity: frames where the target quaternion changes sign (q_ti,k . q_ti,k-1 < 0,
  the same attitude written with the other sign: harmless to the target, but the error
  quaternion flips with it), the largest frame-to-frame jump of the error quaternion q_bt
  outside the frames where a new target is commanded, and the frames where q_bt has eta < 0
  (only with ``error_quaternion: as_computed``: the controller then drives the long way round);
- slews: per target change, the 2 % settling time of the attitude error and the overshoot, the
  largest excursion past the target along the slew's axis, as a fraction of the slew;
- thruster firings: the pointing error at each firing (AC.17's measure): RMS, max, mean, std
  and the fraction within 5 deg.
- wheel drop-out dwell (given each wheel's stiction speed): per wheel, the fraction of the
  samples with |Omega_i| below it, the band where the Sinclair wheel's delivered speed drops out
  (reference section 5: wheels should run with |speed| > 10 rad/s), from the true wheel speeds.
:func:`headline` picks the figures a reviewer asks for first (the Markdown matrix shows them).
"""

from __future__ import annotations

import numpy as np

from adcs.core.signals import Signals
from verify.metrics import settling_time


def findings(signals: Signals, member: int = 0, drop_out_speed_rad_s=None) -> dict:
    """The findings of one member as plain floats and lists (JSON-friendly; radians and seconds);
    drop_out_speed_rad_s (W,): each wheel's stiction speed (None, or none above 0: no dwell)."""
    t = signals.t_s
    out: dict = {}
    dwell = drop_out_dwell(signals, drop_out_speed_rad_s, member)
    if dwell is not None:
        out["wheel_drop_out"] = dwell
    if "determination_error" in signals and "nees" in signals and np.any(signals["nees"][member] != 0):
        err = signals["determination_error"][member]
        out["determination"] = {"rms_rad": _rms(err), "max_rad": float(err.max())}
        if "sunlit_fraction" in signals:
            lit = signals["sunlit_fraction"][0] >= 0.5
            out["determination"] |= {"rms_sunlit_rad": _rms(err[lit]), "rms_eclipse_rad": _rms(err[~lit]),
                                     "max_eclipse_rad": float(err[~lit].max()) if (~lit).any() else float("nan")}
    q_ti, q_bt = signals["q_ti"][member], signals["q_bt"][member]
    flips = np.nonzero(np.sum(q_ti[1:] * q_ti[:-1], axis=1) < 0)[0] + 1
    jumps = np.linalg.norm(np.diff(q_bt, axis=0), axis=1)
    commanded = np.isin(np.arange(1, t.size), [int(np.argmin(np.abs(t - e.time_s))) for e in signals.events if e.steps])
    jumps[commanded] = 0.0  # a commanded target change is a jump by design: count only the others
    long_way = q_bt[:, 3] < 0.0  # the controller's error points the long way round (as_computed only)
    out["target"] = {
        "sign_flips": int(flips.size),
        "sign_flip_times_s": t[flips][:20].tolist(),
        "max_error_quaternion_jump": float(jumps.max()) if jumps.size else 0.0,
        "error_quaternion_jumps_over_0.5": int(np.sum(jumps > 0.5)),
        "frames_error_eta_negative": int(long_way.sum()),
    }
    if long_way.any() and "pointing_error_thruster" in signals:
        out["target"]["max_thruster_error_eta_negative_rad"] = float(signals["pointing_error_thruster"][member][long_way].max())
    slews = []
    changes = signals.events_of("target_change")
    commands = sorted(e.time_s for e in signals.events if "attitude_error" in e.steps)
    # each slew's window ends just before the next change of the command (as verify.evaluate)
    ends = [next((c - 1e-6 for c in commands if c > e.time_s + 1e-9), float(t[-1])) for e in changes]
    error = signals["attitude_error"][member]
    for event, end in zip(changes, ends):
        step = event.steps.get("attitude_error", 0.0)
        if step <= 0:
            continue
        s = settling_time(t, error, event.time_s, end, 0.02 * step)
        after = np.nonzero((t >= event.time_s - 1e-9) & (t <= end + 1e-9))[0]
        # overshoot: the error along the slew's own axis (the error quaternion's direction at the
        # change) changes sign when the attitude passes the target; its largest negative value
        axis = q_bt[after[0], :3] / max(np.linalg.norm(q_bt[after[0], :3]), 1e-300)
        along = 2.0 * np.arcsin(np.clip(q_bt[after, :3] @ axis, -1.0, 1.0))
        overshoot = float(max(0.0, -along.min()) / step)
        slews.append({"time_s": event.time_s, "step_rad": step, "settled": s.settled, "settling_time_s": s.time_s,
                      "overshoot_fraction": overshoot})
    out["slews"] = slews
    firings = signals.events_of("thruster_firing")
    if firings and "pointing_error_thruster" in signals:
        at = [int(np.argmin(np.abs(t - e.time_s))) for e in firings]
        values = signals["pointing_error_thruster"][member][at]
        out["firings"] = {"count": len(at), "rms_rad": _rms(values), "max_rad": float(values.max()),
                          "mean_rad": float(values.mean()), "std_rad": float(values.std()),
                          "fraction_within_5deg": float(np.mean(values <= np.radians(5.0)))}
    return out


def drop_out_dwell(signals: Signals, drop_out_speed_rad_s, member: int = 0) -> dict | None:
    """Per wheel, the fraction of the run's samples with |Omega_i| < its drop-out (stiction)
    speed, from the true ``wheel_speed``; None without wheels or without a drop-out band."""
    if drop_out_speed_rad_s is None or "wheel_speed" not in signals:
        return None
    band = np.asarray(drop_out_speed_rad_s, dtype=float)
    if band.size == 0 or not np.any(band > 0):
        return None
    speed = np.abs(signals["wheel_speed"][member])  # (T, W)
    return {"speed_rad_s": band.tolist(), "fraction": np.mean(speed < band, axis=0).tolist()}


def _rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if np.size(x) else float("nan")


def headline(found: dict) -> dict[str, str]:
    """The figures a reviewer asks for first, as text by row name (degrees and seconds); rows
    the run has nothing for are left out."""
    deg, rows = np.degrees, {}
    d = found.get("determination")
    if d:
        rows["determination error RMS [deg]"] = f"{deg(d['rms_rad']):.3f}"
        if "rms_sunlit_rad" in d:
            rows["determination error RMS sunlit / eclipse [deg]"] = f"{deg(d['rms_sunlit_rad']):.3f} / {deg(d['rms_eclipse_rad']):.3f}"
            rows["determination error max in eclipse [deg]"] = f"{deg(d['max_eclipse_rad']):.3f}"
    f = found.get("firings")
    if f:
        rows["thruster error at firing mean / std [deg]"] = f"{deg(f['mean_rad']):.2f} / {deg(f['std_rad']):.2f} ({f['count']} firings)"
        rows["firings within 5 deg"] = f"{100 * f['fraction_within_5deg']:.1f} %"
    slews = found.get("slews")
    if slews:
        settled = [x["settling_time_s"] for x in slews if x["settled"]]
        rows["slews (attitude error) settled to 2 % and held to the next command"] = f"{len(settled)} of {len(slews)}"
        if settled:
            rows["their settling time median / max [s]"] = f"{np.median(settled):.0f} / {max(settled):.0f}"
        over = [100 * x["overshoot_fraction"] for x in slews]
        rows["slew overshoot mean / max [%]"] = f"{np.mean(over):.1f} / {max(over):.1f}"
    dwell = found.get("wheel_drop_out")
    if dwell:
        rows["wheel drop-out dwell (|speed| < stiction) per wheel [%]"] = " / ".join(f"{100 * x:.1f}" for x in dwell["fraction"])
    target = found.get("target")
    if target:
        rows["target sign flips; error-quaternion jumps > 0.5"] = f"{target['sign_flips']}; {target['error_quaternion_jumps_over_0.5']}"
        if target["frames_error_eta_negative"]:
            rows["frames driven the long way (eta < 0)"] = str(target["frames_error_eta_negative"])
    return rows


def findings_text(found: dict) -> str:
    """A short human-readable table of :func:`findings` (degrees and seconds)."""
    deg = np.degrees
    lines = []
    if "determination" in found:
        d = found["determination"]
        line = f"determination error: RMS {deg(d['rms_rad']):.4f} deg, max {deg(d['max_rad']):.4f} deg"
        if "rms_sunlit_rad" in d:
            line += f" (RMS sunlit {deg(d['rms_sunlit_rad']):.4f} deg, eclipse {deg(d['rms_eclipse_rad']):.4f} deg)"
        lines.append(line)
    tg = found["target"]
    lines.append(f"target sign flips: {tg['sign_flips']}"
                 + (f" (first at {', '.join(f'{x:g}' for x in tg['sign_flip_times_s'][:5])} s)" if tg["sign_flips"] else ""))
    lines.append(f"largest error-quaternion jump between frames (commanded target changes excluded): "
                 f"{tg['max_error_quaternion_jump']:.4f}"
                 f" ({tg['error_quaternion_jumps_over_0.5']} over 0.5)")
    if tg["frames_error_eta_negative"]:
        line = f"frames with the error quaternion's eta < 0 (controller driven the long way): {tg['frames_error_eta_negative']}"
        if "max_thruster_error_eta_negative_rad" in tg:
            line += f", thruster error up to {deg(tg['max_thruster_error_eta_negative_rad']):.2f} deg in them"
        lines.append(line)
    slews = found["slews"]
    if len(slews) > 12:  # a guidance sequence: the statistics, not every slew
        settled = [s["settling_time_s"] for s in slews if s["settled"]]
        over = [100 * s["overshoot_fraction"] for s in slews]
        steps = [deg(s["step_rad"]) for s in slews]
        lines.append(f"slews (attitude error): {len(slews)}, steps {min(steps):.1f}-{max(steps):.1f} deg (mean {np.mean(steps):.1f}); "
                     f"{len(settled)} settled to 2 % before the next command"
                     + (f" (Ts median {np.median(settled):.0f} s, max {max(settled):.0f} s)" if settled else "")
                     + f"; overshoot mean {np.mean(over):.1f} %, max {max(over):.1f} %")
    elif slews:
        lines.append("slews (attitude error):  time [s]  step [deg]  settled  Ts(2%) [s]  overshoot [%]")
        for s in slews:
            lines.append(f"                        {s['time_s']:8.1f}  {deg(s['step_rad']):10.2f}  {str(s['settled']):>7}  {s['settling_time_s']:10.1f}"
                         f"  {100 * s['overshoot_fraction']:12.1f}")
    if "wheel_drop_out" in found:
        dwell = found["wheel_drop_out"]
        lines.append("wheel drop-out dwell (fraction of the run with |speed| below the stiction speed): "
                     + ", ".join(f"wheel {i + 1} {100 * x:.1f} % (< {v:g} rad/s)"
                                 for i, (x, v) in enumerate(zip(dwell["fraction"], dwell["speed_rad_s"]))))
    if "firings" in found:
        f = found["firings"]
        lines.append(f"thruster pointing at {f['count']} firings: RMS {deg(f['rms_rad']):.3f} deg, max {deg(f['max_rad']):.3f} deg")
    return "\n".join(lines)
