"""Recorded signals: the one format the simulator writes and the verifier reads.

A ``Signals`` holds a time grid ``t_s`` (T,) and named channels, each an array (N, T, ...)
(N batch members) in SI with a unit, a frame and a description, plus the events of the run
(e.g. each target change, with the step it commands in each error signal). On disk it is one
``signals.npz``: one array per channel under its name, ``t_s``, and ``__meta__`` (a JSON string
with units, frames, descriptions, events and provenance). ``docs/signals.md`` lists the
channels.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from adcs.core.attitude import attitude_angle_between, axis_angle_between, quat_to_matrix, rotate


@dataclass(frozen=True)
class Channel:
    values: np.ndarray  # (N, T, ...)
    unit: str
    frame: str
    description: str


@dataclass(frozen=True)
class Event:
    """Something that happened at ``time_s``; ``steps`` maps an error signal to the change the
    event commands in it (e.g. the slew angle of a target change), SI. ``member``: the batch
    member it happened to, or None when it happened to every member (a schedule they share)."""

    kind: str
    time_s: float
    steps: dict[str, float] = field(default_factory=dict)
    member: int | None = None


@dataclass
class Signals:
    t_s: np.ndarray
    channels: dict[str, Channel]
    events: list[Event]
    provenance: dict

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name].values

    def __contains__(self, name: str) -> bool:
        return name in self.channels

    @property
    def n_members(self) -> int:
        return max(c.values.shape[0] for c in self.channels.values())

    def events_for(self, member: int) -> list[Event]:
        """The events of batch member ``member``: its own and those every member shares (in
        time order; indexed once per list of events, as a batch's members ask for theirs)."""
        index = self.__dict__.get("_by_member")
        if index is None or index[0] is not self.events or index[1] != len(self.events):
            by_member: dict = {}
            for i, e in enumerate(self.events):
                by_member.setdefault(e.member, []).append((i, e))
            index = self.__dict__["_by_member"] = (self.events, len(self.events), by_member)
        own, shared = index[2].get(member, []), index[2].get(None, [])
        return [e for _, e in (sorted(shared + own, key=lambda p: p[0]) if own and shared else own or shared)]

    def events_of(self, kind: str, member: int = 0) -> list[Event]:
        return [e for e in self.events_for(member) if e.kind == kind]

    def save(self, path: Path) -> None:
        meta = {
            "format": "adcs-verify signals 1",
            "provenance": self.provenance,
            "channels": {
                n: {"unit": c.unit, "frame": c.frame, "description": c.description, "shape": list(c.values.shape)}
                for n, c in self.channels.items()
            },
            "events": [{"kind": e.kind, "time_s": e.time_s, "steps": e.steps, "member": e.member} for e in self.events],
        }
        arrays = {n: c.values for n, c in self.channels.items()}
        np.savez_compressed(path, t_s=self.t_s, __meta__=np.array(json.dumps(meta)), **arrays)

    @classmethod
    def load(cls, path: Path) -> Signals:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["__meta__"]))
            channels = {
                n: Channel(data[n], m["unit"], m["frame"], m["description"]) for n, m in meta["channels"].items()
            }
            t_s = data["t_s"]
        events = [Event(e["kind"], e["time_s"], e["steps"], e.get("member")) for e in meta["events"]]
        return cls(t_s=t_s, channels=channels, events=events, provenance=meta["provenance"])


def pointing_error(q_bt: np.ndarray, axis_b: np.ndarray) -> np.ndarray:
    """Angle between a body axis a and where the target wants it: angle(a, C_bt a), rad."""
    return axis_angle_between(axis_b, rotate(quat_to_matrix(q_bt), axis_b))


def target_change_events(t_s, target_times, target_q_ti, q_initial, body_axes_b, kinds=None, member=None) -> list[Event]:
    """One event per scheduled target that differs from the attitude held before it, inside
    the run; its steps are the commanded change of attitude_error and of each pointing error.
    ``kinds`` (one per row) names each row's event; default "target_change" for every row.
    ``member``: the batch member the targets are (None: every member's)."""
    kinds = ["target_change"] * len(target_times) if kinds is None else kinds
    times = np.asarray(target_times, dtype=float)
    inside = np.flatnonzero((times >= 0.0) & (times <= t_s[-1]))
    if inside.size == 0:
        return []
    # every row inside the run against the one before it (the initial attitude before the first), at once
    q_new = np.asarray(target_q_ti, dtype=float)[inside]
    q_old = np.concatenate([np.asarray(q_initial, dtype=float)[None], q_new[:-1]])
    slews = attitude_angle_between(q_new, q_old)
    c_old, c_new = quat_to_matrix(q_old), quat_to_matrix(q_new)
    pointing = {  # each axis' inertial target direction before and after: C_ti^T a
        name: axis_angle_between(np.einsum("kji,j->ki", c_old, axis), np.einsum("kji,j->ki", c_new, axis))
        for name, axis in body_axes_b.items()
    }
    events = []
    for j in np.flatnonzero(slews > 1e-9):
        steps = {"attitude_error": float(slews[j])} | {f"pointing_error_{name}": float(a[j]) for name, a in pointing.items()}
        events.append(Event(kinds[inside[j]], float(times[inside[j]]), steps, member))
    return events
