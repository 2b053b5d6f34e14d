"""Tests of symbolic.intervals.enclosure: every op against a rigorous arb reference, tightness of the
trigonometric kernels, outward rounding, branch-and-bound enclosures and domain errors."""

from __future__ import annotations

import logging
import math
import zlib
from collections.abc import Callable

import casadi as ca
import flint
import numpy as np
import pytest

from lmict.symbolic.errors import IntervalDomainError
from lmict.symbolic.intervals import elementary, ops
from lmict.symbolic.intervals.enclosure import (
    LIBM_ULPS,
    Enclosure,
    IntervalProgram,
    enclose,
    enclose_quotient,
    interval_eval,
    point_eval_arb,
)

X = ca.SX.sym("x")
Y = ca.SX.sym("y")
XY = ca.vertcat(X, Y)

@pytest.fixture(autouse=True)
def _arb_precision() -> object:
    """Reference computations in arb at 256 bits (python-flint's default is 53)."""
    old = flint.ctx.prec
    flint.ctx.prec = 256
    yield
    flint.ctx.prec = old


Gen = Callable[[np.random.Generator, int], tuple[np.ndarray, np.ndarray]]


# ------------------------------------------------------------------ interval generators


def _widths(rng: np.random.Generator, n: int, top: float = 0.5) -> np.ndarray:
    w = 10.0 ** rng.uniform(-12, top, n)
    w[rng.random(n) < 0.15] = 0.0  # degenerate intervals
    return w


