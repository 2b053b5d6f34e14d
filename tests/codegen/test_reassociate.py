"""Rewrites of a kernel program that change roundings, not the law (lmict.symbolic.machine.reassociate)."""

from __future__ import annotations

import casadi as ca
import numpy as np

from lmict.symbolic.machine.program import build_program
from lmict.symbolic.machine.reassociate import LATENCY, fold_constants, rebalance


def _depth(p, out="tau"):
    d: list[int] = []
    for v in p.values:
        d.append(LATENCY.get(v.op, 1) + max((d[a] for a in v.args), default=0))
    return max(d[i] for i in p.outputs[out])


def test_a_long_chain_is_regrouped_without_recursion_and_keeps_its_value():
    """5,000 terms added one after the other (deeper than Python's recursion limit): the regrouped sum is
    a balanced tree, the same value to roundings; V, kept, is computed in its original order."""
    x = ca.SX.sym("x", 3)
    e = x[0]
    for k in range(5000):
        e = e + ca.sin(x[1] * (k + 1)) * x[2]
    v = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[0] * x[1]
    f = ca.Function("f", [x], [e, v, x[1]], ["x"], ["tau", "V", "w"], {"cse": True})
    p0 = build_program(f, ("tau", "V", "w"))
    p1 = rebalance(fold_constants(p0))
    assert _depth(p1) < _depth(p0) / 100
    assert p1.count()["add"] == p0.count()["add"]
    X = np.random.default_rng(0).uniform(-1, 1, (200, 3))
    a, b = p0.evaluate(X), p1.evaluate(X)
    assert np.max(np.abs(a["tau"] - b["tau"])) <= 1e-11 * np.max(np.abs(a["tau"]))
    assert np.array_equal(a["V"], b["V"])


def test_constants_fold_only_within_the_normal_range():
    """c (d z) -> (c d) z where c d is normal in both precisions; 1e-200 * 1e-200 would underflow: kept.
    (Written as a program: CasADi folds such constants itself when it builds the expression.)"""
    from lmict.symbolic.machine.program import Program, Value

    vals = (Value("input", (), 0.0), Value("const", (), 5.0), Value("mul", (1, 0)), Value("const", (), 3.0),
            Value("mul", (3, 2)), Value("const", (), 1e-200), Value("mul", (5, 0)), Value("mul", (5, 6)),
            Value("add", (4, 2)))                   # 5 x is used twice: it stays, 3 (5 x) becomes 15 x
    p0 = Program(vals, {"tau": (8,), "V": (7,), "w": (0,)}, 1)
    p = fold_constants(p0)
    consts = sorted(v.const for v in p.values if v.op == "const")
    assert 15.0 in consts and 1e-200 in consts and 1e-400 not in consts
    assert p.count()["mul"] == p0.count()["mul"]   # 15 x replaces 3 (5 x); 1e-200 (1e-200 x) unchanged
    X = np.array([[2.0], [-0.5]])
    a, b = p0.evaluate(X), p.evaluate(X)
    assert np.array_equal(a["tau"], b["tau"]) and np.array_equal(a["V"], b["V"])
