"""Back-to-back equivalence (adcs-verify compare): identical runs are equivalent at zero
tolerance; a time-shifted copy passes only with a time-shift tolerance; telemetry replays
from a CSV; violations are reported first and worst, with a plot."""

import json
from pathlib import Path

import numpy as np
import pytest

from adcs.core.signals import Signals
from verify.cli import main
from verify.gates.equivalence import EQUIVALENT, VIOLATED, compare_signal, deviation
from verify.gates.tolerances import Tolerance

ROOT = Path(__file__).resolve().parents[1]
PNG = b"\x89PNG\r\n\x1a\n"
ERROR = "pointing_error_thruster"


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Two flights of the bundled slew, each with --out: (run directory A, run directory B)."""
    dirs = []
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ADCS_VERIFY_RESULT_CACHE", "off")
        for name in ("a", "b"):
            out = tmp_path_factory.mktemp(name)
            assert main([str(ROOT / "scenarios" / "canx45_slew90.yaml"), "--out", str(out)]) == 0
            dirs.append(out / "canx45_slew90")
    return dirs


def shifted_copy(run_dir: Path, path: Path, dt: float) -> Path:
    s = Signals.load(run_dir / "signals.npz")
    Signals(s.t_s + dt, s.channels, s.events, s.provenance).save(path)
    return path


def test_two_identical_runs_are_equivalent_at_zero_tolerance(two_runs, capsys):
    a, b = two_runs
    assert main(["compare", str(a), str(b / "signals.npz")]) == 0
    out = capsys.readouterr().out
    assert [ERROR, "equivalent", "0", "-", "-"] in [line.split() for line in out.splitlines()] and "VIOLATED" not in out
    assert out.count("equivalent") == len(Signals.load(a / "signals.npz").channels)


def test_a_time_shifted_copy_passes_with_a_time_shift_tolerance_and_fails_without(two_runs, tmp_path, capsys):
    a, _ = two_runs
    late = shifted_copy(a, tmp_path / "late.npz", 2.0)
    tolerances = tmp_path / "tol.yaml"
    tolerances.write_text(f"signals:\n  {ERROR}: {{time_shift_s: 2.0}}\n")
    assert main(["compare", str(a), str(late), "--signals", ERROR, "--tolerances", str(tolerances)]) == 0
    capsys.readouterr()

    out = tmp_path / "out"
    assert main(["compare", str(a), str(late), "--signals", ERROR, "--out", str(out)]) == 1
    table = capsys.readouterr().out
    assert [ERROR, "VIOLATED"] in [line.split()[:2] for line in table.splitlines()]
    document = json.loads((out / "equivalence.json").read_text())
    (result,) = document["signals"]
    assert result["status"] == "violated" and result["plot"] == f"{ERROR}.png"
    # the slew starts at 10 s: the first sample that differs is A's at 10 s (B still holds there)
    assert result["first"]["time_s"] == 10.0 and result["first"]["side"] == "A"
    assert result["worst"]["deviation"] == pytest.approx(result["max_deviation"]) and result["worst"]["allowed"] == 0.0
    assert (out / f"{ERROR}.png").read_bytes().startswith(PNG)

    tight = tmp_path / "tight.yaml"
    tight.write_text(f"signals:\n  {ERROR}: {{time_shift_s: 1.5}}\n")
    assert main(["compare", str(a), str(late), "--signals", ERROR, "--tolerances", str(tight)]) == 1


def test_replayed_telemetry_from_a_csv_is_one_side(two_runs, tmp_path, capsys):
    a, _ = two_runs
    s = Signals.load(a / "signals.npz")
    omega, err = s["omega_b"][0], s[ERROR][0]
    rows = [f"{t!r},{float(e)!r},{','.join(repr(float(w)) for w in o)}" for t, e, o in zip(s.t_s.tolist(), err, omega)]
    csv = tmp_path / "telemetry.csv"
    csv.write_text(f"t_s,{ERROR},omega_b[0],omega_b[1],omega_b[2]\n" + "\n".join(rows) + "\n")
    assert main(["compare", str(a), str(csv)]) == 0
    assert "only in A (not compared): " in capsys.readouterr().out

    k = int(np.searchsorted(s.t_s, 40.0))
    fields = rows[k].split(",")
    fields[3] = repr(float(fields[3]) + 1e-3)  # omega_b[1] at t = 40 s, 1 mrad/s off
    rows[k] = ",".join(fields)
    csv.write_text(f"t_s,{ERROR},omega_b[0],omega_b[1],omega_b[2]\n" + "\n".join(rows) + "\n")
    tolerances = tmp_path / "tol.yaml"
    tolerances.write_text("signals:\n  omega_b: {abs: 1.0e-4}\n")
    out = tmp_path / "out"
    assert main(["compare", str(a), str(csv), "--tolerances", str(tolerances), "--out", str(out)]) == 1
    (omega_b,) = [r for r in json.loads((out / "equivalence.json").read_text())["signals"] if r["name"] == "omega_b"]
    assert omega_b["first"]["time_s"] == 40.0 and omega_b["first"]["component"] == "omega_b[1]"
    assert omega_b["worst"]["deviation"] == pytest.approx(1e-3, rel=1e-6) and omega_b["worst"]["allowed"] == 1e-4


@pytest.mark.parametrize("text, message", [
    ("time,x\n0,1\n", ":1:1: time: the first column must be t_s"),
    ("t_s,x\n0,1\n1,zz\n", ":3:3: x: expected a number, got 'zz'"),
    ("t_s,x\n0,1\n0,2\n", ":3:1: t_s: t_s must be finite and strictly ascending, got '0'"),
    ("t_s,w[0],w[2]\n0,1,2\n1,1,2\n", ":1:5: w[0]: w: expected one column w or the columns w[0] .. w[k-1] once each"),
])
def test_a_malformed_csv_is_bad_input_naming_line_column_and_field(two_runs, tmp_path, capsys, text, message):
    csv = tmp_path / "t.csv"
    csv.write_text(text)
    assert main(["compare", str(two_runs[0]), str(csv)]) == 2
    assert f"adcs-verify: error: {csv}{message}" in capsys.readouterr().err


def test_missing_sides_and_unknown_signals_are_bad_input(two_runs, tmp_path, capsys):
    a, b = two_runs
    assert main(["compare", str(a), str(tmp_path / "none.npz")]) == 2
    assert f"{tmp_path / 'none.npz'}: no such file" in capsys.readouterr().err
    assert main(["compare", str(a), str(b), "--signals", "omega_x"]) == 2
    assert "--signals: signal 'omega_x' is not in" in capsys.readouterr().err
    tolerances = tmp_path / "tol.yaml"
    tolerances.write_text("signals:\n  omega_x: {abs: 1}\n")
    assert main(["compare", str(a), str(b), "--tolerances", str(tolerances)]) == 2
    assert f"{tolerances}: signal 'omega_x' is not in" in capsys.readouterr().err


def test_deviation_is_the_distance_from_the_other_sides_range_in_the_window():
    t = np.arange(0.0, 10.0)
    y = np.where(t >= 5, 1.0, 0.0)[:, None]  # a step at 5 s
    x = np.where(t >= 6, 1.0, 0.0)[:, None]  # the same step 1 s late
    inside, dev = deviation(t, x, t, y, 0.0)
    assert inside.all() and dev[:, 0].tolist() == [0, 0, 0, 0, 0, 1, 0, 0, 0, 0]
    _, dev = deviation(t, x, t, y, 1.0)
    assert not dev.any()
    # a half-sample shift needs the interpolated ends of the window, not only the samples
    _, dev = deviation(t, x, t, y, 0.5)
    assert dev[5, 0] == pytest.approx(0.5)


def test_nan_matches_nan_and_members_pair_up():
    t = np.arange(5.0)
    a = np.array([[np.nan, np.nan, 1.0, 2.0, 3.0]])
    assert compare_signal("x", t, a, t, a.copy(), Tolerance(0, 0)).status == EQUIVALENT
    b = a.copy()
    b[0, 1] = 0.0
    result = compare_signal("x", t, a, t, b, Tolerance(0, 0))
    assert result.status == VIOLATED and result.first.time_s == 1.0 and result.worst.deviation == np.inf
    two = np.stack([a[0], a[0] + 1.0])  # members 0 and 1 against one member: member 1 differs
    result = compare_signal("x", t, two, t, a, Tolerance(0, 0))
    assert result.status == VIOLATED and result.worst.component == "x member 1"
