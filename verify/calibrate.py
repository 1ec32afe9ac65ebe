"""``adcs-verify calibrate KIND [DATA.csv] [--out FRAGMENT.yaml] [--report DIR]``: bench data in,
the flight software's belief (or the model's parameters) out, with its uncertainty.

KIND and the columns its CSV holds (a header line, then one row per reading; units in the
names; adcs.calibration.table):

  magnetometer     counts_x,counts_y,counts_z and ref_x_ut,ref_y_ut,ref_z_ut (a rig's field in the
                   nominal sensor axes: --method vector, the default, or three-point) or field_ut
                   (|B| only: many-point, seeded by --seed FRAGMENT.yaml of a three-point or vector
                   calibration, else the datasheet gains, no misalignment, no bias)
  sun-sensor       rotation_deg,sweep_deg,pixel_x,pixel_y (the boresight-rotation sweep)
  gyro             t_s,rate_x_deg_s,rate_y_deg_s,rate_z_deg_s (static: noise, bias, Allan deviation)
  gyro-scale       axis,table_rate_deg_s,rate_x_deg_s,rate_y_deg_s,rate_z_deg_s (rate table)
  gyro-filter      no data: the ADIS16251's Bartlett-filter settings (N, ts) and the lowest-noise
                   one that passes the control loop's rate
  wheel            t_s,speed_rad_s (a coast-down: damping B, Coulomb torque)
  wheel-linearity  t_s,speed_rad_s (under a constant torque command)
  wheel-health     test,max_speed_rad_s,damping_n_m_s (one row per functional test of a life test)
  bearing-life     no data: life for --preload-n, or the allowed preload for --target-life-h

``--out`` writes the scenario fragment (adcs.scenario.calibration_files; the fit's values under
the schema's keys and units, 1-sigma, covariance); ``--report DIR`` the residual plots and
summary.md (verify.report.calibration). Exit codes: 0 done; 1 the fit did not converge
(nothing is written) or wheel-health flagged a failure warning (its outputs are written);
2 bad input (usage, a data file's problem at file:line:column, an output that cannot be
written); 3 internal error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

from adcs.calibration import bearing, gyro, magnetometer, sun_sensor, wheel
from adcs.calibration.result import Fit, NotConverged
from adcs.calibration.table import Column, read_table
from adcs.core.loader import ConfigError, load_model
from adcs.core.units import DEG, to_si
from adcs.scenario.calibration_files import Fragment
from adcs.sensors.magnetometer import IDEAL as MAG_IDEAL
from adcs.sensors.sun_sensors import FineSunSensorConfig
from verify.output import OutputDirError, check_output_dir, check_output_file, write_bytes
from verify.plan import EXIT_NOT_ALL_PASS, EXIT_PASS, bad_input, guarded
from verify.report.calibration import fragment_text, plain, write_report

__all__ = ["calibrate_main", "KINDS"]

XYZ = "xyz"
COUNTS = [f"counts_{a}" for a in XYZ]
REF = [f"ref_{a}_ut" for a in XYZ]
RATES = [f"rate_{a}_deg_s" for a in XYZ]
REFERENCE_ROTOR_INERTIA = 5.16e-5  # kg m^2, GNB ADCS reference section 5
KINDS = ("magnetometer", "sun-sensor", "gyro", "gyro-scale", "gyro-filter", "wheel", "wheel-linearity", "wheel-health",
         "bearing-life")
NO_DATA = ("gyro-filter", "bearing-life")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="adcs-verify calibrate", description=__doc__.split("\n\n")[0],
                                epilog="docs/calibration.md has a worked example of each kind.")
    p.add_argument("kind", choices=KINDS)
    p.add_argument("data", nargs="?", type=Path, metavar="DATA.csv", help="the bench data (every kind but gyro-filter, bearing-life)")
    p.add_argument("--out", type=Path, metavar="FRAGMENT.yaml", help="write the scenario fragment (bearing-life: its result)")
    p.add_argument("--report", type=Path, metavar="DIR", help="write residual plots and summary.md here")
    p.add_argument("--method", choices=("vector", "three-point", "many-point"), help="magnetometer: the method")
    p.add_argument("--seed", type=Path, metavar="FRAGMENT.yaml", help="magnetometer many-point: seed from this fragment")
    p.add_argument("--pixel-pitch-um", type=float, default=FineSunSensorConfig.model_fields["pixel_pitch_um"].default,
                   help="sun-sensor: the pixel pitch the gap is scaled by (default: the datasheet's)")
    p.add_argument("--pixels-per-axis", type=int, default=FineSunSensorConfig.model_fields["pixels_per_axis"].default)
    p.add_argument("--rotor-inertia-kg-m2", type=float, default=REFERENCE_ROTOR_INERTIA, help="wheel: J (default 5.16e-5)")
    p.add_argument("--stiction-speed-rad-s", type=float, default=10.0, help="wheel: readings below are left out")
    p.add_argument("--noise-density-deg-s-rthz", type=float, default=0.056, help="gyro-filter: nu (datasheet 0.056)")
    p.add_argument("--loop-hz", type=float, default=1.0, help="gyro-filter: the control loop's rate the cut-off must reach")
    p.add_argument("--preload-n", type=float, help="bearing-life: the preload P whose life is wanted")
    p.add_argument("--target-life-h", type=float, help="bearing-life: the life whose allowed preload is wanted")
    p.add_argument("--speed-rpm", type=float, default=2000.0, help="bearing-life: N (reference: 2000 rpm)")
    p.add_argument("--rated-load-n", type=float, default=65.0, help="bearing-life: C (reference: 65 N)")
    p.add_argument("--reliability", type=float, default=0.99, help="bearing-life: 0.90..0.99 (ISO 281 a1)")
    p.add_argument("--exponent", type=float, default=3.0, help="bearing-life: K (3 ball bearings, 10/3 roller)")
    p.add_argument("--a2", type=float, default=1.0, help="bearing-life: material factor")
    p.add_argument("--a3", type=float, default=1.0, help="bearing-life: lubrication factor")
    return p


def calibrate_main(argv: list[str]) -> int:
    args = parser().parse_args(argv)  # usage errors exit 2
    return guarded(lambda: _calibrate(args, " ".join(["adcs-verify", "calibrate", *argv])), args.report)


def _calibrate(args, command: str) -> int:
    problems = _usage(args)
    checks = [lambda: check_output_file(args.out, "--out")] if args.out is not None else []
    checks += [lambda: check_output_dir(args.report)] if args.report is not None else []
    for check in checks:
        try:
            check()
        except OutputDirError as err:
            problems.append(str(err).replace("--out " + str(args.report), "--report " + str(args.report)))
    if problems:
        return bad_input(problems)
    if args.kind == "bearing-life":
        return _bearing_life(args)
    try:
        fit, status = FITS[args.kind](args)
    except ConfigError as err:
        return bad_input([p.one_line() for p in err.problems])
    except NotConverged as err:
        print(f"adcs-verify calibrate: {args.kind}: {err}; nothing written", file=sys.stderr)
        return EXIT_NOT_ALL_PASS
    data = args.data if args.data is not None else Path("-")
    if args.out is not None:
        write_bytes(args.out, fragment_text(fit, data, command).encode())
    if args.report is not None:
        write_report(fit, data, args.report)
    print("\n".join([f"{fit.kind} ({fit.method}):", *(f"  {k} = {_show(v)} +- {_show(fit.sigma.get(k))} (1-sigma)"
                                                      for k, v in fit.values.items()), *(f"  {s}" for s in fit.summary)]))
    return status


def _usage(args) -> list[str]:
    if args.kind in NO_DATA and args.data is not None:
        return [f"calibrate {args.kind} takes no data file (got {args.data})"]
    if args.kind not in NO_DATA and args.data is None:
        return [f"calibrate {args.kind} needs DATA.csv"]
    if args.kind == "bearing-life" and (args.preload_n is None) == (args.target_life_h is None):
        return ["calibrate bearing-life needs exactly one of --preload-n and --target-life-h"]
    if (args.method is not None or args.seed is not None) and args.kind != "magnetometer":
        return ["--method and --seed apply to calibrate magnetometer only"]
    if args.report is not None and args.kind == "bearing-life":
        return ["calibrate bearing-life fits nothing: --report does not apply (--out writes its result)"]
    return []


def _show(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


# ------------------------------------------------------------------------------ the kinds


def _magnetometer(args) -> tuple[Fit, int]:
    columns = [Column(n, "count") for n in COUNTS] + [Column(n, "uT") for n in REF] + [Column("field_ut", "uT")]
    method = args.method or None
    table = read_table(args.data, columns, [COUNTS + REF, COUNTS + ["field_ut"]], min_rows=6, what="magnetometer readings")
    method = method or ("vector" if table.has(*REF) else "many-point")
    needed = COUNTS + (["field_ut"] if method == "many-point" else REF)
    if not table.has(*needed):
        raise ConfigError(args.data, f"the {method} method needs the columns {', '.join(needed)}", line=1, column=1, field="<header>")
    if method == "many-point" and len(table) < 12:
        raise ConfigError(args.data, f"{len(table)} rows of data; the many-point fit needs at least 12",
                          line=int(table.lines[-1]) + 1, column=1, field="<rows>")
    counts = table.stack(*COUNTS)
    if method == "vector":
        return magnetometer.vector_fit(counts, table.stack(*REF)), EXIT_PASS
    if method == "three-point":
        try:
            return magnetometer.three_point(counts, table.stack(*REF), table.lines), EXIT_PASS
        except ValueError as exc:
            raise ConfigError(args.data, str(exc), line=1, column=1, field="<rows>") from None
    seed, name, sigma = _magnetometer_seed(args.seed)
    return magnetometer.many_point(counts, table["field_ut"], seed, seed_name=name, seed_sigma_deg=sigma), EXIT_PASS


def _magnetometer_seed(path: Path | None):
    """(estimate, its name, the misalignment's 1-sigma or None) of a fragment, else of the datasheet."""
    values, sigma, name = dict(MAG_IDEAL), None, "the datasheet (identity misalignment, no bias)"
    values = {f"believed_{k}": v for k, v in values.items()}
    if path is not None:
        fragment = load_model(path, Fragment)
        missing = [k for k in values if k not in fragment.values]
        if fragment.kind != "magnetometer" or missing:
            raise ConfigError(path, f"a seed must be a magnetometer fragment holding {', '.join(values)}", line=1, column=1,
                              field="values")
        values = {k: fragment.values[k] for k in values}
        sigma, name = fragment.uncertainty_1sigma.get("believed_misalignment_deg"), f"{path} ({fragment.method})"
        if sigma is None:
            raise ConfigError(path, "a seed fragment must give the 1-sigma of believed_misalignment_deg (the many-point "
                                    "fit carries it over)", line=1, column=1, field="uncertainty_1sigma")
    est = magnetometer.MagnetometerEstimate(np.asarray(values["believed_gain_counts_per_ut"], float) / to_si(1.0, "uT"),
                                            np.asarray(values["believed_misalignment_deg"], float) * DEG,
                                            np.asarray(values["believed_bias_ut"], float) * to_si(1.0, "uT"))
    return est, name, sigma


def _sun_sensor(args) -> tuple[Fit, int]:
    cols = [Column("rotation_deg", "deg"), Column("sweep_deg", "deg"), Column("pixel_x", "px"), Column("pixel_y", "px")]
    table = read_table(args.data, cols, [[c.name for c in cols]], min_rows=20, what="sun-sensor sweep readings")
    pixel = table.stack("pixel_x", "pixel_y")
    bad = np.nonzero((pixel < 0) | (pixel >= args.pixels_per_axis) | (pixel != np.round(pixel)))
    if bad[0].size:
        row, col = bad[0][0], bad[1][0]
        raise ConfigError(args.data, f"expected a whole pixel index 0..{args.pixels_per_axis - 1}, got {pixel[row, col]:g}",
                          line=int(table.lines[row]), column=1, field=("pixel_x", "pixel_y")[col])
    return sun_sensor.calibrate_fss(table["rotation_deg"], table["sweep_deg"], pixel, pixels_per_axis=args.pixels_per_axis,
                                    pixel_pitch_um=args.pixel_pitch_um), EXIT_PASS


def _gyro(args) -> tuple[Fit, int]:
    cols = [Column("t_s", "s")] + [Column(n, "deg/s") for n in RATES]
    table = read_table(args.data, cols, [[c.name for c in cols]], min_rows=64, what="static gyro readings")
    return gyro.static_statistics(table["t_s"], table.stack(*RATES)), EXIT_PASS


def _gyro_scale(args) -> tuple[Fit, int]:
    cols = [Column("axis", "1"), Column("table_rate_deg_s", "deg/s")] + [Column(n, "deg/s") for n in RATES]
    table = read_table(args.data, cols, [[c.name for c in cols]], min_rows=9, what="rate-table gyro readings")
    axis = table["axis"]
    bad = np.nonzero(~np.isin(axis, (0.0, 1.0, 2.0)))[0]
    if bad.size:
        raise ConfigError(args.data, f"expected the axis 0, 1 or 2 (x, y, z), got {axis[bad[0]]:g}", line=int(table.lines[bad[0]]),
                          column=1, field="axis")
    return gyro.scale_factor_fit(table["table_rate_deg_s"], axis.astype(int), table.stack(*RATES)), EXIT_PASS


def _gyro_filter(args) -> tuple[Fit, int]:
    rows = gyro.filter_table(noise_density_deg_s_rthz=args.noise_density_deg_s_rthz, loop_hz=args.loop_hz)
    passing = [r for r in rows if r["passes_loop"]]
    if not passing:
        raise NotConverged(f"no Bartlett setting has its cut-off at or above {args.loop_hz:g} Hz")
    best = min(passing, key=lambda r: r["resolution_lsb"])
    lines = [f"N={r['bartlett_n']:>3} ts={r['sample_time_ms']:.4f} ms: fc {r['cutoff_hz']:.3f} Hz, delay {r['delay_s']:.4f} s, "
             f"|H({args.loop_hz:g} Hz)| {r['gain_at_loop']:.4f}, rho {r['resolution_lsb']:.2f} LSB = {r['resolution_deg_s']:.4f} "
             f"deg/s{'' if r['passes_loop'] else ' (fc below the loop rate)'}" for r in rows]
    values = {"bartlett_n": best["bartlett_n"], "sample_time_ms": best["sample_time_ms"]}
    lines.insert(0, f"lowest effective resolution with fc >= {args.loop_hz:g} Hz: N = {best['bartlett_n']}, ts = "
                    f"{best['sample_time_ms']:.4f} ms (fc {best['cutoff_hz']:.3f} Hz, rho {best['resolution_lsb']:.2f} LSB)")
    f = np.linspace(0.01, 20.0, 400)
    curves = {"f (Hz)": f} | {f"N={n} at 256 Hz": gyro.bartlett_response(f, n, 1.0 / 256.0) for n in (8, 16, 32, 64, 128)}
    return Fit("gyro-filter", "Bartlett settings", gyro.SECTION, values, {"bartlett_n": 0.0, "sample_time_ms": 0.0},
               ["bartlett_n", "sample_time_ms"], np.zeros((2, 2)), ["a design choice, not a measurement"],
               {"Bartlett response |H(f)|": curves}, lines), EXIT_PASS


def _wheel(args) -> tuple[Fit, int]:
    cols = [Column("t_s", "s"), Column("speed_rad_s", "rad/s")]
    table = read_table(args.data, cols, [["t_s", "speed_rad_s"]], min_rows=5, what="wheel speed telemetry")
    if args.kind == "wheel-linearity":
        return wheel.torque_linearity(table["t_s"], table["speed_rad_s"], rotor_inertia_kg_m2=args.rotor_inertia_kg_m2), EXIT_PASS
    return wheel.coast_down(table["t_s"], table["speed_rad_s"], rotor_inertia_kg_m2=args.rotor_inertia_kg_m2,
                            stiction_speed_rad_s=args.stiction_speed_rad_s), EXIT_PASS


def _wheel_health(args) -> tuple[Fit, int]:
    cols = [Column("test", "1"), Column("max_speed_rad_s", "rad/s"), Column("damping_n_m_s", "N m s/rad")]
    table = read_table(args.data, cols, [[c.name for c in cols]], min_rows=2, what="life-test results")
    fit, flagged = wheel.health_trend(table["test"], table["max_speed_rad_s"], table["damping_n_m_s"])
    return fit, EXIT_NOT_ALL_PASS if flagged else EXIT_PASS


def _bearing_life(args) -> int:
    options = dict(speed_rpm=args.speed_rpm, rated_load_n=args.rated_load_n, reliability=args.reliability, a2=args.a2,
                   a3=args.a3, exponent=args.exponent)
    try:
        if args.preload_n is not None:
            result = {"preload_n": args.preload_n, "life_hours": bearing.life_hours(args.preload_n, **options)}
        else:
            result = {"target_life_h": args.target_life_h,
                      "allowed_preload_n": bearing.allowed_preload_n(args.target_life_h, **options)}
    except ValueError as exc:
        return bad_input([f"calibrate bearing-life: {exc}"])
    doc = {"kind": "bearing-life", "inputs": options, "result": plain(result)}
    text = "\n".join(f"{k}: {v:.6g}" if isinstance(v, float) else f"{k}: {v}" for k, v in {**options, **result}.items())
    print(text)
    if args.out is not None:
        write_bytes(args.out, yaml.safe_dump(doc, sort_keys=False).encode())
    return EXIT_PASS


FITS = {"magnetometer": _magnetometer, "sun-sensor": _sun_sensor, "gyro": _gyro, "gyro-scale": _gyro_scale,
        "gyro-filter": _gyro_filter, "wheel": _wheel, "wheel-linearity": _wheel, "wheel-health": _wheel_health}
