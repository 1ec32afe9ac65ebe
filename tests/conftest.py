"""Shared fixtures: paths to the bundled scenarios and a helper to write YAML variants."""

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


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


@pytest.fixture(autouse=True)
def _no_result_cache(monkeypatch):
    """Every test flies what it verifies (tests/test_result_cache.py turns the cache on)."""
    monkeypatch.setenv("ADCS_VERIFY_RESULT_CACHE", "off")


def ac16_limit(value: float):
    """An edit_requirements for scenario_variant: AC.16's limit set to ``value`` s."""

    def edit(reqs):
        next(r for r in reqs["requirements"] if r["id"] == "AC.16")["limit"]["value"] = value

    return edit
