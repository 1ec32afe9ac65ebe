"""The frame-loop kernel of a stage table: its source, from the template adcs/fly/frame_loop.py,
and the module compiled from it.

numba cannot iterate over stages of different types except through ``literal_unroll``, which
was measured here to drop the writes of an inlined overload silently (numba 0.68), and a
helper per stage ran the loop at 0.6x its speed (numba reference-counts every array a
helper's arguments bind). So each table gets its own kernel text: the template's ``#@``
lines and its ARGUMENTS are filled in from the table (:func:`kernel_text`), and the loop calls
every sensor's measure kernel itself, as if written by hand. The text is written once into
the kernel cache directory under the hash of its content, created atomically and never
rewritten (a concurrent process never reads half a file), and imported from there
(:func:`load_kernel`). numba files the compiled kernel under a folder named by the hash of that
file's folder and checks it against a hash of the file's bytes: it belongs to the cache
directory, not to the checkout.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType

from adcs.core.jit_cache import PACKAGE_ROOT, derived_cache_dir
from adcs.stages import Table, sensor_stages

TEMPLATE = Path(__file__).with_name("frame_loop.py")

#: what a sensor may sense of the truth at frame k: name -> the frame loop's expression (SI;
#: inertial is TEME, adcs.environment). The environment's rows are the precomputed ones
#: (adcs.environment.stage); a sensor sees the flight software's nothing.
SENSES = {
    "t_k": "t_k",  # true time of frame k, s
    "key": "key",  # the member's uint64 noise key (adcs.core.noise)
    "omega_b": "x[0:3]",  # body rate, rad/s
    "omega_dot_b": "omega_dot",  # its change over the last substep, rad/s^2 (PRELUDES)
    "q_bi": "x[3:7]",  # attitude, body from inertial
    "b_i": "env.b_i_t[j]",  # geomagnetic field, T
    "r_i": "env.r_i_m[j]",  # position, m
    "sun_i": "env.sun_i[j]",  # geocentric sun unit vector
    "sun_distance": "env.sun_distance_m[j]",  # m
    "sunlit_fraction": "env.sunlit_fraction[j]",  # of the solar disc (shadow)
    "albedo_u_i": "albedo.u_i[j]",  # (M, 3) the albedo cells' directions
    "albedo_e": "albedo.e_w_m2[j]",  # (M,) their irradiance, W/m^2
}

#: statements a sense needs before the measure call reads it
PRELUDES = {"omega_dot_b": "_rate_change(x, omega_prev, k, dt, omega_dot)"}


def kernel_arguments_text(inputs_fields: tuple[str, ...], stages: Table) -> str:
    """The kernels' parameters after the member and frame bounds: each FlightInputs field, the
    state, each stage's record as ``<stage>_rec`` (adcs.fly.simulation.kernel_arguments)."""
    return ", ".join([*inputs_fields, "state", *(f"{name}_rec" for name in stages)])


def kernel_text(stages: Table, inputs_fields: tuple[str, ...]) -> str:
    """The template with the table's sensors filled in (module docstring of adcs/fly/frame_loop.py)."""
    sensors = sensor_stages(stages)
    unknown = {name: sorted(set(s.sensor.senses) - set(SENSES)) for name, s in sensors.items()}
    if any(unknown.values()):
        raise ValueError(f"sensors sense what the frame loop does not offer: {unknown}; known: {sorted(SENSES)}")
    fills = {
        "#@ sensor imports": [f"from {s.sensor.measure.__module__} import {s.sensor.measure.__name__}"
                              for s in sensors.values()],
        "#@ sensor flags": [f"{name}_on = {name}.enabled[b] != 0.0" for name in sensors],
        "#@ sensor measurements": [line for name, s in sensors.items() for line in _measure_lines(name, s.sensor)],
    }
    lines = []
    for line in TEMPLATE.read_text().splitlines():
        marker = line.strip()
        if marker in fills:
            indent = line[: len(line) - len(line.lstrip())]
            lines += [indent + filled for filled in fills[marker]]
        else:
            lines.append(line)
    text = "\n".join(lines).replace("ARGUMENTS)", kernel_arguments_text(inputs_fields, stages) + ")")
    header = ["# Written by adcs.fly.kernel_source from adcs/fly/frame_loop.py and a stage table; never edited.",
              *_outside_the_package(sensors)]
    return "\n".join([*header, text]) + "\n"


def _outside_the_package(sensors: Table) -> list[str]:
    """A line ``# <module>: sha256 <digest of its file>`` per sensor module outside adcs/. The
    kernel cache's directory is keyed by adcs/ alone (adcs.core.jit_cache) and numba checks a
    cached kernel against its own file's bytes, so without this line an edit of such a module
    (a user's sensor, tests/toy_sensor.py) would fly the kernel compiled before the edit; with
    it the text, its file and its cache entry change. (What that module imports from outside
    adcs/ is not followed.)"""
    lines = []
    for s in sensors.values():
        module = s.sensor.measure.__module__
        source = Path(sys.modules[module].__file__).resolve()
        if not source.is_relative_to(PACKAGE_ROOT):
            lines.append(f"# {module}: sha256 {hashlib.sha256(source.read_bytes()).hexdigest()[:16]}")
    return lines


def _measure_lines(name: str, sensor) -> list[str]:
    args = ", ".join([name, "b", "k", "j", *(SENSES[s] for s in sensor.senses), f"{name}_rec"])
    preludes = [PRELUDES[s] for s in sensor.senses if s in PRELUDES]
    return [f"if {name}_on:", *(f"    {p}" for p in preludes), f"    {sensor.measure.__name__}({args})"]


def load_kernel(stages: Table, inputs_fields: tuple[str, ...]) -> ModuleType:
    """The module compiled from :func:`kernel_text`, imported (once per process) from the
    kernel cache directory (a private temporary directory if that is not writable: compiled
    every run, never a failed run)."""
    text = kernel_text(stages, inputs_fields)
    name = f"adcs_frame_loop_{hashlib.sha256(text.encode()).hexdigest()[:16]}"
    if name in sys.modules:
        return sys.modules[name]
    path = written_once(text, name)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def written_once(text: str, name: str) -> Path:
    """``<name>.py`` holding ``text`` in the kernel cache, created atomically (a concurrent
    process writes the same bytes; whichever links first wins and the file is never replaced)."""
    folder = derived_cache_dir("frame_loop")
    for place in ([folder] if folder is not None else []) + [None]:
        try:
            where = Path(tempfile.mkdtemp(prefix="adcs-frame-loop-")) if place is None else place
            where.mkdir(parents=True, exist_ok=True)
            path = where / f"{name}.py"
            if path.is_file() and path.read_text() == text:
                return path
            fd, partial = tempfile.mkstemp(dir=where, suffix=".partial")
            with os.fdopen(fd, "w") as out:
                out.write(text)
            try:
                os.link(partial, path)
            except FileExistsError:  # written meanwhile by another process (same name: same text)
                pass
            finally:
                os.unlink(partial)
            if path.read_text() == text:
                return path
        except OSError:
            continue
    raise OSError("cannot write the frame-loop kernel anywhere")  # not even the temporary directory
