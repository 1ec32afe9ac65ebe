"""Campaign chunks on Dask's ``distributed`` scheduler: a LocalCluster of worker processes
(``--workers N``), or an existing cluster (``--scheduler ADDRESS``).

Each chunk is one task (verify.campaign.fly_members on members lo..hi-1), so a worker flies a
whole batch through the vectorised simulator and returns only its members' verdicts. The
plan (validated scenario, selected requirements, dispersions) is sent once to every worker;
the files a scenario names (requirement files, CSVs, TLEs) must be readable at the same paths
on the workers (a shared file system on a real cluster). A member's results do not depend on
where it flies (verify.campaign), so the campaign equals its in-process run.

A search's own parameter values (verify.sensitivity) fly the same way, a batch of scenarios
a task (:meth:`DaskEngine.map_scenarios`).

Fail closed: the scheduler reruns the task of a worker that dies (up to
``distributed.scheduler.allowed-failures`` times); a chunk that still fails comes back as
``error`` verdicts for its members, with their seeds, and the campaign goes on.
"""

from __future__ import annotations

from dataclasses import replace

from verify.campaign import crashed, fly_members, fly_scenarios, merge

CONNECT_TIMEOUT_S = 10.0  # how long an existing scheduler (--scheduler) has to answer


class SchedulerUnreachable(Exception):
    """No Dask scheduler answered at the address given (bad input: exit 2)."""


def _fly_chunk(plan, lo: int, hi: int):
    return fly_members(plan, plan.draws, lo, hi, plan.seed)


def _fly_points(plan, scenarios, lo: int, hi: int, noise_of: int | None):
    return fly_scenarios(plan, scenarios, lo, hi, plan.seed, noise_of=noise_of)


class DaskEngine:
    def __init__(self, *, scheduler: str | None = None, workers: int | None = None, log=print):
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler is None:
            # one thread per worker process: the flight's numba threads do the work inside it
            self.cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                                        dashboard_address=None, silence_logs=40)
        try:
            self.client = Client(scheduler or self.cluster, timeout=CONNECT_TIMEOUT_S)
        except OSError as exc:  # refused or timed out
            raise SchedulerUnreachable(f"--scheduler {scheduler}: no Dask scheduler answered within {CONNECT_TIMEOUT_S:g} s "
                                       f"({exc}); expected the address of a running scheduler, tcp://host:port") from None
        except (ValueError, TypeError) as exc:  # distributed could not read the address
            raise SchedulerUnreachable(f"--scheduler {scheduler}: not a scheduler address ({exc}); expected tcp://host:port") from None
        n = len(self.client.scheduler_info()["workers"])
        log(f"  Dask: {n} worker(s) at {self.client.scheduler.address}" + ("" if scheduler else " (local cluster)"))

    def map(self, plan, chunks):
        """ChunkResults of ``chunks`` [(lo, hi)], in the order they finish."""
        from distributed import as_completed

        light = self.client.scatter(replace(plan, built=None), broadcast=True)
        futures = {self.client.submit(_fly_chunk, light, lo, hi, pure=False): (lo, hi) for lo, hi in chunks}
        for future in as_completed(futures):
            lo, hi = futures[future]
            try:
                yield future.result()
            except Exception as exc:  # noqa: BLE001 - the task failed for good (workers kept dying): its members are errors
                yield merge([crashed(plan, plan.draws, k, plan.seed, exc) for k in range(lo, hi)])

    def map_scenarios(self, plan, batches, noise_of: int | None):
        """ChunkResults of ``batches`` [(scenarios, lo, hi)] flown as members lo..hi-1 (noise keys as
        verify.campaign.fly_scenarios), in the order they finish: a search's own parameter values."""
        from distributed import as_completed

        light = self.client.scatter(replace(plan, built=None), broadcast=True)
        futures = {self.client.submit(_fly_points, light, scenarios, lo, hi, noise_of, pure=False): (lo, hi)
                   for scenarios, lo, hi in batches}
        for future in as_completed(futures):
            lo, hi = futures[future]
            try:
                yield future.result()
            except Exception as exc:  # noqa: BLE001 - the task failed for good: its points are errors
                yield merge([crashed(plan, None, k, plan.seed, exc) for k in range(lo, hi)])

    def worker_pids(self) -> dict[str, int]:
        import os

        return self.client.run(os.getpid)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
