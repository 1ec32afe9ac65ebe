"""Executing plans: fly each scenario (or take its cached result), evaluate its requirements on
every member and write its flight's artefacts (signals, plots, findings, the controller design).

A campaign flies in chunks (verify.campaign_run), through a Dask engine when given
(verify.distributed); a streamed run flies and is evaluated from its files (verify.streamed);
a run whose inputs match a stored one is not flown (verify.result_cache). Outputs are written
file by file through a temporary name (verify.output).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from adcs.fly.run import run_scenario
from adcs.fly.simulation import FRAME_LOOP
from verify import result_cache, streamed
from verify.evaluate import evaluate_batch
from verify.output import write_bytes, write_with
from verify.plan import Plan, run_dir_names
from verify.report.findings import findings, findings_text
from verify.report.thrust_events import thrust_events_csv
from verify.run_record import RunRecord


def execute(plans: list[Plan], out: Path | None, report: Path | None, log, engine=None, use_cache: bool = True) -> list[dict]:
    """Fly every scenario (a campaign in chunks, verify.campaign, through ``engine`` when given:
    verify.distributed), or take its cached result (verify.result_cache), evaluate its
    requirements on every member, write artefacts; returns the runs' records."""
    runs = []
    cache_root = result_cache.cache_root() if use_cache else None
    compile_note = not FRAME_LOOP.is_cached()
    for plan, dir_name in zip(plans, run_dir_names(plans)):
        sim = plan.scenario.simulation
        if sim.stream is not None:  # a long run, streamed to OUT/<run>/stream/ and evaluated from there
            log(f"flying {plan.path} ({sim.duration_s:g} s simulated, step {sim.step_s:g} s, streamed) ...")
            started = time.perf_counter()
            runs.append(streamed.execute_streamed(plan, dir_name, out, log))
            log(f"  done in {time.perf_counter() - started:.2f} s wall (flown and evaluated)")
            continue
        key = result_cache.run_key(plan.path, plan.scenario, seed=plan.seed, members=plan.members, member=plan.member)
        run = RunRecord.of(plan, dir_name, key["scenario_sha256"])
        run_dir = None if out is None else out / dir_name
        keeps_figures = out is not None or report is not None
        entry = None if cache_root is None else result_cache.load(cache_root, key, signals=out is not None, figures=keeps_figures)
        if entry is not None:
            log(f"{plan.path}: cached result used (stored {entry.stored_utc}); --no-cache flies it again")
            _fill(run, entry.results, **entry.fields, figures=entry.figures())
            run.cache = {"hit": True, "stored_utc": entry.stored_utc}
            if run_dir is not None:
                entry.extract_flight_files(run_dir)
        else:
            if compile_note:
                log("compiling the simulation kernel for this machine (once, about a minute; cached afterwards) ...")
                compile_note = False
            fly_plan(plan, run, run_dir, keeps_figures, log, engine)
            run.cache = {"hit": False}
            if cache_root is not None:
                _store(cache_root, key, run, run_dir, keeps_figures, log)
        runs.append(run)
        if run_dir is not None:
            if run.controller_design is not None:
                write_bytes(run_dir / "controller_design.txt", run.controller_design.encode() + b"\n")
            write_bytes(run_dir / "findings.txt", findings_text(run.findings).encode() + b"\n")
            for name, png in run.figures.items():
                write_bytes(run_dir / name, png)
            log(f"  wrote {run_dir}/ (signals.npz, findings.txt, {len(run.figures)} plots)")
    return runs


def _fill(run: RunRecord, results, *, findings, signals_members, member_parameters, figures) -> None:
    """A run's outcome, flown or from the cache."""
    run.results, run.findings, run.signals_members = results, findings, signals_members
    run.member_parameters, run.figures = member_parameters, figures


def _store(cache_root, key, run: RunRecord, run_dir: Path | None, keeps_figures: bool, log) -> None:
    """Keep a flown run's outcome and flight files in the result cache."""
    flight_files = {} if run_dir is None else {p.name: p for p in (run_dir / "signals.npz", run_dir / "thrust_events.csv") if p.is_file()}
    fields = {"findings": run.findings, "signals_members": run.signals_members, "member_parameters": run.member_parameters}
    try:
        result_cache.store(cache_root, key, run.results, fields, run.figures if keeps_figures else None, flight_files)
    except OSError as exc:  # an unwritable cache costs the next run its flight, never this one
        log(f"adcs-verify: could not cache the result of {run.scenario} ({exc.strerror or exc})")


def fly_plan(plan: Plan, run: RunRecord, run_dir: Path | None, keeps_figures: bool, log, engine) -> None:
    """Fly one scenario and evaluate it into ``run``: its results, findings, signals_members,
    member_parameters and figures (none unless kept); writes signals.npz and thrust_events.csv
    into ``run_dir``."""
    sim = plan.scenario.simulation
    n = plan.members
    log(f"flying {plan.path} ({sim.duration_s:g} s simulated, step {sim.step_s:g} s"
        + (f", {n} members" if n > 1 else "") + (f", member {plan.member}" if plan.member is not None else "") + ") ...")
    started = time.perf_counter()
    if n > 1:
        from verify.campaign_run import fly_campaign

        checkpoint = None if run_dir is None else run_dir / "campaign"
        results, signals, signal_members, values = fly_campaign(plan, log, checkpoint=checkpoint, engine=engine)
    else:
        built, signals = run_scenario(plan.scenario, plan.path, built=plan.built)
        results = [evaluate_batch(sel.requirement, signals) for sel in plan.selected]
        if plan.member is not None:
            results = [replace(r, members=[replace(v, member=plan.member) for v in r.members]) for r in results]
        signal_members = [0 if plan.member is None else plan.member]
        values = [] if plan.draws is None or plan.member is None else [plan.draws.values(plan.member)]
    log(f"  done in {time.perf_counter() - started:.2f} s wall")
    drop_out = plan.built.inputs.drive.stiction_speed[0]  # each wheel's drop-out band (adcs.actuators.reaction_wheel)
    _fill(run, results, findings=findings(signals, drop_out_speed_rad_s=drop_out), signals_members=signal_members, figures={},
          member_parameters=[{"member": (plan.member if plan.member is not None else k), "values": v} for k, v in enumerate(values)])
    if keeps_figures:
        # plots cost matplotlib's import (0.3 s) and the drawing: only a run that keeps them pays
        from verify.report.figures import campaign_figures, run_figures

        run.figures = run_figures(run, signals, plan.scenario, members=signal_members)
        if n > 1:
            run.figures |= campaign_figures(run, plan.scenario)
    if run_dir is not None:
        write_with(run_dir / "signals.npz", signals.save)
        if n == 1 and plan.built.guidance.firings.times_s.size:
            write_bytes(run_dir / "thrust_events.csv", thrust_events_csv(plan.built, signals).encode())
