"""Sun sensors: a fine (pinhole) and a coarse (photocell) sun sensor on each of the six cube faces.

Faces f = 0..5 have outward normals n_f = +X -X +Y -Y +Z -Z (body). Sensor frame of face f: rows
of C_sb = [x_s; y_s; z_s] with z_s = n_f the FSS boresight (FACE_SENSOR_AXES_B).

Coarse sun sensors (GNB ADCS reference section 4, "Coarse sun sensors": linear in intensity,
cosine in angle, wide field of view, so they see albedo):

    css_f = G_f (E_sun max(0, s_b . n_f) + sum_i E_i max(0, u_i . n_f)) + sigma_css w_f   counts
    E_sun = 1361 W/m^2 nu (1 AU / d_sun)^2                    (nu = sunlit fraction, Kopp & Lean 2011)

with (u_i, E_i) the albedo cells of adcs.environment.albedo (u_i inertial; the cosine is formed
as u_i . C_bi^T n_f, the same number). The counts are neither rounded (the ADC step is below the
noise) nor saturated. Every frame all six are read and the brightest face selects the FSS that is
read (reference). The selection is judged against the face of the largest true sun cosine,
css_selection_correct (1/0), in and out of eclipse alike (in umbra the FSS output is invalid
anyway). Albedo fools it only in the dead-band between faces (tests): at 615 km, 5 deg from the
sub-solar point, the face 45.1 deg from the sun beats the one at 44.9 deg because it looks further
down (fooled up to a 0.35 deg difference there, 0.11 deg at 2 deg, 0.58 deg at 10 deg); both are
then outside their FSS field of view, so the pick is harmless, as the reference judged.

Fine sun sensor of face f (reference section 4, "Fine sun sensor"): a pinhole at gap h above a
square detector of n = 256 pixels of pitch p per axis. The sun ray s_s = C_sb s_b through the
pinhole lands at P = O - h [s_x, s_y] / s_z (detector coordinates from its centre; O is the point
below the pinhole, nominally the centre). The reference's centroid is counted from the spot to
the origin, C = O - P = h [s_x, s_y] / s_z, so that

    s_s = [C_x, C_y, h] / |[C_x, C_y, h]|         (the true direction when C is exact)

The spot is located to a pixel: the sensor outputs the pixel index i = floor(P / p + n/2) per axis
(recorded as fss_pixel), with centroid noise sigma_px w (pixels) added to P / p before that. The
flight software (adcs.fsw.measurement) turns the pixel into a direction with the geometry it
BELIEVES (:meth:`FineSunSensorConfig.belief`: h_bel, p_bel, O_bel stated as ``believed_*``, else
the datasheet's, the schema defaults): C = O_bel - (i + 1/2 - n/2) p_bel,
s_s = [C_x, C_y, h_bel] / |...| and s_b = C_sb^T s_s. The output is valid only if s_z >= cos(fov half-angle), the spot lands on the detector
(0 <= floor(P / p + n/2) < n per axis) and nu >= min_sunlit_fraction; an invalid output is zero.
Resolution near boresight: atan(p / h) per pixel (0.37 deg for 6.5 um / 1.0 mm; reference:
0.3-0.4 deg); error at most half a pixel per axis, 0.19 deg per axis, 0.26 deg in all.
The FSS ignores albedo: no ground patch lifts its response by one bit (reference), so a face
that sees only albedo reads as no sun. A truth that differs from the belief flies uncalibrated
(the report lists it, :func:`uncalibrated`); the sun is the geocentric direction (parallax < 0.003
deg in LEO).

Field of view: the detector's half-width n p / 2 = 0.832 mm at h = 1.0 mm gives 39.8 deg per
axis (49.6 deg across the corners), inside the 60 deg half-angle limit. NOTE: the reference's
two figures disagree for a pinhole over 256 pixels: +-45 deg calibration sweeps need
p >= h tan 45 / 128 (7.8 um at 1.0 mm), i.e. 0.45 deg per pixel. The 0.3-0.4 deg resolution is
kept here; set pixel_pitch_um to 7.8 for the +-45 deg field of view.

Noise (adcs.core.noise, stream STREAM): CSS face f counter k DRAWS_PER_FRAME + f, FSS centroid x, y
counters k DRAWS_PER_FRAME + 6, + 7 (drawn only when the standard deviation is non-zero).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, field_validator, model_validator

from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec
from adcs.core.loader import ConfigModel
from adcs.core.noise import normal
from adcs.core.presets import Preset, catalogue_of, from_defaults, merged
from adcs.core.units import DEG
from adcs.environment.albedo import AU_M, SOLAR_IRRADIANCE_W_M2, AlbedoCells, albedo_cells, no_albedo

__all__ = [
    "STREAM", "DRAWS_PER_FRAME", "FACE_NAMES", "FACE_SENSOR_AXES_B", "FineSunSensorConfig", "CoarseSunSensorConfig",
    "AlbedoConfig", "SunSensorsConfig", "SunSensorParams", "SunSensorRecord", "SUN_SENSOR_CHANNELS",
    "sun_sensors_from_config", "albedo_from_config", "fss_measure", "sun_sensors_measure_into",
]

STREAM = 1001  # noise stream of the sun sensors (adcs.core.noise)
DRAWS_PER_FRAME = 8  # 6 CSS faces, FSS centroid x and y
N_FACES = 6
FACE_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
#: (6, 3, 3) C_sb of each face: rows x_s, y_s, z_s (= outward normal, FSS boresight) in body axes
FACE_SENSOR_AXES_B = np.array([
    [[0, 1, 0], [0, 0, 1], [1, 0, 0]],
    [[0, -1, 0], [0, 0, 1], [-1, 0, 0]],
    [[0, 0, 1], [1, 0, 0], [0, 1, 0]],
    [[0, 0, -1], [1, 0, 0], [0, -1, 0]],
    [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
    [[-1, 0, 0], [0, 1, 0], [0, 0, -1]],
], dtype=np.float64)


# ----------------------------------------------------------------------------------- schema


class FineSunSensorConfig(ConfigModel):
    """Pinhole fine sun sensor, the same on every face (module docstring)."""

    gap_mm: float = Field(
        default=1.0, gt=0.0, description="Pinhole-to-detector gap h. Reference: 0.9-1.1 mm by datasheet, the "
        "calibrated value at the low end. ASSUMPTION: 1.0 mm, the datasheet's nominal value.")
    pixel_pitch_um: float = Field(
        default=6.5, gt=0.0, description="Detector pixel pitch p. ASSUMPTION: 6.5 um, so one pixel near boresight "
        "is atan(p/h) = 0.37 deg, the reference's 0.3-0.4 deg resolution (the reference gives no pitch); the field "
        "of view is then 39.8 deg per axis, less than the reference's +-45 deg calibration sweeps (7.8 um would "
        "cover them at 0.45 deg per pixel).")
    pixels_per_axis: int = Field(default=256, ge=2, description="Detector elements per axis (reference: 256).")
    origin_offset_px: tuple[float, float] = Field(
        default=(0.0, 0.0), description="Point below the pinhole relative to the detector centre (sensor x, y), "
        "pixels. ASSUMPTION: 0 (reference: nominally pixel (128, 128), in practice offset and found by "
        "calibration).")
    fov_half_angle_deg: float = Field(
        default=60.0, gt=0.0, lt=90.0, description="Largest sun angle off boresight the housing passes. "
        "ASSUMPTION: 60 deg (not given; calibration sweeps covered +-45 deg, reference); with the default "
        "detector the detector edge (39.8 deg per axis) limits first.")
    believed_gap_mm: float | None = Field(
        default=None, gt=0.0, description="Gap the flight software uses (a calibration's result); null: the datasheet's 1.0 mm.")
    believed_pixel_pitch_um: float | None = Field(
        default=None, gt=0.0, description="Pixel pitch the flight software uses; null: the datasheet's (the default pitch).")
    believed_origin_offset_px: tuple[float, float] | None = Field(
        default=None, description="Origin the flight software uses (sensor x, y, pixels from the centre); null: the centre.")

    @field_validator("gap_mm", "believed_gap_mm")
    @classmethod
    def _gap_unit(cls, v, info):
        if v is not None and not 0.05 <= v <= 20.0:
            raise ValueError(f"{info.field_name}={v}: a pinhole gap lies in [0.05, 20] mm (is it given in metres?)")
        return v

    def belief(self) -> dict:
        """The geometry the flight software uses, boundary units, keyed as :data:`IDEAL`: each
        ``believed_*`` stated, else the datasheet's (never the truth)."""
        return {name: ideal if getattr(self, f"believed_{name}") is None else getattr(self, f"believed_{name}")
                for name, ideal in IDEAL.items()}
    centroid_noise_px: float = Field(
        default=0.0, ge=0.0, description="Standard deviation of the spot centroid per axis, pixels, before "
        "quantisation. ASSUMPTION: 0 (the reference gives the quantisation, not a noise).")
    min_sunlit_fraction: float = Field(
        default=0.5, ge=0.0, le=1.0, description="Sunlit fraction below which the FSS gives no output. "
        "ASSUMPTION: 0.5 (half the solar disc; the reference gives no threshold).")


