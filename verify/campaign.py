"""Monte Carlo campaigns: members drawn from a scenario's dispersions, flown in batches through
the one vectorised simulator, each member's verdicts kept, the batch's statistics reported.

Member m of a campaign is fully determined by (scenario, run seed, m): its dispersed
parameters (adcs.scenario.dispersions) and its noise key (adcs.core.noise) derive from them, so it
flies the same in a batch of any size, in any chunk, on any worker, and alone
(``--member m``). A campaign is flown in chunks of members sized to the memory budget
(:func:`chunk_size`); only each member's verdicts (without their evidence) outlive a chunk.
A chunk whose flight raises is flown again member by member, so a crashing member is
reported as ``error`` with its seed and the others keep their verdicts.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from adcs.core.loader import ConfigError, FieldError, Marks, locate, validate
from adcs.fly.build import build, dispersion_reach
from adcs.fly.run import run_scenario
from adcs.scenario.budget import estimate_run_bytes
from adcs.scenario.dispersions import Parameter, member_values, parameters, path_text, with_values
from adcs.scenario.schema import Scenario
from verify.evaluate import criterion_of, evaluate, make_verdict
from verify.statistics import clopper_pearson
from verify.verdicts import ERROR, BatchVerdict, Verdict

#: memory one chunk's recording may take (the record and the derived signals)
CHUNK_BYTES = 1 << 30
#: most members per chunk (progress granularity; the threads are kept busy well below it)
MAX_CHUNK = 100


@dataclass(frozen=True)
class Draws:
    """A scenario's dispersions, ready to give any member's parameters and scenario."""

    path: Path
    raw: dict  # the scenario file's data
    marks: Marks
    params: list[Parameter]
    seed: int
    #: member -> (values, scenario), each drawn and validated once per process (a campaign's
    #: preflight validates every member, its chunks reuse them)
    _members: dict = field(default_factory=dict, compare=False, repr=False)

    def values(self, member: int) -> dict:
        """{parameter path: value} of ``member`` (in the units of the scenario file)."""
        return self._member(member)[0]

    def scenario(self, member: int) -> Scenario:
        """Member ``member``'s scenario."""
        return self._member(member)[1]

    def __getstate__(self):
        """Pickled (to Dask workers) without the drawn members: each worker draws its chunk's."""
        return self.__dict__ | {"_members": {}}

    def _member(self, member: int) -> tuple[dict, Scenario]:
        if member not in self._members:
            values = member_values(self.params, self.seed, member)
            self._members[member] = values, self.with_values(values, f"member {member}'s draws (seed {self.seed})")
        return self._members[member]

    def with_values(self, values: dict, what: str = "the values") -> Scenario:
        """The scenario file with ``values`` ({parameter path: value}) written in, without its
        dispersions. A value the schema refuses is a ConfigError at the line of the dispersion
        that drew it, naming the parameter and its value."""
        data = with_values(self.raw, values)
        data.pop("dispersions", None)
        try:
            return validate(Scenario, data, self.marks, self.path)
        except ConfigError as err:
            first = err.problems[0]
            culprit = next((p for p in self.params if any(_overlaps(text, first.field or "") for text in map(path_text, p.paths))), None)
            where = ("dispersions",) if culprit is None else ("dispersions", culprit.index, "parameter")
            drawn = "" if culprit is None else f" at {culprit.name} = {_short(values.get(culprit.name))}"
            raise locate(self.path, self.marks, FieldError(
                where, f"{what} give an invalid scenario{drawn}: {first.field}: {first.message}")) from None


def _overlaps(a: str, b: str) -> bool:
    """Whether dotted paths ``a`` and ``b`` name the same value or one holds the other."""
    short, long = sorted((a, b), key=len)
    return bool(short) and long.startswith(short) and long[len(short):len(short) + 1] in ("", ".", "[")


def _short(value) -> str:
    """A drawn value as the message shows it (numbers to 6 digits)."""
    if isinstance(value, list):
        return "[" + ", ".join(map(_short, value)) + "]"
    return f"{value:.6g}" if isinstance(value, float) else repr(value)


