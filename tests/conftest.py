"""Shared fixtures: paths to the bundled scenarios, a helper to write YAML variants, a private
set-up cache; the order the suite's files start in."""

from collections import Counter
from pathlib import Path
from unittest import mock

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]

#: the files that start first, in this order: each compiles a kernel of its own on a cold cache
#: or runs for minutes. test.sh's two workers (pytest-xdist, a file per worker, in collection
#: order: --no-loadscope-reorder) start with the first two, so on a cold cache one compiles
#: the frame loop while the other compiles the toy sensor's (and then loads the frame loop:
#: adcs.core.jit_cache.compiled_once) instead of both compiling the frame loop at once; the
#: in-process mutation fuzz then flies on a warm kernel, and the longest files start early.
FIRST = ("test_mission_checks.py", "test_stage_table.py", "test_mutation_fuzz.py", "test_kernel_cache.py",
         "test_kernel_cache_repeat.py", "test_mutation_fuzz_surfaces.py", "test_validation_doc.py")


def pytest_collection_modifyitems(items):
    """The files of FIRST first, then the others by their number of tests, most first (what
    pytest-xdist's own reordering does), each file's tests in their order."""
    count = Counter(item.path.name for item in items)
    rank = {name: i for i, name in enumerate(FIRST)}
    items.sort(key=lambda item: (rank.get(item.path.name, len(FIRST)), -count[item.path.name], item.path.name))


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture
def scenario_variant(tmp_path):
    """Write a modified copy of a bundled scenario (and optionally of its requirement file)."""

    def make(name: str, edit_scenario=None, edit_requirements=None) -> Path:
        scenario = yaml.safe_load((ROOT / "scenarios" / name).read_text())
        requirements = yaml.safe_load((ROOT / "requirements" / "canx45.yaml").read_text())
        if edit_scenario:
            edit_scenario(scenario)
        if edit_requirements:
            edit_requirements(requirements)
        (tmp_path / "requirements").mkdir(exist_ok=True)
        (tmp_path / "scenarios").mkdir(exist_ok=True)
        (tmp_path / "requirements" / "canx45.yaml").write_text(yaml.safe_dump(requirements))
        path = tmp_path / "scenarios" / name
        path.write_text(yaml.safe_dump(scenario, sort_keys=False))
        return path

    return make


@pytest.fixture
def setup_cache(tmp_path, monkeypatch):
    """A private, empty set-up cache (adcs.core.derived_cache); yields its directory."""
    from adcs.core import derived_cache

    monkeypatch.setattr(derived_cache, "cache_dir", lambda: tmp_path / "derived")
    return tmp_path / "derived"


@pytest.fixture(autouse=True)
def _no_result_cache(monkeypatch):
    """Every test flies what it verifies (tests/test_result_cache.py turns the cache on)."""
    monkeypatch.setenv("ADCS_VERIFY_RESULT_CACHE", "off")


def ac16_limit(value: float):
    """An edit_requirements for scenario_variant: AC.16's limit set to ``value`` s."""

    def edit(reqs):
        next(r for r in reqs["requirements"] if r["id"] == "AC.16")["limit"]["value"] = value

    return edit


def without_figures():
    """A context in which the CLI, in this process, draws no figures (it writes every other
    artefact): for a test that reads only verdicts and files, of runs whose figures other
    tests draw (a short run's figures take most of its time)."""
    return mock.patch("verify.report.figures.run_figures", lambda *args, **kwargs: {})
