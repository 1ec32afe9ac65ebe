"""Sun sensors: FSS quantisation, field of view and eclipse; CSS selection with and without albedo; noise."""

from collections import namedtuple

import numpy as np
import pydantic
import pytest
from scipy.spatial.transform import Rotation

from adcs.core.attitude import matrix_to_quat_shepperd, quat_to_matrix
from adcs.core.channels import allocate
from adcs.environment import albedo as al
from adcs.fsw.measurement import SUN_VECTOR_CHANNELS, SunVectorRecord, sun_calibration_from_config, sun_vector_into
from adcs.sensors import sun_sensors as ss

R = al.EARTH_RADIUS_M
AU = al.AU_M
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
NO_ALBEDO_U, NO_ALBEDO_E = np.zeros((1, 3)), np.zeros(1)
NORMALS = ss.FACE_SENSOR_AXES_B[:, 2, :]
PIXEL_RAD = np.arctan(6.5e-6 / 1.0e-3)


def _params(n_members=1, **sections):
    """(sensor parameters, the flight software's calibration) of the section."""
    cfg = ss.SunSensorsConfig(preset="gnb_sun_sensors", **{"coarse": {"noise_counts": 0.0}, **sections})
    return ss.sun_sensors_from_config(cfg, n_members), sun_calibration_from_config(cfg, ss.FACE_SENSOR_AXES_B, n_members)


def _record(n_samples, n_members=1):
    return allocate(ss.SunSensorRecord, ss.SUN_SENSOR_CHANNELS, n_members, n_samples, 0)


def _measure(params, q_bi, sun_i, sunlit=None, albedo=None, key=7, member=0, n_members=1):
    """Run the kernel and the flight software's conversion (adcs.fsw.measurement) over samples k
    (q_bi (K, 4), sun_i (K, 3)) with one albedo set for all; ``params`` as :func:`_params`."""
    params, calibration = params
    q_bi, sun_i = np.atleast_2d(q_bi), np.atleast_2d(sun_i)
    n = max(len(q_bi), len(sun_i), 1 if sunlit is None else np.size(sunlit))
    q_bi = np.broadcast_to(q_bi, (n, 4))
    sun_i = np.broadcast_to(sun_i, (n, 3))
    sunlit = np.ones(n) if sunlit is None else np.broadcast_to(sunlit, (n,))
    u, e = (NO_ALBEDO_U, NO_ALBEDO_E) if albedo is None else albedo
    rec = _record(n, n_members)
    vector = allocate(SunVectorRecord, SUN_VECTOR_CHANNELS, n_members, n, 0)
    for k in range(n):
        ss.sun_sensors_measure_into(params, member, k, k, np.uint64(key), np.ascontiguousarray(q_bi[k]),
                                    np.ascontiguousarray(sun_i[k]), AU, float(sunlit[k]), u, e, rec)
        sun_vector_into(calibration, member, k, rec, vector)
    return namedtuple("Read", rec._fields + vector._fields)(*rec, *vector)


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.einsum("...i,...i->...", a, b), -1.0, 1.0)))


def _in_view_directions(face, n, tan_max, rng):
    """n body sun directions whose spot lands on face's detector (|tan| < tan_max per axis)."""
    t = rng.uniform(-tan_max, tan_max, size=(n, 2))
    s_s = np.column_stack([t, np.ones(n)])
    s_s /= np.linalg.norm(s_s, axis=1, keepdims=True)
    return s_s @ ss.FACE_SENSOR_AXES_B[face]  # C_sb^T s_s


def _triad(a_i, b_i, a_b, b_b):
    """C_bi taking the inertial pair (a_i, b_i) to the body pair (a_b, b_b) (a exactly)."""
    def frame(a, b):
        t1 = a / np.linalg.norm(a)
        t2 = np.cross(a, b)
        t2 /= np.linalg.norm(t2)
        return np.column_stack([t1, t2, np.cross(t1, t2)])
    return frame(a_b, b_b) @ frame(a_i, b_i).T


# ----------------------------------------------------------------------------------- config


def test_config_defaults_and_assumptions_are_stated():
    cfg = ss.SunSensorsConfig(preset="gnb_sun_sensors")
    assert cfg.fine.pixels_per_axis == 256 and 0.9 <= cfg.fine.gap_mm <= 1.1  # reference values
    reference = {"pixels_per_axis", "enabled"}
    for model in (ss.FineSunSensorConfig, ss.CoarseSunSensorConfig, ss.AlbedoConfig):
        for name, info in model.model_fields.items():
            if name not in reference and not name.startswith("believed_"):  # a belief's default is the datasheet's value
                assert "ASSUMPTION" in (info.description or ""), f"{model.__name__}.{name}"
    with pytest.raises(pydantic.ValidationError):
        ss.SunSensorsConfig(preset="gnb_sun_sensors", fine={"gap_m": 1.0})  # unknown key
    with pytest.raises(pydantic.ValidationError, match="whole number"):
        ss.SunSensorsConfig(preset="gnb_sun_sensors", albedo={"cell_deg": 7.0})


