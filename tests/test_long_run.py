"""Long runs (adcs.fly.segments, adcs.fly.stream, verify.streamed): a run flown in segments and streamed
to disk equals the run flown in one piece bit for bit; a run stopped after a segment and
resumed equals the uninterrupted one; requirements evaluated from the files equal the
in-memory evaluation; memory holds one segment."""

from pathlib import Path

import numpy as np
import pytest
import yaml

import adcs.fly.simulation
from adcs.environment.albedo import albedo_cells
from adcs.environment.precompute import precompute_environment
from adcs.fly.build import build
from adcs.fly.run import record_to_signals
from adcs.fly.segments import segment_bounds, segment_inputs
from adcs.fly.simulation import fly
from adcs.fly.stream import StreamedSignals, fly_streamed, merge_windows, segment_path
from adcs.scenario.schema import Scenario
from verify.cli import main
from verify.evaluate import evaluate, evaluate_batch
from verify.requirements import Requirement
from verify.streamed import evaluate_batch_streamed, evaluate_streamed, problem, summarise
from verify.verdicts import BatchVerdict

ROOT = Path(__file__).resolve().parents[1]


def _brite(duration_s: float, segment_s: float | None, **extra) -> Scenario:
    """brite_observe with every model on: gyros with their bias estimated (power cycles), a
    detumble-then-active mode schedule, the first slew early."""
    data = yaml.safe_load((ROOT / "scenarios" / "brite_observe.yaml").read_text())
    data["simulation"]["duration_s"] = duration_s
    data["spacecraft"]["sensors"]["gyro"] = {"preset": "adis16251"}
    data["flight_software"]["estimator"]["estimate_gyro_bias"] = True
    data["flight_software"]["detumble_gain_a_m2_s_per_t"] = 1.0e4
    data["flight_software"]["modes"] = [{"time_s": 0, "mode": "detumble"}, {"time_s": 100, "mode": "active"}]
    data["targets"][0]["time_s"] = 150.0
    data["requirements"] = []
    if segment_s is not None:
        data["simulation"]["stream"] = {"segment_s": segment_s}
    data.update(extra)
    return Scenario.model_validate(data)


def _streamed(tmp_path, scenario, **kw):
    return fly_streamed(build(scenario, ROOT / "scenarios"), scenario, tmp_path / "stream", {"test": True}, **kw)


def _all(stream: StreamedSignals):
    return stream.rows(list(stream.channels), 0, stream.n_samples)


@pytest.fixture(scope="module")
def short_whole():
    built = build(_brite(600.0, None), ROOT / "scenarios")
    return record_to_signals(built, fly(built.inputs), {})


def test_a_streamed_run_in_segments_equals_the_run_in_one_piece_bit_for_bit(tmp_path, short_whole):
    stream = _streamed(tmp_path, _brite(600.0, 170.0))  # four segments, the last of 90 samples
    assert len(stream.bounds) == 4 and stream.n_samples == short_whole.t_s.size
    got = _all(stream)
    assert set(got.channels) == set(short_whole.channels)
    assert np.array_equal(got.t_s, short_whole.t_s)
    for name, channel in short_whole.channels.items():
        assert np.array_equal(got[name], channel.values, equal_nan=True), name
    assert [(e.kind, e.time_s, e.steps) for e in stream.events] == [(e.kind, e.time_s, e.steps) for e in short_whole.events]


def test_a_run_stopped_after_a_segment_resumes_and_equals_the_uninterrupted_run(tmp_path, short_whole):
    scenario = _brite(600.0, 170.0)
    assert _streamed(tmp_path, scenario, stop_after=1) is None
    directory = tmp_path / "stream"
    assert segment_path(directory, 1).exists() and not segment_path(directory, 2).exists()
    assert not (directory / "run.json").exists()
    (directory / f".{segment_path(directory, 2).name}.tmp").write_bytes(b"a torn write")  # a writer killed mid-file
    first = segment_path(directory, 0).stat().st_mtime_ns
    stream = _streamed(tmp_path, scenario)
    assert segment_path(directory, 0).stat().st_mtime_ns == first  # resumed, not re-flown
    assert not list(directory.glob(".*.tmp"))
    got = _all(stream)
    for name, channel in short_whole.channels.items():
        assert np.array_equal(got[name], channel.values, equal_nan=True), name


def test_a_stream_directory_of_another_run_is_refused(tmp_path):
    from adcs.fly.stream import StreamError

    _streamed(tmp_path, _brite(300.0, 170.0), stop_after=0)
    with pytest.raises(StreamError, match="another run"):
        _streamed(tmp_path, _brite(600.0, 170.0))