class CoarseSunSensorConfig(ConfigModel):
    """Photocell coarse sun sensor, the same on every face (module docstring)."""

    gain_counts_per_w_m2: float = Field(
        default=2.5, gt=0.0, description="Response C per W/m^2 at normal incidence. ASSUMPTION: 2.5 counts per "
        "W/m^2 (3400 counts in full sun, inside a 12-bit converter); the reference gives the law, not the value.")
    noise_counts: float = Field(
        default=0.0, ge=0.0, description="Standard deviation of each reading, counts; 0 (ideal) unless stated "
        "(gnb_sun_sensors: 5 counts, an ASSUMPTION).")


class AlbedoConfig(ConfigModel):
    """Earth albedo seen by the coarse sun sensors (adcs.environment.albedo)."""

    enabled: bool = Field(default=True, description="Include Earth albedo in the CSS readings.")
    cell_deg: float = Field(
        default=5.0, gt=0.0, le=90.0, description="Size of a cell of the Earth grid. ASSUMPTION: 5 deg (total "
        "within 1 % of the fine-grid value at 615 km, about 0.1 s per orbit).")
    reflectivity: float = Field(
        default=0.30, ge=0.0, le=1.0, description="Uniform Lambertian reflectivity of the Earth. ASSUMPTION: "
        "0.30, the Earth's mean Bond albedo (no clouds, oceans or seasons).")
    max_cells: int = Field(
        default=64, ge=1, le=4096, description="Brightest cells kept per sample. ASSUMPTION: 64 (at 5 deg and "
        "615 km at most 76 contribute; the dropped ones hold at most 0.2 % of the total); memory 32 B per cell "
        "and sample.")

    @field_validator("cell_deg")
    @classmethod
    def _divides_180(cls, v: float) -> float:
        n = round(180.0 / v)
        if abs(n * v - 180.0) > 1e-9:
            raise ValueError(f"180 deg must be a whole number of cells (e.g. 10, 5, 2.5, 1), got {v}")
        return v


