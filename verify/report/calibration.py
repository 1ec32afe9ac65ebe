"""What ``adcs-verify calibrate`` writes: the scenario fragment, the residual plots, the summary.

The fragment's layout is adcs.scenario.calibration_files.Fragment's (a scenario takes it in with
``calibration_file:``); every number is a plain float in the schema's units. The report
directory holds one PNG per residual set of the fit (``<name>.png``) and ``summary.md``: the
method, the values with their 1-sigma, what the method cannot observe, the fit's own lines.
Every file is written through a temporary name (verify.output).
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from adcs.calibration.result import Fit  # noqa: E402
from adcs.scenario.calibration_files import Fragment  # noqa: E402
from verify.output import safe_name, write_bytes  # noqa: E402

__all__ = ["fragment_text", "write_report", "plain"]


def plain(value):
    """numpy scalars and arrays as plain floats and lists (what YAML's safe dumper writes)."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return value


def fragment_text(fit: Fit, data_path: Path, command: str) -> str:
    """The fragment's YAML text, checked against its own schema before it is written."""
    doc = {"kind": fit.kind, "method": fit.method, "data": str(data_path), "section": fit.section,
           "values": plain(fit.values), "uncertainty_1sigma": plain(fit.sigma),
           "covariance": {"parameters": list(fit.parameters), "matrix": plain(np.asarray(fit.covariance))},
           "not_observable": list(fit.not_observable), "summary": list(fit.summary)}
    Fragment.model_validate(doc)
    header = (f"# Calibration fragment written by: {command}\n"
              f"# Take it into a scenario with 'calibration_file: <this file>' under {fit.section}\n"
              "# (docs/calibration.md); values and 1-sigma in the schema's units, covariance in the same units.\n")
    return header + yaml.safe_dump(doc, sort_keys=False, width=120, default_flow_style=None)


def summary_text(fit: Fit, data_path: Path) -> str:
    lines = [f"# {fit.kind} calibration ({fit.method})", "", f"Data: `{data_path}`", ""]
    if fit.values:
        lines += ["| key | value | 1-sigma |", "| --- | --- | --- |"]
        lines += [f"| `{k}` | {_short(v)} | {_short(fit.sigma.get(k, ''))} |" for k, v in fit.values.items()]
        lines.append("")
    if fit.not_observable:
        lines += ["Not observable by this method:", ""] + [f"- {n}" for n in fit.not_observable] + [""]
    lines += ["Fit:", ""] + [f"- {s}" for s in fit.summary] + [""]
    lines += ["Plots: " + ", ".join(f"`{safe_name(n)}.png`" for n in fit.residuals), ""] if fit.residuals else []
    return "\n".join(lines)


def _short(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return f"{value:.6g}" if isinstance(value, (float, np.floating)) else str(value)


def _figure(title: str, columns: dict[str, np.ndarray]) -> bytes:
    names = list(columns)
    x_name, y_names = names[0], names[1:]
    fig, ax = plt.subplots(figsize=(7.0, 4.0), dpi=110)
    log = title.lower().startswith("allan")
    for name in y_names:
        style = dict(marker="o", linestyle="-" if log else "none", markersize=3 if not log else 4)
        ax.plot(columns[x_name], columns[name], label=name, **style)
    if log:
        ax.set_xscale("log")
        ax.set_yscale("log")
    else:
        ax.axhline(0.0, color="0.5", linewidth=0.8)
    ax.set_xlabel(x_name)
    ax.set_ylabel(y_names[0] if len(y_names) == 1 else "value")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    if len(y_names) > 1:
        ax.legend()
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()


def write_report(fit: Fit, data_path: Path, directory: Path) -> list[Path]:
    """One PNG per residual set and summary.md into ``directory``; the paths written."""
    written = []
    for title, columns in fit.residuals.items():
        path = directory / f"{safe_name(title)}.png"
        write_bytes(path, _figure(title, columns))
        written.append(path)
    write_bytes(directory / "summary.md", summary_text(fit, data_path).encode())
    return [*written, directory / "summary.md"]
