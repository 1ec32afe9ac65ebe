"""Streamed runs: a long run flown segment by segment (adcs.fly.segments), each segment's signals
written to disk as it finishes with the state at its end (the checkpoint), and read back in
pieces; a killed run resumed from its last complete segment equals the uninterrupted run bit
for bit (nothing but adcs.fly.simulation.FlightState crosses a segment boundary).

Storage: Apache Parquet through pyarrow, one file per segment. Why Parquet rather than zarr:

- the file is the unit of atomicity: a segment is written under a temporary name, flushed and
  renamed into place (POSIX rename is atomic), so a segment file that exists is complete, and
  its checkpoint travels in the same file's metadata: signals and state cannot disagree. A zarr
  store appends to chunked arrays spread over many files; a kill in mid-append leaves partial
  chunks that a resume would have to find and cut back.
- columnar with column projection: a requirement reads one or two channels of a segment, not
  all of its sixty-odd, and a file's footer gives its row count without reading the data.
- lossless float64 (the read-back is bit for bit what was recorded), zstd-compressed, and a
  format every Arrow tool (pandas, polars, DuckDB) opens for analysis outside this tool; one
  wheel (pyarrow), no codec stack to configure.

Layout of the stream directory::

    manifest.json                 the run: scenario sha256, seed, members, frames, frames a segment,
                                  the package's source fingerprint; written before the first segment
    segment-000000.parquet, ...   one per segment, rows = its samples
    run.json                      after the last segment: events, provenance (the run is complete)

A segment file has a column ``t_s`` and one column per channel (adcs.fly.run.record_channels), a
fixed-size list of N x prod(shape) float64 per sample (members, then the channel's own axes);
its schema metadata holds ``adcs.core.channels`` (JSON: unit, frame, description, shape (N, ...)
per channel), ``adcs.segment`` (JSON: index, k0, k1, the eclipse windows it saw) and
``adcs.state`` (the FlightState at frame k1, an .npz).

Resume protocol: the manifest must match the run about to fly (else :class:`StreamError`: the
directory holds another run); temporary files of a killed writer are removed; the complete
segments are those present from 0 on without a gap; flying continues from the state in the last
of them. Memory: one segment's record, channels and environment (adcs.scenario.budget sizes it).
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from adcs.core.jit_cache import source_fingerprint
from adcs.core.signals import Channel, Event, Signals
from adcs.fly.run import record_channels, run_events
from adcs.fly.segments import frames_per_segment, segment_bounds, segment_inputs, timeline_rows
from adcs.fly.simulation import FlightState, fly_segment, initial_state

__all__ = ["StreamError", "StreamedSignals", "fly_streamed", "check_stream_dir", "manifest_for", "merge_windows"]

FORMAT = "adcs-verify stream 1"
MANIFEST, RUN = "manifest.json", "run.json"


class StreamError(Exception):
    """The stream directory cannot hold this run (another run's segments are there)."""


def segment_path(directory: Path, index: int) -> Path:
    return Path(directory) / f"segment-{index:06d}.parquet"


def manifest_for(built, frames: int, provenance: dict) -> dict:
    """What identifies a streamed run of ``frames`` frames a segment: a resume must continue the same one."""
    timing = built.inputs.timing
    return {
        "format": FORMAT, "scenario_sha256": provenance.get("scenario_sha256"), "seed": built.seed,
        "members": built.n_members, "frame_s": timing.frame_s, "n_frames": timing.n_frames, "n_sub": timing.n_sub,
        "frames_per_segment": frames, "source": source_fingerprint(),
    }


def check_stream_dir(directory: Path, manifest: dict) -> None:
    """Raise StreamError if ``directory`` holds the segments of a run other than ``manifest``'s."""
    path = Path(directory) / MANIFEST
    if path.exists() and json.loads(path.read_text()) != manifest:
        raise StreamError(f"{directory} holds the segments of another run (a different scenario, seed, members, "
                          "segment length or source version); remove it to start afresh")


def merge_windows(windows: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Eclipse windows of consecutive segments as the whole run's: a window still open at a
    segment's last row ends there, where the next segment's starts (segments share that row,
    adcs.fly.segments), and the two are one. Windows of one run never touch otherwise: a window
    ends at its first sunlit sample, the next starts at a later shadowed one."""
    out: list[tuple[float, float]] = []
    for start, end in windows:
        if out and out[-1][1] == start:
            out[-1] = (out[-1][0], end)
        else:
            out.append((start, end))
    return out


def _write_atomic(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    with open(tmp, "rb+") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _state_bytes(state: FlightState) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **state._asdict())
    return buf.getvalue()


def _state_from_bytes(data: bytes) -> FlightState:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return FlightState(**{name: z[name].copy() for name in FlightState._fields})


def _table(t_s: np.ndarray, channels: dict[str, Channel], meta: dict, state: FlightState) -> pa.Table:
    columns, info = {"t_s": pa.array(t_s)}, {}
    for name, ch in channels.items():
        values = np.asarray(ch.values, dtype=np.float64)
        rows = np.ascontiguousarray(np.moveaxis(values, 1, 0)).reshape(values.shape[1], -1)  # (T, N x ...)
        columns[name] = pa.FixedSizeListArray.from_arrays(pa.array(rows.reshape(-1)), rows.shape[1])
        info[name] = {"unit": ch.unit, "frame": ch.frame, "description": ch.description,
                      "shape": [values.shape[0], *values.shape[2:]]}
    metadata = {b"adcs.channels": json.dumps(info).encode(), b"adcs.segment": json.dumps(meta).encode(),
                b"adcs.state": _state_bytes(state)}
    return pa.table(columns).replace_schema_metadata(metadata)


def _segment_meta(path: Path) -> tuple[dict, dict, bytes] | None:
    """(segment meta, channel info, state bytes) of a segment file, or None if it cannot be read."""
    try:
        md = pq.read_schema(path).metadata
        return json.loads(md[b"adcs.segment"]), json.loads(md[b"adcs.channels"]), md[b"adcs.state"]
    except (OSError, KeyError, ValueError, pa.ArrowException):
        return None


def completed_segments(directory: Path, bounds: list[tuple[int, int]]) -> int:
    """How many segments, from the first on without a gap, are complete on disk."""
    for i, (k0, k1) in enumerate(bounds):
        meta = _segment_meta(segment_path(directory, i)) if segment_path(directory, i).exists() else None
        if meta is None or (meta[0]["k0"], meta[0]["k1"]) != (k0, k1):
            return i
    return len(bounds)


def fly_streamed(built, scenario, directory: Path, provenance: dict, *, stop_after: int | None = None,
                 threads: int | None = None, log=None) -> StreamedSignals | None:
    """Fly ``built`` (a streamed scenario) into ``directory``, resuming from its last complete
    segment (module docstring), and return the stream opened for reading. ``stop_after``: stop
    once segment ``stop_after`` is on disk (an interrupted run; returns None)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    timing = built.inputs.timing
    frames = frames_per_segment(timing, scenario.simulation.stream)
    manifest = manifest_for(built, frames, provenance)
    check_stream_dir(directory, manifest)
    for tmp in directory.glob(".*.tmp"):
        tmp.unlink()
    if not (directory / MANIFEST).exists():
        _write_atomic(directory / MANIFEST, lambda p: p.write_text(json.dumps(manifest, indent=1)))
    bounds = segment_bounds(timing.n_frames, frames)
    done = completed_segments(directory, bounds)
    state = initial_state(built.inputs) if done == 0 else _state_from_bytes(_segment_meta(segment_path(directory, done - 1))[2])
    if done and log:
        log(f"  resuming at segment {done} of {len(bounds)} (t = {bounds[done - 1][1] * timing.frame_s:g} s)")
    for i in range(done, len(bounds)):
        k0, k1 = bounds[i]
        inputs, timeline = segment_inputs(built, scenario, k0, k1)
        record = fly_segment(inputs, state, k0, k1, threads=threads)
        t_s = np.arange(k0, k1) * timing.frame_s
        channels = record_channels(built, record, timeline_rows(timeline, k1 - k0), t_s, inputs.ephemeris)
        windows = [] if timeline is None else timeline.eclipse_windows()  # rows k0 .. min(k1, n_frames)
        meta = {"index": i, "k0": k0, "k1": k1, "eclipse_windows": windows}
        table = _table(t_s, channels, meta, state)
        _write_atomic(segment_path(directory, i), lambda p: pq.write_table(table, p, compression="zstd"))
        del record, channels, table
        if log:
            log(f"  segment {i + 1}/{len(bounds)} written (t = {t_s[-1]:g} s)")
        if stop_after is not None and i >= stop_after and i < len(bounds) - 1:
            return None
    windows = merge_windows([tuple(w) for i in range(len(bounds))
                             for w in _segment_meta(segment_path(directory, i))[0]["eclipse_windows"]])
    events = run_events(built, timing.n_frames * timing.frame_s, windows)
    run = {"provenance": provenance, "events": [{"kind": e.kind, "time_s": e.time_s, "steps": e.steps, "member": e.member}
                                                 for e in events]}
    _write_atomic(directory / RUN, lambda p: p.write_text(json.dumps(run)))
    return StreamedSignals(directory)


@dataclass(frozen=True)
class ChannelInfo:
    unit: str
    frame: str
    description: str
    shape: tuple[int, ...]  # (N, ...) per sample


class StreamedSignals:
    """A complete streamed run, read a piece at a time: :meth:`rows` gives a Signals over any
    range of samples with the channels asked for (only those columns are read), every piece
    with all of the run's events."""

    def __init__(self, directory: Path):
        self.directory = Path(directory)
        manifest = json.loads((self.directory / MANIFEST).read_text())
        run = json.loads((self.directory / RUN).read_text())
        self.frame_s = float(manifest["frame_s"])
        self.n_samples = int(manifest["n_frames"]) + 1
        self.t_end = int(manifest["n_frames"]) * self.frame_s
        self.provenance = run["provenance"]
        self.events = [Event(e["kind"], e["time_s"], e["steps"], e.get("member")) for e in run["events"]]
        self.bounds = segment_bounds(int(manifest["n_frames"]), int(manifest["frames_per_segment"]))
        _, info, _ = _segment_meta(segment_path(self.directory, 0))
        self.channels = {n: ChannelInfo(c["unit"], c["frame"], c["description"], tuple(c["shape"])) for n, c in info.items()}
        self.n_members = max(c.shape[0] for c in self.channels.values())
        self._cache: tuple = (None, None, {})

    def __contains__(self, name: str) -> bool:
        return name in self.channels

    def _segment(self, index: int, names: tuple[str, ...]) -> dict[str, np.ndarray]:
        """The channels ``names`` of one segment, (N, T_seg, ...) each (the last one read is kept)."""
        cached_index, cached_names, arrays = self._cache
        if cached_index != index or not set(names) <= set(cached_names):
            table = pq.read_table(segment_path(self.directory, index), columns=list(names))
            arrays = {}
            for name in names:
                column = table.column(name).combine_chunks()
                shape = self.channels[name].shape
                flat = column.flatten().to_numpy(zero_copy_only=False).reshape(len(column), *shape)
                arrays[name] = np.moveaxis(flat, 0, 1)
            self._cache = (index, tuple(names), arrays)
        return {n: arrays[n] for n in names}

    def rows(self, names, i0: int, i1: int) -> Signals:
        """Samples i0 <= i < i1 of the channels ``names`` (unknown names are left out)."""
        names = tuple(n for n in dict.fromkeys(names) if n in self.channels)
        i0, i1 = max(0, i0), min(self.n_samples, i1)
        parts: dict[str, list] = {n: [] for n in names}
        for index, (k0, k1) in enumerate(self.bounds):
            if k1 <= i0 or k0 >= i1:
                continue
            arrays = self._segment(index, names)
            for n in names:
                parts[n].append(arrays[n][:, max(i0, k0) - k0:min(i1, k1) - k0])
        channels = {}
        for n in names:
            c = self.channels[n]
            values = parts[n][0] if len(parts[n]) == 1 else np.concatenate(parts[n], axis=1)
            channels[n] = Channel(values, c.unit, c.frame, c.description)
        return Signals(t_s=np.arange(i0, i1) * self.frame_s, channels=channels, events=self.events, provenance=self.provenance)

    def pieces(self, names):
        """One Signals per segment, in time order."""
        for k0, k1 in self.bounds:
            yield self.rows(names, k0, k1)
