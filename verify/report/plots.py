"""One PNG per evaluated requirement: the signal, the limit, the evaluation window(s)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from adcs.config.units import from_si, to_si  # noqa: E402
from adcs.signals import Signals  # noqa: E402
from verify.verdicts import Verdict  # noqa: E402

#: how a signal's SI unit is shown on a plot axis
DISPLAY_UNIT = {"rad": "deg", "rad/s": "deg/s", "N m": "mN m", "N m s": "mN m s", "T": "uT"}
COLOURS = {"pass": "tab:green", "fail": "tab:red", "untested": "tab:orange", "error": "tab:purple"}


def plot_requirement(v: Verdict, signals: Signals, path: Path, *, scenario_name: str, member: int = 0) -> Path:
    """Write the evidence plot of verdict ``v`` to ``path`` and return it."""
    fig, ax = plt.subplots(figsize=(9, 4.8), layout="constrained")
    title = f"{scenario_name} - {v.id}: {v.verdict.upper()}"
    if v.value is not None:
        title += f"  ({v.signal} = {v.value:.4g} {v.unit}, limit {v.comparison} {v.limit:g} {v.unit}, margin {v.margin:+.3g} {v.unit})"
    ax.set_title(title, fontsize=10, color=COLOURS[v.verdict])
    fig.suptitle(v.text, fontsize=9, style="italic")
    if v.signal in signals:
        channel = signals.channels[v.signal]
        unit = DISPLAY_UNIT.get(channel.unit, channel.unit)
        y = from_si(np.asarray(channel.values[member], dtype=float), unit)
        if y.ndim > 1:
            y = np.linalg.norm(y.reshape(y.shape[0], -1), axis=1)
        ax.plot(signals.t_s, y, color="tab:blue", lw=1.4, label=f"{v.signal} [{unit}]")
        ax.set_ylabel(f"{v.signal} [{unit}]")
        windows = v.evidence.get("windows", [])
        for i, (start, end) in enumerate(windows):
            ax.axvspan(start, end, color="0.9", zorder=0, label="evaluation window" if i == 0 else None)
        if "bands" in v.evidence:  # settling: band, trigger, deadline, settled point
            limit_s = to_si(v.limit, v.unit)
            for i, ((start, end), band) in enumerate(zip(windows, v.evidence["bands"])):
                b = from_si(band, unit)
                ax.hlines(b, start, end, colors="tab:green", linestyles="--", label=f"settling band (+/-{b:.3g} {unit})" if i == 0 else None)
                ax.axvline(start, color="k", lw=0.8, ls=":", label="trigger" if i == 0 else None)
                ax.axvline(start + limit_s, color="tab:red", lw=1.0, ls="--", label=f"limit ({v.limit:g} {v.unit} after trigger)" if i == 0 else None)
            if v.value is not None and v.evidence.get("settled", False) and len(windows) == 1:
                t_set = windows[0][0] + to_si(v.value, v.unit)
                ax.axvline(t_set, color="tab:green", lw=1.0, label=f"settled at +{v.value:.4g} {v.unit}")
            if windows:
                peak = max(float(np.max(y)), from_si(max(v.evidence["bands"]), unit) * 5)
                ax.set_ylim(bottom=0, top=peak * 1.05)
                inset = ax.inset_axes([0.55, 0.35, 0.42, 0.35])
                inset.plot(signals.t_s, y, color="tab:blue", lw=1.2)
                for (start, end), band in zip(windows, v.evidence["bands"]):
                    inset.hlines(from_si(band, unit), start, end, colors="tab:green", linestyles="--")
                    inset.axvline(start + limit_s, color="tab:red", lw=1.0, ls="--")
                inset.set_ylim(0, 3 * from_si(max(v.evidence["bands"]), unit))
                inset.set_xlim(windows[0][0], windows[-1][1])
                inset.set_title("zoom on the band", fontsize=8)
                inset.tick_params(labelsize=7)
        elif v.value is not None:
            ax.axhline(from_si(to_si(v.limit, v.unit), unit), color="tab:red", ls="--", label=f"limit {v.limit:g} {v.unit}")
    else:
        ax.text(0.5, 0.5, v.note or "no signal", ha="center", va="center", transform=ax.transAxes, wrap=True)
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
