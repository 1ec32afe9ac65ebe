"""The figures of a run as PNG bytes, by file name: written under --out and embedded in the
--report. Each requirement's evidence is drawn for its worst member."""

from __future__ import annotations

import io

from adcs.signals import Signals
from verify.output import safe_name
from verify.report.plots import plot_environment, plot_estimation, plot_requirement, plot_sensors
from verify.report.run_plots import plot_attitude, plot_wheels


def _png(draw) -> bytes:
    buf = io.BytesIO()
    draw(buf)
    return buf.getvalue()


def run_figures(run: dict, signals: Signals, scenario) -> dict[str, bytes]:
    """{file name: PNG} for every requirement of ``run`` and the standard plots its signals allow."""
    name = scenario.name
    figures = {}
    for result in run["results"]:
        worst = result.worst
        figures[f"{safe_name(worst.id)}.png"] = _png(lambda buf: plot_requirement(worst, signals, buf, scenario_name=name))
    figures["attitude.png"] = _png(lambda buf: plot_attitude(signals, buf, scenario_name=name))
    figures["wheels.png"] = _png(lambda buf: plot_wheels(signals, buf, scenario_name=name))
    if any(channel in signals for channel in ("omega_b_meas", "b_b_meas", "q_bi_meas", "sun_b_meas", "dipole_b")):
        # (without sensors or magnetorquers its one panel, the wheels, is wheels.png's)
        figures["sensors.png"] = _png(lambda buf: plot_sensors(signals, buf, scenario_name=name))
    if "sunlit_fraction" in signals:
        figures["environment.png"] = _png(lambda buf: plot_environment(signals, buf, scenario_name=name))
    if scenario.flight_software.estimator != "truth":
        figures["estimation.png"] = _png(lambda buf: plot_estimation(signals, buf, scenario_name=name))
    return figures
