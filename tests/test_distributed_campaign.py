"""Campaigns on Dask's distributed scheduler (verify.distributed): the same members' verdicts as
the in-process campaign, and a worker killed mid-campaign loses no member."""

import os
import signal

import pytest
import yaml

import verify.campaign as campaign
from verify.campaign import fly_members, merge
from verify.campaign_run import fly_campaign
from verify.plan import prepare

pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    from tests.conftest import ROOT

    data = yaml.safe_load((ROOT / "scenarios" / "canx45_ato_monte_carlo.yaml").read_text())
    data["simulation"]["duration_s"] = 100.0
    data["requirements"] = [{"file": str(ROOT / "requirements" / "canx45.yaml"), "ids": ["AC.07", "AC.17"]}]
    path = tmp_path_factory.mktemp("dask") / "scenario.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return prepare(path, None, 8)


@pytest.fixture(scope="module")
def engine():
    from verify.distributed import DaskEngine

    engine = DaskEngine(workers=2, log=lambda msg: None)
    yield engine
    engine.close()


def _values(result):
    return [[(v.member, v.verdict, v.value, v.margin) for v in members] for members in result.verdicts]


def test_a_local_cluster_campaign_equals_the_in_process_campaign(plan, engine, monkeypatch):
    monkeypatch.setattr(campaign, "MAX_CHUNK", 3)
    here, _, _, _ = fly_campaign(plan, lambda msg: None)
    there, _, _, _ = fly_campaign(plan, lambda msg: None, engine=engine)
    assert [[(v.member, v.verdict, v.value, v.margin) for v in r.members] for r in here] == \
           [[(v.member, v.verdict, v.value, v.margin) for v in r.members] for r in there]
    assert [len(r.members) for r in there] == [8, 8]


def test_killing_a_worker_mid_campaign_loses_no_finished_member(plan, engine):
    chunks = [(lo, lo + 2) for lo in range(0, 8, 2)]
    expected = _values(merge([fly_members(plan, plan.draws, lo, hi, plan.seed) for lo, hi in chunks]))
    finished, killed = [], False
    for result in engine.map(plan, chunks):
        finished.append(result)
        if not killed:  # one chunk is in: kill a worker while the others fly (its task is rerun elsewhere)
            os.kill(next(iter(engine.worker_pids().values())), signal.SIGKILL)
            killed = True
    assert killed and sorted((r.lo, r.hi) for r in finished) == chunks
    assert _values(merge(finished)) == expected
