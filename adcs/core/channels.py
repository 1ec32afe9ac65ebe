"""What a model records: channel specifications, and the record arrays allocated from them.

Every stage of the frame loop (adcs.fly.simulation) owns a NamedTuple of record arrays and a
tuple of :class:`ChannelSpec` in the same order, one per field: name, per-sample shape, unit,
frame and meaning. The kernel fills the arrays, (N, T) + shape each; adcs.fly.run turns them into
named signals (adcs.core.signals) with the metadata of their spec, and docs/signals.md lists them.
A shape entry ``"W"`` stands for the number of wheels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ChannelSpec:
    name: str
    shape: tuple  # per sample; ints, or "W" for the number of wheels
    unit: str
    frame: str
    description: str

    def core_shape(self, n_wheels: int) -> tuple[int, ...]:
        return tuple(n_wheels if d == "W" else int(d) for d in self.shape)


def allocate(record_type, specs: tuple[ChannelSpec, ...], n_members: int, n_samples: int, n_wheels: int):
    """A ``record_type`` (NamedTuple whose fields are the specs' names, in order) of zeroed
    (N, T) + shape float64 arrays."""
    assert record_type._fields == tuple(s.name for s in specs), (record_type._fields, specs)
    return record_type(*(np.zeros((n_members, n_samples) + s.core_shape(n_wheels)) for s in specs))


def floats_per_sample(specs: tuple[ChannelSpec, ...], n_wheels: int) -> int:
    """Float64 values one member records per sample under ``specs``."""
    return sum(int(np.prod(s.core_shape(n_wheels))) for s in specs)
