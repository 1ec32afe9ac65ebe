"""Requirement file schema (pydantic v2): what a requirement may say; docs/requirements-language.md
gives the meaning of every construct.

A requirement is prose (``id``, ``text`` as written, ``applies_to``, ``source``, ``rationale``)
and a checkable part, read as a structured sentence:

    [scope: while CONDITIONS (each a condition or any_of conditions), after EVENT, from/to, per orbit]
    [trigger: upon EVENT [after N] [for N | until EVENT]]
    SIGNAL [component | reduce] METRIC COMPARISON LIMIT

The metric is one entry of :data:`verify.metrics.METRICS`; its schema is the ``type``-
discriminated union :data:`Metric` below (adding a metric: one model here, one function there).
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from adcs.core.loader import ConfigModel as Strict, FieldError  # unknown keys, non-finite numbers refused
from adcs.core.units import UNITS, si_unit, to_si

#: conditions a scope may hold ``while`` (verify.windows.condition_mask gives their samples)
CONDITIONS = ("sunlit", "eclipse", "umbra", "penumbra", "observing", "mode_detumble", "mode_passive", "mode_active")


class Quantity(Strict):
    value: float
    unit: str = Field(description="one of adcs.core.units.UNITS")

    @field_validator("unit")
    @classmethod
    def _known_unit(cls, unit):
        if unit not in UNITS:
            raise ValueError(f"unknown unit {unit!r}; expected one of {', '.join(repr(u) for u in UNITS)}")
        return unit

    @property
    def si(self) -> float:
        return to_si(self.value, self.unit)


class Bound(Quantity):
    """A bound on a magnitude |signal|: zero or more (a negative one could never be met)."""

    @model_validator(mode="after")
    def _not_negative(self):
        if self.value < 0:
            raise FieldError(("value",), f"a bound on |signal| cannot be negative, got {self.value:g}")
        return self


class Band(Quantity):
    """A settling band about zero error: positive."""

    @model_validator(mode="after")
    def _positive(self):
        if self.value <= 0:
            raise FieldError(("value",), f"a settling band must be positive, got {self.value:g}")
        return self


class Delay(Quantity):
    """A time from an event: zero or more, in a time unit."""

    @model_validator(mode="after")
    def _time(self):
        if si_unit(self.unit) != "s":
            raise FieldError(("unit",), f"expected a time unit (s, min), got {self.unit!r}")
        if self.value < 0:
            raise FieldError(("value",), f"a delay cannot be negative, got {self.value:g}")
        return self


class Duration(Delay):
    """The length of a window: positive, in a time unit."""

    @model_validator(mode="after")
    def _positive(self):
        if self.value <= 0:
            raise FieldError(("value",), f"a duration must be positive, got {self.value:g}")
        return self


class Budget(Strict):
    """A time limit derived from the run: the orbit period less the longest eclipse less the
    longest observation (AC.13), each measured from the run's signals and events."""

    from_: Literal["orbit_period"] = Field(alias="from")
    minus: list[Literal["longest_eclipse", "observation_duration"]] = Field(default_factory=list)
    unit: Literal["s", "min"] = "min"


class AfterEvent(Strict):
    event: str = Field(description="event kind, e.g. mode_active, eclipse_exit")
    delay: Delay | None = None


def _check_condition(condition: str) -> str:
    if condition not in CONDITIONS:
        raise ValueError(f"unknown condition {condition!r}; expected one of {', '.join(CONDITIONS)}")
    return condition


class AnyOf(Strict):
    """One entry of ``while`` that holds where at least one of its conditions holds (STL's or)."""

    any_of: list[str] = Field(min_length=2, description=f"two or more conditions, of {CONDITIONS}")

    @field_validator("any_of")
    @classmethod
    def _known(cls, conditions):
        return [_check_condition(c) for c in conditions]

    def words(self) -> str:
        return "(" + " or ".join(self.any_of) + ")"


