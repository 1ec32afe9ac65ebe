"""The on-disk kernel cache under repetition and concurrency, through the real CLI in fresh
processes (issue: the cache broke every run after the 33rd, and 1 concurrent pair in 12).

Each process gets its own cache root (XDG_CACHE_HOME) so the test sees exactly what the CLI
writes there. Slow: a cold run compiles the frame loop (about a minute and a half on two cores),
so only the edit test compiles it, once, after the edit (its concurrent pair: one compiles, the
other waits and loads); it and the forty sequential runs (test_kernel_cache_repeat.py) start
from a copy of the suite's own warm cache, and the compile lock is shown on a tiny kernel."""

import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numba.core.config as numba_config
import pytest
from numba.core.caching import _CacheLocator

from adcs.core.jit_cache import (
    IN_USE_S,
    KEEP_OTHER,
    cache_base,
    compiled_once,
    configure_numba_cache,
    prune_fingerprints,
    source_fingerprint,
    tree_fingerprint,
)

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
    """The files of adcs-verify's caches under ``cache_root`` (matplotlib keeps its font list beside them)."""
    return sorted(p for p in (cache_root / "adcs-verify").rglob("*") if p.is_file())


def warm_copy_of_the_suites_cache(cache_root: Path) -> int:
    """Fill ``cache_root`` (an XDG_CACHE_HOME) with a copy of this process's kernel cache
    (:func:`copy_the_suites_kernel_cache`); the number of files copied."""
    copy_the_suites_kernel_cache(cache_root / "adcs-verify" / "numba" / source_fingerprint())
    return len(cache_files(cache_root))