def draws_of(path: Path, raw: dict, marks: Marks, scenario: Scenario, seed: int) -> Draws | None:
    """The scenario's dispersions (None without any), each checked against what the simulator
    flies: moving a parameter by one scale of its distribution must change some member's
    kernel input, and nothing the members of a batch share (adcs.fly.build.dispersion_reach)."""
    if not scenario.dispersions:
        return None
    params = parameters(scenario.dispersions, scenario.model_dump(exclude={"dispersions"}))
    draws = Draws(path, raw, marks, params, seed)
    for p in params:
        if p.spec.scale() == 0.0:
            continue  # a zero-width dispersion moves nothing by design
        where = ("dispersions", p.index, "parameter")
        data = with_values(raw, p.probe())
        data.pop("dispersions", None)
        try:
            probe = validate(Scenario, data, marks, path)
        except ConfigError as err:
            raise locate(path, marks, FieldError(where, f"{p.name} moved by one scale of its distribution gives an invalid scenario: "
                                                        f"{err.problems[0].message}")) from None
        per_member, shared = dispersion_reach(scenario, probe, path.parent)
        if shared:
            raise locate(path, marks, FieldError(where, f"{p.name} changes {', '.join(shared)}, which the members of a batch share "
                                                        "(time grid, environment, disturbance model, schedules' times): it cannot be dispersed"))
        if not per_member:
            raise locate(path, marks, FieldError(where, f"dispersing {p.name} changes nothing the simulator flies "
                                                        "(is its model fitted and enabled?)"))
    return draws