def test_params_shapes_and_disabled():
    p = ss.sun_sensors_from_config(ss.SunSensorsConfig(preset="gnb_sun_sensors"), 3)
    assert p.enabled.all() and p.normals_b.shape == (3, 6, 3) and p.c_sb.shape == (3, 6, 3, 3)
    assert p.gap_m.shape == p.pixel_pitch_m.shape == p.css_gain.shape == (3, 6) and p.origin_m.shape == (3, 6, 2)
    np.testing.assert_allclose(p.c_sb[1] @ np.swapaxes(p.c_sb[1], -1, -2), np.broadcast_to(np.eye(3), (6, 3, 3)),
                               atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(p.c_sb[0]), 1.0)
    np.testing.assert_array_equal(p.c_sb[2, :, 2, :], p.normals_b[2])
    off = ss.sun_sensors_from_config(None, 2), sun_calibration_from_config(None, ss.FACE_SENSOR_AXES_B, 2)
    assert not off[0].enabled.any() and off[0].c_sb.shape == (2, 6, 3, 3) and not off[1].enabled
    rec = _measure(off, IDENTITY, [1.0, 0.0, 0.0])
    assert all(not np.any(getattr(rec, f)) for f in rec._fields)  # writes nothing
    free = _record(1)  # free space: the environment arrays are zeros
    ss.sun_sensors_measure_into(_params()[0], 0, 0, 0, np.uint64(1), IDENTITY, np.zeros(3), 0.0, 0.0, NO_ALBEDO_U,
                                NO_ALBEDO_E, free)
    assert all(not np.any(getattr(free, f)) for f in free._fields)
    assert ss.SunSensorRecord._fields == tuple(c.name for c in ss.SUN_SENSOR_CHANNELS)
    u, e, total = ss.albedo_from_config(None, np.ones((4, 3)), np.ones((4, 3)), np.ones(4))
    assert u.shape == (4, 1, 3) and e.shape == (4, 1) and not total.any()


# --------------------------------------------------------------------------------------- FSS


@pytest.mark.parametrize("face", range(6))
def test_fss_noise_free_within_half_a_pixel(face):
    rng = np.random.default_rng(face)
    s_b = _in_view_directions(face, 400, 0.8, rng)
    rec = _measure(_params(), IDENTITY, s_b)
    assert np.all(rec.sun_meas_valid[0] == 1.0) and np.all(rec.fss_face[0] == face)
    np.testing.assert_allclose(rec.sun_b_true[0], s_b, atol=1e-14)
    err = _angle_deg(rec.sun_b_meas[0], s_b)
    bound = np.degrees(np.sqrt(2.0) / 2.0 * 6.5e-6 / 1.0e-3)  # half a pixel on each axis, 0.26 deg
    assert err.max() <= bound * (1 + 1e-9)
    # per axis: the projected angle is within half a pixel (0.19 deg near boresight, less off axis)
    c = ss.FACE_SENSOR_AXES_B[face]
    m_s, t_s = rec.sun_b_meas[0] @ c.T, s_b @ c.T
    axis_err = np.abs(np.arctan(m_s[:, :2] / m_s[:, 2:]) - np.arctan(t_s[:, :2] / t_s[:, 2:]))
    assert axis_err.max() <= 0.5 * PIXEL_RAD * (1 + 1e-9)
    assert axis_err.max() > 0.3 * PIXEL_RAD  # the output is quantised, not the truth passed through


def test_fss_without_quantisation_returns_the_true_vector():
    """A vanishing pixel (1e-6 um, 2^40 pixels) leaves only the pinhole geometry: sign convention check."""
    geometry = {"pixel_pitch_um": 1e-6, "origin_offset_px": (3.0e5, -7.0e5)}  # calibrated: believed as true
    p = _params(fine=geometry | {"pixels_per_axis": 2**40} | {f"believed_{k}": v for k, v in geometry.items()})
    s_b = _in_view_directions(2, 200, 0.8, np.random.default_rng(11))
    rec = _measure(p, IDENTITY, s_b)
    assert np.all(rec.sun_meas_valid[0] == 1.0)
    np.testing.assert_allclose(rec.sun_b_meas[0], s_b, atol=1e-8)


