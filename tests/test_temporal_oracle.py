"""verify.temporal against an independent oracle: rtamt's discrete-time offline STL monitor.

rtamt (nickovic/rtamt, PyPI ``rtamt``, the ``test`` extra) parses an STL specification and evaluates
its robustness at every sample of a trace. Here random signals go through both rtamt and the
project's vectorised operators, and the robustness must agree at every sample to 1e-12 absolute,
including the last b samples of the run, where a bounded future window [i + a, i + b] runs past
the end: rtamt cuts the window at the last sample, and gives +inf (always) / -inf (eventually)
where no sample is left, exactly as verify.temporal does (see its module docstring).

Not compared with rtamt: NaN samples. rtamt feeds them to Python's min/max, whose result then
depends on the order of the operands; verify.temporal ignores them (fmin/fmax), checked here
against a brute-force min/max over the non-NaN samples instead.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from verify import temporal

rtamt = pytest.importorskip("rtamt")

TOL = 1e-12
C = 0.25  # the predicate threshold written into every specification


@functools.lru_cache(maxsize=None)
def _spec(formula: str, period_ms: int | None = None):
    """A parsed rtamt specification over the float signal ``x`` (parsing costs ~20 ms; cached)."""
    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("x", "float")
    if period_ms is not None:
        spec.set_sampling_period(period_ms, "ms", 0.1)
    spec.spec = formula
    spec.parse()
    return spec


def _rtamt(formula: str, x: np.ndarray, period_ms: int | None = None) -> np.ndarray:
    """rtamt's robustness of ``formula`` at every sample of x, recorded at 1 s (or period_ms)."""
    spec = _spec(formula, period_ms)
    step = 1.0 if period_ms is None else period_ms / 1000.0
    dataset = {"time": [k * step for k in range(x.size)], "x": [float(v) for v in x]}
    if x.size >= 2:
        out = spec.evaluate(dataset)
        return np.array([value for _, value in out], dtype=float)
    # rtamt 0.4.10's AbstractDiscreteTimeOfflineInterpreter.evaluate checks the sampling period
    # with a variable that is only bound inside its loop over consecutive timestamps, so a
    # one-sample trace raises UnboundLocalError there. Do what evaluate does, minus that check.
    interpreter = spec.offline_interpreter
    if not spec.set_ast_flag:
        interpreter.set_ast(spec.ast)
        spec.set_ast_flag = True
    interpreter.set_variable_to_ast_from_dataset(dataset)
    interpreter.ast.offline_results["time"] = dataset["time"]
    return np.array(interpreter.visitAst(interpreter.ast, x.size)[-1], dtype=float)


def _assert_same(ours: np.ndarray, oracle: np.ndarray) -> None:
    assert ours.shape == oracle.shape
    # the vacuous windows (+inf / -inf) must match exactly, the rest to 1e-12
    assert np.array_equal(np.isposinf(ours), np.isposinf(oracle))
    assert np.array_equal(np.isneginf(ours), np.isneginf(oracle))
    finite = np.isfinite(oracle)
    np.testing.assert_allclose(ours[finite], oracle[finite], rtol=0, atol=TOL)


