"""Scenario schema of the space environment: orbit, shadow model, disturbance torques (pydantic v2).

Every model forbids unknown keys. Units are in the field names (_deg, _km, _m, _m2, _a_m2, _s).
Defaults are sized for the GNB bus (under 7 kg, 20 cm cube) and each is stated, as an assumption,
in its field's description. Validation errors are pydantic ``ValidationError`` (a ValueError
subclass) with the offending location; the YAML loader maps them to file:line.
"""

from __future__ import annotations

from datetime import datetime, timezone
from typing import Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from adcs.core.loader import ConfigModel as _Model  # unknown keys and non-finite numbers refused
from adcs.environment.disturbances import DisturbanceParams, cube_panels, make_params
from adcs.environment.orbit import validate_tle
from adcs.environment.tle_catalog import load_tle

__all__ = [
    "MeanElementsConfig",
    "OrbitConfig",
    "ShadowConfig",
    "PanelConfig",
    "GeometryConfig",
    "GravityGradientConfig",
    "AeroConfig",
    "SrpConfig",
    "MagneticConfig",
    "DisturbancesConfig",
    "EnvironmentConfig",
    "disturbance_params_from_config",
]

Vector3 = tuple[float, float, float]


def _utc(value: datetime) -> datetime:
    """Naive UTC datetime (aware values are converted; naive values are taken as UTC)."""
    if value.tzinfo is not None:
        value = value.astimezone(timezone.utc).replace(tzinfo=None)
    return value


class MeanElementsConfig(_Model):
    """SGP4 (TLE-style, Kozai, TEME) mean elements. Not osculating elements."""

    epoch_utc: datetime = Field(description="Element epoch, UTC (a naive time is taken as UTC).")
    semi_major_axis_km: float | None = Field(
        default=None, gt=6378.135, description="Mean semi-major axis; give this or altitude_km.")
    altitude_km: float | None = Field(
        default=None, gt=0.0, description="Mean altitude above the WGS-72 equatorial radius 6378.135 km; "
                                          "give this or semi_major_axis_km.")
    eccentricity: float = Field(ge=0.0, lt=1.0)
    inclination_deg: float = Field(ge=0.0, le=180.0)
    raan_deg: float
    arg_perigee_deg: float
    mean_anomaly_deg: float
    bstar: float = Field(default=0.0, description="SGP4 drag term B* (1/earth radii). Assumption: 0 (no decay).")

    @field_validator("epoch_utc")
    @classmethod
    def _normalise_epoch(cls, v: datetime) -> datetime:
        return _utc(v)

    @model_validator(mode="after")
    def _one_size(self):
        if (self.semi_major_axis_km is None) == (self.altitude_km is None):
            raise ValueError("orbit.elements: give exactly one of semi_major_axis_km or altitude_km")
        return self


