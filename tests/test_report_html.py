"""The HTML design-review report, the effective parameters it lists, the attitude and wheels plots,
and the report rendered by a real browser (headless Chromium)."""

from __future__ import annotations

import base64
import html
import io
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import matplotlib.image
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import LineCollection

from adcs.core.signals import Event
from adcs.fly.run import load_scenario, run_scenario
from verify.output import safe_name as safe_id
from verify.report.html import html_report
from verify.report.parameters import effective_parameters
from verify.report.run_plots import plot_attitude, plot_wheels

ROOT = Path(__file__).resolve().parents[1]
SLEW = ROOT / "scenarios" / "canx45_slew90.yaml"
ORBIT = ROOT / "scenarios" / "canx45_disturbed_orbit.yaml"
PNG = b"\x89PNG\r\n\x1a\n"
TRAP = "<script>alert('x')</script> & \"quoted\""


def _png(plot, signals, name: str) -> bytes:
    buffer = io.BytesIO()
    plot(signals, buffer, scenario_name=name)
    return buffer.getvalue()


def _evidence_png(signals) -> bytes:
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot(signals.t_s, np.rad2deg(signals["pointing_error_thruster"][0]))
    ax.axvline(60.0, color="tab:red", ls="--")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()


def _requirement(verdict: str, value, margin, *, members: int = 1, note: str = "") -> dict:
    per_member = [
        {"member": k, "verdict": "fail" if (verdict == "fail" and k == 1) else "pass", "value": value + k,
         "margin": margin - k, "margin_normalised": (margin - k) / 50.0, "note": ""}
        for k in range(members)
    ]
    return {
        "id": "AC.16", "text": "Slew the thruster up to 90 deg within at most 50 s.", "verdict": verdict,
        "value": value, "limit": 50.0, "unit": "s", "margin": margin, "comparison": "<=", "margin_normalised": margin / 50.0,
        "signal": "pointing_error_thruster", "note": note, "metric": "settling_time",
        "statement": "upon target_change, pointing_error_thruster settles within 50 s to 2 % of the step",
        "rationale": "Read as the 2 % settling time of the thruster pointing error.", "source": "GNB ADCS reference section 9",
        "requirement_file": "requirements/canx45.yaml",
        "batch": {"members": members, "passed": sum(m["verdict"] == "pass" for m in per_member),
                  "all_pass": verdict == "pass", "worst_member": members - 1 if verdict == "pass" else 1, "worst_margin": margin},
        "members": per_member,
    }


@pytest.fixture(scope="module")
def flown():
    """The slew flown for real: its build, signals and report figures."""
    scenario = load_scenario(SLEW)
    built, signals = run_scenario(scenario, SLEW)
    figures = {
        "attitude.png": _png(plot_attitude, signals, scenario.name),
        "wheels.png": _png(plot_wheels, signals, scenario.name),
        f"{safe_id('AC.16')}.png": _evidence_png(signals),
    }
    return scenario, built, signals, figures


@pytest.fixture(scope="module")
def document(flown):
    """A results document following the schema: the real slew and a hand-made batch of three."""
    scenario, built, signals, _ = flown
    run = {
        "name": "canx45_slew90", "scenario": "scenarios/canx45_slew90.yaml",
        "scenario_sha256": signals.provenance["scenario_sha256"], "seed": signals.provenance["seed"],
        "spacecraft": scenario.spacecraft.name, "members": 1, "description": scenario.description,
        "requirements": [_requirement("pass", 31.0, 19.0)], "findings": {},
        "controller_design": built.design.summary(), "parameters": effective_parameters(scenario, SLEW),
    }
    batch = {
        **run, "name": "batch<3>", "members": 3, "description": TRAP, "controller_design": None,
        "requirements": [_requirement("fail", 48.0, 2.0, members=3, note=TRAP)],
    }
    return {"tool": {"name": "adcs-verify", "version": "0.1.0"},
            "platform": {"python": "3.11.7", "system": "Linux-test", "machine": "x86_64"}, "runs": [run, batch]}


@pytest.fixture(scope="module")
def report(document, flown) -> str:
    return html_report(document, {"canx45_slew90": flown[3]}).decode("utf-8")


class _Tags(HTMLParser):
    """Every start tag with its attributes."""

    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, dict]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def _tags(text: str) -> list[tuple[str, dict]]:
    parser = _Tags()
    parser.feed(text)
    return parser.tags


# --- effective parameters --------------------------------------------------------------------