def test_fss_step_between_adjacent_pixels_near_boresight():
    """Sweep the sun 1.5 deg either side of the +Z boresight about y: the output moves in steps of one
    pixel, atan(p/h) = 0.372 deg, within the reference's 0.3-0.4 deg."""
    a = np.radians(np.linspace(-1.5, 1.5, 3001))
    s_b = np.column_stack([np.sin(a), np.zeros_like(a), np.cos(a)])
    rec = _measure(_params(), IDENTITY, s_b)
    assert np.all(rec.sun_meas_valid[0] == 1.0) and np.all(rec.fss_face[0] == 4)
    out = np.degrees(np.arctan2(rec.sun_b_meas[0, :, 0], rec.sun_b_meas[0, :, 2]))
    levels = np.unique(np.round(out, 9))
    steps = np.diff(levels)
    assert 7 <= len(levels) <= 10
    assert np.all((steps > 0.3) & (steps < 0.4)), steps
    changes = np.degrees(a[1:][np.diff(out) != 0.0])  # input angles at which the output moves
    assert np.all((np.diff(changes) > 0.3) & (np.diff(changes) < 0.4))


def test_fss_outside_field_of_view_is_invalid():
    p = _params()
    # per-axis edge of the detector: tan = 128 p / h = 0.832 (39.8 deg); the +Z face is still selected
    tans = np.array([[0.80, 0.0], [0.86, 0.0], [0.0, -0.86], [0.70, 0.70], [0.85, 0.85], [0.95, 0.2]])
    s_s = np.column_stack([tans, np.ones(len(tans))])
    s_b = s_s / np.linalg.norm(s_s, axis=1, keepdims=True)
    rec = _measure(p, IDENTITY, s_b)
    np.testing.assert_array_equal(rec.fss_face[0], 4)
    np.testing.assert_array_equal(rec.sun_meas_valid[0], [1, 0, 0, 1, 0, 0])
    assert not rec.sun_b_meas[0, rec.sun_meas_valid[0] == 0].any()  # never a vector when invalid
    # the half-angle limit of the housing: 20 deg refuses 25 deg, accepts 15 deg
    narrow = _params(fine={"fov_half_angle_deg": 20.0})
    s_b = np.array([[np.sin(np.radians(a)), 0.0, np.cos(np.radians(a))] for a in (15.0, 25.0)])
    np.testing.assert_array_equal(_measure(narrow, IDENTITY, s_b).sun_meas_valid[0], [1, 0])
    # random directions over the sphere: a valid output is always within 0.27 deg of the truth
    s_b = Rotation.random(3000, random_state=np.random.default_rng(3)).apply([0.0, 0.0, 1.0])
    rec = _measure(p, IDENTITY, s_b)
    valid = rec.sun_meas_valid[0] == 1.0
    assert 0.75 < valid.mean() < 0.85  # 6 x 1.69 sr of 4 pi
    assert _angle_deg(rec.sun_b_meas[0, valid], s_b[valid]).max() < 0.27
    assert not rec.sun_b_meas[0, ~valid].any()


def test_fss_in_eclipse_is_invalid():
    s_b = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    rec = _measure(_params(), IDENTITY, s_b, sunlit=np.array([0.0, 0.2, 0.49, 0.51, 1.0]))
    np.testing.assert_array_equal(rec.sun_meas_valid[0], [0, 0, 0, 1, 1])
    assert not rec.sun_b_meas[0, :3].any()
    assert not rec.css_counts[0, 0].any()  # umbra, no albedo: the CSS read nothing
    np.testing.assert_allclose(rec.css_counts[0, 3, 4] / rec.css_counts[0, 4, 4], 0.51)  # penumbra dims the CSS


def test_fss_reads_through_the_attitude():
    """Body vectors: a random attitude, the sun inertial; the measured body vector matches C_bi s_i."""
    rng = np.random.default_rng(5)
    q = Rotation.random(300, random_state=rng).as_quat()  # [x y z w], a unit quaternion
    sun_i = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    rec = _measure(_params(), q, sun_i)
    truth = np.einsum("kij,j->ki", quat_to_matrix(q), sun_i)
    np.testing.assert_allclose(rec.sun_b_true[0], truth, atol=1e-12)
    valid = rec.sun_meas_valid[0] == 1.0
    assert valid.sum() > 50 and _angle_deg(rec.sun_b_meas[0, valid], truth[valid]).max() < 0.27


