"""Trigonometric normalization: value-preserving, canonical for equal expressions."""

from __future__ import annotations

import casadi as ca
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lmict.symbolic.expr.atoms import Interner
from lmict.symbolic.expr.trig import normalize

Q = ca.SX.sym("q", 3)


def _values(expr: ca.SX, pts: np.ndarray) -> np.ndarray:
    return np.array(ca.Function("f", [Q], [ca.densify(ca.SX(expr))]).map(pts.shape[0])(pts.T), dtype=float)


def _pts(k: int = 500) -> np.ndarray:
    return np.random.default_rng(3).uniform(-4, 4, (k, 3))


def test_two_ways_of_writing_the_same_inertia_give_one_form() -> None:
    q1, q2 = Q[0], Q[1]
    com = ca.SX(1) / 12 + 0.25 * ca.sin(q1) ** 2 + 0.25 * ca.cos(q1) ** 2
    coupling = ca.cos(q1) * ca.cos(q1 + q2) + ca.sin(q1) * ca.sin(q1 + q2)
    a, b = normalize(com), normalize(ca.SX(1) / 3)
    assert Interner().equal(normalize(coupling), normalize(ca.cos(q2)))
    assert abs(float(ca.evalf(a)) - 1 / 3) <= 1e-16 if a.is_constant() else np.allclose(_values(a, _pts()), 1 / 3)
    assert b.is_constant()


def test_non_trigonometric_factors_are_kept_and_values_preserved() -> None:
    q1, q2, q3 = Q[0], Q[1], Q[2]
    e = ca.sqrt(2 + ca.cos(q1)) * ca.sin(q2 + q3) + ca.exp(q3) * ca.cos(q1) ** 2 / (3 + ca.sin(q2))
    pts = _pts()
    assert np.max(np.abs(_values(normalize(e), pts) - _values(e, pts))) <= 1e-12 * np.max(np.abs(_values(e, pts)))


def test_thirds_are_not_rounded_constants() -> None:
    q1 = Q[0]
    out = normalize(ca.cos(q1) / 3 + ca.sin(q1) ** 2 / 3)
    # a term's coefficient 1/3 is a division by 3 (a lone constant is the correctly rounded double)
    assert "0.333333*" not in str(out) and "*0.333333" not in str(out) and "/@1" in str(out)
    pts = _pts()
    assert np.max(np.abs(_values(out, pts) - _values(ca.cos(Q[0]) / 3 + ca.sin(Q[0]) ** 2 / 3, pts))) <= 1e-15


_terms = st.lists(st.tuples(st.integers(-5, 5), st.integers(0, 2), st.integers(0, 2), st.sampled_from([0, 1, 2]),
                            st.sampled_from(["q2", "q1+q2", "q2-q3"])), min_size=1, max_size=5)


@settings(max_examples=40, deadline=None)
@given(_terms)
def test_random_trig_polynomials_keep_their_values(terms) -> None:
    angle = {"q2": Q[1], "q1+q2": Q[0] + Q[1], "q2-q3": Q[1] - Q[2]}
    e = ca.SX(0)
    for c, ks, kc, kv, a in terms:
        e = e + c * ca.sin(angle[a]) ** ks * ca.cos(Q[0]) ** kc * Q[2] ** kv
    pts = _pts(200)
    ref = _values(e, pts)
    assert np.max(np.abs(_values(normalize(e), pts) - ref)) <= 1e-11 * max(1.0, float(np.max(np.abs(ref))))


def test_large_multiples_stay_whole_so_the_form_evaluates_as_accurately_as_the_users() -> None:
    """cos(60 q) is not expanded into a degree-60 polynomial (coefficients ~1e23 that cancel in double, issue 22):
    the normalized form stays within a few ulps of the user's form, evaluated in double, and keeps sin(60 q)."""
    for expr in (1e-3 * (1 - ca.cos(60 * Q[0])), ca.sin(7 * Q[1]) * ca.cos(Q[0] + 5 * Q[2]),
                 ca.sin(-9 * Q[0]) ** 2 + ca.cos(9 * Q[0]) ** 2):
        out = normalize(expr)
        assert "cos(s0)^" not in str(out) and "^58" not in str(out)
        pts = _pts()
        a, b = _values(expr, pts), _values(out, pts)
        assert np.max(np.abs(a - b)) <= 1e-14 * max(1.0, float(np.max(np.abs(a))))
    assert str(normalize(ca.sin(-9 * Q[0]) ** 2 + ca.cos(9 * Q[0]) ** 2)) == "1"
    assert "sin((60*q_0))" in str(normalize(ca.gradient(1e-3 * (1 - ca.cos(60 * Q[0])), Q))).replace(" ", "")


def test_sums_and_double_angles_are_still_expanded() -> None:
    e = normalize(ca.sin(Q[0] + 2 * Q[1]) - ca.sin(Q[0]) * ca.cos(2 * Q[1]))
    assert "sin(2" not in str(e) and "cos(2" not in str(e)
    pts = _pts()
    ref = np.cos(pts[:, 0]) * np.sin(2 * pts[:, 1])
    assert np.allclose(_values(e, pts).ravel(), ref, atol=1e-14)
