"""One scenario's run as every output reads it: the matrix's column, results.json's run, the
junit suite, the TAP points, the baseline's comparison and the report's section.

Built in one place (:meth:`RunRecord.of`) for a flown, cached or streamed run alike; the
outcome fields of a run that has not been evaluated yet are empty.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from adcs.scenario.catalogue import selected_presets
from verify.provenance import git_state
from verify.report.parameters import effective_parameters


@dataclass
class RunRecord:
    name: str  # the scenario file's stem (-2, -3, ... for repeats): the run's output directory
    scenario: str  # the scenario file as given
    scenario_sha256: str
    seed: int  # the run seed
    spacecraft: str
    description: str
    members: int  # a campaign of members 0..members-1 when > 1
    member: int | None  # one member of a campaign flown alone
    selected: list  # verify.preflight.Selected: the requirements, in the order of ``results``
    controller_design: str | None  # adcs.fsw.design's summary, None without a designed controller
    parameters: list  # verify.report.parameters.effective_parameters
    git: dict | None  # verify.provenance.git_state of the scenario's directory
    presets: dict = field(default_factory=dict)  # adcs.scenario.catalogue.selected_presets: {part: its named hardware}
    results: list = field(default_factory=list)  # verify.verdicts.BatchVerdict per selected requirement
    findings: dict = field(default_factory=dict)  # verify.report.findings
    signals_members: list = field(default_factory=lambda: [0])  # the members the kept signals hold
    member_parameters: list = field(default_factory=list)  # [{"member", "values"}]: each member's dispersed values
    figures: dict = field(default_factory=dict)  # {file name: PNG}
    cache: dict | None = None  # {"hit", "stored_utc"} of the result cache; None when it was not consulted

    @classmethod
    def of(cls, plan, name: str, scenario_sha256: str) -> RunRecord:
        """The record of verify.plan.Plan ``plan`` before it is flown."""
        built = plan.built
        return cls(
            name=name, scenario=str(plan.path), scenario_sha256=scenario_sha256, seed=plan.seed,
            spacecraft=plan.scenario.spacecraft.name, description=plan.scenario.description, members=plan.members,
            member=plan.member, selected=plan.selected, parameters=effective_parameters(plan.scenario, plan.path),
            presets=selected_presets(plan.scenario.spacecraft),
            git=git_state(plan.path.resolve().parent),
            controller_design=None if built.design is None else built.design.summary(),
        )

    @property
    def all_pass(self) -> bool:
        """Every selected requirement passes, and there is at least one."""
        return bool(self.results) and all(r.passed for r in self.results)