# --------------------------------------------------------------------------------------- CSS


def test_css_without_albedo_selects_the_largest_cosine():
    s_b = Rotation.random(3000, random_state=np.random.default_rng(9)).apply([1.0, 0.0, 0.0])
    rec = _measure(_params(), IDENTITY, s_b)
    np.testing.assert_array_equal(rec.fss_face[0], np.argmax(s_b @ NORMALS.T, axis=1))
    assert np.all(rec.css_selection_correct[0] == 1.0)
    expected = 2.5 * al.SOLAR_IRRADIANCE_W_M2 * np.maximum(s_b @ NORMALS.T, 0.0)
    np.testing.assert_allclose(rec.css_counts[0], expected, rtol=1e-12, atol=1e-9)


def _sun_lit_geometry(rng, n, max_angle_from_sub_solar_deg=80.0):
    """Random spacecraft positions at 615 km on the day side (sun along inertial x)."""
    g = np.radians(rng.uniform(0.0, max_angle_from_sub_solar_deg, n))
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    return (R + 615e3) * np.column_stack([np.cos(g), np.sin(g) * np.cos(phi), np.sin(g) * np.sin(phi)])


def test_albedo_alone_never_outranks_a_face_within_45_deg_of_the_sun():
    rng = np.random.default_rng(21)
    p = _params()
    sun = np.array([1.0, 0.0, 0.0])
    positions = _sun_lit_geometry(rng, 40)
    checked, worst_ratio, brightest_dark = 0, 0.0, 0.0
    for r in positions:
        cells = al.albedo_cells(r[None], sun[None], [AU])
        q = Rotation.random(100, random_state=rng).as_quat()
        rec = _measure(p, q, sun, albedo=(cells.u_i[0], cells.e_w_m2[0]))
        cos = rec.sun_b_true[0] @ NORMALS.T
        for k in range(len(q)):
            f = int(np.argmax(cos[k]))
            if cos[k, f] <= np.cos(np.radians(45.0)):
                continue
            dark = rec.css_counts[0, k, cos[k] <= 0.0]  # faces that see only albedo
            worst_ratio = max(worst_ratio, dark.max() / rec.css_counts[0, k, f])
            brightest_dark = max(brightest_dark, dark.max())
            checked += 1
    assert checked > 1000
    assert brightest_dark > 2.5 * 250.0  # the albedo-only faces did see a bright Earth
    print(f"albedo-only faces: brightest {brightest_dark:.0f} counts, at most {worst_ratio:.2f} of the sunlit face")
    assert worst_ratio < 0.5, worst_ratio  # ... and stayed well below the sunlit face


def test_albedo_fools_the_selection_near_the_sub_solar_point():
    """5 deg from the sub-solar point the sun sits 0.1 deg nearer the +X normal than the +Z normal
    (44.9 / 45.1 deg), and +Z looks 10 deg further down at the bright Earth: its albedo outweighs the
    sun's cosine difference (1361 W/m^2 sin 45 deg x 0.2 deg = 3.4 W/m^2), so the CSS pick +Z. The
    recorded flag shows it; without albedo the pick is +X."""
    gamma = np.radians(5.0)
    sun_i = np.array([1.0, 0.0, 0.0])
    zenith_i = np.array([np.cos(gamma), np.sin(gamma), 0.0])
    r_i = (R + 615e3) * zenith_i
    th_s = np.radians(45.1)  # sun angle from +Z in the body x-z plane; from +X: 44.9 deg
    sun_b = np.array([np.sin(th_s), 0.0, np.cos(th_s)])
    zenith_b = np.array([np.sin(th_s + gamma), 0.0, np.cos(th_s + gamma)])  # +X up 50.1 deg, +Z up 39.9 deg
    q = matrix_to_quat_shepperd(_triad(sun_i, zenith_i, sun_b, zenith_b))
    cells = al.albedo_cells(r_i[None], sun_i[None], [AU])
    fooled = _measure(_params(), q, sun_i, albedo=(cells.u_i[0], cells.e_w_m2[0]))
    clear = _measure(_params(), q, sun_i)
    np.testing.assert_allclose(fooled.sun_b_true[0, 0], sun_b, atol=1e-12)
    assert clear.fss_face[0, 0] == 0 and clear.css_selection_correct[0, 0] == 1.0
    assert fooled.fss_face[0, 0] == 4 and fooled.css_selection_correct[0, 0] == 0.0
    counts = fooled.css_counts[0, 0]
    print(f"near sub-solar: CSS +X {counts[0]:.1f}, +Z {counts[4]:.1f} counts; true sun angles 44.9 / 45.1 deg")
    # harmless, as the reference judged: both faces see the sun at 45 deg, outside their FSS field of view
    assert fooled.sun_meas_valid[0, 0] == 0.0 and clear.sun_meas_valid[0, 0] == 0.0


