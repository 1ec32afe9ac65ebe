"""adcs.fly.run.preview_signals: what requirements are checked against before flying must be what a
flight records: the same channels with the same units and shapes past the time axis, and the
same events."""

from pathlib import Path

import pytest

from adcs.fly.build import build
from adcs.fly.run import load_scenario, preview_signals, run_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", ["canx45_slew90.yaml", "canx45_disturbed_orbit.yaml", "studies/singularity_modified.yaml"])
def test_the_preview_names_every_channel_unit_and_event_a_flight_records(name):
    path = ROOT / "scenarios" / name
    scenario = load_scenario(path)
    built = build(scenario, path.parent, batch_size=2)
    preview = preview_signals(built)
    _, flown = run_scenario(scenario, path, built=built)
    assert set(preview.channels) == set(flown.channels)
    for key, channel in flown.channels.items():
        assert preview.channels[key].unit == channel.unit, key
        assert preview[key].shape[0] == channel.values.shape[0] and preview[key].shape[2:] == channel.values.shape[2:], key
    assert [(e.kind, e.time_s, e.member, e.steps) for e in preview.events] == [(e.kind, e.time_s, e.member, e.steps) for e in flown.events]