class Scope(Strict):
    """Where the requirement is judged; every part narrows the run (they all must hold)."""

    while_: list[Annotated[Union[Annotated[str, Tag("condition")], Annotated[AnyOf, Tag("any_of")]],
                           Discriminator(lambda v: "any_of" if isinstance(v, (dict, AnyOf)) else "condition")]] = Field(default_factory=list, alias="while",
                                            description=f"conditions (all must hold), of {CONDITIONS}, or {{any_of: [...]}}")
    after: AfterEvent | None = None
    from_s: float = Field(0.0, ge=0)
    to_s: float | None = Field(None, ge=0)
    per_orbit: bool = Field(False, description="judge each complete orbit of the window on its own")

    @field_validator("while_")
    @classmethod
    def _known_conditions(cls, conditions):
        return [c if isinstance(c, AnyOf) else _check_condition(c) for c in conditions]

    def conditions(self) -> list[str]:
        """Every condition the scope names, those inside an any_of included (the channels it reads)."""
        return [name for c in self.while_ for name in (c.any_of if isinstance(c, AnyOf) else [c])]

    @model_validator(mode="after")
    def _ordered(self):
        if self.to_s is not None and self.to_s < self.from_s:
            raise FieldError(("to_s",), f"to_s={self.to_s:g} must not be before from_s={self.from_s:g}")
        return self


class Trigger(Strict):
    """``upon`` each event of a kind; a response window ``after`` a delay and ``for`` a duration,
    or ``until`` the next event of a kind (the run's end when none follows)."""

    upon: str = Field(description="event kind, e.g. target_change, thruster_firing, observation_start")
    after: Duration | None = None
    for_: Duration | None = Field(None, alias="for")
    until: str | None = Field(None, min_length=1, description="event kind that ends each response window, e.g. observation_end")

    @model_validator(mode="after")
    def _one_end(self):
        if self.for_ is not None and self.until is not None:
            raise FieldError(("until",), "a response window ends after 'for' a duration or 'until' an event: give one, not both")
        return self

    @property
    def windowed(self) -> bool:
        """Each event opens a response window (``for`` or ``until``)."""
        return self.for_ is not None or self.until is not None


# --- metrics: one model per entry of verify.metrics.METRICS -------------------------------------
class _Magnitude(Strict):
    """Metrics of |signal| (vector signals: the norm, or the largest |component| with reduce: max_abs)."""


class Max(_Magnitude):
    type: Literal["max"]


class Min(_Magnitude):
    type: Literal["min"]


class Mean(_Magnitude):
    type: Literal["mean"]


class Rms(_Magnitude):
    type: Literal["rms"]


class Percentile(_Magnitude):
    type: Literal["percentile"]
    q: float = Field(gt=0, lt=100, description="percent")


class FractionWithin(_Magnitude):
    """Fraction of the window's samples where |signal| <= bound; with a trigger (and no ``for``),
    of the trigger's events."""

    type: Literal["fraction_within"]
    bound: Bound


class AtEvents(_Magnitude):
    """|signal| at each trigger event, reduced over the events."""

    type: Literal["at_events"]
    reduce: Literal["rms", "max", "mean", "std"] = "rms"


class SettlingTime(_Magnitude):
    """Time after each trigger after which |signal| stays within the band until the command next
    changes (or, with ``window``, until that long after the trigger): band_fraction of the
    commanded step (2 %), or an absolute band."""

    type: Literal["settling_time"]
    band_fraction: float | None = Field(None, gt=0, lt=1)
    band: Band | None = None
    window: Duration | None = Field(None, description="how long after each trigger the band must hold at most")

    @model_validator(mode="after")
    def _one_band(self):
        if (self.band_fraction is None) == (self.band is None):
            raise FieldError(("band_fraction",), "give exactly one of band_fraction (of the step, e.g. 0.02) or band (absolute)")
        return self


class LockDuration(_Magnitude):
    """The longest continuous interval of the window with |signal| <= bound."""

    type: Literal["lock_duration"]
    bound: Bound


class Stability(Strict):
    """The largest change of the signal over any interval of the stated length inside the window:
    peak-to-peak (vector signals: the largest over components) or standard deviation (vector:
    sqrt of the summed variances)."""

    type: Literal["stability"]
    measure: Literal["peak_to_peak", "std"] = "peak_to_peak"
    interval: Duration