def test_parameters_of_the_slew_give_line_comment_and_assumption():
    rows = {p["path"]: p for p in effective_parameters(load_scenario(SLEW), SLEW)}
    mass = rows["spacecraft.mass_kg"]
    assert (mass["value"], mass["line"], mass["assumption"]) == (6.5, 12, True)
    assert mass["comment"].startswith("ASSUMPTION: the source says")
    inertia = rows["spacecraft.inertia_kg_m2"]  # a matrix is one leaf; its comment is the block above
    assert inertia["line"] == 16 and inertia["assumption"] and len(inertia["value"]) == 3
    assert rows["spacecraft.wheels[0].axis_b"] == {"path": "spacecraft.wheels[0].axis_b", "value": [1.0, 0.0, 0.0],
                                                   "assumption": False, "comment": "", "line": 22, "source": None,
                                                   "preset": None}
    inertia = rows["spacecraft.wheels[0].rotor_inertia_kg_m2"]  # the Sinclair preset's value, not written in the file
    assert (inertia["value"], inertia["line"]) == (5.16e-5, None)
    assert inertia["comment"] == "from preset sinclair_rw: rotor inertia Is (reference section 5)"
    stiction = rows["spacecraft.wheels[2].stiction_speed_rad_s"]
    assert stiction["value"] == 10.0 and stiction["comment"].startswith("from preset sinclair_rw: below 10 rad/s")
    assert rows["spacecraft.wheels[1].stiction_period_s"]["assumption"]  # the preset's ASSUMPTION is reported as one
    assert rows["spacecraft.wheels[0].preset"]["value"] == "sinclair_rw" and rows["spacecraft.wheels[0].preset"]["line"] == 23
    default = rows["spacecraft.wheels[0].friction_compensation"]  # not written in the file
    assert default["line"] is None and not default["assumption"] and default["comment"] == ""
    merged = rows["spacecraft.wheels[2].max_torque_mn_m"]  # '<<: *wheel' inherits the anchor's line and comment
    assert merged["line"] == 26 and merged["assumption"]
    assert rows["spacecraft.wheels[2].axis_b"]["line"] == 33
    assert not rows["name"]["assumption"]  # the file's header block mentions ASSUMPTION but belongs to no key
    controller = rows["flight_software.controller.settling_time_s"]
    assert controller["comment"].startswith("DESIGN CHOICE") and not controller["assumption"]
    assert rows["requirements[0].ids"]["value"] == ["AC.16"]


def test_parameters_cover_every_leaf_once():
    scenario = load_scenario(ORBIT)
    rows = effective_parameters(scenario, ORBIT)
    paths = [p["path"] for p in rows]
    assert len(paths) == len(set(paths))
    rows = {p["path"]: p for p in rows}
    assert rows["spacecraft.sensors.gyro.on_off_hold_s"]["line"] is None  # 'gyro: {preset: adis16251}': every gyro figure the preset's
    assert rows["spacecraft.sensors.star_tracker"]["value"] is None and rows["flight_software.modes"]["value"] == []
    assert rows["spacecraft.magnetorquers.max_dipole_a_m2"]["assumption"]
    assert rows["flight_software.magnetorquer_law.gain_per_s"]["assumption"]
    tle_line = next(n for n, line in enumerate(ORBIT.read_text().splitlines(), 1) if line.strip().startswith("tle_name:"))
    assert rows["environment.orbit.tle_name"]["line"] == tle_line
    # a model default (neither written nor a preset's) is never an assumption; a value the file does not
    # write is one where its preset says so, or where the flight software flies a true error it is not told of
    defaults = [p for p in rows.values() if p["line"] is None and p["assumption"]]
    assert defaults and all(p["preset"] for p in defaults)
    told_nothing = [p for p in defaults if "flies uncalibrated" in p["comment"]]
    assert [p["path"] for p in told_nothing] == ["spacecraft.sensors.gyro.scale_factor_error"]
    assert "from preset adis16251: ASSUMPTION: 1 %" in told_nothing[0]["comment"]


def test_a_hash_inside_quotes_is_not_a_comment(tmp_path):
    text = SLEW.read_text().replace("  name: CanX-4&5\n", '  name: "CanX #4 & 5"   # ASSUMPTION: a quoted hash\n')
    path = tmp_path / "quoted.yaml"
    path.write_text(text)
    rows = {p["path"]: p for p in effective_parameters(load_scenario(path), path)}
    assert rows["spacecraft.name"]["value"] == "CanX #4 & 5"
    assert rows["spacecraft.name"]["comment"] == "ASSUMPTION: a quoted hash" and rows["spacecraft.name"]["assumption"]


# --- run plots ---------------------------------------------------------------------------------