class SunSensorsConfig(ConfigModel):
    """A fine and a coarse sun sensor on each of the six faces, and the albedo they see."""

    preset: str | None = Field(default=None, description="Named parts (:data:`PRESETS`): gnb_sun_sensors.")
    fine: FineSunSensorConfig = Field(default_factory=FineSunSensorConfig)
    coarse: CoarseSunSensorConfig = Field(default_factory=CoarseSunSensorConfig)
    albedo: AlbedoConfig = Field(default_factory=AlbedoConfig)

    _preset = model_validator(mode="before")(lambda data: merged(data, PRESETS, "sun sensor"))


#: the named sun sensors (adcs.core.presets): the models' defaults are the GNB fine and coarse sensors' figures
PRESETS = catalogue_of(Preset(
    "gnb_sun_sensors", "the GNB pinhole fine sun sensor and photocell coarse sun sensor on each face (reference section 4)",
    from_defaults(FineSunSensorConfig, ("gap_mm", "pixel_pitch_um", "pixels_per_axis", "fov_half_angle_deg",
                                        "min_sunlit_fraction"), "fine.")
    | from_defaults(CoarseSunSensorConfig, ("gain_counts_per_w_m2",), "coarse.")
    | {"coarse.noise_counts": (5.0, "ASSUMPTION: 5 counts (0.15 % of full sun; the reference gives none)")}))


