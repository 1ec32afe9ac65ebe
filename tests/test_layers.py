"""The shape of the code: declared layers (import-linter, pyproject.toml's [tool.importlinter]),
no private name imported across modules, no function over 80 lines (numba kernels included)."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("adcs", "verify")
MAX_FUNCTION_LINES = 80


def sources():
    return sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*.py"))


def test_the_import_contracts_are_kept():
    lint = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(lint), "--config", str(ROOT / "pyproject.toml")], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "4 kept, 0 broken" in done.stdout


def private_imports(path: Path) -> list[str]:
    """`from X import _name` of this project's modules (relative imports included)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").split(".")[0] in PACKAGES):
            found += [f"{path.name}:{node.lineno}: {a.name}" for a in node.names
                      if a.name.startswith("_") and not a.name.startswith("__")]
    return found


def test_no_private_name_is_imported_across_modules():
    tests = sorted((ROOT / "tests").rglob("*.py")) + sorted((ROOT / "benchmarks").rglob("*.py"))
    assert [hit for path in sources() + tests for hit in private_imports(path)] == []


def test_the_private_import_check_sees_relative_and_absolute_imports(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("from .frames import _centuries, julian_dates\nfrom adcs.core.loader import _dotted\n"
                     "from numpy import _core\nfrom . import __version__\n")
    assert private_imports(probe) == ["probe.py:1: _centuries", "probe.py:2: _dotted"]


def test_no_function_is_longer_than_80_lines():
    """Every source, and the frame-loop kernel as written from the template and the stage table."""
    from adcs.fly.simulation import FRAME_LOOP

    long = []
    for path in [*sources(), Path(FRAME_LOOP.module.__file__)]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"{path}:{node.lineno}: {node.name} ({lines} lines)")
    assert long == []


def test_validating_a_scenario_does_not_import_the_kernel_or_the_verifier():
    probe = ("import sys, adcs.scenario.schema; "
             "print(sorted(m for m in sys.modules if m.startswith(('adcs.fly', 'verify'))))")
    done = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"
