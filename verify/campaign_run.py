"""Running a campaign: its chunks flown in this process or on an engine (verify.distributed),
each finished chunk saved as it lands (so an interrupted campaign resumes), progress with
throughput and an ETA, and one member flown alone again for the evidence plots.

The store (``OUT/<run>/campaign/chunk-<lo>-<hi>.json``) is keyed by a fingerprint of
everything that decides the members' verdicts: the scenario and requirement files' bytes,
the seed, the number of members, the chunking, the tool's version and its source
fingerprint. Chunks of another fingerprint are ignored (and replaced as the campaign goes).
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from pathlib import Path

import adcs
from adcs.core.jit_cache import source_fingerprint
from verify.campaign import ChunkResult, batch_verdicts, chunk_size, fly_members, merge
from verify.output import write_bytes
from verify.verdicts import Verdict


def campaign_fingerprint(plan, size: int) -> str:
    digest = hashlib.sha256()
    for part in [plan.path.read_bytes()] + [sel.file.read_bytes() for sel in {s.file: s for s in plan.selected}.values()]:
        digest.update(hashlib.sha256(part).digest())
    digest.update(json.dumps([plan.seed, plan.members, size, [s.requirement.id for s in plan.selected],
                              adcs.__version__, source_fingerprint()]).encode())
    return digest.hexdigest()[:20]


class ChunkStore:
    """Finished chunks on disk, one JSON file each, written atomically (verify.output)."""

    def __init__(self, directory: Path, fingerprint: str):
        self.directory, self.fingerprint = directory, fingerprint

    def save(self, result: ChunkResult) -> None:
        doc = {"fingerprint": self.fingerprint, "lo": result.lo, "hi": result.hi, "values": result.values,
               "verdicts": [[v.to_dict() for v in members] for members in result.verdicts]}
        write_bytes(self.directory / f"chunk-{result.lo:06d}-{result.hi:06d}.json", json.dumps(doc).encode())

    def load(self) -> dict[tuple[int, int], ChunkResult]:
        found = {}
        for path in sorted(self.directory.glob("chunk-*.json")) if self.directory.is_dir() else []:
            try:
                doc = json.loads(path.read_text())
                if doc["fingerprint"] != self.fingerprint:
                    continue
                verdicts = [[Verdict(**v) for v in members] for members in doc["verdicts"]]
                found[(doc["lo"], doc["hi"])] = ChunkResult(doc["lo"], doc["hi"], verdicts, doc["values"])
            except (OSError, ValueError, KeyError, TypeError):
                continue  # a damaged chunk is flown again
        return found


def fly_campaign(plan, log, *, checkpoint: Path | None = None, engine=None):
    """Fly members 0..plan.members-1; returns (per-requirement BatchVerdicts, the signals kept,
    the member numbers those signals hold, every member's dispersed values)."""
    n = plan.members
    size = chunk_size(plan.scenario, n)
    chunks = [(lo, min(n, lo + size)) for lo in range(0, n, size)]
    store = None if checkpoint is None else ChunkStore(checkpoint, campaign_fingerprint(plan, size))
    done = {} if store is None else {c: r for c, r in store.load().items() if c in chunks}
    if done:
        log(f"  resuming: {sum(hi - lo for lo, hi in done)} of {n} members already flown (from {checkpoint})")
    todo = [c for c in chunks if c not in done]
    keep = len(chunks) == 1
    progress = _Progress(n, sum(hi - lo for lo, hi in done), plan.scenario.simulation.duration_s, log, plan.path.name)
    flights = (engine.map(plan, todo) if engine is not None
               else (fly_members(plan, plan.draws, lo, hi, plan.seed, keep_signals=keep) for lo, hi in todo))
    for result in flights:
        done[(result.lo, result.hi)] = result
        if store is not None:
            store.save(result)
        progress.update(result.hi - result.lo)
    progress.close()
    merged = merge(list(done.values()))
    results = batch_verdicts(plan, merged)
    signals = next((r.signals for r in done.values() if r.signals is not None), None)
    if signals is not None:
        return results, signals, list(range(n)), merged.values
    member = _representative(results)
    alone = fly_members(plan, plan.draws, member, member + 1, plan.seed, keep_signals=True)
    for batch, own in zip(results, alone.verdicts):
        in_campaign = next(v for v in batch.members if v.member == member)
        if (own[0].verdict, own[0].value) != (in_campaign.verdict, in_campaign.value) and own[0].verdict != "error":
            raise RuntimeError(f"member {member} alone gives {own[0].id} = {own[0].value} ({own[0].verdict}); "
                               f"in the campaign {in_campaign.value} ({in_campaign.verdict}): a member must not depend on its batch")
    log(f"  member {member} (the worst) flown alone again for the plots and signals.npz")
    return results, alone.signals, [member], merged.values


def _representative(results) -> int:
    """The member the plots show: the worst member of the requirement with the smallest normalised margin."""
    def score(batch):
        w = batch.worst
        return (w.verdict != "fail", w.margin_normalised if w.margin_normalised is not None else float("inf"))

    return min(results, key=score).worst.member if results else 0


class _Progress:
    """A progress bar with throughput and ETA on a terminal (tqdm); elsewhere a line per chunk,
    at most every 10 s."""

    def __init__(self, total: int, done: int, sim_s: float, log, name: str):
        self.total, self.done, self.sim_s, self.log = total, done, sim_s, log
        self.started, self.first, self.last_line = time.perf_counter(), done, 0.0
        self.bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="member", desc=f"  {name}", file=sys.stderr, dynamic_ncols=True)

    def update(self, k: int) -> None:
        self.done += k
        elapsed = time.perf_counter() - self.started
        rate = (self.done - self.first) / elapsed if elapsed > 0 else 0.0
        if self.bar is not None:
            self.bar.set_postfix_str(f"{rate * self.sim_s:,.0f} sim-s/s", refresh=False)
            self.bar.update(k)
        elif time.perf_counter() - self.last_line >= 10.0 or self.done == self.total:
            self.last_line = time.perf_counter()
            eta = (self.total - self.done) / rate if rate > 0 else float("nan")
            self.log(f"  {self.done}/{self.total} members ({100 * self.done / self.total:.0f} %), "
                     f"{rate * self.sim_s:,.0f} sim-s/s, ETA {eta:.0f} s")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
