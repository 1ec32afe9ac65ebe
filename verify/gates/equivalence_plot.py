"""The evidence of a violated equivalence: both signals with A's tolerance band, a close-up of
the worst violation, and the deviation against the allowance over the run (SI, as recorded)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from verify.gates.equivalence import SignalResult, deviation, fold  # noqa: E402


def plot_violation(result: SignalResult, t_a, a: np.ndarray, t_b, b: np.ndarray, path, names: tuple[str, str]) -> None:
    """Draw ``result`` (VIOLATED) for its worst component into ``path`` (a PNG file or buffer)."""
    members, c, tol = max(a.shape[0], b.shape[0]), result.worst.index, result.tolerance
    xa, xb = fold(a, members)[:, c], fold(b, members)[:, c]
    band = tol.abs + tol.rel * np.abs(xa)
    fig, (full, close, dev_ax) = plt.subplots(3, 1, figsize=(10, 8.5), constrained_layout=True)
    for ax in (full, close):
        ax.fill_between(t_a, xa - band, xa + band, color="tab:blue", alpha=0.15, lw=0, label="A's tolerance band")
        ax.plot(t_a, xa, color="tab:blue", lw=1.0, label=f"A: {names[0]}")
        ax.plot(t_b, xb, color="tab:orange", lw=1.0, ls="--", label=f"B: {names[1]}")
        for v, colour, what in ((result.first, "tab:purple", "first"), (result.worst, "tab:red", "worst")):
            ax.axvline(v.time_s, color=colour, lw=0.8, ls=":", label=f"{what} violation: {v.component}, {v.side}'s sample at t = {v.time_s:g} s")
        ax.set_ylabel(result.worst.component)
    full.set_title(f"{result.name}: {result.violations} samples outside the tolerance (abs {tol.abs:g}, rel {tol.rel:g}, "
                   f"time shift {tol.time_shift_s:g} s)")
    full.legend(fontsize=7, loc="best")
    step = float(np.median(np.diff(t_a))) if len(t_a) > 1 else 1.0
    half = max(20 * step, 3 * tol.time_shift_s)
    close.set_xlim(result.worst.time_s - half, result.worst.time_s + half)
    close.set_title(f"close-up of the worst violation: deviation {result.worst.deviation:.4g} > allowed {result.worst.allowed:.4g}")
    sides = {"A": (t_a, a, t_b, b), "B": (t_b, b, t_a, a)}
    t_x, x, t_y, y = sides[result.worst.side]
    inside, dev = deviation(np.asarray(t_x, float), fold(x, members), np.asarray(t_y, float), fold(y, members), tol.time_shift_s)
    t_in, x_in = np.asarray(t_x)[inside], fold(x, members)[inside, c]
    allowed = tol.abs + tol.rel * np.abs(x_in)
    other = "A" if result.worst.side == "B" else "B"
    dev_ax.plot(t_in, dev[:, c], color="tab:blue", lw=1.0, label=f"deviation of {result.worst.side}'s samples from {other}")
    dev_ax.plot(t_in, allowed, color="k", lw=0.8, ls="--", label="allowed")
    over = dev[:, c] > allowed
    dev_ax.plot(t_in[over], dev[over, c], ".", color="tab:red", ms=3, label="violations")
    dev_ax.set_xlabel("t (s)")
    dev_ax.set_ylabel("deviation")
    dev_ax.legend(fontsize=7, loc="best")
    for ax in (full, dev_ax):
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)