def _drawn(plot, signals, monkeypatch, **kwargs):
    """The matplotlib figure ``plot`` draws (captured as it is closed) and its PNG bytes."""
    figures = []
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: (figures.append(fig), real_close(fig)))
    buffer = io.BytesIO()
    plot(signals, buffer, scenario_name="s", **kwargs)
    monkeypatch.setattr(plt, "close", real_close)
    return figures[-1], buffer.getvalue()


def _curves(ax) -> list[np.ndarray]:
    return [np.asarray(line.get_ydata(), float) for line in ax.get_lines() if len(line.get_xdata()) > 2]


def _vertical_lines_at(ax) -> list[float]:
    """The x of every full-height vertical line on ``ax`` (verify.report.plots.vertical_lines
    draws them as one collection in the x-axis transform: x in data, y from 0 to 1 of the axes)."""
    return [float(segment[0, 0]) for c in ax.collections if isinstance(c, LineCollection)
            and c.get_transform() == ax.get_xaxis_transform() for segment in c.get_segments()
            if segment[0, 0] == segment[1, 0] and (segment[0, 1], segment[1, 1]) == (0.0, 1.0)]


def test_attitude_plot_draws_the_recorded_errors_rates_and_target_changes(flown, monkeypatch):
    """Panel 1: attitude_error and each pointing error in deg; panel 2 the same (log, floored);
    panel 3: omega_b in deg/s; a dotted line at the target change (10 s) in each panel."""
    _, _, signals, _ = flown
    fig, png = _drawn(plot_attitude, signals, monkeypatch)
    assert png.startswith(PNG)
    errors = [np.rad2deg(signals[name][0]) for name in ("attitude_error", "pointing_error_gps_antenna", "pointing_error_thruster")]
    top, log, rates = fig.axes[:3]
    for drawn, expected in zip(_curves(top), errors, strict=True):
        np.testing.assert_allclose(drawn, expected, rtol=1e-12)
    for drawn, expected in zip(_curves(log), errors, strict=True):
        np.testing.assert_allclose(drawn, np.maximum(expected, 1e-5 * max(e.max() for e in errors)), rtol=1e-12)
    for drawn, expected in zip(_curves(rates), np.rad2deg(signals["omega_b"][0]).T, strict=True):
        np.testing.assert_allclose(drawn, expected, rtol=1e-12)
    assert all(_vertical_lines_at(ax) == [10.0] for ax in (top, log, rates))
    assert max(errors[0]) == pytest.approx(90.0, abs=0.5)  # the 90 deg slew is what is drawn


def test_wheel_plot_draws_the_recorded_speeds_and_torques(flown, monkeypatch):
    """Panel 1: wheel_speed (rad/s); panel 2: per wheel the command (dashed) then the delivered
    motor torque, in mN m."""
    _, _, signals, _ = flown
    fig, png = _drawn(plot_wheels, signals, monkeypatch)
    assert png.startswith(PNG)
    speeds, torques = fig.axes[0], fig.axes[1]
    for drawn, expected in zip(_curves(speeds), signals["wheel_speed"][0].T, strict=True):
        np.testing.assert_allclose(drawn, expected, rtol=1e-12)
    expected = [c for i in range(3) for c in (signals["wheel_torque_cmd"][0][:, i], signals["wheel_torque_motor"][0][:, i])]
    lines = [line for line in torques.get_lines() if len(line.get_xdata()) > 2]
    assert [line.get_linestyle() for line in lines] == ["--", "-"] * 3
    for line, values in zip(lines, expected, strict=True):
        np.testing.assert_allclose(np.asarray(line.get_ydata(), float), values * 1e3, rtol=1e-12)


def test_run_plots_write_pngs_to_streams_and_files(flown, tmp_path):
    _, _, signals, figures = flown
    for name in ("attitude.png", "wheels.png"):
        assert figures[name].startswith(PNG)
        image = matplotlib.image.imread(io.BytesIO(figures[name]))
        assert image.shape[0] > 500 and image.shape[1] > 800 and np.var(image[..., :3]) > 1e-3
    orbit = load_scenario(ORBIT)
    _, orbit_signals = run_scenario(orbit, ORBIT)  # eclipses and every sensor's valid channel
    for plot in (plot_attitude, plot_wheels):
        path = tmp_path / f"{plot.__name__}.png"
        assert plot(orbit_signals, path, scenario_name=orbit.name) == path
        assert path.read_bytes().startswith(PNG)


