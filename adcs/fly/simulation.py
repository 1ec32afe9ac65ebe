"""The frame loop: a fixed pipeline of stage kernels at the control period, RK4 substeps in
between, batch first.

One call flies a whole batch (a single run is a batch of one). For every member and every
control frame k (t_k = k T) the stages run in this order, each a small numba kernel owned by
the package of its model:

    1. truth: record the plant state at t_k                                  (adcs.dynamics)
    2. flight software, from its own belief only:
         measure   -> rate, field, sun vector from the raw outputs          (adcs.fsw.measurement)
         estimate  -> q_bi_est, omega_b_est  (``truth``: the plant state)   (adcs.fsw.estimator)
         target    -> q_ti from the schedule                                (adcs.fsw.guidance)
       (guidance, schedules and laws on the on-board clock t_ob and position: adcs.fsw.ephemeris)
         control   -> q_bt, u_b, wheel torque commands                      (adcs.fsw.control)
    3. the commands are held (zero-order hold) over the frame; n_sub RK4 substeps integrate
       the plant (adcs.dynamics), with at each substep start the delivered motor torque (the
       wheels' torque loops advance with the substep; adcs.actuators.reaction_wheel) and the
       external torque: the scheduled one plus, with
       an environment, the disturbance torques from the actual attitude (adcs.environment.stage).

Each model contributes a parameter tuple (SI arrays with a leading batch axis N, built by its
``from_config``), and each stage a record tuple with its channel specifications
(adcs.core.channels): :class:`FlightInputs` and adcs.stages.FlightRecord, both derived from
the stage table (adcs.stages), gather them. The kernel takes each tuple as its own argument,
bound by name (:func:`kernel_arguments`), and calls the model kernels from the frame loop
itself: numba reference-counts every array a helper's arguments bind, and a helper per stage
ran the loop at 0.6x its speed (measured), so helpers hold only glue that binds few arrays.
The kernel's text is the template adcs/fly/frame_loop.py completed from the table
(adcs.fly.kernel_source): a sensor's measure call is written there by its table row.

Why numba: Python's per-call overhead (about 1 us per numpy call, tens per RK4 substep) caps a
per-step loop of small numpy calls at a few hundred simulated seconds per wall-second. The loop
is one ``njit`` kernel (cached on disk so a second process pays no compilation; members spread
over threads, see :func:`fly`), built from the same single-member model kernels the rest of the
package calls.
There is no second, slow implementation of any model.

Everything is recorded on the frame grid (T = n_frames + 1 samples, the last one at the end of
the run); commands and the frame-mean delivered wheel torque of the last sample are those the
flight software would issue there (they are not applied).

A run is resumable at any frame: what the loop carries from frame to frame is an explicit
:class:`FlightState`, and :func:`fly_segment` flies frames k0..k1 from one into a record of
k1 - k0 samples. :func:`fly` is one segment over the whole run; a long run is many
(adcs.fly.segments, adcs.fly.stream), bit for bit the same.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numpy as np

from adcs.actuators.magnetorquer import MagnetorquerParams
from adcs.actuators.reaction_wheel import WheelDrive
from adcs.core.jit_cache import compiled_once, kernel_is_cached
from adcs.dynamics import RigidBodyWheels
from adcs.environment.albedo import AlbedoCells
from adcs.environment.disturbances import DisturbanceParams
from adcs.environment.stage import EnvironmentArrays, ExternalTorque
from adcs.fly.kernel_source import load_kernel
from adcs.fsw.control import ControllerParams
from adcs.fsw.ekf import workspace as ekf_workspace
from adcs.fsw.ephemeris import OnboardEphemeris
from adcs.fsw.estimator import EstimatorParams
from adcs.fsw.guidance import TargetParams
from adcs.fsw.measurement import GyroCalibration, MagnetometerCalibration, SunCalibration
from adcs.fsw.modes import ModeSchedule
from adcs.fsw.momentum import MomentumLawParams
from adcs.stages import STAGES, Table, allocate_record, fitted_stages, recorded_stages, sensor_stages


class Timing(NamedTuple):
    frame_s: float  # control period
    n_frames: int
    n_sub: int  # RK4 substeps per frame


#: what the kernel reads besides the sensors, one parameter tuple per model (SI; each sensor
#: stage of the table adds its own, named as the stage: adcs.stages.SensorModel)
MODEL_INPUTS = (
    ("timing", Timing),
    ("member_keys", np.ndarray),  # (N,) uint64 noise keys (adcs.core.noise.member_keys)
    ("x0", np.ndarray),  # (N, 7 + W) initial [omega_b, q_bi, Omega]
    ("plant", RigidBodyWheels),  # (N, ...) arrays
    ("drive", WheelDrive),  # (N, W) arrays
    ("estimator", EstimatorParams),
    ("targets", TargetParams),
    ("controller", ControllerParams),
    ("external", ExternalTorque),
    ("environment", EnvironmentArrays),  # (T, ...) shared by the batch
    ("disturbances", DisturbanceParams),  # shared; each member's own inertia is used for gravity gradient
    ("albedo", AlbedoCells),  # (T, M, ...) shared by the batch (the sun sensors' albedo cells)
    ("magnetorquers", MagnetorquerParams),
    ("momentum_law", MomentumLawParams),
    ("modes", ModeSchedule),
    ("gyro_calibration", GyroCalibration),  # the flight software's conversions of the raw outputs (adcs.fsw.measurement)
    ("magnetometer_calibration", MagnetometerCalibration),
    ("sun_calibration", SunCalibration),
    ("ephemeris", OnboardEphemeris),  # (T, ...) the flight software's own orbit, field and sun, shared by the batch
)


class _InputsOfATable:
    """The methods of a table's inputs tuple (:func:`inputs_type`)."""

    __slots__ = ()
    stages: Table

    def active_stages(self) -> set[str]:
        """Stages that record (adcs.stages.recorded_stages)."""
        return recorded_stages(fitted_stages(self, self.stages), self.stages)

    @property
    def n_members(self) -> int:
        return self.x0.shape[0]

    @property
    def n_wheels(self) -> int:
        return self.x0.shape[1] - 7


