"""Taylor coefficients by series arithmetic (lmict.symbolic.expr.series) against repeated differentiation."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from lmict.symbolic.expr.series import taylor_coefficients
from lmict.symbolic.sector.factorization import SAFE_DELTA, quotient

X, Y, W = ca.SX.sym("x"), ca.SX.sym("y"), ca.SX.sym("w")

EXPRESSIONS = {
    "sin(y - x) - sin(y)": ca.sin(Y - X) - ca.sin(Y),
    "the cart-pole's tracking numerator": (0.03582 * W + 0.005 * Y - 0.70632 * ca.sin(Y - X)) / (0.072 * ca.cos(Y - X))
    - (0.03582 * W + 0.005 * Y - 0.70632 * ca.sin(Y)) / (0.072 * ca.cos(Y)),
    "products, squares, reciprocals": (X + Y) ** 2 * ca.cos(X * W) / (2 + ca.sin(X)) - 1 / (3 + X * Y),
    "exp and integer powers": ca.exp(X * Y) * (X + 1) ** 3 - 1 + (2 - X) ** -2,
    "constant": ca.SX(2.5) + 0 * Y,
}


def _derivatives(expr: ca.SX, n: int) -> list[ca.SX]:
    out, d = [], expr
    for k in range(n):
        out.append(ca.substitute(d, X, ca.SX(0)) / math.factorial(k))
        d = ca.jacobian(d, X)
    return out


@pytest.mark.parametrize("name", list(EXPRESSIONS))
def test_series_coefficients_equal_the_derivatives_at_random_points(name: str) -> None:
    expr = EXPRESSIONS[name]
    got = taylor_coefficients(expr, X, 5)
    assert got is not None
    f = ca.Function("f", [ca.vertcat(X, Y, W)], [ca.vertcat(*got), ca.vertcat(*_derivatives(expr, 5))])
    rng = np.random.default_rng(1)
    worst = 0.0
    for p in rng.uniform(-1.5, 1.5, (200, 3)):
        a, b = (np.array(v).ravel() for v in f(p))
        worst = max(worst, float(np.max(np.abs(a - b) / (1 + np.abs(b)))))
    assert worst <= 1e-12, worst


def test_an_operation_without_a_series_rule_falls_back_to_differentiation() -> None:
    assert taylor_coefficients(ca.atan(Y - X), X, 3) is None
    q = quotient("q", ca.atan(Y - X) - ca.atan(Y), ca.vertcat(X, Y), 0, order=2, series=True)
    assert not q.series                                  # formed by differentiation, and says so
    assert quotient("q", ca.sin(Y - X) - ca.sin(Y), ca.vertcat(X, Y), 0, order=2, series=True).series


@pytest.mark.parametrize("series", [False, True])
def test_the_safe_form_matches_the_quotient_on_both_sides_of_delta(series: bool) -> None:
    num = EXPRESSIONS["the cart-pole's tracking numerator"]
    q = quotient("q", num, ca.vertcat(X, Y, W), 0, order=2, series=series)
    f = ca.Function("f", [X, Y, W], [q.expr, num / X])
    for y, w in ((0.1, -2.0), (-0.08, 1.5), (0.0, 0.0)):
        at0 = float(f(0.0, y, w)[0])
        assert math.isfinite(at0)
        for x in (1e-12, -3e-9):                # num / x in floats cancels here: continuity instead
            assert abs(float(f(x, y, w)[0]) - at0) <= 1e-9 * (1 + abs(at0))
        for x in (0.99 * SAFE_DELTA, -0.99 * SAFE_DELTA, 1.01 * SAFE_DELTA, 0.05):
            safe, exact = (float(v) for v in f(x, y, w))
            assert abs(safe - exact) <= 1e-9 * (1 + abs(exact)), (x, y, w, safe, exact)


def test_the_coefficients_are_exact_in_the_reals_not_rounded_factorials() -> None:
    """c_k of sin(y - x) is (-1)^.. sin or cos(y) / k! exactly: evaluated in 256-bit ball arithmetic on the
    expression as built, the ball must contain the exact value (a rounded 1/k constant would miss it)."""
    import flint

    from lmict.symbolic.intervals.program import IntervalProgram

    co = taylor_coefficients(ca.sin(Y - X), X, 7)
    prog = IntervalProgram.from_function(ca.Function("c", [Y], co[1:]))
    y = flint.arb(0.3)
    got = prog.evaluate_arb([y], prec=256)
    old_prec = flint.ctx.prec
    flint.ctx.prec = 256
    try:
        want = [-y.cos(), -y.sin() / 2, y.cos() / 6, y.sin() / 24, -y.cos() / 120, -y.sin() / 720]
        for g, w in zip(got, want, strict=True):
            d = g - w
            assert d.contains(0) and float(d.rad()) < 1e-60, (g, w)
    finally:
        flint.ctx.prec = old_prec