Metric = Annotated[
    Union[Max, Min, Mean, Rms, Percentile, FractionWithin, AtEvents, SettlingTime, LockDuration, Stability],
    Field(discriminator="type"),
]

#: metrics that are judged per trigger event (a trigger is required, and ``for`` is not allowed)
EVENT_METRICS = ("at_events", "settling_time")


class Requirement(Strict):
    id: str = Field(min_length=1)
    text: str = Field(description="the requirement as written in its source")
    applies_to: list[str] = Field(min_length=1, description="spacecraft names (scenario spacecraft.name)")
    source: str = ""
    rationale: str = Field("", description="how the text is read into the checkable part")
    signal: str = Field(description="a recorded channel (docs/signals.md)")
    component: int | None = Field(None, ge=0, description="one element of a vector signal")
    reduce: Literal["norm", "max_abs"] = "norm"
    scope: Scope = Scope()
    trigger: Trigger | None = None
    metric: Metric
    comparison: Literal["<=", "<", ">=", ">", "within"] = "<="
    limit: Annotated[Union[Annotated[Quantity, Tag("quantity")], Annotated[Budget, Tag("budget")]],
                     Discriminator(lambda v: "budget" if isinstance(v, Budget) or (isinstance(v, dict) and "from" in v) else "quantity")]
    tolerance: Quantity | None = Field(None, description="with comparison 'within': |value - limit| <= tolerance")
    probability: float | None = Field(None, gt=0, lt=1, description="judge a campaign: P(a member passes) >= probability ...")
    confidence: float | None = Field(None, gt=0, lt=1, description="... at this confidence (Clopper-Pearson lower bound)")

    @field_validator("metric", mode="before")
    @classmethod
    def _shorthand(cls, metric):
        """``metric: rms`` is ``metric: {type: rms}``."""
        return {"type": metric} if isinstance(metric, str) else metric

    @model_validator(mode="after")
    def _consistent(self):
        if (self.probability is None) != (self.confidence is None):
            raise FieldError(("probability" if self.probability is None else "confidence",),
                             "a statistical criterion needs both probability and confidence (e.g. probability: 0.99, confidence: 0.95)")
        self._tolerance_consistent()
        self._trigger_consistent()
        kind = self.metric.type
        if isinstance(self.limit, Budget) and kind not in ("settling_time", "lock_duration"):
            raise FieldError(("limit",), f"a time budget limits a time: metric {kind} does not measure one")
        if kind in ("settling_time",) and isinstance(self.limit, Quantity) and self.limit.value <= 0:
            raise FieldError(("limit", "value"), f"a settling time limit must be positive, got {self.limit.value:g}")
        return self


    def _trigger_consistent(self):
        """The per-event metrics need a trigger and take no response window (settling_time may end
        its windows ``until`` an event); every other metric with a trigger needs one (``for`` or
        ``until``), except fraction_within, which without one counts the events."""
        kind, trigger = self.metric.type, self.trigger
        if kind in EVENT_METRICS:
            if trigger is None:
                raise FieldError(("metric", "type"), f"{kind} is judged per event: it needs a trigger (e.g. trigger: {{upon: target_change}})")
            if trigger.for_ is not None or trigger.after is not None:
                raise FieldError(("trigger",), f"{kind} is judged at (or from) each event: trigger 'after' and 'for' do not apply")
            if trigger.until is not None and kind != "settling_time":
                raise FieldError(("trigger", "until"), f"{kind} is judged at each event: 'until' applies to settling_time and "
                                 "to the metrics of a response window, not to it")
        elif kind != "fraction_within" and trigger is not None and not trigger.windowed:
            raise FieldError(("trigger",), f"with a trigger, {kind} is computed over each event's response window: give its "
                             "length (for: {value: 15, unit: min}) or the event that ends it (until: observation_end)")

    def _tolerance_consistent(self):
        """``within`` needs a tolerance > 0 in a unit of the limit's quantity, and a plain limit;
        the other comparisons take none."""
        if self.comparison != "within":
            if self.tolerance is not None:
                raise FieldError(("tolerance",), f"a tolerance applies to comparison 'within', not {self.comparison!r}")
            return
        if self.tolerance is None:
            raise FieldError(("comparison",), "comparison 'within' needs a tolerance (e.g. tolerance: {value: 0.004, unit: deg})")
        if isinstance(self.limit, Budget):
            raise FieldError(("limit",), "comparison 'within' compares with a stated value, not a time budget")
        if si_unit(self.tolerance.unit) != si_unit(self.limit.unit):
            raise FieldError(("tolerance", "unit"), f"tolerance unit {self.tolerance.unit!r} does not measure the limit's "
                             f"quantity ({self.limit.unit!r})")
        if self.tolerance.value <= 0:
            raise FieldError(("tolerance", "value"), f"a tolerance must be positive, got {self.tolerance.value:g}")

    def comparison_words(self) -> str:
        """The comparison as statements and reports print it before the limit: "<=", or
        "within 0.004 deg of"."""
        return self.comparison if self.tolerance is None else f"within {self.tolerance.value:g} {self.tolerance.unit} of"

    def tolerance_in_limit_unit(self) -> float | None:
        """The tolerance expressed in the limit's unit (None unless comparison is 'within')."""
        if self.tolerance is None:
            return None
        return to_si(self.tolerance.value, self.tolerance.unit) / to_si(1.0, self.limit.unit)