# ------------------------------------------------------------------------------- parameters


class SunSensorParams(NamedTuple):
    """Kernel parameters, SI; per-member arrays have the batch axis N first."""

    enabled: np.ndarray  # (N,) 1.0 where fitted (the frame loop measures only those members)
    normals_b: np.ndarray  # (N, 6, 3) CSS unit normals
    c_sb: np.ndarray  # (N, 6, 3, 3) FSS mountings, rows x_s, y_s, z_s (boresight)
    gap_m: np.ndarray  # (N, 6) pinhole gap h
    pixel_pitch_m: np.ndarray  # (N, 6)
    origin_m: np.ndarray  # (N, 6, 2) point below the pinhole from the detector centre
    n_pixels: int  # per axis
    cos_fov: float  # cos of the FSS half-angle limit
    min_sunlit_fraction: float
    centroid_noise_px: float
    css_gain: np.ndarray  # (N, 6) counts per W/m^2
    css_noise_counts: float


#: the fine sensor's geometry the flight software believes when the scenario states none: the datasheet's
IDEAL = {name: FineSunSensorConfig.model_fields[name].default for name in ("gap_mm", "pixel_pitch_um", "origin_offset_px")}


def uncalibrated(cfg: SunSensorsConfig | None) -> dict[str, str]:
    """{key under ``fine``: why} of the fine sensor's true geometry the flight software does not
    know (an assumption the report lists)."""
    if cfg is None:
        return {}
    return {f"fine.{name}": f"flies uncalibrated: no believed_{name} is stated, so the flight software assumes {ideal}"
            for name, ideal in IDEAL.items() if getattr(cfg.fine, f"believed_{name}") is None and getattr(cfg.fine, name) != ideal}


def sun_sensors_from_config(cfg: SunSensorsConfig | None, n_members: int) -> SunSensorParams:
    """Batched parameters; ``cfg`` None: no sun sensors (enabled zero, arrays of the default's shapes)."""
    c = cfg if cfg is not None else SunSensorsConfig()
    fine, coarse = c.fine, c.coarse
    ones = np.ones(N_FACES)
    return SunSensorParams(
        enabled=np.full(n_members, float(cfg is not None)),
        normals_b=batched(FACE_SENSOR_AXES_B[:, 2, :], n_members),
        c_sb=batched(FACE_SENSOR_AXES_B, n_members),
        gap_m=batched(fine.gap_mm * 1e-3 * ones, n_members),
        pixel_pitch_m=batched(fine.pixel_pitch_um * 1e-6 * ones, n_members),
        origin_m=batched(np.tile(np.array(fine.origin_offset_px) * fine.pixel_pitch_um * 1e-6, (N_FACES, 1)),
                         n_members),
        n_pixels=int(fine.pixels_per_axis),
        cos_fov=math.cos(fine.fov_half_angle_deg * DEG),
        min_sunlit_fraction=float(fine.min_sunlit_fraction),
        centroid_noise_px=float(fine.centroid_noise_px),
        css_gain=batched(coarse.gain_counts_per_w_m2 * ones, n_members),
        css_noise_counts=float(coarse.noise_counts),
    )


def albedo_from_config(cfg: SunSensorsConfig | None, r_i_m, sun_i, sun_distance_m) -> AlbedoCells:
    """The albedo cells the CSS see on the frame grid (inputs as adcs.environment.albedo.albedo_cells);
    zeros of shape (T, 1, 3), (T, 1) without sun sensors or with albedo off."""
    n_samples = np.asarray(sun_distance_m).reshape(-1).shape[0]
    if cfg is None or not cfg.albedo.enabled:
        return no_albedo(n_samples)
    a = cfg.albedo
    return albedo_cells(r_i_m, sun_i, sun_distance_m, cell_deg=a.cell_deg, reflectivity=a.reflectivity,
                        max_cells=a.max_cells)


