"""Forty sequential runs and four concurrent ones on a warm kernel cache, through the real CLI in
fresh processes (issue: the cache broke every run after the 33rd). In a file of its own so that
the suite's workers (test.sh: pytest-xdist, a file per worker) fly it beside the cold-cache tests
of test_kernel_cache.py, whose helpers it shares."""

from concurrent.futures import ThreadPoolExecutor

import pytest
from test_kernel_cache import cache_files, cli, warm_copy_of_the_suites_cache  # tests/ is on sys.path (no package)


@pytest.mark.slow
def test_forty_sequential_runs_on_a_warm_cache_pass_and_write_nothing(tmp_path):
    cache = tmp_path / "cache"
    copied = warm_copy_of_the_suites_cache(cache)
    counts = []
    for run in range(1, 41):
        args = ("--out", str(tmp_path / "out")) if run in (1, 2, 40) else ()
        done = cli(cache, *args, debug_cache=run == 3)
        assert done.returncode == 0, (run, done.stderr[-2000:])
        counts.append(len(cache_files(cache)))
        if run == 3:  # a warm process loads every kernel and compiles (saves) nothing
            log = done.stdout + done.stderr
            assert "data loaded from" in log and "data saved to" not in log and "index saved to" not in log
    assert copied > 0 and counts == [copied] * 40, (copied, counts)

    # warm and concurrent: four processes at once on the cache the sequential runs used
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: cli(cache), range(4)))
    assert [r.returncode for r in results] == [0] * 4, [r.stderr[-1000:] for r in results]
    assert len(cache_files(cache)) == copied