# ------------------------------------------------------------------------------------- noise


def test_css_noise_statistics_match_the_configuration():
    sigma = 5.0
    p = _params(coarse={"noise_counts": sigma})
    s_b = np.array([0.6, 0.0, 0.8])
    expected = 2.5 * al.SOLAR_IRRADIANCE_W_M2 * np.maximum(NORMALS @ s_b, 0.0)
    n_frames, keys = 1000, (3, 4, 5, 6)
    counts = np.concatenate([_measure(p, IDENTITY, np.tile(s_b, (n_frames, 1)), key=key).css_counts[0]
                             for key in keys])  # (4000, 6)
    n = counts.shape[0]
    resid = counts - expected
    assert np.all(np.abs(resid.mean(axis=0)) < 4.0 * sigma / np.sqrt(n))
    assert np.all(np.abs(resid.std(axis=0, ddof=1) / sigma - 1.0) < 4.0 / np.sqrt(2.0 * n))
    assert np.abs(np.corrcoef(resid.T) - np.eye(6)).max() < 4.0 / np.sqrt(n)  # faces independent
    lag = np.corrcoef(resid[1:n_frames, 0], resid[: n_frames - 1, 0])[0, 1]
    assert abs(lag) < 4.0 / np.sqrt(n_frames)  # frames independent


def test_noise_is_a_function_of_key_and_frame():
    p = _params(coarse={"noise_counts": 5.0}, fine={"centroid_noise_px": 1.5})
    s_b = np.tile([0.05, 0.02, 1.0], (50, 1))
    a = _measure(p, IDENTITY, s_b, key=42)
    b = _measure(p, IDENTITY, s_b, key=42)
    c = _measure(p, IDENTITY, s_b, key=43)
    for field in a._fields:
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.array_equal(a.css_counts, c.css_counts)
    assert not np.array_equal(a.sun_b_meas, c.sun_b_meas)
    # member 1 of a batch of two with the same key draws what member 0 of a batch of one does
    p2 = _params(2, coarse={"noise_counts": 5.0}, fine={"centroid_noise_px": 1.5})
    d = _measure(p2, IDENTITY, s_b, key=42, member=1, n_members=2)
    np.testing.assert_array_equal(d.css_counts[1], a.css_counts[0])
    np.testing.assert_array_equal(d.sun_b_meas[1], a.sun_b_meas[0])
    # the centroid noise moves the FSS output by more than the quantisation alone
    err = _angle_deg(a.sun_b_meas[0], s_b / np.linalg.norm(s_b, axis=1, keepdims=True))
    assert err.max() > 0.3 and len(np.unique(np.round(a.sun_b_meas[0, :, 0], 12))) > 3


def test_the_flight_softwares_geometry_is_its_belief_not_the_truth():
    """A true origin offset of 3 pixels with no stated belief: the flight software reads the spot
    from the detector centre, so a sun on boresight is read 3 to 3.5 pixels off (atan(n p / h));
    stated, it reads to within the half-pixel quantisation."""
    fine = {"origin_offset_px": (3.0, 0.0)}
    off = _params(fine=fine)
    calibrated = _params(fine=fine | {"believed_origin_offset_px": (3.0, 0.0)})
    axes = ss.FACE_SENSOR_AXES_B[0]
    for params, expected_px in ((off, np.hypot(3.5, 0.5)), (calibrated, np.hypot(0.5, 0.5))):  # the spot read at a pixel centre
        rec = _measure(params, IDENTITY, axes[2])
        angle = np.arccos(np.clip(np.dot(rec.sun_b_meas[0, 0], axes[2]), -1, 1))
        p, h = params[0].pixel_pitch_m[0, 0], params[0].gap_m[0, 0]
        assert rec.sun_meas_valid[0, 0] == 1.0 and angle <= np.arctan(expected_px * p / h) * (1 + 1e-9) + 1e-12
        if params is off:
            assert angle > np.arctan(2.5 * p / h)
    assert list(ss.uncalibrated(ss.SunSensorsConfig(preset="gnb_sun_sensors", fine=fine))) == ["fine.origin_offset_px"]
    assert ss.uncalibrated(ss.SunSensorsConfig(preset="gnb_sun_sensors", fine=fine | {"believed_origin_offset_px": (3.0, 0.0)})) == {}