def chunk_size(scenario: Scenario, n_members: int) -> int:
    """Members per chunk: as many as CHUNK_BYTES of recording allows, at most MAX_CHUNK."""
    n_samples = scenario.simulation.duration_s / scenario.flight_software.control_period_s + 1.0
    size = lambda n: estimate_run_bytes(n, n_samples, len(scenario.spacecraft.wheels), scenario.optional_stages())  # noqa: E731
    per_member = size(2) - size(1)  # what one more member records (adcs.scenario.budget)
    return max(1, min(n_members, MAX_CHUNK, int(CHUNK_BYTES // per_member)))


@dataclass(frozen=True)
class ChunkResult:
    """Members lo..hi-1: per requirement, each member's verdict (no evidence); each member's
    dispersed values; the signals when asked for."""

    lo: int
    hi: int
    verdicts: list[list[Verdict]]
    values: list[dict]
    signals: object = None


def fly_members(plan, draws: Draws | None, lo: int, hi: int, seed: int, *, keep_signals: bool = False) -> ChunkResult:
    """Fly members lo..hi-1 of ``plan``'s campaign as one batch and evaluate every requirement
    on each; a flight that raises is flown member by member (one batch of one per member)."""
    return fly_scenarios(plan, None if draws is None else [draws.scenario(k) for k in range(lo, hi)], lo, hi, seed,
                         keep_signals=keep_signals, draws=draws)


def fly_scenarios(plan, members: list[Scenario] | None, lo: int, hi: int, seed: int, *, keep_signals: bool = False,
                  draws: Draws | None = None, noise_of: int | None = None) -> ChunkResult:
    """Fly the given member scenarios (None: the nominal) as members lo..hi-1 (their noise
    keys; ``noise_of``: every one with member noise_of's) of one batch and evaluate every
    requirement on each (falsification flies its own parameter values this way, with one
    member's noise: ``Draws.with_values``)."""
    try:
        built = build(plan.scenario, plan.path.parent, batch_size=hi - lo, seed=seed, first_member=lo, members=members,
                      member_ids=None if noise_of is None else [noise_of] * (hi - lo))
        _, signals = run_scenario(plan.scenario, plan.path, built=built)
    except Exception as exc:  # noqa: BLE001 - a crashing member must not take the campaign down
        if hi - lo > 1:
            return merge([fly_scenarios(plan, None if members is None else members[k - lo:k - lo + 1], k, k + 1, seed,
                                        draws=draws, noise_of=noise_of) for k in range(lo, hi)])
        return crashed(plan, draws, lo, seed, exc)
    verdicts = [[replace(evaluate(sel.requirement, signals, member=b), member=lo + b, evidence={}) for b in range(hi - lo)]
                for sel in plan.selected]
    values = [{} if draws is None else draws.values(k) for k in range(lo, hi)]
    return ChunkResult(lo, hi, verdicts, values, signals if keep_signals else None)


def fly_batches(plan, scenarios: list[Scenario], *, first: int = 0, noise_of: int | None = None, engine=None) -> ChunkResult:
    """Fly ``scenarios`` as members first..first+n-1 (their noise keys; ``noise_of``: every one
    with member noise_of's) in batches of :func:`chunk_size`, in this process or on ``engine``
    (verify.distributed), merged in order: the way a search flies its own parameter values."""
    step = chunk_size(plan.scenario, max(1, len(scenarios)))
    chunks = [(lo, min(len(scenarios), lo + step)) for lo in range(0, len(scenarios), step)]
    if engine is not None:
        parts = list(engine.map_scenarios(plan, [(scenarios[lo:hi], first + lo, first + hi) for lo, hi in chunks], noise_of))
    else:
        parts = [fly_scenarios(plan, scenarios[lo:hi], first + lo, first + hi, plan.seed, noise_of=noise_of) for lo, hi in chunks]
    return merge(parts)


def crashed(plan, draws, member: int, seed: int, exc: Exception) -> ChunkResult:
    from adcs.core.noise import member_keys

    note = (f"the flight of member {member} raised {type(exc).__name__}: {exc} (run seed {seed}, "
            f"noise key {int(member_keys(seed, [member])[0]):#018x}; rerun it alone with --member {member})")
    verdicts = [[make_verdict(sel.requirement, member, ERROR, note=note)] for sel in plan.selected]
    try:
        values = [{} if draws is None else draws.values(member)]
    except Exception:  # noqa: BLE001
        values = [{}]
    return ChunkResult(member, member + 1, verdicts, values)


def merge(parts: list[ChunkResult]) -> ChunkResult:
    """Chunks of consecutive members as one."""
    parts = sorted(parts, key=lambda p: p.lo)
    n_req = len(parts[0].verdicts)
    return ChunkResult(parts[0].lo, parts[-1].hi, [[v for p in parts for v in p.verdicts[i]] for i in range(n_req)],
                       [v for p in parts for v in p.values])


def batch_verdicts(plan, result: ChunkResult) -> list[BatchVerdict]:
    return [BatchVerdict(members, criterion_of(sel.requirement)) for members, sel in zip(result.verdicts, plan.selected)]


def rank_correlations(batch: BatchVerdict, member_parameters: list[dict]) -> list[dict]:
    """Each dispersed number's Spearman rank correlation with the requirement's value over the
    members with one (``scipy.stats.spearmanr``), with its two-sided p-value: [{parameter, rho,
    p_value}], largest |rho| first. ``member_parameters``: [{"member", "values": {path: value}}]
    (a vector's elements ``path[i]``); tied paths (one draw, the same values) are listed once,
    by their first path; rho and p_value are None where either side does not vary."""
    import warnings

    from scipy.stats import spearmanr

    by_member = {p["member"]: p["values"] for p in member_parameters}
    members = [v for v in batch.members if v.value is not None and v.member in by_member]
    if len(members) < 3:
        return []
    columns: dict[str, tuple] = {}
    for path in by_member[members[0].member]:
        for name, column in _elements(path, [by_member[v.member][path] for v in members]):
            if column not in columns.values():
                columns[name] = column
    y = np.array([v.value for v in members], dtype=float)
    rows = []
    for name, column in columns.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a constant column: rho is NaN
            rho, p_value = spearmanr(np.array(column, dtype=float), y)
        finite = bool(np.isfinite(rho))
        rows.append({"parameter": name, "rho": float(rho) if finite else None, "p_value": float(p_value) if finite else None})
    return sorted(rows, key=lambda r: -abs(r["rho"]) if r["rho"] is not None else 1.0)


def _elements(path: str, values: list) -> list[tuple[str, tuple]]:
    """(name, the members' values) of each number of a dispersed path: itself, or ``path[i]...``."""
    first = values[0]
    if isinstance(first, (list, tuple)):
        return [pair for i in range(len(first)) for pair in _elements(f"{path}[{i}]", [v[i] for v in values])]
    return [(path, tuple(float(v) for v in values))]


def monte_carlo_summary(batch: BatchVerdict, member_parameters: list[dict] = ()) -> dict:
    """results.json's ``monte_carlo`` block of one requirement (verify.statistics), with each
    dispersed number's rank correlation with the value (:func:`rank_correlations`)."""
    n, k = len(batch.members), batch.n_passed
    lo, hi = clopper_pearson(k, n)
    worst = batch.worst
    values = np.array([v.value for v in batch.members if v.value is not None], dtype=float)
    percentiles = {f"p{q:g}": float(np.percentile(values, q)) for q in (1, 5, 50, 95, 99)} if values.size else {}
    summary = {
        "members": n, "passed": k, "pass_fraction": k / n, "ci95": [lo, hi],
        "worst_member": worst.member, "worst_margin": worst.margin,
        "percentiles": percentiles, "unit": worst.unit,
        "errors": [{"member": v.member, "note": v.note} for v in batch.members if v.verdict == ERROR],
        "untested": sum(v.verdict == "untested" for v in batch.members),
        "spearman": rank_correlations(batch, list(member_parameters)),
    }
    if batch.criterion is not None:
        summary["criterion"] = {"probability": batch.criterion[0], "confidence": batch.criterion[1],
                                "lower_bound": batch.pass_lower_bound}
    return summary