# ----------------------------------------------------------------------------------- record


class SunSensorRecord(NamedTuple):
    """What the sun sensors record at each frame, (N, T, ...): their raw outputs and the true sun."""

    fss_pixel: np.ndarray
    sun_meas_valid: np.ndarray
    fss_face: np.ndarray
    css_counts: np.ndarray
    css_selection_correct: np.ndarray
    sun_b_true: np.ndarray


SUN_SENSOR_CHANNELS = (
    ChannelSpec("fss_pixel", (2,), "px", "sensor x, y", "pixel index of the spot centroid on the selected face's "
                "FSS, 0..n-1 per axis; 0 when invalid"),
    ChannelSpec("sun_meas_valid", (), "1", "-", "1 when the selected FSS gave an output (in its field of view, "
                "not in eclipse), else 0"),
    ChannelSpec("fss_face", (), "1", "-", "face whose FSS was read (brightest CSS): 0..5 = +X -X +Y -Y +Z -Z"),
    ChannelSpec("css_counts", (6,), "counts", "faces +X -X +Y -Y +Z -Z", "coarse sun sensor readings, sun and albedo"),
    ChannelSpec("css_selection_correct", (), "1", "-", "1 when the brightest CSS is the face of the largest true "
                "sun cosine, 0 when albedo or noise chose another"),
    ChannelSpec("sun_b_true", (3,), "1", "body", "true sun unit vector (geocentric direction)"),
)


# ----------------------------------------------------------------------------------- kernels


@njit(cache=True, inline="always")
def fss_measure(params, b, f, s0, s1, s2, noise_x_px, noise_y_px):
    """FSS of face f of member b for the true body sun vector (s0, s1, s2) and centroid noise (pixels):
    (valid, i_x, i_y), the pixel the spot centroid falls in, valid 1.0 / 0.0 (module docstring;
    sunlit fraction not tested here)."""
    c = params.c_sb[b, f]
    sx = c[0, 0] * s0 + c[0, 1] * s1 + c[0, 2] * s2
    sy = c[1, 0] * s0 + c[1, 1] * s1 + c[1, 2] * s2
    sz = c[2, 0] * s0 + c[2, 1] * s1 + c[2, 2] * s2
    if sz <= 0.0 or sz < params.cos_fov:
        return 0.0, 0.0, 0.0
    h = params.gap_m[b, f]
    p = params.pixel_pitch_m[b, f]
    ox = params.origin_m[b, f, 0]
    oy = params.origin_m[b, f, 1]
    half = 0.5 * params.n_pixels
    ix = math.floor((ox - h * sx / sz) / p + noise_x_px + half)  # pixel the spot centroid falls in
    iy = math.floor((oy - h * sy / sz) / p + noise_y_px + half)
    if ix < 0 or iy < 0 or ix >= params.n_pixels or iy >= params.n_pixels:
        return 0.0, 0.0, 0.0
    return 1.0, float(ix), float(iy)


