"""Property: no mutation of the bundled scenario and requirement files crashes the tool.

Hypothesis mutates the parsed files (delete a key, change a value's type, put in non-finite,
negative, zero, huge and tiny numbers) or their text (break the YAML), and for every
mutation the CLI must end with exit 0, 1 or 2, never 3; print no traceback; give every
exit-2 line as ``adcs-verify: error: file:line:column: field: message``; and leave ``--out``
untouched on exit 2. Many mutations go through the CLI in this process (validation, and the
flight where validation passes); a sample goes through the real console entry point in a
fresh process. Derandomised, so CI sees the same examples every night.
"""

import contextlib
import copy
import io
import math
import os
import re
import subprocess
import sys
import zlib
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from tests.conftest import without_figures
from verify.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]
ERROR_LINE = re.compile(r"^adcs-verify: error: .+:\d+:\d+: \S+: .+")
FILES = {
    "slew": ROOT / "scenarios" / "canx45_slew90.yaml",
    "orbit": ROOT / "scenarios" / "canx45_disturbed_orbit.yaml",
    "requirements": ROOT / "requirements" / "canx45.yaml",
}
ORIGINAL = {name: yaml.safe_load(path.read_text()) for name, path in FILES.items()}
NUMBERS = [math.inf, -math.inf, math.nan, -1.0, 0.0, 0, 1e300, -1e300, 1e-300, 1e12, 2**64, -(2**63), 0.5, 3]
OTHER_VALUES = ["text", "", True, None, [], {}, [1, 2], {"a": 1}, "2024-02-30"]
TEXT_BREAKS = [":", "[", "{", "}", "\t", "- ", "&a ", "*nope ", "!!python/object/apply:os.system ['true'] ", '"', "\x00", "  ", "\n  x: 1\n", "<<: 3\n"]
BUDGET_GIB = "1.5"  # keeps every accepted mutation's flight short (adcs.scenario.budget)