class RequirementFile(Strict):
    requirements: list[Requirement] = Field(min_length=1)

    @field_validator("requirements")
    @classmethod
    def _unique_ids(cls, reqs):
        seen = {}
        for k, r in enumerate(reqs):
            if r.id in seen:
                raise FieldError((k, "id"), f"requirement id {r.id!r} appears twice (first as requirements[{seen[r.id]}])")
            seen[r.id] = k
        return reqs


def statement(req: Requirement) -> str:
    """The requirement's checkable part as one structured sentence (docs/requirements-language.md):
    "[while C,] [after E,] [per orbit,] [upon E [after N] [for N | until the next E],] the METRIC of SIGNAL <= LIMIT";
    an any_of entry of ``while`` reads "(C1 or C2)"."""
    from verify.metrics import METRICS

    parts = []
    s = req.scope
    if s.from_s or s.to_s is not None:
        parts.append(f"from {s.from_s:g} s" + (f" to {s.to_s:g} s" if s.to_s is not None else ""))
    if s.while_:
        parts.append("while " + " and ".join(c.words() if isinstance(c, AnyOf) else c for c in s.while_))
    if s.after is not None:
        parts.append(f"after {s.after.event}" + (f" + {s.after.delay.value:g} {s.after.delay.unit}" if s.after.delay else ""))
    if s.per_orbit:
        parts.append("in each orbit")
    if req.trigger is not None:
        t = req.trigger
        words = f"upon each {t.upon}"
        if t.after is not None:
            words += f", after {t.after.value:g} {t.after.unit}"
        if t.for_ is not None:
            words += f", for {t.for_.value:g} {t.for_.unit}"
        if t.until is not None:
            words += f", until the next {t.until}"
        parts.append(words)
    signal = req.signal + (f"[{req.component}]" if req.component is not None else "")
    if METRICS[req.metric.type].magnitude:
        signal = f"|{signal}|" if req.reduce == "norm" else f"max |{signal}_i|"
    if isinstance(req.limit, Budget):
        terms = " - ".join(["the orbit period"] + [t.replace("_", " ") for t in req.limit.minus])
        limit = f"({terms}) in {req.limit.unit}"
    else:
        limit = f"{req.limit.value:g} {req.limit.unit}"
    sentence = f"{METRICS[req.metric.type].phrase(req.metric)} {signal} {req.comparison_words()} {limit}"
    if req.probability is not None:
        parts.insert(0, f"with probability >= {req.probability:g} at {100 * req.confidence:g} % confidence")
    return ", ".join(parts + [sentence]) if parts else sentence