class OrbitConfig(_Model):
    """Exactly one of: ``tle`` (two lines, optionally preceded by a name), ``tle_name`` (a set from
    the packaged catalogue adcs/data/tle/gnb.tle), or mean ``elements``."""

    tle: list[str] | None = Field(default=None, description="[line1, line2] or [name, line1, line2].")
    tle_name: str | None = Field(default=None, description="Name (or unique prefix) of a packaged TLE, "
                                                          "e.g. 'CANX-2 (2017'.")
    elements: MeanElementsConfig | None = None
    start_utc: datetime | None = Field(
        default=None, description="Start of the run, UTC. Default: the element set's epoch.")
    max_days_from_epoch: float = Field(
        default=30.0, gt=0.0,
        description="Refuse a run that reaches further than this from the element epoch. Assumption: "
                    "30 days; SGP4 from a LEO TLE drifts a few km per day (adcs.environment.orbit), so "
                    "beyond a month the along-track position is unknown and drag decay unmodelled. Raise "
                    "it deliberately to fly a stale element set.")

    @field_validator("tle_name")
    @classmethod
    def _packaged(cls, v: str | None) -> str | None:
        if v is not None:
            load_tle(v)  # ValueError naming the packaged sets when there is no (unique) match
        return v

    @field_validator("start_utc")
    @classmethod
    def _normalise_start(cls, v: datetime | None) -> datetime | None:
        return None if v is None else _utc(v)

    @field_validator("tle")
    @classmethod
    def _check_tle(cls, v):
        if v is None:
            return v
        if len(v) not in (2, 3):
            raise ValueError(f"orbit.tle: expected [line1, line2] or [name, line1, line2], got {len(v)} strings")
        l1, l2 = validate_tle(v[-2], v[-1])
        return [*v[:-2], l1, l2]

    @model_validator(mode="after")
    def _exactly_one(self):
        given = [k for k in ("tle", "tle_name", "elements") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("orbit: give exactly one of 'tle', 'tle_name' or 'elements'"
                             + (f" (got {', '.join(given)})" if given else " (got none)"))
        return self


class ShadowConfig(_Model):
    model: Literal["conical", "cylindrical"] = Field(
        default="conical", description="conical: umbra and penumbra (default); cylindrical: umbra only.")


class PanelConfig(_Model):
    normal_b: Vector3 = Field(description="Outward normal, body frame (normalised on use).")
    area_m2: float = Field(gt=0.0)
    cp_b_m: Vector3 = Field(description="Centre of pressure relative to the centre of mass, body frame.")

    @field_validator("normal_b")
    @classmethod
    def _nonzero(cls, v):
        if np.linalg.norm(v) == 0.0:
            raise ValueError("normal_b must not be the zero vector")
        return v


class GeometryConfig(_Model):
    """Surface model shared by the aero and SRP torques."""

    cube_edge_m: float = Field(
        default=0.20, gt=0.0, description="Assumption: the GNB bus as a 0.20 m cube, six flat faces.")
    cp_offset_b_m: Vector3 = Field(
        default=(0.005, 0.003, 0.002),
        description="Assumption: geometric centre of the bus relative to its centre of mass (a few mm "
                    "per axis, a typical integration tolerance; the source gives no figure).")
    panels: list[PanelConfig] | None = Field(
        default=None, description="Explicit panels; when given they replace the cube.")

    def panel_array(self) -> np.ndarray:
        """(P, 7) panels [n_b, area_m2, cp_b_m]."""
        if self.panels is None:
            return cube_panels(self.cube_edge_m, self.cp_offset_b_m)
        rows = []
        for p in self.panels:
            n = np.asarray(p.normal_b, dtype=np.float64)
            rows.append([*(n / np.linalg.norm(n)), p.area_m2, *p.cp_b_m])
        return np.asarray(rows, dtype=np.float64).reshape(-1, 7)


class GravityGradientConfig(_Model):
    enabled: bool = True


class AeroConfig(_Model):
    enabled: bool = True
    drag_coefficient: float = Field(
        default=2.2, gt=0.0, description="Assumption: 2.2, the customary flat-plate free-molecular value.")


class SrpConfig(_Model):
    enabled: bool = True
    reflect_specular: float = Field(
        default=0.1, ge=0.0, le=1.0,
        description="Assumption: faces mostly covered by solar cells (absorptance ~0.8); reflectance 0.2 "
                    "split evenly between specular and diffuse.")
    reflect_diffuse: float = Field(default=0.1, ge=0.0, le=1.0, description="See reflect_specular.")

    @model_validator(mode="after")
    def _sum(self):
        if self.reflect_specular + self.reflect_diffuse > 1.0:
            raise ValueError(f"reflect_specular + reflect_diffuse = "
                             f"{self.reflect_specular + self.reflect_diffuse} exceeds 1")
        return self


class MagneticConfig(_Model):
    enabled: bool = True
    residual_dipole_b_a_m2: Vector3 = Field(
        default=(0.001, 0.001, 0.001),
        description="Assumption: 1e-3 A m^2 per axis, a small, magnetically clean nanosatellite "
                    "(published CubeSat residuals range 1e-3 to 1e-1 A m^2).")


class DisturbancesConfig(_Model):
    geometry: GeometryConfig = GeometryConfig()
    gravity_gradient: GravityGradientConfig = GravityGradientConfig()
    aero: AeroConfig = AeroConfig()
    srp: SrpConfig = SrpConfig()
    magnetic: MagneticConfig = MagneticConfig()


class EnvironmentConfig(_Model):
    orbit: OrbitConfig
    shadow: ShadowConfig = ShadowConfig()
    disturbances: DisturbancesConfig = DisturbancesConfig()


def disturbance_params_from_config(cfg: DisturbancesConfig, inertia_b) -> DisturbanceParams:
    """Numba-ready :class:`DisturbanceParams` from the schema and the body inertia (3, 3) kg m^2."""
    return make_params(
        inertia_b_kg_m2=inertia_b,
        panels=cfg.geometry.panel_array(),
        drag_coefficient=cfg.aero.drag_coefficient,
        reflect_specular=cfg.srp.reflect_specular,
        reflect_diffuse=cfg.srp.reflect_diffuse,
        dipole_b_a_m2=cfg.magnetic.residual_dipole_b_a_m2,
        enable_gravity_gradient=cfg.gravity_gradient.enabled,
        enable_aero=cfg.aero.enabled,
        enable_srp=cfg.srp.enabled,
        enable_magnetic=cfg.magnetic.enabled,
    )
