"""The figures of a run as PNG bytes, by file name: written under --out and embedded in the
--report. Each requirement's evidence is drawn for its worst member (of a campaign: the member
the kept signals hold); a campaign adds a histogram of the members' values per requirement."""

from __future__ import annotations

import io
from dataclasses import replace

from adcs.core.signals import Signals
from verify.evaluate import evaluate
from verify.output import safe_name
from verify.report.plots import plot_campaign, plot_environment, plot_estimation, plot_requirement, plot_sensors
from verify.report.run_plots import plot_attitude, plot_wheels


def _png(draw) -> bytes:
    buf = io.BytesIO()
    draw(buf)
    return buf.getvalue()


def run_figures(run, signals: Signals, scenario, members: list[int] | None = None) -> dict[str, bytes]:
    """{file name: PNG} for every requirement of ``run`` and the standard plots its signals allow;
    ``members``: the member numbers ``signals`` holds (default 0..N-1)."""
    name = scenario.name
    members = list(range(signals.n_members)) if members is None else members
    figures = {}
    for result, selected in zip(run.results, run.selected):
        worst = result.worst
        if not worst.evidence:  # a campaign keeps no evidence: evaluate the member the signals hold
            index = members.index(worst.member) if worst.member in members else 0
            worst = replace(evaluate(selected.requirement, signals, member=index), member=members[index])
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


def campaign_figures(run, scenario) -> dict[str, bytes]:
    """{mc_<id>.png: PNG}: the distribution of each requirement's value over the members."""
    return {f"mc_{safe_name(r.members[0].id)}.png": _png(lambda buf, r=r: plot_campaign(r, buf, scenario_name=scenario.name))
            for r in run.results}