def paths(node, prefix=()):
    """Every path to a value in a parsed YAML tree (mapping keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            out += paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            out += paths(value, (*prefix, index))
    return out


DELETE = object()


def value_at(tree, path):
    for part in path:
        tree = tree[part]
    return tree


def mutate(tree, path, value):
    """Set the value at ``path`` (or delete it, for DELETE) in place."""
    parent = value_at(tree, path[:-1])
    if value is DELETE:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value


def is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@st.composite
def mutated_files(draw):
    """{file name: text} for the three files with one to three mutations applied."""
    trees = copy.deepcopy(ORIGINAL)
    for _ in range(draw(st.integers(1, 3))):
        tree = trees[draw(st.sampled_from(sorted(FILES)))]
        if not isinstance(tree, dict) or not paths(tree):
            continue
        numeric = [p for p in paths(tree) if is_number(value_at(tree, p))]
        how = draw(st.sampled_from(["delete", "retype", "number", "number", "number"]))
        if how == "number" and numeric:
            value = draw(st.sampled_from(NUMBERS) | st.floats(-1e4, 1e4, allow_nan=False))
            mutate(tree, draw(st.sampled_from(numeric)), value)
        else:
            value = DELETE if how == "delete" else draw(st.sampled_from(OTHER_VALUES))
            mutate(tree, draw(st.sampled_from(paths(tree))), value)
    texts = {name: yaml.safe_dump(tree, sort_keys=False, allow_unicode=True) for name, tree in trees.items()}
    if draw(st.integers(0, 3)) == 0:  # break the text of one file: insert something, or cut it short
        name = draw(st.sampled_from(sorted(FILES)))
        text = texts[name]
        at = draw(st.integers(0, len(text)))
        if draw(st.booleans()):
            texts[name] = text[:at] + draw(st.sampled_from(TEXT_BREAKS)) + text[at:]
        else:
            texts[name] = text[:at]
    return texts


def lay_out(texts, where: Path) -> Path:
    """Write the files as scenarios/<name>.yaml beside requirements/canx45.yaml; the scenario path."""
    (where / "scenarios").mkdir(parents=True, exist_ok=True)
    (where / "requirements").mkdir(exist_ok=True)
    (where / "requirements" / "canx45.yaml").write_text(texts["requirements"])
    for name in ("slew", "orbit"):
        (where / "scenarios" / f"{name}.yaml").write_text(texts[name])
    return where / "scenarios"


LAST_ARGV: list[str] = []  # the in-process CLI's last arguments: which files that run read
PLOTTED_ONE_IN = 4  # drawing a run's figures is nine tenths of an in-process example's time


def main(argv):
    """verify.cli.main, remembering its arguments (the test functions' source stays as it was, so
    hypothesis' derandomised examples stay the same). One accepted mutation in PLOTTED_ONE_IN,
    chosen by a checksum of the files it flies (the same example draws on a replay), draws and
    writes its figures; the others write every other artefact. The console-entry-point test
    draws them all."""
    LAST_ARGV[:] = argv
    scenario = next(Path(a) for a in argv if a.endswith(".yaml"))
    plotted = zlib.crc32(scenario.read_bytes() + (scenario.parent.parent / "requirements" / "canx45.yaml").read_bytes())
    with without_figures() if plotted % PLOTTED_ONE_IN else contextlib.nullcontext():
        return cli_main(argv)


def files_read(out: Path) -> list[Path]:
    """The files of ``out``'s layout (lay_out) the run read: the scenario the in-process CLI was
    given, or both (the console entry point flies both), and the requirements."""
    where = out.parent
    given = [Path(a) for a in LAST_ARGV if a.endswith(".yaml") and Path(a).parent == where / "scenarios"]
    scenarios = given or [where / "scenarios" / f"{name}.yaml" for name in ("slew", "orbit")]
    return [*scenarios, where / "requirements" / "canx45.yaml"]


def has_non_finite(text: str) -> bool:
    """Whether a YAML text parses to a tree holding a NaN or an infinity (False if it does not parse)."""
    def walk(node):
        if isinstance(node, dict):
            return any(walk(v) for v in node.values())
        if isinstance(node, list):
            return any(walk(v) for v in node)
        return isinstance(node, float) and not math.isfinite(node)

    try:
        return walk(yaml.safe_load(text))
    except yaml.YAMLError:
        return False


def check_contract(code, err, out: Path):
    """Exit 0, 1 or 2, never a traceback; exit 2 as file:line lines, --out untouched. Every number
    must be finite (README): a NaN or inf in a file the run reads is exit 2, never a verdict."""
    assert code in (0, 1, 2), err
    if any(has_non_finite(path.read_text()) for path in files_read(out)):
        assert code == 2, f"exit {code} after a non-finite number was injected\n{err}"
    assert "Traceback" not in err, err
    if code == 2:
        lines = [line for line in err.splitlines() if line.strip()]
        assert lines and all(ERROR_LINE.match(line) for line in lines), err
        assert sorted(p.name for p in out.iterdir()) == ["results.json"], err
        assert (out / "results.json").read_text() == "previous results"


def fresh_out(where: Path) -> Path:
    out = where / "out"
    out.mkdir(exist_ok=True)
    for p in out.iterdir():
        if p.is_file():
            p.unlink()
    (out / "results.json").write_text("previous results")
    return out


@settings(max_examples=250, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(texts=mutated_files(), which=st.sampled_from(["slew", "orbit"]))
def test_mutations_in_process_never_crash(texts, which, tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ADCS_VERIFY_MEMORY_GIB", BUDGET_GIB)
    where = tmp_path_factory.mktemp("m")
    scenarios = lay_out(texts, where)
    out = fresh_out(where)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main([str(scenarios / f"{which}.yaml"), "--out", str(out)])
    check_contract(code, err.getvalue(), out)


@settings(max_examples=6, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(texts=mutated_files())
def test_mutations_through_the_console_entry_point(texts, tmp_path_factory):
    where = tmp_path_factory.mktemp("cli")
    scenarios = lay_out(texts, where)
    out = fresh_out(where)
    env = dict(os.environ, ADCS_VERIFY_MEMORY_GIB=BUDGET_GIB)
    done = subprocess.run(
        [sys.executable, "-m", "verify.cli", str(scenarios / "slew.yaml"), str(scenarios / "orbit.yaml"), "--out", str(out)],
        capture_output=True, text=True, env=env, timeout=600,
    )
    check_contract(done.returncode, done.stderr, out)