def inputs_type(stages: Table) -> type:
    """The inputs tuple of a table: :data:`MODEL_INPUTS`, then each sensor stage's parameter tuple."""
    fields = [*MODEL_INPUTS, *((name, stage.sensor.params) for name, stage in sensor_stages(stages).items())]
    doc = ("Everything the kernel reads, one parameter tuple per model (MODEL_INPUTS, then the sensors of the "
           "stage table, adcs.stages). SI units.")
    return type("FlightInputs", (NamedTuple("FlightInputsFields", fields), _InputsOfATable),
                {"__slots__": (), "__doc__": doc, "__module__": __name__, "stages": stages})


class FlightState(NamedTuple):
    """What the frame loop carries from one frame to the next, per member (leading batch axis N):
    at a frame boundary this and the frame number are the whole of a run's past, so a run
    flown in segments (:func:`fly_segment`) continues exactly where the previous one stopped.
    Everything else the loop keeps is scratch, written before it is read within a frame; the
    sensors hold no state (their noise is keyed by the frame number, adcs.core.noise), nor does the
    environment (precomputed from time alone)."""

    x: np.ndarray  # (N, 7 + W) plant state [omega_b, q_bi, Omega] at the next frame
    omega_prev: np.ndarray  # (N, 3) body rate at the start of the last substep (the gyros' filter delay)
    integral: np.ndarray  # (N, 3) the controller's integral state p (PID)
    q_prev: np.ndarray  # (N, 4) the previous frame's target (sign continuity)
    lag_state: np.ndarray  # (N, W, 2) the wheels' torque loops [tau_l, dtau_l/dt]
    fsw_lag: np.ndarray  # (N, W, 2) the estimator's model of those loops
    tau_cmd_prev: np.ndarray  # (N, W) the previous frame's wheel torque commands (the estimator's propagation)
    wheel_prev: np.ndarray  # (N, W) the previous frame's tachometer readings (idem)
    law_memory: np.ndarray  # (N, 4) B-dot's last valid field reading [t, b_b] (adcs.fsw.momentum)
    ekf_x: np.ndarray  # (N, 10) the filter's nominal state (adcs.fsw.ekf)
    ekf_p: np.ndarray  # (N, 9, 9) its covariance
    indices: np.ndarray  # (N, 4) int64 schedule rows in force: target, command, external torque, mode


def initial_state(inputs: FlightInputs) -> FlightState:
    """The state before frame 0: the initial plant state, everything else at rest (the filter
    is initialised at frame 0 from its own parameters, adcs.fsw.estimator)."""
    x0 = inputs.x0
    n, w = inputs.n_members, inputs.n_wheels
    x_ekf, p_ekf = ekf_workspace()[:2]
    return FlightState(
        x=x0.copy(), omega_prev=x0[:, 0:3].copy(), integral=np.zeros((n, 3)), q_prev=x0[:, 3:7].copy(),
        lag_state=np.zeros((n, w, 2)), fsw_lag=np.zeros((n, w, 2)), tau_cmd_prev=np.zeros((n, w)),
        wheel_prev=np.zeros((n, w)), law_memory=np.tile([-np.inf, 0.0, 0.0, 0.0], (n, 1)),
        ekf_x=np.zeros((n, x_ekf.size)), ekf_p=np.zeros((n, *p_ekf.shape)), indices=np.full((n, 4), -1, dtype=np.int64),
    )