@njit(cache=True)
def sun_sensors_measure_into(params, b, k, row, key, q_bi, sun_i, sun_distance_m, sunlit_fraction, albedo_u_i,
                             albedo_e_w_m2, record):
    """Read the six CSS, select and read one FSS, for member b at frame k; writes record.<field>[b, row]
    (``row``: k less the first frame of the record, adcs.fly.simulation.fly_segment).

    q_bi (4,) true attitude, sun_i (3,) geocentric sun unit vector (inertial), sun_distance_m and
    sunlit_fraction scalars, albedo_u_i (M, 3) / albedo_e_w_m2 (M,) the frame's albedo cells
    (descending, zero-padded); key the member's uint64 noise key. Allocates nothing. Without a
    sun (sun_i zero or sun_distance_m 0, as adcs.environment.stage gives for free space) or when
    not enabled it writes nothing.
    """
    if params.enabled[b] == 0.0:
        return
    e1, e2, e3, eta = q_bi[0], q_bi[1], q_bi[2], q_bi[3]  # C_bi = C(q_bi), adcs.core.attitude
    d = eta * eta - (e1 * e1 + e2 * e2 + e3 * e3)
    c00, c01, c02 = d + 2.0 * e1 * e1, 2.0 * (e1 * e2 + eta * e3), 2.0 * (e1 * e3 - eta * e2)
    c10, c11, c12 = 2.0 * (e2 * e1 - eta * e3), d + 2.0 * e2 * e2, 2.0 * (e2 * e3 + eta * e1)
    c20, c21, c22 = 2.0 * (e3 * e1 + eta * e2), 2.0 * (e3 * e2 - eta * e1), d + 2.0 * e3 * e3
    s0 = c00 * sun_i[0] + c01 * sun_i[1] + c02 * sun_i[2]
    s1 = c10 * sun_i[0] + c11 * sun_i[1] + c12 * sun_i[2]
    s2 = c20 * sun_i[0] + c21 * sun_i[1] + c22 * sun_i[2]
    norm2 = s0 * s0 + s1 * s1 + s2 * s2
    if norm2 == 0.0 or sun_distance_m <= 0.0:
        return  # no sun (free space, no environment): the record stays zero, i.e. invalid
    inv = 1.0 / math.sqrt(norm2)
    s0, s1, s2 = s0 * inv, s1 * inv, s2 * inv
    record.sun_b_true[b, row, 0] = s0
    record.sun_b_true[b, row, 1] = s1
    record.sun_b_true[b, row, 2] = s2

    e_sun = SOLAR_IRRADIANCE_W_M2 * sunlit_fraction * (AU_M / sun_distance_m) ** 2
    first = k * DRAWS_PER_FRAME
    true_face, true_cos = 0, -2.0
    selected, selected_counts = 0, -np.inf
    for f in range(N_FACES):
        n0, n1, n2 = params.normals_b[b, f, 0], params.normals_b[b, f, 1], params.normals_b[b, f, 2]
        cos_sun = n0 * s0 + n1 * s1 + n2 * s2
        if cos_sun > true_cos:
            true_face, true_cos = f, cos_sun
        flux = e_sun * max(cos_sun, 0.0)
        m0 = c00 * n0 + c10 * n1 + c20 * n2  # n_f in inertial axes: C_bi^T n_f
        m1 = c01 * n0 + c11 * n1 + c21 * n2
        m2 = c02 * n0 + c12 * n1 + c22 * n2
        for i in range(albedo_e_w_m2.shape[0]):
            e = albedo_e_w_m2[i]
            if e <= 0.0:
                break  # descending and zero-padded
            cos_cell = albedo_u_i[i, 0] * m0 + albedo_u_i[i, 1] * m1 + albedo_u_i[i, 2] * m2
            if cos_cell > 0.0:
                flux += e * cos_cell
        counts = params.css_gain[b, f] * flux
        if params.css_noise_counts > 0.0:
            counts += params.css_noise_counts * normal(key, STREAM, first + f)
        record.css_counts[b, row, f] = counts
        if counts > selected_counts:
            selected, selected_counts = f, counts
    record.fss_face[b, row] = selected
    record.css_selection_correct[b, row] = 1.0 if selected == true_face else 0.0

    nx, ny = 0.0, 0.0
    if params.centroid_noise_px > 0.0:
        nx = params.centroid_noise_px * normal(key, STREAM, first + 6)
        ny = params.centroid_noise_px * normal(key, STREAM, first + 7)
    valid, ix, iy = fss_measure(params, b, selected, s0, s1, s2, nx, ny)
    if sunlit_fraction < params.min_sunlit_fraction:
        valid, ix, iy = 0.0, 0.0, 0.0
    record.sun_meas_valid[b, row] = valid
    record.fss_pixel[b, row, 0] = ix
    record.fss_pixel[b, row, 1] = iy
