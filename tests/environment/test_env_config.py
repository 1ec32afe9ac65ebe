"""Environment schema: exactly-one orbit source, extra keys forbidden, defaults, params mapping."""

from datetime import datetime, timezone

import numpy as np
import pytest
from pydantic import ValidationError

from adcs.environment.config import DisturbancesConfig, EnvironmentConfig, OrbitConfig, disturbance_params_from_config
from adcs.environment.tle_catalog import load_tle

NAME, L1, L2 = load_tle("CANX-2 (2017")
ELEMENTS = dict(epoch_utc="2026-03-20T12:00:00Z", altitude_km=615.0, eccentricity=0.0,
                inclination_deg=97.8, raan_deg=0.0, arg_perigee_deg=0.0, mean_anomaly_deg=0.0)


def test_orbit_sources():
    assert OrbitConfig(tle=[L1, L2]).tle == [L1, L2]
    assert OrbitConfig(tle=[NAME, L1, L2]).tle[0] == NAME
    assert OrbitConfig(tle_name="BRITE-TORONTO").tle_name == "BRITE-TORONTO"
    cfg = OrbitConfig(elements=ELEMENTS, start_utc=datetime(2026, 3, 20, 14, tzinfo=timezone.utc))
    assert cfg.elements.epoch_utc == datetime(2026, 3, 20, 12)  # aware -> naive UTC
    assert cfg.start_utc == datetime(2026, 3, 20, 14)


def test_exactly_one_orbit_source():
    with pytest.raises(ValidationError, match="exactly one of 'tle', 'tle_name' or 'elements' \\(got tle, elements\\)"):
        OrbitConfig(tle=[L1, L2], elements=ELEMENTS)
    with pytest.raises(ValidationError, match="got none"):
        OrbitConfig()
    with pytest.raises(ValidationError, match="exactly one of semi_major_axis_km or altitude_km"):
        OrbitConfig(elements={**ELEMENTS, "semi_major_axis_km": 7000.0})


def test_bad_tle_in_config_names_the_line():
    bad = L2[:68] + str((int(L2[68]) + 1) % 10)
    with pytest.raises(ValueError, match="TLE line 2: checksum"):
        OrbitConfig(tle=[L1, bad])


def test_unknown_keys_are_errors_at_every_level():
    with pytest.raises(ValidationError, match="extra"):
        EnvironmentConfig(orbit={"tle": [L1, L2]}, magnetic_field="igrf")
    with pytest.raises(ValidationError, match="extra"):
        EnvironmentConfig(orbit={"tle": [L1, L2]}, disturbances={"aero": {"enabled": True, "cd": 2.0}})
    with pytest.raises(ValidationError):
        EnvironmentConfig(orbit={"tle": [L1, L2]}, shadow={"model": "flat"})


def test_defaults_and_params():
    cfg = EnvironmentConfig(orbit={"tle": [L1, L2]})
    assert cfg.shadow.model == "conical"
    d = cfg.disturbances
    assert d.aero.drag_coefficient == 2.2 and d.geometry.cube_edge_m == 0.20
    for model in (DisturbancesConfig,):
        for name, fld in model.model_fields.items():
            sub = fld.annotation
            for sub_name, sub_field in sub.model_fields.items():
                if sub_name != "enabled" and sub_field.default is not None:
                    assert sub_field.description, f"{name}.{sub_name} has no documented assumption"
    inertia = np.diag([0.047, 0.047, 0.047])
    p = disturbance_params_from_config(d, inertia)
    assert p.panels.shape == (6, 7)
    assert p.enable_gravity_gradient == p.enable_aero == p.enable_srp == p.enable_magnetic == 1.0
    np.testing.assert_allclose(p.dipole_b_a_m2, 1e-3)
    off = disturbance_params_from_config(DisturbancesConfig(aero={"enabled": False}), inertia)
    assert off.enable_aero == 0.0 and off.enable_srp == 1.0


def test_explicit_panels_and_reflectivity_sum():
    d = DisturbancesConfig(geometry={"panels": [{"normal_b": [0, 0, 2], "area_m2": 0.1, "cp_b_m": [0, 0, 0.1]}]})
    p = disturbance_params_from_config(d, np.eye(3))
    np.testing.assert_allclose(p.panels, [[0, 0, 1, 0.1, 0, 0, 0.1]])
    with pytest.raises(ValidationError, match="exceeds 1"):
        DisturbancesConfig(srp={"reflect_specular": 0.7, "reflect_diffuse": 0.5})