def _signal(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(C, 1.0, n)


def _windows(n: int):
    """(a, b): a in {0, 1, 3}; b from a up to past the trace's end."""
    for a in (0, 1, 3):
        for b in sorted({a, a + 1, a + 4, max(a, n - 2), max(a, n - 1), max(a, n), n + a + 5}):
            yield a, b


LENGTHS = (1, 2, 3, 4, 7, 16, 61, 200)
SEEDS = (0, 1, 2)
OPS = {"always": temporal.always, "eventually": temporal.eventually}


@pytest.mark.parametrize("n", LENGTHS)
@pytest.mark.parametrize("cmp", ["<=", ">="])
def test_predicate(n, cmp):
    for seed in SEEDS:
        x = _signal(seed, n)
        _assert_same(temporal.predicate(x, cmp, C), _rtamt(f"x {cmp} {C}", x))


@pytest.mark.parametrize("n", LENGTHS)
@pytest.mark.parametrize("op", sorted(OPS))
@pytest.mark.parametrize("cmp", ["<=", ">="])
def test_bounded_window(n, op, cmp):
    """always/eventually[a, b] at every sample, the run's last b samples included."""
    for a, b in _windows(n):
        formula = f"{op}[{a},{b}](x {cmp} {C})"
        for seed in SEEDS:
            x = _signal(seed, n)
            ours = OPS[op](temporal.predicate(x, cmp, C), a, b)
            _assert_same(ours, _rtamt(formula, x))


@pytest.mark.parametrize("n", LENGTHS)
@pytest.mark.parametrize("op", sorted(OPS))
def test_unbounded_is_a_window_to_the_end(n, op):
    """rtamt's untimed always/eventually (the whole suffix) is our window [0, b] with b >= T - 1."""
    for seed in SEEDS:
        x = _signal(seed, n)
        oracle = _rtamt(f"{op}(x <= {C})", x)
        for b in (n - 1, n, 10 * n):
            _assert_same(OPS[op](temporal.predicate(x, "<=", C), 0, max(b, 0)), oracle)


@pytest.mark.parametrize("n", LENGTHS)
@pytest.mark.parametrize("b,c", [(0, 0), (2, 1), (5, 3), (3, 9), (40, 2), (250, 250)])
def test_nested_always_eventually(n, b, c):
    """G_[0,b] F_[0,c] (x >= C): "keeps coming back within c samples", for b samples."""
    for seed in SEEDS:
        x = _signal(seed, n)
        ours = temporal.always(temporal.eventually(temporal.predicate(x, ">=", C), 0, c), 0, b)
        _assert_same(ours, _rtamt(f"always[0,{b}](eventually[0,{c}](x >= {C}))", x))
        ours = temporal.eventually(temporal.always(temporal.predicate(x, "<=", C), 1, c + 1), 3, b + 3)
        _assert_same(ours, _rtamt(f"eventually[3,{b + 3}](always[1,{c + 1}](x <= {C}))", x))


@pytest.mark.parametrize("n", LENGTHS)
def test_boolean_connectives(n):
    """not / and / or over windows are -rho / min / max of the operands' robustness."""
    lo, hi = C - 0.5, C + 0.5
    for seed in SEEDS:
        x = _signal(seed, n)
        g = temporal.always(temporal.predicate(x, "<=", hi), 1, 4)
        f = temporal.eventually(temporal.predicate(x, ">=", lo), 0, 2)
        _assert_same(np.minimum(g, f), _rtamt(f"always[1,4](x <= {hi}) and eventually[0,2](x >= {lo})", x))
        _assert_same(np.maximum(g, f), _rtamt(f"always[1,4](x <= {hi}) or eventually[0,2](x >= {lo})", x))
        _assert_same(-g, _rtamt(f"not(always[1,4](x <= {hi}))", x))


@pytest.mark.parametrize("n", (1, 5, 33))
def test_window_in_time_units(n):
    """A window in seconds at a 100 ms recording period is the same window in samples."""
    for seed in SEEDS:
        x = _signal(seed, n)
        ours = temporal.always(temporal.predicate(x, "<=", C), 2, 5)
        _assert_same(ours, _rtamt(f"always[200ms,500ms](x <= {C})", x, period_ms=100))


@pytest.mark.parametrize("n", LENGTHS)
def test_over_a_contiguous_mask_is_rtamt_window_at_zero(n):
    """always_over / eventually_over on the mask of samples [s, e] is rtamt's G_[s,e] / F_[s,e]
    at sample 0, the empty mask (s past the end) included (+inf / -inf)."""
    for seed in SEEDS:
        x = _signal(seed, n)
        rho = temporal.predicate(x, "<=", C)
        for s, e in {(0, 0), (0, n - 1), (n // 3, n // 2), (n - 1, n - 1), (max(n - 2, 0), n + 4), (n, n + 2)}:
            mask = np.zeros(n, dtype=bool)
            mask[s:e + 1] = True
            _assert_same(np.array([temporal.always_over(rho, mask)]),
                         _rtamt(f"always[{s},{e}](x <= {C})", x)[:1])
            _assert_same(np.array([temporal.eventually_over(rho, mask)]),
                         _rtamt(f"eventually[{s},{e}](x <= {C})", x)[:1])


def test_over_an_arbitrary_mask_is_the_min_max_of_the_masked_samples():
    """A non-contiguous mask has no single rtamt window; checked against plain min / max."""
    rng = np.random.default_rng(7)
    for n in (1, 2, 9, 100):
        for _ in range(20):
            rho = rng.normal(size=n)
            mask = rng.random(n) < 0.4
            expected_min = rho[mask].min() if mask.any() else math.inf
            expected_max = rho[mask].max() if mask.any() else -math.inf
            assert temporal.always_over(rho, mask) == expected_min
            assert temporal.eventually_over(rho, mask) == expected_max


def test_nan_samples_are_ignored():
    """Not an rtamt comparison (see the module docstring): a NaN sample neither holds nor fails."""
    rng = np.random.default_rng(11)
    for n in (1, 3, 20, 150):
        rho = rng.normal(size=n)
        rho[rng.random(n) < 0.3] = np.nan
        mask = rng.random(n) < 0.5
        for a, b in _windows(n):
            lo = [_nan_reduce(np.min, rho[i + a:i + b + 1], math.inf) for i in range(n)]
            hi = [_nan_reduce(np.max, rho[i + a:i + b + 1], -math.inf) for i in range(n)]
            np.testing.assert_array_equal(temporal.always(rho, a, b), lo)
            np.testing.assert_array_equal(temporal.eventually(rho, a, b), hi)
        assert temporal.always_over(rho, mask) == _nan_reduce(np.min, rho[mask], math.inf)
        assert temporal.eventually_over(rho, mask) == _nan_reduce(np.max, rho[mask], -math.inf)


def _nan_reduce(reduce, values, empty):
    values = values[~np.isnan(values)]
    return float(reduce(values)) if values.size else empty


@settings(max_examples=60, deadline=None)
@given(
    data=st.lists(st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False), min_size=1, max_size=80),
    a=st.integers(0, 6),
    width=st.integers(0, 90),
    op=st.sampled_from(sorted(OPS)),
    cmp=st.sampled_from(["<=", ">="]),
)
def test_hypothesis_windows(data, a, width, op, cmp):
    """Arbitrary signals and windows (often past the run's end) against rtamt."""
    x = np.array(data)
    b = a + width
    ours = OPS[op](temporal.predicate(x, cmp, C), a, b)
    _assert_same(ours, _rtamt(f"{op}[{a},{b}](x {cmp} {C})", x))