class FrameLoop:
    """A stage table's frame loop: its inputs tuple (:func:`inputs_type`), its record tuple
    (adcs.stages.record_type) and its kernel (adcs.fly.kernel_source). Inputs of the tuple
    fly by its loop (:func:`fly_segment` looks it up)."""

    def __init__(self, stages: Table):
        self.stages = stages
        self.inputs = inputs_type(stages)
        self.module = load_kernel(stages, self.inputs._fields)
        _LOOPS[self.inputs] = self

    def is_cached(self) -> bool:
        """Whether this kernel is in numba's on-disk cache (no compilation before the first flight)."""
        return kernel_is_cached(Path(self.module.__file__), "fly_members_kernel")

    def compiled_once(self):
        """A context for a call of the kernel: a cold kernel compiles in one process at a time
        (adcs.core.jit_cache.compiled_once); the others load what it saved."""
        return compiled_once(Path(self.module.__file__), self.module.fly_members_kernel)


_LOOPS: dict[type, FrameLoop] = {}

#: the frame loop of adcs.stages.STAGES
FRAME_LOOP = FrameLoop(STAGES)
FlightInputs = FRAME_LOOP.inputs
fly_members_kernel = FRAME_LOOP.module.fly_members_kernel
fly_member_kernel = FRAME_LOOP.module.fly_member_kernel


def kernel_arguments(inputs, state: FlightState, record) -> dict:
    """The kernel's arguments by name: each FlightInputs field, ``state``, and each stage's
    record as ``<stage>_rec``. numba folds them onto the kernel's parameters, so an input or a
    stage added to its tuple but not to the kernel is a TypeError, never a shifted argument."""
    return {**inputs._asdict(), "state": state, **{f"{name}_rec": rec for name, rec in record._asdict().items()}}


def fly_segment(inputs, state: FlightState, k0: int, k1: int, *, threads: int | None = None):
    """Fly frames k0 <= k < k1 (0 <= k0 < k1 <= n_frames + 1) of every member from ``state``,
    which is advanced in place to frame k1; returns their records, k1 - k0 samples (row j is
    frame k0 + j). ``inputs.environment`` and ``inputs.albedo`` must hold the frames from k0 on,
    through min(k1, n_frames) (a frame interpolates its environment up to the next one's):
    adcs.fly.segments precomputes them per segment. Segments flown back to back give bit for bit
    the records of one segment over the run: nothing but ``state`` crosses a boundary.

    Members are independent, so a batch is split into contiguous chunks flown by ``threads``
    (default: one per CPU) Python threads, each running the compiled loop with the GIL
    released (``nogil``). numba's own ``parallel=True``/``prange`` did the same but, with the
    kernel's thirty tuple arguments, tripled the first compilation (65 s instead of 22 s).
    A member's result does not depend on the chunking. The loop is compiled with
    ``error_model="numpy"`` (IEEE results for x/0, as ``parallel=True`` implied): numba's
    default Python error model checks every division and ran the loop at half the speed; a
    diverged run ends in non-finite values, which the verifier reports as ``error``.
    """
    n_frames = inputs.timing.n_frames
    if not 0 <= k0 < k1 <= n_frames + 1:
        raise ValueError(f"frames [{k0}, {k1}) are not a segment of a run of {n_frames + 1} samples")
    rows = min(k1, n_frames) - k0 + 1
    if (inputs.environment.r_i_m.shape[0] < rows or inputs.ephemeris.b_i_t.shape[0] < rows
            or (inputs.sun_sensors.enabled.any() and inputs.albedo.e_w_m2.shape[0] < rows)):
        raise ValueError(f"frames [{k0}, {k1}) need {rows} environment rows from frame {k0}")
    loop = _LOOPS[type(inputs)]
    record = allocate_record(inputs.n_members, k1 - k0, inputs.n_wheels, inputs.active_stages(), loop.stages)
    named = kernel_arguments(inputs, state, record)
    kernel = loop.module.fly_members_kernel
    n = inputs.n_members
    workers = max(1, min(n, threads or os.cpu_count() or 1))
    with loop.compiled_once():
        if workers == 1:
            kernel(0, n, k0, k1, **named)
            return record
        bounds = np.linspace(0, n, workers + 1).round().astype(np.int64)
        with ThreadPoolExecutor(workers) as pool:
            for done in [pool.submit(kernel, int(lo), int(hi), k0, k1, **named) for lo, hi in zip(bounds[:-1], bounds[1:])]:
                done.result()
    return record


def fly(inputs, *, threads: int | None = None):
    """Fly every member of the batch over the whole run: one segment, frames 0 to n_frames
    (:func:`fly_segment`); returns the stages' records."""
    return fly_segment(inputs, initial_state(inputs), 0, inputs.timing.n_frames + 1, threads=threads)
