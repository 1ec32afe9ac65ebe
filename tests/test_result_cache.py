"""The result cache: an unchanged run is not flown again and gives the same artefacts; any
change to what it depends on, --no-cache or a corrupted entry flies it again."""

import json
import zipfile

import pytest

import verify.execute
from verify import result_cache
from verify.cli import main

SLEW = "canx45_slew90.yaml"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    root = tmp_path / "results-cache"
    monkeypatch.setenv("ADCS_VERIFY_RESULT_CACHE", str(root))
    return root


@pytest.fixture
def flights(monkeypatch):
    """The number of flights adcs.fly.run.run_scenario made through the CLI."""
    calls = []
    real = verify.execute.run_scenario

    def counting(*args, **kwargs):
        calls.append(args[1])
        return real(*args, **kwargs)

    monkeypatch.setattr(verify.execute, "run_scenario", counting)
    return calls


def files(directory):
    return {p.relative_to(directory): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def test_an_unchanged_scenario_is_not_flown_again_and_gives_the_same_artefacts(scenario_variant, cache, flights, tmp_path, capsys):
    path = scenario_variant(SLEW)
    first, second = tmp_path / "first", tmp_path / "second"
    assert main([str(path), "--out", str(first)]) == 0
    assert len(flights) == 1 and "cached result used" not in capsys.readouterr().err
    assert main([str(path), "--out", str(second)]) == 0
    assert len(flights) == 1
    assert f"{path}: cached result used (stored " in capsys.readouterr().err
    a, b = files(first), files(second)
    assert set(a) == set(b) and {"canx45_slew90/signals.npz", "canx45_slew90/AC.16.png"} <= {str(p) for p in a}
    differing = [p for p in a if a[p] != b[p]]
    assert [str(p) for p in differing] == ["results.json"]  # only its cache record
    one, two = json.loads(a[differing[0]]), json.loads(b[differing[0]])
    assert one["runs"][0].pop("cache") == {"hit": False} and two["runs"][0].pop("cache")["hit"] is True
    assert one == two
    assert main([str(path)]) == 0 and len(flights) == 1  # an entry with signals serves a run without --out


def test_editing_the_requirement_file_flies_again(scenario_variant, cache, flights, tmp_path):
    path = scenario_variant(SLEW)
    assert main([str(path)]) == 0 and main([str(path)]) == 0
    assert len(flights) == 1
    requirements = tmp_path / "requirements" / "canx45.yaml"
    requirements.write_text(requirements.read_text() + "\n# reviewed\n")
    assert main([str(path)]) == 0
    assert len(flights) == 2


def test_no_cache_flies_and_a_new_seed_misses(scenario_variant, cache, flights):
    path = scenario_variant(SLEW)
    assert main([str(path)]) == 0
    assert main([str(path), "--no-cache"]) == 0
    assert len(flights) == 2
    assert main([str(path), "--seed", "7"]) == 0
    assert len(flights) == 3
    assert main([str(path), "--seed", "7"]) == 0 and main([str(path)]) == 0
    assert len(flights) == 3


def test_an_entry_without_what_the_run_writes_is_a_miss(scenario_variant, cache, flights, tmp_path):
    path = scenario_variant(SLEW)
    assert main([str(path)]) == 0
    assert main([str(path), "--report", str(tmp_path / "report.html")]) == 0  # needs the figures
    assert main([str(path), "--out", str(tmp_path / "out")]) == 0  # needs signals.npz
    assert len(flights) == 3
    assert (tmp_path / "out" / "canx45_slew90" / "signals.npz").is_file()


def test_a_corrupted_entry_is_ignored_and_replaced(scenario_variant, cache, flights):
    path = scenario_variant(SLEW)
    assert main([str(path)]) == 0
    (entry,) = cache.glob("*.zip")
    entry.write_bytes(entry.read_bytes()[: entry.stat().st_size // 2])
    assert main([str(path)]) == 0
    assert len(flights) == 2
    with zipfile.ZipFile(entry) as archive:
        assert archive.testzip() is None
    assert main([str(path)]) == 0 and len(flights) == 2


def test_the_key_names_every_file_a_scenario_names(scenario_variant, root, tmp_path):
    from adcs.fly.run import load_scenario

    path = scenario_variant(SLEW)
    key = result_cache.run_key(path, load_scenario(path), seed=1, members=1, member=None)
    assert set(key["files"]) == {"../requirements/canx45.yaml"}
    assert {"scenario_sha256", "tool_version", "adcs_source", "verify_source"} <= set(key)
    assert key["options"] == {"seed": 1, "members": 1, "member": None}
    assert result_cache.key_hash(key) != result_cache.key_hash(key | {"options": {"seed": 1, "members": 1, "member": 3}})

    (path.parent / "commands.csv").write_text("time_s,w1,w2,w3\n0,0,0,0\n")
    open_loop = scenario_variant(SLEW, edit_scenario=lambda s: s["flight_software"].update(controller={"type": "open_loop", "csv": "commands.csv"}))
    assert "commands.csv" in result_cache.named_files(open_loop, load_scenario(open_loop))
    orbit = root / "scenarios" / "canx45_disturbed_orbit.yaml"
    assert "adcs:data/tle/gnb.tle" in result_cache.named_files(orbit, load_scenario(orbit))


def test_the_cache_can_be_turned_off(monkeypatch, tmp_path):
    monkeypatch.setenv("ADCS_VERIFY_RESULT_CACHE", "off")
    assert result_cache.cache_root() is None
    monkeypatch.delenv("ADCS_VERIFY_RESULT_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert result_cache.cache_root() == tmp_path / "adcs-verify" / "results"


def test_concurrent_writers_and_readers_see_whole_entries(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    from verify.verdicts import BatchVerdict, Verdict

    key = {"format": result_cache.FORMAT, "scenario": "x"}
    results = [BatchVerdict([Verdict("AC.16", "text", "pass", 31.0, 50.0, "s", 19.0, "<=", "e")])]
    big = tmp_path / "signals.npz"
    big.write_bytes(bytes(range(256)) * 20_000)  # 5 MB: a write takes long enough to overlap reads

    def work(i):
        if i % 2:
            return result_cache.store(tmp_path / "cache", key, results, {"findings": {}}, {"AC.16.png": b"png"}, {"signals.npz": big})
        return result_cache.load(tmp_path / "cache", key, signals=True, figures=True)

    with ThreadPoolExecutor(8) as pool:
        done = list(pool.map(work, range(40)))
    loaded = [d for d in done if isinstance(d, result_cache.Entry)]
    assert loaded and all(e.results[0].members[0].margin == 19.0 and e.figures() == {"AC.16.png": b"png"} for e in loaded)
    assert [p.name for p in (tmp_path / "cache").iterdir()] == [f"{result_cache.key_hash(key)}.zip"]  # no temporaries left


def test_the_store_keeps_the_most_recently_used_entries_within_its_size(tmp_path):
    import os

    from verify.result_cache import prune

    for i in range(5):  # entries used at t = 1000 + 100 i, 1 kB each
        (tmp_path / f"entry{i}.zip").write_bytes(b"x" * 1000)
        os.utime(tmp_path / f"entry{i}.zip", (1000 + 100 * i, 1000 + 100 * i))
    (tmp_path / ".entry9.tmp-1-ab.zip").write_bytes(b"x")  # a killed writer's, long ago
    os.utime(tmp_path / ".entry9.tmp-1-ab.zip", (0, 0))
    (tmp_path / ".entry8.tmp-2-cd.zip").write_bytes(b"x")  # a writer's at work now
    removed = prune(tmp_path, max_bytes=2500, now=5000.0)
    assert sorted(p.name for p in removed) == [".entry9.tmp-1-ab.zip", "entry0.zip", "entry1.zip", "entry2.zip"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [".entry8.tmp-2-cd.zip", "entry3.zip", "entry4.zip"]