def copy_the_suites_kernel_cache(fingerprint_dir: Path) -> None:
    """Copy this process's kernel cache, after a CLI run of SCENARIOS on it (which compiles only
    if nothing in the suite has yet), to ``fingerprint_dir``. numba files a kernel under a folder
    named by the hash of its source file's folder, and the frame-loop kernel's source is written
    into the cache itself (adcs.fly.kernel_source): the copy's folder is renamed for its new place."""
    done = subprocess.run([sys.executable, "-m", "verify.cli", *SCENARIOS], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    shutil.copytree(numba_config.CACHE_DIR, fingerprint_dir)
    old, new = (_CacheLocator.get_suitable_cache_subpath(str(Path(root) / "frame_loop" / "kernel.py"))
                for root in (numba_config.CACHE_DIR, fingerprint_dir))
    (fingerprint_dir / old).rename(fingerprint_dir / new)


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


# --- a pinned cache directory never runs stale code (issue 25) --------------------------------

GG_LINE = "k = 3.0 * MU_EARTH_M3_S2 / (r * r * r)"  # adcs/environment/disturbances.py, tau_gg's factor

FLY_GRAVITY_GRADIENT = """
import sys, yaml
from pathlib import Path
import adcs
assert Path(adcs.__file__).resolve().is_relative_to(Path.cwd().resolve()), adcs.__file__
from adcs.fly.run import load_scenario, run_scenario
data = yaml.safe_load(Path("scenarios/canx45_disturbed_orbit.yaml").read_text())
data["spacecraft"].pop("sensors"); data["spacecraft"].pop("magnetorquers")
data["flight_software"] = {"control_period_s": 1.0, "estimator": "truth", "controller": {"type": "open_loop", "wheel_torque_commands": [{"time_s": 0.0, "wheel_torque_mn_m": [0.0, 0.0, 0.0]}]}}
data["initial"]["attitude"] = {"axis": [1, 1, 0], "angle_deg": 30}
for name in ("aero", "srp", "magnetic"):
    data["environment"]["disturbances"][name] = {"enabled": False}
data["simulation"]["duration_s"] = 5.0
data["requirements"] = []
path = Path("gg.yaml"); path.write_text(yaml.safe_dump(data))
_, signals = run_scenario(load_scenario(path), path)
print(repr(float(signals["torque_gravity_gradient_b"][0, 0, 0])))
"""


def fly_copy(copy: Path, cache_env: dict) -> float:
    """The recorded gravity-gradient torque (x, frame 0) from a fresh process importing ``copy``."""
    done = subprocess.run([sys.executable, "-c", FLY_GRAVITY_GRADIENT], cwd=copy, capture_output=True, text=True,
                          env=copy_env(copy, cache_env), timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return float(done.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_an_edit_reaches_the_next_flights_which_compile_it_at_once_and_the_cache_then_stops_growing(tmp_path):
    """tau_gg = 3 mu / r^3 o_b x (I o_b): doubling its factor 3 -> 6 in a copy of the package
    doubles the recorded torque on the same pinned cache directory (the frame-loop kernel
    inlines it; numba alone would load the old kernel). The pinned directory starts with the
    suite's kernels for the unedited sources (the copy has their fingerprint), so the first
    flight loads them. After the edit two CLI processes of the copy fly at once on the edited
    sources' empty directory (the race of the original issue: 1 concurrent pair in 12 failed):
    both pass, and the frame loop compiles once (adcs.core.jit_cache.compiled_once): one
    process saves it, the other loads what the first saved. Two more runs load everything and
    save nothing. The unpinned root (XDG_CACHE_HOME) is keyed the same way: the test below."""
    copy = tmp_path / "copy"
    for part in ("adcs", "verify", "scenarios", "requirements"):
        shutil.copytree(ROOT / part, copy / part, ignore=shutil.ignore_patterns("__pycache__"))
    assert tree_fingerprint(copy / "adcs") == source_fingerprint()
    copy_the_suites_kernel_cache(tmp_path / "pinned" / "adcs-verify" / source_fingerprint())
    cache_env = {"NUMBA_CACHE_DIR": str(tmp_path / "pinned")}
    before = fly_copy(copy, cache_env)
    source = copy / "adcs" / "environment" / "disturbances.py"
    assert source.read_text().count(GG_LINE) == 1
    source.write_text(source.read_text().replace(GG_LINE, GG_LINE.replace("3.0 *", "6.0 *")))
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda _: cli_of(copy, cache_env | {"NUMBA_DEBUG_CACHE": "1"}), range(2)))
    assert [r.returncode for r in results] == [0] * 2, [r.stderr[-1000:] for r in results]
    kernel_log = [[line for line in r.stdout.splitlines() if "fly_members_kernel" in line] for r in results]
    saved = [any("data saved to" in line for line in log) for log in kernel_log]
    loaded = [any("data loaded from" in line for line in log) for log in kernel_log]
    assert sorted(saved) == [False, True] and loaded == [not s for s in saved], kernel_log
    settled = len(cache_files(tmp_path / "pinned"))
    for _ in range(2):
        assert cli_of(copy, cache_env).returncode == 0 and len(cache_files(tmp_path / "pinned")) == settled
    after = fly_copy(copy, cache_env)
    assert before != 0.0 and after == pytest.approx(2.0 * before, rel=1e-12), (before, after)
    assert len([p for p in (tmp_path / "pinned").rglob("*") if p.is_dir() and len(p.name) == 16]) == 2


def cli_of(copy: Path, cache_env: dict) -> subprocess.CompletedProcess:
    """The CLI of the package copy ``copy`` on SCENARIOS, in a fresh process on ``cache_env``."""
    return subprocess.run([sys.executable, "-m", "verify.cli", *SCENARIOS], cwd=copy, capture_output=True, text=True,
                          env=copy_env(copy, cache_env), timeout=900)


def copy_env(copy: Path, cache_env: dict) -> dict:
    """This process's environment for a fresh process of the package copy ``copy`` on the cache roots ``cache_env``."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    return env | cache_env | {"PYTHONPATH": str(copy)}


@pytest.mark.parametrize("variable", ["NUMBA_CACHE_DIR", "XDG_CACHE_HOME"])
def test_either_cache_root_holds_the_kernels_under_the_sources_fingerprint(tmp_path, monkeypatch, variable):
    """Pinned or not, numba's cache directory is <root>/adcs-verify/.../<fingerprint of the
    sources>, and the fingerprint moves with any edit of any module: the edit test above flies
    this for NUMBA_CACHE_DIR; here both roots resolve so, without compiling."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv(variable, str(tmp_path / "root"))
    monkeypatch.setattr(numba_config, "CACHE_DIR", numba_config.CACHE_DIR)  # restored after the test
    configure_numba_cache()
    assert Path(numba_config.CACHE_DIR) == cache_base() / source_fingerprint()
    assert Path(numba_config.CACHE_DIR).is_dir() and Path(numba_config.CACHE_DIR).is_relative_to(tmp_path / "root")

    copy = tmp_path / "copy"
    shutil.copytree(ROOT / "adcs", copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = tree_fingerprint(copy)
    source = copy / "environment" / "disturbances.py"
    source.write_text(source.read_text().replace(GG_LINE, GG_LINE.replace("3.0 *", "6.0 *")))
    tree_fingerprint.cache_clear()
    assert tree_fingerprint(copy) != before


# --- a cold kernel compiles in one process at a time --------------------------------------------

TINY_KERNEL = """
from numba import njit


@njit(cache=True)
def plus_one(x):
    return x + 1.0
"""

CALL_TINY_KERNEL = """
import sys, time
from pathlib import Path
from adcs.core.jit_cache import compiled_once
sys.path.insert(0, sys.argv[1])
import tiny
print("waiting", flush=True)
with compiled_once(Path(tiny.__file__), tiny.plus_one):
    entered = time.time()
    assert tiny.plus_one(1.0) == 2.0
print(entered, tiny.plus_one.stats.cache_hits[tiny.plus_one.signatures[0]], flush=True)
"""


def test_a_cold_kernel_waits_for_the_process_compiling_it_and_then_loads_it(tmp_path):
    """While another process holds a kernel's compile lock (adcs.core.jit_cache.compiled_once),
    a process calling it cold waits and then compiles it; the next process finds it in the
    cache and goes straight through (without a lock: it loads it)."""
    import fcntl

    (tmp_path / "tiny.py").write_text(TINY_KERNEL)
    env = copy_env(ROOT, {"NUMBA_CACHE_DIR": str(tmp_path / "cache")})
    command = [sys.executable, "-c", CALL_TINY_KERNEL, str(tmp_path)]
    with open(tmp_path / "tiny.compile.lock", "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        first = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert first.stdout.readline().strip() == "waiting"
        time.sleep(1.0)  # time enough to compile the tiny kernel, were it not waiting
        released = time.time()
    out, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    entered, hits = out.split()
    assert float(entered) >= released and hits == "0"  # it waited, then compiled
    second = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    assert second.stdout.split()[-1] == "1"  # loaded from the cache the first one saved


def test_without_a_place_for_the_lock_the_kernel_still_runs(tmp_path):
    from numba import njit

    kernel = njit(lambda x: x + 1.0)
    with compiled_once(tmp_path / "no" / "such" / "dir" / "kernel.py", kernel):
        assert kernel(1.0) == 2.0
    assert not (tmp_path / "no").exists()