def test_segments_are_segment_sized_and_add_nothing_to_the_setup_cache(tmp_path, monkeypatch, setup_cache):
    sizes = []
    allocate = adcs.fly.simulation.allocate_record

    def spy(n_members, n_samples, *rest):
        sizes.append(n_samples)
        return allocate(n_members, n_samples, *rest)

    monkeypatch.setattr(adcs.fly.simulation, "allocate_record", spy)
    scenario = _brite(1000.0, 200.0)
    built = build(scenario, ROOT / "scenarios")
    assert built.inputs.environment.r_i_m.shape[0] == 201 and built.inputs.albedo.e_w_m2.shape[0] == 201
    assert built.environment.t_s.size == 201
    kept = sorted(setup_cache.iterdir())  # the build's own: its first segment's field
    assert any(p.name.startswith("igrf-") for p in kept)
    fly_streamed(built, scenario, tmp_path / "stream", {})
    assert sizes == [200] * 5 + [1]  # samples 0..1000: five segments of 200 frames and the last sample
    for k0, k1 in segment_bounds(built.inputs.timing.n_frames, 200):
        inputs, timeline = segment_inputs(built, scenario, k0, k1)
        assert inputs.environment.r_i_m.shape[0] == min(k1, 1000) - k0 + 1 == timeline.t_s.size
    assert sorted(setup_cache.iterdir()) == kept  # a long run's segments: computed, never kept


def test_a_segments_environment_is_the_whole_runs_rows_bit_for_bit():
    config = _brite(600.0, None).environment
    t = np.arange(5001) * 1.0
    whole = precompute_environment(config, t)
    cells = albedo_cells(whole.r_i_m, whole.sun_i, whole.sun_distance_m)
    for k0, k1 in [(0, 1400), (1399, 2900), (2899, 5001)]:  # rows a segment reads, away from any chunk edge
        part = precompute_environment(config, t[k0:k1], field_t_s=2500.0)
        for name in ("r_i_m", "v_i_m_s", "b_i_t", "sun_i", "sun_distance_m", "sunlit_fraction", "rho_kg_m3", "alt_m"):
            assert np.array_equal(getattr(part, name), getattr(whole, name)[k0:k1]), (k0, name)
        part_cells = albedo_cells(part.r_i_m, part.sun_i, part.sun_distance_m)
        for name in cells._fields:
            assert np.array_equal(getattr(part_cells, name), getattr(cells, name)[k0:k1]), (k0, name)


def test_eclipse_windows_split_at_a_segment_boundary_merge_into_one():
    assert merge_windows([(10.0, 50.0), (50.0, 80.0), (90.0, 95.0)]) == [(10.0, 80.0), (90.0, 95.0)]


def _req(**fields) -> Requirement:
    base = {"id": "X", "text": "x", "applies_to": ["BRITE"], "comparison": "<=", "limit": {"value": 1.0, "unit": "deg"},
            "signal": "pointing_error_telescope", "metric": "rms"}
    return Requirement.model_validate(base | fields)


REQUIREMENTS = [  # (requirement, exact): per-orbit and windowed metrics bit for bit, pooled ones to rounding
    (_req(scope={"per_orbit": True}, metric={"type": "lock_duration", "bound": {"value": 0.5, "unit": "deg"}},
          comparison=">=", limit={"value": 15, "unit": "min"}), True),  # AC.12
    (_req(scope={"per_orbit": True}, metric="max"), True),
    (_req(scope={"per_orbit": True, "while": ["observing"]}, metric="rms"), True),
    (_req(scope={"per_orbit": True, "while": ["observing"]}, signal="attitude_error_b",
          metric={"type": "stability", "measure": "peak_to_peak", "interval": {"value": 60, "unit": "s"}},
          limit={"value": 1.5, "unit": "arcmin"}), True),
    (_req(scope={"per_orbit": True, "while": ["sunlit"]}, metric={"type": "percentile", "q": 95}), True),
    (_req(trigger={"upon": "observation_start", "for": {"value": 600, "unit": "s"}}, metric="max"), True),
    (_req(metric="max", signal="determination_error", limit={"value": 60, "unit": "arcsec"}), True),
    (_req(scope={"while": ["observing"]}), False),  # AC.10
    (_req(signal="determination_error", limit={"value": 60, "unit": "arcsec"}), False),
    (_req(scope={"while": [{"any_of": ["observing", "eclipse"]}]}, signal="determination_error",
          limit={"value": 60, "unit": "arcsec"}), False),  # an OR of conditions, as DET-BRITE's
    (_req(scope={"while": ["eclipse"]}, metric={"type": "fraction_within", "bound": {"value": 0.5, "unit": "deg"}},
          comparison=">=", limit={"value": 0.9, "unit": "1"}), False),
    (_req(metric="mean"), False),
]