def test_run_plots_accept_events_with_a_member(flown, monkeypatch):
    _, _, signals, _ = flown

    signals = type(signals)(signals.t_s, signals.channels, signals.events + [Event("thruster_firing", 50.0, {}, 0),
                                                                            Event("target_change", 70.0, {}, 1)], signals.provenance)
    assert _png(plot_attitude, signals, "members").startswith(PNG)
    assert _png(plot_wheels, signals, "members").startswith(PNG)
    fig, _ = _drawn(plot_attitude, signals, monkeypatch)  # member 0: its own firing, not member 1's target change
    for ax in fig.axes[:3]:
        assert _vertical_lines_at(ax) == [10.0]
        assert [list(map(float, line.get_xdata())) for line in ax.get_lines() if line.get_marker() == "v"] == [[50.0]]


# --- the report ---------------------------------------------------------------------------------


def test_report_has_every_run_and_requirement_and_the_matrix_first(report, document, flown):
    assert report.startswith("<!DOCTYPE html>")
    matrix = report.index('id="requirement-matrix"')
    for run in document["runs"]:
        for req in run["requirements"]:
            anchor = f'id="run-{safe_id(run["name"])}-{safe_id(req["id"])}"'
            assert anchor in report and report.index(anchor) > matrix
    assert "canx45_slew90" in report and "batch&lt;3&gt;" in report
    assert report.index('id="requirement-matrix"') < report.index("<h3>Requirements</h3>")
    assert "2/3 passed, worst member 1" in report
    assert 'class="pass"' in report and 'class="fail"' in report
    assert "settles within 50 s to 2 % of the step" in report and "GNB ADCS reference section 9" in report
    assert "margin +19 s" in report and "+38 %" in report
    assert "requirements/canx45.yaml" in report and "settling_time" in report
    assert document["runs"][0]["scenario_sha256"] in report
    design = flown[1].design.summary()  # the controller design, escaped, in its own block
    assert design and f"<pre>{html.escape(design)}</pre>" in report


def test_report_escapes_all_text(report):
    assert "<script" not in report
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt; &amp; &quot;quoted&quot;" in report
    assert "CanX-4&amp;5" in report and "CanX-4&5" not in report


def test_report_embeds_every_figure_and_references_nothing_outside(report, flown):
    images = [attrs for tag, attrs in _tags(report) if tag == "img"]
    assert len(images) == len(flown[3])
    for attrs in images:
        prefix = "data:image/png;base64,"
        assert attrs["src"].startswith(prefix) and attrs["alt"]
        assert base64.b64decode(attrs["src"][len(prefix):]).startswith(PNG)
    for tag, attrs in _tags(report):
        for name, value in attrs.items():
            if name in ("src", "href", "srcset", "action", "data"):
                assert value.startswith(("#", "data:")), (tag, name, value)
    assert not re.search(r"https?://", report)
    assert "url(" not in report and "@import" not in report


def test_report_lists_assumptions_and_flags_them_among_all_parameters(report, document):
    parameters = document["runs"][0]["parameters"]
    assumptions = [p for p in parameters if p["assumption"]]
    assert assumptions and len(parameters) > len(assumptions)
    section = report[report.index("<h3>Assumptions</h3>"):report.index("<h3>Effective parameters</h3>")]
    for p in assumptions:
        assert f"<code>{p['path']}</code>" in section
    table = report[report.index("<h3>Effective parameters</h3>"):]
    assert table.count('<tr class="assumption">') >= len(assumptions)
    assert "<code>spacecraft.wheels[0].friction_compensation</code>" in table and ">default<" in table
    # a value the Sinclair preset supplied names it in the line column, with its note
    row = table[table.index("<code>spacecraft.wheels[0].stiction_speed_rad_s</code>"):].split("</tr>")[0]
    assert "preset <code>sinclair_rw</code>" in row and "from preset sinclair_rw: below 10 rad/s" in row


# --- in a browser ---------------------------------------------------------------------------------


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if found := shutil.which(name):
            return found
    return "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None


def test_report_renders_in_headless_chromium(report, tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip("no chromium binary found (install Debian's chromium: apt-get install chromium)")
    page = tmp_path / "report.html"
    page.write_text(report, encoding="utf-8")
    shot = tmp_path / "report.png"
    flags = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--hide-scrollbars",
             f"--user-data-dir={tmp_path / 'profile'}"]
    subprocess.run([*flags, f"--screenshot={shot}", "--window-size=1280,2000", page.as_uri()],
                   check=True, capture_output=True, timeout=180)
    image = matplotlib.image.imread(shot)[..., :3]
    assert image.shape[:2] == (2000, 1280)
    assert np.var(image) > 1e-3
    non_white = np.mean(np.any(image < 0.9, axis=-1))
    assert 0.02 < non_white < 0.95, non_white
    dom = subprocess.run([*flags, "--dump-dom", page.as_uri()], check=True, capture_output=True, text=True, timeout=180).stdout
    assert 'id="requirement-matrix"' in dom and "AC.16" in dom
