"""The on-disk kernel cache under repetition and concurrency, through the real CLI in fresh
processes (issue: the cache broke every run after the 33rd, and 1 concurrent pair in 12).

Each process gets its own cache root (XDG_CACHE_HOME) so the test sees exactly what the CLI
writes there. Slow: the cold runs compile the kernels (about a minute on two cores)."""

import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from adcs.core.jit_cache import IN_USE_S, KEEP_OTHER, prune_fingerprints

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = [str(ROOT / "scenarios" / "canx45_slew90.yaml"), str(ROOT / "scenarios" / "canx45_disturbed_orbit.yaml")]


def cli(cache_root: Path, *args: str, debug_cache: bool = False) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(cache_root)
    if debug_cache:
        env["NUMBA_DEBUG_CACHE"] = "1"
    return subprocess.run(
        [sys.executable, "-m", "verify.cli", *SCENARIOS, *args], capture_output=True, text=True, env=env, timeout=600
    )


def cache_files(cache_root: Path) -> list[Path]:
    return sorted(p for p in cache_root.rglob("*") if p.is_file())


@pytest.mark.slow
def test_forty_sequential_runs_pass_and_the_cache_stops_growing_after_the_first(tmp_path):
    cache = tmp_path / "cache"
    counts = []
    for run in range(1, 41):
        args = ("--out", str(tmp_path / "out")) if run in (1, 2, 40) else ()
        done = cli(cache, *args, debug_cache=run == 3)
        assert done.returncode == 0, (run, done.stderr[-2000:])
        counts.append(len(cache_files(cache)))
        if run == 3:  # a warm process loads every kernel and compiles (saves) nothing
            log = done.stdout + done.stderr
            assert "data loaded from" in log and "data saved to" not in log and "index saved to" not in log
    assert counts[0] > 0 and counts[1] == counts[0] and counts[-1] == counts[1], counts

    # warm and concurrent: four processes at once on the cache the sequential runs made
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: cli(cache), range(4)))
    assert [r.returncode for r in results] == [0] * 4, [r.stderr[-1000:] for r in results]
    assert len(cache_files(cache)) == counts[-1]


@pytest.mark.slow
def test_four_concurrent_runs_on_a_cold_cache_all_pass(tmp_path):
    cache = tmp_path / "cache"
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: cli(cache), range(4)))
    assert [r.returncode for r in results] == [0] * 4, [r.stderr[-1000:] for r in results]
    settled = len(cache_files(cache))
    assert cli(cache).returncode == 0 and len(cache_files(cache)) == settled


def test_old_fingerprint_directories_are_pruned_but_recent_ones_kept(tmp_path):
    now = time.time()
    current = tmp_path / "current"
    current.mkdir()
    ages_h = {"a": 2, "b": 3, "c": 30, "d": 300, "e": 0.5}  # hours since last use
    for name, hours in ages_h.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "kernel.nbi").write_text("x")
        os.utime(tmp_path / name, (now - hours * 3600, now - hours * 3600))
    removed = prune_fingerprints(tmp_path, keep=current, now=now)
    # the KEEP_OTHER most recent others (e, a) stay; of the rest, those idle over IN_USE_S go
    assert KEEP_OTHER == 2 and IN_USE_S == 3600
    assert sorted(p.name for p in removed) == ["b", "c", "d"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "current", "e"]
