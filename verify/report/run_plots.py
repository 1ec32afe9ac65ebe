"""Standard run plots: attitude (errors, body rates, events) and wheels (speeds, torques, sensor availability)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from adcs.core.signals import Signals  # noqa: E402
from adcs.core.units import RPM, from_si  # noqa: E402
from verify.report.plots import DISPLAY_UNIT, save_png, shade_eclipses, vertical_lines  # noqa: E402
from verify.windows import intervals  # noqa: E402

#: the sensor-availability channels of the wheels plot and their row labels
VALID_CHANNELS = {"gyro_valid": "gyros", "mag_valid": "magnetometer", "st_valid": "star tracker", "sun_meas_valid": "sun sensors"}


def _mark_events(ax, signals: Signals, member: int, *, label: bool) -> None:
    """Target changes as dotted lines, thruster firings as red ticks at the top of ``ax``."""
    changes = [e.time_s for e in signals.events_of("target_change", member)]
    many = len(changes) > 20  # a guidance sequence: lighter lines
    vertical_lines(ax, changes, color="0.4" if many else "k", lw=0.6 if many else 0.8, ls=":", label="target change" if label else None)
    firings = [e.time_s for e in signals.events_of("thruster_firing", member)]
    if firings:
        ax.plot(firings, np.full(len(firings), 0.97), "v", color="tab:red", ms=4 if len(firings) > 20 else 6,
                transform=ax.get_xaxis_transform(), label="thruster firing" if label else None)


def _shade(ax, signals: Signals, *, label: bool) -> None:
    if "sunlit_fraction" in signals:
        shade_eclipses(ax, signals.t_s, signals["sunlit_fraction"][0], label=label)


def plot_attitude(signals: Signals, path, *, scenario_name: str, member: int = 0):
    """Attitude error and every pointing error (linear, then logarithmic), body rates below;
    target changes and thruster firings marked, eclipses shaded. ``path``: a file or a binary stream."""
    t = signals.t_s
    errors = ["attitude_error"] + sorted(n for n in signals.channels if n.startswith("pointing_error_"))
    unit = DISPLAY_UNIT["rad"]
    fig, axes = plt.subplots(3, 1, figsize=(11, 9), sharex=True, height_ratios=[1.3, 1, 1])
    fig.subplots_adjust(left=0.08, right=0.98, top=0.93, bottom=0.06, hspace=0.28)
    values = {name: from_si(signals[name][member], unit) for name in errors}
    peak = max(float(np.max(y, initial=0.0, where=np.isfinite(y))) for y in values.values())
    floor = 1e-5 * peak if peak > 0 else 1e-6  # the log axis' bottom: zero error sits on it
    for name, y in values.items():
        axes[0].plot(t, y, lw=1.2, label=f"{name} (final {y[-1]:.3g} {unit})")
        axes[1].semilogy(t, np.maximum(y, floor), lw=1.0)
    axes[1].set_ylim(bottom=floor)
    axes[0].set_ylabel(f"error [{unit}]")
    axes[0].set_title("attitude and pointing errors (angle to target)", fontsize=9)
    axes[1].set_ylabel(f"error [{unit}], log")
    axes[1].set_title("the same on a logarithmic scale (fine pointing)", fontsize=9)
    rate_unit = DISPLAY_UNIT["rad/s"]
    omega = from_si(signals["omega_b"][member], rate_unit)
    for i, axis in enumerate("xyz"):
        axes[2].plot(t, omega[:, i], lw=1.0, label=f"omega {axis}")
    axes[2].set_ylabel(f"body rate [{rate_unit}]")
    axes[2].set_title("true body rate relative to inertial, body axes", fontsize=9)
    for i, ax in enumerate(axes):
        _shade(ax, signals, label=i == 0)
        _mark_events(ax, signals, member, label=i == 0)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[2].legend(fontsize=8, loc="upper right", ncol=3)
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(t[0], t[-1])
    fig.suptitle(f"{scenario_name}: attitude (member {member})", fontsize=10)
    save_png(fig, path, dpi=100)
    return path


def plot_wheels(signals: Signals, path, *, scenario_name: str, member: int = 0):
    """Wheel speeds (rad/s, rpm on the right), commanded and delivered motor torques, and the
    availability of every fitted sensor; target changes marked, eclipses shaded. ``path``: a
    file or a binary stream."""
    t = signals.t_s
    valid = [name for name in VALID_CHANNELS if name in signals]
    heights = [1.2, 1.2] + ([0.25 + 0.18 * len(valid)] if valid else [])
    fig, axes = plt.subplots(len(heights), 1, figsize=(11, 2.6 * sum(heights) + 1.0), sharex=True, layout="constrained",
                             height_ratios=heights)
    speed = signals["wheel_speed"][member]
    colours = [f"C{i}" for i in range(speed.shape[1])]
    for i, colour in enumerate(colours):
        axes[0].plot(t, speed[:, i], color=colour, lw=1.2, label=f"wheel {i + 1}")
    axes[0].set_ylabel("wheel speed [rad/s]")
    axes[0].secondary_yaxis("right", functions=(lambda w: w / RPM, lambda rpm: rpm * RPM)).set_ylabel("[rpm]")
    axes[0].set_title("wheel speed relative to the body", fontsize=9)

    unit = DISPLAY_UNIT["N m"]
    cmd, motor = from_si(signals["wheel_torque_cmd"][member], unit), from_si(signals["wheel_torque_motor"][member], unit)
    for i, colour in enumerate(colours):
        axes[1].plot(t, cmd[:, i], color=colour, lw=1.0, ls="--", label=f"wheel {i + 1} commanded")
        axes[1].plot(t, motor[:, i], color=colour, lw=1.2, label=f"wheel {i + 1} motor")
    axes[1].set_ylabel(f"torque [{unit}]")
    axes[1].set_title("wheel torque: commanded (dashed) and delivered by the motor (solid)", fontsize=9)
    axes[1].legend(fontsize=7, loc="upper right", ncol=len(colours))

    if valid:
        ax = axes[2]
        dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
        for row, name in enumerate(valid):
            spans = [(a, b - a + dt) for a, b in intervals(t, signals[name][member] > 0)]
            ax.broken_barh(spans, (row - 0.35, 0.7), color="tab:green")
        ax.set_yticks(range(len(valid)), [f"{VALID_CHANNELS[n]} ({n})" for n in valid], fontsize=8)
        ax.set_ylim(len(valid) - 0.5, -0.5)
        ax.set_title("sensor availability (green: a valid reading this frame)", fontsize=9)
    for i, ax in enumerate(axes):
        _shade(ax, signals, label=i == 0)
        _mark_events(ax, signals, member, label=i == 0)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right", ncol=len(colours))
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(t[0], t[-1])
    sensors = "sensor availability" if valid else "no sensor fitted"
    fig.suptitle(f"{scenario_name}: reaction wheels and {sensors} (member {member})", fontsize=10)
    save_png(fig, path, dpi=100)
    return path