def test_requirements_evaluated_from_the_files_equal_the_in_memory_evaluation(tmp_path):
    duration = 11_800.0  # two orbits of BRITE-Toronto (5874 s) and a little
    built = build(_brite(duration, None), ROOT / "scenarios")
    whole = record_to_signals(built, fly(built.inputs), {})
    stream = _streamed(tmp_path, _brite(duration, 2500.0))  # orbits and observations straddle segments
    summary = summarise(stream)
    for req, exact in REQUIREMENTS:
        assert not problem(req), req
        mine, theirs = evaluate_streamed(req, stream, summary), evaluate(req, whole)
        assert mine.verdict == theirs.verdict and mine.verdict in ("pass", "fail"), (req.scope, req.metric, mine.note)
        if exact:
            assert (mine.value, mine.margin, mine.note) == (theirs.value, theirs.margin, theirs.note), (req.metric, req.scope)
        else:
            assert mine.value == pytest.approx(theirs.value, rel=1e-12, abs=0.0), (req.metric, req.scope)
    per_orbit = evaluate_streamed(REQUIREMENTS[0][0], stream, summary)
    assert "worst of 2 orbits" in per_orbit.note
    # one aggregate: a probability requirement is judged on the campaign, streamed or in memory
    # (one member cannot show P >= 0.99 at 95 % confidence, although it passes)
    statistical = _req(metric="max", signal="determination_error", limit={"value": 10, "unit": "deg"},
                       probability=0.99, confidence=0.95)
    mine, theirs = evaluate_batch_streamed(statistical, stream, summary), evaluate_batch(statistical, whole)
    assert mine.members[0].verdict == theirs.members[0].verdict == "pass"
    assert BatchVerdict(theirs.members).verdict == "pass"  # without the criterion it would pass
    assert mine.verdict == theirs.verdict == "fail"
    assert mine.pass_lower_bound == theirs.pass_lower_bound < 0.99


def test_unsupported_requirements_on_a_streamed_run_are_named():
    assert "settling" in problem(_req(trigger={"upon": "target_change"},
                                      metric={"type": "settling_time", "band": {"value": 0.5, "unit": "deg"}},
                                      limit={"value": 30, "unit": "min"}))
    assert "per orbit" in problem(_req(metric={"type": "percentile", "q": 95}))
    assert "until" in problem(_req(trigger={"upon": "observation_start", "until": "observation_end"}, metric="max"))


def _write(tmp_path, scenario_data: dict) -> Path:
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(scenario_data, sort_keys=False))
    return path


def _brite_data(**simulation) -> dict:
    data = yaml.safe_load((ROOT / "scenarios" / "brite_observe.yaml").read_text())
    data["simulation"] |= simulation
    data["requirements"] = [{"file": str(ROOT / "requirements" / "brite.yaml")}]
    return data


def test_a_streamed_run_with_an_unsupported_requirement_or_no_out_is_bad_input(tmp_path, capsys):
    path = _write(tmp_path, _brite_data(duration_s=600.0, stream={"segment_s": 300}))
    assert main([str(path), "--out", str(tmp_path / "out")]) == 2  # AC.11 (stability over the run), AC.13 (settling)
    err = capsys.readouterr().err
    assert "AC.11" in err and "AC.13" in err and "per_orbit" in err
    assert not (tmp_path / "out").exists()
    data = _brite_data(duration_s=600.0, stream={"segment_s": 300})
    data["requirements"][0]["ids"] = ["AC.10", "DET-BRITE"]
    assert main([str(_write(tmp_path, data))]) == 2
    assert "give --out" in capsys.readouterr().err


def test_the_cli_streams_a_run_and_verifies_it(tmp_path):
    import json

    data = _brite_data(duration_s=5700.0, stream={"segment_s": 2000})  # through the first observation (4743-5643 s)
    data["requirements"][0]["ids"] = ["AC.10", "AC.12", "DET-BRITE"]
    out = tmp_path / "out"
    assert main([str(_write(tmp_path, data)), "--out", str(out)]) in (0, 1)
    reqs = {r["id"]: r for r in json.loads((out / "results.json").read_text())["runs"][0]["requirements"]}
    assert reqs["AC.12"]["verdict"] == "untested"  # shorter than an orbit
    assert reqs["AC.10"]["verdict"] in ("pass", "fail") and reqs["DET-BRITE"]["verdict"] in ("pass", "fail")
    assert sorted(p.name for p in (out / "long" / "stream").glob("segment-*.parquet")) == [
        "segment-000000.parquet", "segment-000001.parquet", "segment-000002.parquet"]


def test_a_run_over_the_memory_budget_is_pointed_to_streaming(monkeypatch):
    monkeypatch.setenv("ADCS_VERIFY_MEMORY_GIB", "1")
    data = _brite_data(duration_s=8_640_000.0)
    data["requirements"] = []
    with pytest.raises(ValueError, match="simulation.stream"):
        Scenario.model_validate(data)
    data["simulation"]["stream"] = {"segment_s": 86400}
    Scenario.model_validate(data)  # one day a segment fits
    data["simulation"]["stream"] = {"segment_s": 1.5}
    with pytest.raises(ValueError, match="whole number"):
        Scenario.model_validate(data)


def test_the_100_day_campaign_passes_every_check_before_flying(tmp_path):
    from verify.plan import prepare
    from verify.streamed import check

    path = ROOT / "scenarios" / "long" / "brite_100day.yaml"
    plan = prepare(path)  # schemas, requirements, the 100-day orbit's checks, the first day's environment
    sim = plan.scenario.simulation
    assert sim.duration_s == 8_640_000 and sim.stream.segment_s == 86_400
    assert plan.built.inputs.environment.r_i_m.shape[0] == 86_401  # one day in memory, not 100
    assert [s.requirement.id for s in plan.selected] == ["AC.10", "AC.12", "DET-BRITE"]
    assert check(plan, "brite_100day", tmp_path) == []