def g_any(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo = rng.uniform(-5, 5, n)
    lo[:3] = [-1.0, 0.0, -2.0]
    hi = lo + _widths(rng, n)
    hi[:3] = [1.0, 0.0, 0.0]
    return lo, hi


def g_pos(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo = 10.0 ** rng.uniform(-3, 1, n)
    return lo, lo + _widths(rng, n)


def g_nonzero(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = g_pos(rng, n)
    flip = rng.random(n) < 0.5
    return np.where(flip, -hi, lo), np.where(flip, -lo, hi)


def g_nonneg(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = g_pos(rng, n)
    lo[:5] = 0.0
    return lo, hi


def g_unit(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    a = np.sort(rng.uniform(-1, 1, (n, 2)), axis=1)
    a[0], a[1] = [-1.0, 1.0], [0.5, 1.0]
    return a[:, 0], a[:, 1]


def g_open_unit(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    a = np.sort(rng.uniform(-0.999, 0.999, (n, 2)), axis=1)
    return a[:, 0], a[:, 1]


def g_gt1(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = g_pos(rng, n)
    lo, hi = lo + 1.0, hi + 1.0
    lo[0] = 1.0
    return lo, hi


def g_gtm1(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = g_pos(rng, n)
    return lo - 0.999, hi - 0.999


def g_trig(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo = rng.uniform(-10, 10, n)
    return lo, lo + _widths(rng, n, top=0.9)


def g_tan(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    k = rng.integers(-3, 4, n)
    a = np.sort(rng.uniform(-1.5, 1.5, (n, 2)), axis=1)
    return a[:, 0] + k * math.pi, a[:, 1] + k * math.pi


def g_bool(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    choices = np.array([[0, 0], [1, 1], [0, 1], [-1, 2], [2, 3], [-2, -1], [-1, 0]], float)
    c = choices[rng.integers(0, len(choices), n)]
    return c[:, 0], c[:, 1]


def g_small_int(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    a = np.sort(rng.integers(-3, 4, (n, 2)), axis=1).astype(float)
    return a[:, 0], a[:, 1]


# (name, expression in X (and Y), generator for X, generator for Y or None, op code)
UNARY_CASES = [
    ("neg", -X, g_any, "OP_NEG"),
    ("twice", 2 * X, g_any, "OP_TWICE"),
    ("inv", 1 / X, g_nonzero, "OP_INV"),
    ("sq", X**2, g_any, "OP_SQ"),
    ("sqrt", ca.sqrt(X), g_nonneg, "OP_SQRT"),
    ("fabs", ca.fabs(X), g_any, "OP_FABS"),
    ("exp", ca.exp(X), g_any, "OP_EXP"),
    ("expm1", ca.expm1(X), g_any, "OP_EXPM1"),
    ("log", ca.log(X), g_pos, "OP_LOG"),
    ("log1p", ca.log1p(X), g_gtm1, "OP_LOG1P"),
    ("sin", ca.sin(X), g_trig, "OP_SIN"),
    ("cos", ca.cos(X), g_trig, "OP_COS"),
    ("tan", ca.tan(X), g_tan, "OP_TAN"),
    ("atan", ca.atan(X), g_any, "OP_ATAN"),
    ("asin", ca.asin(X), g_unit, "OP_ASIN"),
    ("acos", ca.acos(X), g_unit, "OP_ACOS"),
    ("tanh", ca.tanh(X), g_any, "OP_TANH"),
    ("sinh", ca.sinh(X), g_any, "OP_SINH"),
    ("cosh", ca.cosh(X), g_any, "OP_COSH"),
    ("asinh", ca.asinh(X), g_any, "OP_ASINH"),
    ("acosh", ca.acosh(X), g_gt1, "OP_ACOSH"),
    ("atanh", ca.atanh(X), g_open_unit, "OP_ATANH"),
    ("pow3", X**3, g_any, "OP_MUL"),
    ("pow7", X**7, g_any, "OP_SQ"),  # CasADi expands integer powers into sq / mul
    ("pow6", X**6, g_any, "OP_SQ"),
    ("pow-3", X**-3, g_nonzero, "OP_INV"),
    ("pow-2", X**-2, g_nonzero, "OP_INV"),
    ("pow2.5", X**2.5, g_nonneg, "OP_CONSTPOW"),
    ("pow-0.5", X**-0.5, g_pos, "OP_CONSTPOW"),
    ("sign", ca.sign(X), g_any, "OP_SIGN"),
    ("floor", ca.floor(X), g_any, "OP_FLOOR"),
    ("ceil", ca.ceil(X), g_any, "OP_CEIL"),
    ("not", ca.logic_not(X), g_bool, "OP_NOT"),
]

BINARY_CASES = [
    ("add", X + Y, g_any, g_any, "OP_ADD"),
    ("sub", X - Y, g_any, g_any, "OP_SUB"),
    ("mul", X * Y, g_any, g_any, "OP_MUL"),
    ("div", X / Y, g_any, g_nonzero, "OP_DIV"),
    ("fmin", ca.fmin(X, Y), g_any, g_any, "OP_FMIN"),
    ("fmax", ca.fmax(X, Y), g_any, g_any, "OP_FMAX"),
    ("pow", X**Y, g_pos, g_any, "OP_POW"),
    ("hypot", ca.hypot(X, Y), g_any, g_any, "OP_HYPOT"),
    ("atan2", ca.atan2(X, Y), g_any, g_any, "OP_ATAN2"),
    ("lt", X < Y, g_small_int, g_small_int, "OP_LT"),
    ("le", X <= Y, g_small_int, g_small_int, "OP_LE"),
    ("eq", X == Y, g_small_int, g_small_int, "OP_EQ"),
    ("ne", X != Y, g_small_int, g_small_int, "OP_NE"),
    ("and", ca.logic_and(X, Y), g_bool, g_bool, "OP_AND"),
    ("or", ca.logic_or(X, Y), g_bool, g_bool, "OP_OR"),
    ("if_else_zero", ca.if_else(X, Y, 0), g_bool, g_any, "OP_IF_ELSE_ZERO"),
]


def _points(rng: np.random.Generator, lo: float, hi: float, n: int = 4) -> list[float]:
    return [lo, hi] + list(lo + rng.random(n) * (hi - lo))


def _contains(lo: float, hi: float, v: flint.arb) -> bool:
    """Certainly lo <= v <= hi (v is a rigorous arb ball)."""
    return bool(flint.arb(lo) <= v) and bool(v <= flint.arb(hi))


def _check_op(expr: ca.SX, opname: str, lo: np.ndarray, hi: np.ndarray, pts: Callable) -> None:
    f = ca.Function("f", [XY], [expr])
    prog = IntervalProgram.from_function(f)
    assert int(getattr(ca, opname)) in prog.ops(), f"{opname} not in the graph of {expr}"
    out_lo, out_hi, invalid = prog.evaluate(lo, hi)
    assert not invalid.any()
    assert np.all(out_lo[:, 0] <= out_hi[:, 0])
    checked = 0
    for k in range(lo.shape[0]):
        for p in pts(k):
            v = prog.evaluate_arb(list(p))[0]
            assert _contains(out_lo[k, 0], out_hi[k, 0], v), (
                f"{expr}: box {lo[k]}..{hi[k]} gives [{out_lo[k, 0]!r}, {out_hi[k, 0]!r}] "
                f"but f({p}) = {v}"
            )
            checked += 1
    assert checked > 100


@pytest.mark.parametrize("name,expr,gen,opname", UNARY_CASES, ids=[c[0] for c in UNARY_CASES])
def test_unary_op_contains_arb_values(name: str, expr: ca.SX, gen: Gen, opname: str) -> None:
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    n = 40
    xl, xh = gen(rng, n)
    lo = np.column_stack([xl, np.zeros(n)])
    hi = np.column_stack([xh, np.zeros(n)])
    _check_op(expr, opname, lo, hi, lambda k: [(p, 0.0) for p in _points(rng, xl[k], xh[k])])


@pytest.mark.parametrize("name,expr,gx,gy,opname", BINARY_CASES, ids=[c[0] for c in BINARY_CASES])
def test_binary_op_contains_arb_values(name: str, expr: ca.SX, gx: Gen, gy: Gen, opname: str) -> None:
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    n = 40
    xl, xh = gx(rng, n)
    yl, yh = gy(rng, n)
    lo = np.column_stack([xl, yl])
    hi = np.column_stack([xh, yh])

    def pts(k: int) -> list[tuple[float, float]]:
        corners = [(a, b) for a in (xl[k], xh[k]) for b in (yl[k], yh[k])]
        inner = list(zip(_points(rng, xl[k], xh[k], 2), _points(rng, yl[k], yh[k], 2), strict=True))
        if gx is g_small_int:  # integer points so equality is actually hit
            inner += [(float(a), float(b)) for a in range(int(xl[k]), int(xh[k]) + 1)
                      for b in range(int(yl[k]), int(yh[k]) + 1)]
        return corners + inner

    _check_op(expr, opname, lo, hi, pts)


TIGHT_UNARY = {"neg", "twice", "inv", "sq", "sqrt", "fabs", "exp", "log", "sin", "cos", "tan",
               "atan", "tanh", "sinh", "cosh", "pow6", "pow7", "pow-2", "pow2.5"}


@pytest.mark.parametrize("name,expr,gen,opname",
                         [c for c in UNARY_CASES if c[0] in TIGHT_UNARY],
                         ids=[c[0] for c in UNARY_CASES if c[0] in TIGHT_UNARY])
def test_unary_op_is_tight(name: str, expr: ca.SX, gen: Gen, opname: str) -> None:
    """The enclosure is not much wider than the densely sampled range."""
    rng = np.random.default_rng(1 + zlib.crc32(name.encode()))
    n = 40
    xl, xh = gen(rng, n)
    f = ca.Function("f", [XY], [expr])
    prog = IntervalProgram.from_function(f)
    out_lo, out_hi, _ = prog.evaluate(np.column_stack([xl, np.zeros(n)]),
                                      np.column_stack([xh, np.zeros(n)]))
    for k in range(n):
        s = np.linspace(xl[k], xh[k], 2001)
        vals = prog.evaluate_float(np.column_stack([s, np.zeros_like(s)]))[:, 0]
        smin, smax = vals.min(), vals.max()
        tol = 1e-13 * (1 + max(abs(smin), abs(smax))) + 2e-3 * (smax - smin)
        assert smin - tol <= out_lo[k, 0] <= smin and smax <= out_hi[k, 0] <= smax + tol, (
            name, xl[k], xh[k], out_lo[k, 0], out_hi[k, 0], smin, smax)


# ------------------------------------------------------------------- rounding / tightness


def test_addition_is_rounded_outward() -> None:
    f = ca.Function("f", [XY], [X + Y])
    lo, hi = interval_eval(f, np.array([[0.1, 0.2]]), np.array([[0.1, 0.2]]))
    exact = flint.arb(0.1) + flint.arb(0.2)  # exact sum of the two doubles
    nearest = 0.1 + 0.2  # 0.30000000000000004
    assert bool(flint.arb(lo[0, 0]) < exact) and bool(exact < flint.arb(hi[0, 0]))
    assert lo[0, 0] < nearest < hi[0, 0]
    assert lo[0, 0] == np.nextafter(nearest, -np.inf) and hi[0, 0] == np.nextafter(nearest, np.inf)


def test_multiplication_rounding_and_zero_times_inf() -> None:
    f = ca.Function("f", [XY], [X * Y])
    lo, hi = interval_eval(f, np.array([[0.1, 0.1], [0.0, 1.0], [0.0, -np.inf]]),
                           np.array([[0.1, 0.1], [1.0, np.inf], [0.0, np.inf]]))
    assert bool(flint.arb(lo[0, 0]) < flint.arb(0.1) * flint.arb(0.1) < flint.arb(hi[0, 0]))
    assert lo[1, 0] <= 0.0 and hi[1, 0] == np.inf and not np.isnan(lo).any()
    # [0, 0] * [-inf, inf] is (essentially) zero, not NaN or [-inf, inf]
    assert -1e-300 < lo[2, 0] <= 0.0 <= hi[2, 0] < 1e-300


def _hostile_intervals(rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Endpoints drawn from 0, -0, +-inf, 1e308, subnormals and ordinary values, sorted per row."""
    pool = np.array([0.0, -0.0, np.inf, -np.inf, 1e308, -1e308, 5e-324, -5e-324, 1.0, -2.5, 0.1, 3e-8])
    a = np.where(rng.random((2, k)) < 0.5, rng.choice(pool, (2, k)), rng.normal(0, 10, (2, k)))
    return np.minimum(a[0], a[1]), np.maximum(a[0], a[1])


def test_fast_product_kernels_equal_the_careful_hull() -> None:
    """i_mul's one-pass hull and i_mul_const give exactly the careful four-product hull (0 * inf = 0),
    and i_div / i_add / i_sub agree with the careful NaN handling, on hostile endpoints."""
    rng = np.random.default_rng(7)
    ctx = ops.EvalContext(4000, strict=False)
    x, y = _hostile_intervals(rng, 4000), _hostile_intervals(rng, 4000)
    with np.errstate(all="ignore"):
        fast = ops.i_mul(ctx, x, y)
        careful = ops._i_mul_careful(x, y)
        assert np.array_equal(fast[0], careful[0]) and np.array_equal(fast[1], careful[1])
        for c in (0.0, -0.0, 2.5, -3.0, np.inf, -np.inf, 1e308):
            kc = np.full(4000, c)
            got = ops.i_mul_const(x, c)
            want = ops._i_mul_careful(x, (kc, kc))
            assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1]), c
        for fn, lo_of, hi_of in ((ops.i_add, lambda: x[0] + y[0], lambda: x[1] + y[1]),
                                 (ops.i_sub, lambda: x[0] - y[1], lambda: x[1] - y[0])):
            lo, hi = fn(ctx, x, y)
            w_lo, w_hi = ops.fix_nan(ops.down(lo_of()), ops.up(hi_of()))
            assert np.array_equal(lo, w_lo) and np.array_equal(hi, w_hi)
        lo, hi = ops.i_div(ctx, x, y)
        assert not (np.isnan(lo).any() or np.isnan(hi).any())
    # and every result encloses the products of sampled members (finite rows)
    t, s = rng.random(4000), rng.random(4000)
    with np.errstate(all="ignore"):
        px = np.clip(x[0] + t * (x[1] - x[0]), x[0], x[1])
        py = np.clip(y[0] + s * (y[1] - y[0]), y[0], y[1])
        ok = np.isfinite(px) & np.isfinite(py) & np.isfinite(px * py)
    assert ok.sum() > 1000 and np.all(fast[0][ok] <= px[ok] * py[ok]) and np.all(px[ok] * py[ok] <= fast[1][ok])


def test_the_fast_kernels_honour_the_basic_widening_constant(monkeypatch) -> None:
    """The one-pass kernels widen by BASIC_ULPS ulps, like the careful paths (not a hard-coded one)."""
    ctx = ops.EvalContext(1)
    x, y = (np.array([0.1]), np.array([0.3])), (np.array([0.7]), np.array([0.9]))
    one = [ops.i_add(ctx, x, y), ops.i_sub(ctx, x, y), ops.i_mul(ctx, x, y), ops.i_div(ctx, x, y),
           ops.i_mul_const(x, 3.0)]
    monkeypatch.setattr(ops, "BASIC_ULPS", 3)
    three = [ops.i_add(ctx, x, y), ops.i_sub(ctx, x, y), ops.i_mul(ctx, x, y), ops.i_div(ctx, x, y),
             ops.i_mul_const(x, 3.0)]
    for (lo1, hi1), (lo3, hi3) in zip(one, three, strict=True):
        assert lo3[0] == ops.down(np.nextafter(lo1, np.inf), 3)[0]
        assert hi3[0] == ops.up(np.nextafter(hi1, -np.inf), 3)[0]


def test_libm_widening_is_the_module_constant() -> None:
    assert LIBM_ULPS == ops.LIBM_ULPS == 4 and ops.BASIC_ULPS == 1
    f = ca.Function("f", [XY], [ca.exp(X)])
    lo, hi = interval_eval(f, np.array([[1.0, 0.0]]), np.array([[1.0, 0.0]]))
    assert hi[0, 0] == ops.up(np.exp(1.0), LIBM_ULPS)
    assert lo[0, 0] == ops.down(np.exp(1.0), LIBM_ULPS)


@pytest.mark.parametrize("p", [0, 1, 2, 3, 4, 5, 6, 7, -1, -2, -3, -4])
def test_integer_constpow_kernel(p: int) -> None:
    """The integer branch of OP_CONSTPOW (CasADi usually expands these, so test directly)."""
    rng = np.random.default_rng(100 + p)
    lo, hi = (g_any if p >= 0 else g_nonzero)(rng, 60)
    ctx = ops.EvalContext(lo.size)
    r_lo, r_hi = elementary.i_constpow(ctx, (lo, hi), float(p))
    for k in range(lo.size):
        if p % 2 == 0 and p > 0 and lo[k] <= 0 <= hi[k]:
            assert r_lo[k] == 0.0
        for t in _points(rng, lo[k], hi[k]):
            v = flint.arb(t) ** p
            assert _contains(r_lo[k], r_hi[k], v), (p, lo[k], hi[k], t, r_lo[k], r_hi[k])
    if p < 0:
        with pytest.raises(IntervalDomainError, match="OP_CONSTPOW"):
            elementary.i_constpow(ops.EvalContext(1), (np.array([-1.0]), np.array([1.0])), float(p))


def test_sq_of_interval_containing_zero() -> None:
    f = ca.Function("f", [XY], [X**2, X * X, ca.constpow(X, 4)])
    lo, hi = interval_eval(f, np.array([[-2.0, 0.0]]), np.array([[3.0, 0.0]]))
    assert lo[0, 0] == 0.0 and 9.0 <= hi[0, 0] < 9.0 + 1e-14
    assert lo[0, 2] == 0.0 and 81 <= hi[0, 2] < 81 + 1e-12


def _true_trig_range(fn: str, a: float, b: float) -> tuple[flint.arb, flint.arb]:
    """Exact range of sin/cos over [a, b] from the endpoints and the k pi/2 inside."""
    vals = [getattr(flint.arb(a), fn)(), getattr(flint.arb(b), fn)()]
    half_pi = flint.arb.pi() / 2
    for k in range(math.floor(a / (math.pi / 2)) - 1, math.ceil(b / (math.pi / 2)) + 2):
        c = k * half_pi
        if bool(c > flint.arb(a)) and bool(c < flint.arb(b)):
            r = k % 4 if fn == "sin" else (k + 1) % 4  # exact value at k pi/2
            vals.append(flint.arb([0, 1, 0, -1][r]))
    lo = vals[0]
    hi = vals[0]
    for v in vals[1:]:
        lo = lo.min(v)
        hi = hi.max(v)
    return lo, hi


@pytest.mark.parametrize("fn", ["sin", "cos"])
def test_sin_cos_tight_across_extrema(fn: str) -> None:
    rng = np.random.default_rng(3)
    a = rng.uniform(-8, 8, 300)
    b = a + rng.uniform(0, 6.2, 300)
    a[:4] = [1.0, 3.0, -0.1, 2.0]
    b[:4] = [2.0, 3.3, 0.1, 4.0]
    f = ca.Function("f", [XY], [getattr(ca, fn)(X)])
    lo, hi = interval_eval(f, np.column_stack([a, 0 * a]), np.column_stack([b, 0 * b]))
    ulp_tol = 6 * np.spacing(1.0)
    for k in range(a.size):
        t_lo, t_hi = _true_trig_range(fn, a[k], b[k])
        assert bool(flint.arb(lo[k, 0]) <= t_lo) and bool(t_hi <= flint.arb(hi[k, 0]))
        assert bool(t_lo - flint.arb(lo[k, 0]) < ulp_tol), (fn, a[k], b[k], lo[k, 0], t_lo)
        assert bool(flint.arb(hi[k, 0]) - t_hi < ulp_tol), (fn, a[k], b[k], hi[k, 0], t_hi)
    # explicit extrema: sin on [1, 2] reaches 1 at pi/2; cos on [3, 3.3] reaches -1 at pi
    if fn == "sin":
        assert hi[0, 0] == 1.0 and lo[0, 0] < math.sin(1.0)
    else:
        assert lo[1, 0] == -1.0 and hi[2, 0] == 1.0


def test_tan_tight_and_monotone() -> None:
    f = ca.Function("f", [XY], [ca.tan(X)])
    a = np.array([-1.2, 2.0, -0.2])
    b = np.array([1.3, 4.0, 0.2])
    lo, hi = interval_eval(f, np.column_stack([a, 0 * a]), np.column_stack([b, 0 * b]))
    for k in range(3):
        ta, tb = flint.arb(a[k]).tan(), flint.arb(b[k]).tan()
        assert bool(flint.arb(lo[k, 0]) <= ta) and bool(tb <= flint.arb(hi[k, 0]))
        assert bool(ta - flint.arb(lo[k, 0]) < 6 * np.spacing(abs(float(ta))) + 1e-300)
        assert bool(flint.arb(hi[k, 0]) - tb < 6 * np.spacing(abs(float(tb))) + 1e-300)


def test_float_evaluator_matches_casadi() -> None:
    e, v1, v2 = ca.SX.sym("e"), ca.SX.sym("v1"), ca.SX.sym("v2")
    s = ca.vertcat(e, v1, v2)
    expr = (0.072 * v1**2 * ca.sin(e) - 5e-5 * v2 - 24.525 * ca.tan(e)
            + 0.17361 * v1 / ca.cos(e) + ca.if_else(e < 0, ca.fabs(v2), ca.fmin(v1, v2) ** 3))
    f = ca.Function("f", [s], [expr])
    pts = np.random.default_rng(0).uniform(-1, 1, (200, 3)) * [0.2, 10, 10]
    ours = IntervalProgram.from_function(f).evaluate_float(pts)[:, 0]
    theirs = np.array(f(pts.T)).ravel()
    np.testing.assert_allclose(ours, theirs, rtol=1e-14, atol=1e-14)
    lo, hi = interval_eval(f, pts, pts)  # degenerate boxes contain CasADi's value
    assert np.all(lo[:, 0] <= theirs) and np.all(theirs <= hi[:, 0])
    arb_val = point_eval_arb(f, list(pts[0]))[0]
    assert _contains(lo[0, 0], hi[0, 0], arb_val)


def test_non_strict_mode_flags_rows() -> None:
    f = ca.Function("f", [XY], [ca.sqrt(X) + Y])
    prog = IntervalProgram.from_function(f)
    lo, hi, bad = prog.evaluate(np.array([[-1.0, 0.0], [1.0, 0.0]]),
                                np.array([[1.0, 0.0], [4.0, 1.0]]), strict=False)
    assert bad.tolist() == [True, False]
    assert lo[0, 0] == -np.inf and hi[0, 0] == np.inf
    assert lo[1, 0] <= 1.0 and 3.0 <= hi[1, 0] < 3.0 + 1e-14


# ------------------------------------------------------------------------ enclosures


def _syms(*names: str) -> list[ca.SX]:
    return [ca.SX.sym(n) for n in names]


def _check_enclosure(expr: ca.SX, s: ca.SX, lower: list[float], upper: list[float],
                     width: float = 0.01) -> Enclosure:
    enc = enclose(expr, s, lower, upper)
    f = ca.Function("f", [s], [expr])
    rng = np.random.default_rng(11)
    pts = np.asarray(lower) + rng.random((100_000, len(lower))) * (np.asarray(upper) - lower)
    vals = np.array(f(pts.T)).ravel()
    assert np.all(vals >= enc.lower) and np.all(vals <= enc.upper)
    assert enc.lower <= enc.inner_lower <= enc.inner_upper <= enc.upper
    # inner values are attained (up to rounding): not beyond the sampled extremes by much
    assert enc.inner_upper >= vals.max() - 1e-3 * (vals.max() - vals.min())
    assert enc.inner_lower <= vals.min() + 1e-3 * (vals.max() - vals.min())
    assert 0.0 <= enc.width_ratio() <= width, enc
    assert enc.boxes >= 1
    return enc


def test_enclose_sec() -> None:
    (x,) = _syms("x")
    enc = _check_enclosure(1 / ca.cos(x), ca.vertcat(x), [-0.2], [0.2])
    assert enc.lower <= 1.0 and enc.upper >= 1 / math.cos(0.2)


def test_enclose_tan_as_ratio() -> None:
    (x,) = _syms("x")
    enc = _check_enclosure(ca.sin(x) / ca.cos(x), ca.vertcat(x), [-0.2], [0.2])
    assert bool(flint.arb(enc.upper) >= flint.arb(0.2).tan())


def test_enclose_velocity_polynomial() -> None:
    x, v = _syms("x", "v")
    expr = x * v**2 * ca.sin(x) + 3 * v / ca.cos(x)
    enc = _check_enclosure(expr, ca.vertcat(x, v), [-0.2, -10], [0.2, 10])
    assert enc.upper >= 0.2 * 100 * math.sin(0.2) + 30 / math.cos(0.2)
    assert enc.lower <= -30.0


def test_enclose_cart_pole_offset() -> None:
    e, v1, v2 = _syms("e", "v1", "v2")
    expr = (0.072 * v1**2 * ca.sin(e) - 5e-5 * v2 - 24.525 * ca.tan(e)
            + 0.17361 * v1 / ca.cos(e))
    enc = _check_enclosure(expr, ca.vertcat(e, v1, v2), [-0.2, -10, -10], [0.2, 10, 10])
    assert 5.5 < enc.inner_upper <= enc.upper < 5.6  # the true max is about 5.52, not 5.31
    assert -5.6 < enc.lower <= enc.inner_lower < -5.5


def test_enclose_ignores_unbounded_unused_symbol() -> None:
    x, y = _syms("x", "y")
    enc = enclose(ca.sin(x) + 1, ca.vertcat(x, y), [-1.0, -np.inf], [1.0, np.inf])
    assert enc.lower <= 1 - math.sin(1) and enc.upper >= 1 + math.sin(1)
    assert enc.width_ratio() <= 0.01


def test_enclose_constant_is_exact() -> None:
    x, y = _syms("x", "y")
    enc = enclose(ca.SX(2.5), ca.vertcat(x, y), [-np.inf, 0], [np.inf, 1])
    assert (enc.lower, enc.upper, enc.inner_lower, enc.inner_upper) == (2.5, 2.5, 2.5, 2.5)
    assert enc.width_ratio() == 0.0


def test_enclose_budget_exhausted_still_rigorous(caplog: pytest.LogCaptureFixture) -> None:
    (x,) = _syms("x")
    expr = ca.sin(x) * ca.cos(x) - 0.5 * ca.sin(2 * x)  # == 0, not simplified by CasADi
    assert not expr.is_constant()
    with caplog.at_level(logging.INFO, logger="lmict.symbolic.intervals.enclosure"):
        enc = enclose(expr, ca.vertcat(x), [-1.0], [1.0], max_boxes=500)
    assert enc.lower <= 0.0 <= enc.upper and enc.upper - enc.lower > 1e-12
    assert enc.boxes <= 500
    assert any("max_boxes" in r.getMessage() for r in caplog.records)


def test_enclose_non_smooth_expression() -> None:
    x, y = _syms("x", "y")
    expr = ca.fabs(x) * y + ca.if_else(x < 0.3, ca.fmax(x, y), 2.0)
    s = ca.vertcat(x, y)
    enc = enclose(expr, s, [-1, -1], [1, 1], max_boxes=50_000)
    f = ca.Function("f", [s], [expr])
    pts = np.random.default_rng(5).uniform(-1, 1, (50_000, 2))
    pts[:4] = [[0.3, 1], [0.29999999, 1], [-1, -1], [1, 1]]
    vals = np.array(f(pts.T)).ravel()
    assert np.all(vals >= enc.lower) and np.all(vals <= enc.upper)


# ------------------------------------------------------------------- quotients


def test_quotient_sinc() -> None:
    (x,) = _syms("x")
    enc = enclose_quotient(ca.sin(x), ca.vertcat(x), 0, [-0.2], [0.2])
    assert bool(flint.arb(enc.lower) <= flint.arb(0.2).sin() / flint.arb(0.2))
    assert enc.upper >= 1.0 and enc.inner_upper == 1.0
    assert 0 <= enc.width_ratio() <= 0.01


def test_quotient_tan_over_x() -> None:
    (x,) = _syms("x")
    enc = enclose_quotient(ca.tan(x), ca.vertcat(x), 0, [-0.2], [0.2])
    assert enc.lower <= 1.0 and enc.inner_lower == 1.0
    assert bool(flint.arb(enc.upper) >= flint.arb(0.2).tan() / flint.arb(0.2))
    assert 0 <= enc.width_ratio() <= 0.01


def test_quotient_with_other_variables_contains_samples() -> None:
    x, v = _syms("x", "v")
    num = v**2 * ca.sin(x) + 3 * v * (1 - ca.cos(x))
    s = ca.vertcat(v, x)
    enc = enclose_quotient(num, s, 1, [-10, -0.2], [10, 0.2])
    pts = np.random.default_rng(2).random((100_000, 2)) * [20, 0.4] - [10, 0.2]
    q = np.array(ca.Function("q", [s], [num / x])(pts.T)).ravel()
    assert np.all(q >= enc.lower) and np.all(q <= enc.upper)
    assert 0 <= enc.width_ratio() <= 0.01


def test_quotient_rejects_non_vanishing_numerator() -> None:
    (x,) = _syms("x")
    with pytest.raises(IntervalDomainError, match="does not vanish at x = 0"):
        enclose_quotient(ca.cos(x), ca.vertcat(x), 0, [-0.2], [0.2])


def test_quotient_removable_singularity_is_proved_not_sampled() -> None:
    """A numerator that is 1e-13 sin(y) at x = 0 passes every sampled tolerance but has a genuine pole."""
    x, y = _syms("x", "y")
    s = ca.vertcat(x, y)
    with pytest.raises(IntervalDomainError, match="cannot prove that the numerator vanishes at x = 0"):
        enclose_quotient(ca.sin(x) * ca.cos(y) + 1e-13 * ca.sin(y), s, 0, [-0.2, -0.2], [0.2, 0.2])
    # the same expression built twice (no shared node, so no structural zero): proved by the exact linear
    # form; and a trigonometric identity, proved symbolically
    twice = 3 * (ca.sin(y) * ca.cos(x)) - 3 * (ca.sin(y) * ca.cos(x)) + x * ca.cos(y)
    assert not ca.substitute(twice, x, ca.SX(0)).is_zero()
    enc = enclose_quotient(twice, s, 0, [-0.2, -0.2], [0.2, 0.2])
    assert enc.lower <= math.cos(0.2) and enc.upper >= 1.0
    ident = ca.sin(y) ** 2 + ca.cos(y) ** 2 - 1 + x * ca.cos(y)
    enc = enclose_quotient(ident, s, 0, [-0.2, -0.2], [0.2, 0.2])
    assert enc.lower <= math.cos(0.2) and enc.upper >= 1.0


def test_quotient_derivative_independent_of_a_coordinate() -> None:
    """d numerator / dx does not depend on x: the gradient programs stay aligned (dense)."""
    x, y = _syms("x", "y")
    enc = enclose_quotient(x * (y + 1), ca.vertcat(x, y), 0, [-0.5, 1.0], [0.5, 2.0], rel_tol=1e-6)
    assert enc.lower <= 2.0 and enc.upper >= 3.0
    assert enc.upper - enc.lower <= 1.0 + 1e-5


@pytest.mark.parametrize("off", [0.0, 0.03, -0.11])
def test_quotient_tight_off_the_hyperplane(off: float) -> None:
    """The Taylor form about x = 0 keeps boxes beside the hyperplane tight (the quotient's own extension
    cancels there): a two-variable sinc-like function is enclosed to the tolerance in few boxes."""
    x, y = _syms("x", "y")
    num = ca.sin(x) * ca.cos(y + off) - ca.sin(y + off) * (1 - ca.cos(x))
    enc = enclose_quotient(num, ca.vertcat(x, y), 0, [-0.2, -0.2], [0.2, 0.2], rel_tol=1e-5, mag_tol=1e-6)
    pts = np.random.default_rng(4).random((50_000, 2)) * 0.4 - 0.2
    q = np.array(ca.Function("q", [ca.vertcat(x, y)], [num / x])(pts.T)).ravel()
    assert np.all(q >= enc.lower) and np.all(q <= enc.upper)
    assert enc.upper - enc.inner_upper <= 2e-6 and enc.inner_lower - enc.lower <= 2e-6
    assert enc.boxes < 20_000


def test_quotient_rejects_non_smooth_numerator() -> None:
    (x,) = _syms("x")
    with pytest.raises(IntervalDomainError, match="OP_FABS"):
        enclose_quotient(ca.fabs(x) * x, ca.vertcat(x), 0, [-0.2], [0.2])


# ----------------------------------------------------------------------- domain errors


@pytest.mark.parametrize("expr_fn,box,pattern,where", [
    (lambda x: 1 / x, (-1.0, 1.0), r"OP_INV.*containing 0.*\[-1\.0, 1\.0\]", r"fails at x = 0 \(OP_INV"),
    (lambda x: 2.0 / (x + 3), (-4.0, -2.0), r"OP_DIV.*containing 0", r"fails at x = -3 \(OP_DIV"),
    (lambda x: ca.tan(x), (1.0, 2.0), r"OP_TAN.*pole.*\[1\.0, 2\.0\]",
     r"thinner than .* still fails.* at x in \[1\.570796326\d*, 1\.570796327\d*\] \(OP_TAN"),
    (lambda x: ca.log(x), (-1.0, 1.0), r"OP_LOG.*\[-1\.0, 1\.0\]", r"fails at x = 0 \(OP_LOG"),
    (lambda x: ca.sqrt(x), (-1.0, 1.0), r"OP_SQRT.*below 0", r"fails at x = -0\.5 \(OP_SQRT"),
    (lambda x: ca.erf(x), (-1.0, 1.0), r"OP_ERF.*unsupported", r"OP_ERF.*unsupported"),
])
def test_domain_errors(expr_fn: Callable[[ca.SX], ca.SX], box: tuple[float, float],
                       pattern: str, where: str) -> None:
    """A single evaluation names the failing interval; the enclosure splits first and names the point (or
    the sub-box too thin to split) where the failure persists."""
    (x,) = _syms("x")
    expr = expr_fn(x)
    with pytest.raises(IntervalDomainError, match=where):
        enclose(expr, ca.vertcat(x), [box[0]], [box[1]])
    f = ca.Function("f", [ca.vertcat(x)], [expr])
    with pytest.raises(IntervalDomainError, match=pattern):
        interval_eval(f, np.array([[box[0]]]), np.array([[box[1]]]))


def _contains_samples(expr: ca.SX, syms: ca.SX, lo: list[float], hi: list[float], enc, k: int = 20_000) -> None:
    pts = np.random.default_rng(3).random((k, len(lo))) * (np.array(hi) - lo) + lo
    pts[:4, 0] = [lo[0], hi[0], lo[0], hi[0]]                 # the faces, where the plain enclosure fails
    v = np.array(ca.Function("f", [syms], [expr]).map(k)(pts.T)).ravel()
    assert np.all(np.isfinite(v)) and np.all(v >= enc.lower) and np.all(v <= enc.upper)


def test_denominator_containing_zero_is_split_not_refused() -> None:
    """Issue 22: 1/(0.09 - 0.6 x + x^2) on [-0.15, 0.15] is bounded ((0.3 - x)^2 >= 0.0225), but the
    plain enclosure of its denominator over the whole box is [0 - rounding, ...]: the box is split."""
    x, y = _syms("x", "y")
    den = 0.09 - 0.6 * x + x * x
    f = ca.Function("d", [ca.vertcat(x)], [den])
    d_lo, _ = interval_eval(f, np.array([[-0.15]]), np.array([[0.15]]))
    assert d_lo[0, 0] <= 0.0                                # the whole box's denominator encloses 0
    expr = 1.0 / den * ca.cos(y)
    enc = enclose(expr, ca.vertcat(x, y), [-0.15, -1.0], [0.15, 1.0], rel_tol=1e-5)
    _contains_samples(expr, ca.vertcat(x, y), [-0.15, -1.0], [0.15, 1.0], enc)
    assert enc.upper == pytest.approx(1 / 0.0225, rel=1e-4) and enc.lower > 0


def test_quotient_splits_a_failing_denominator() -> None:
    """The same split inside :func:`enclose_quotient` (numerator vanishing at x = 0)."""
    (x,) = _syms("x")
    num = 1.0 / (0.09 - 0.6 * x + x * x) - 1.0 / (0.09 + 0.6 * x + x * x)
    enc = enclose_quotient(num, ca.vertcat(x), 0, [-0.15], [0.15], rel_tol=1e-5, mag_tol=1e-6)
    _contains_samples(num / x, ca.vertcat(x), [-0.15], [0.15], enc)
    assert enc.lower > 0


@pytest.mark.parametrize("expr_fn,where", [
    (lambda x, y: 1 / (x - 0.3) * ca.cos(y), r"x in \[0\.29999999\d*, 0\.30000000\d*\]  y in \[-1, 1\]"),
    (lambda x, y: ca.sin(y) / (x * x + y * y), r"fails at x = 0  y = 0"),
])
def test_genuine_pole_in_two_dimensions_is_refused_fast(expr_fn, where: str) -> None:
    """A pole on a line is cut out by splitting across it (the slab test), not by covering the line."""
    x, y = _syms("x", "y")
    with pytest.raises(IntervalDomainError, match=where) as info:
        enclose(expr_fn(x, y), ca.vertcat(x, y), [-1.0, -1.0], [1.0, 1.0])
    assert "no finite enclosure over the box x in [-1, 1]  y in [-1, 1]" in str(info.value)


def test_unbounded_symbol_is_named() -> None:
    x, vel = _syms("x", "vel")
    with pytest.raises(IntervalDomainError, match="vel"):
        enclose(ca.sin(x) * vel, ca.vertcat(x, vel), [-1.0, -np.inf], [1.0, 5.0])
