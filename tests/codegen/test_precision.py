"""The rigorous single-vs-double analysis (lmict.codegen.precision) on small programs written by hand."""

from __future__ import annotations

import numpy as np

from lmict.codegen.kernel import Program, Value
from lmict.codegen.precision import _analyse, single_precision_bound, thresholds


def test_an_undecided_mask_as_a_real_may_be_off_by_one():
    """toreal(d < 0.5) with d rounded before the comparison: on a sub-box around 0.5 the float and the exact
    comparison can differ, so the value may be off by 1 (not 0)."""
    vals = (Value("input", (), 0.0), Value("input", (), 1.0), Value("sub", (0, 1)), Value("const", (), 0.5),
            Value("lt", (2, 3), kind="mask"), Value("toreal", (4,)))
    prog = Program(vals, {"tau": (5,), "V": (2,)}, 2)
    L, H = np.array([[0.0, 0.49]]), np.array([[0.0, 0.51]])   # column 1 holds d = y0 - y1
    _, E = _analyse(prog, "single", L, H, prog, {1: 0})
    assert E[5][0] >= 1.0
    _, E = _analyse(prog, "single", np.array([[0.0, 0.1]]), np.array([[0.0, 0.2]]), prog, {1: 0})
    assert E[5][0] < 1e-300  # decided: exact (0, rounded up to the smallest double)


def test_a_switch_on_a_rounded_difference_is_split_into_its_sides():
    """select(|xd - x| < 1e-4, 1, (sin xd - sin x) / (xd - x)): the grid cuts at +-1e-4 with thick pieces
    (shared end points: every real difference is in a piece), the bound is finite and holds at samples on
    both sides, and the cyclic pair (only read through the difference) may be anywhere."""
    V = [Value("input", (), 0.0), Value("input", (), 1.0), Value("sub", (1, 0)), Value("abs", (2,)),
         Value("const", (), 1e-4), Value("lt", (3, 4), kind="mask"), Value("const", (), 1.0),
         Value("select", (5, 6, 2)), Value("sin", (1,)), Value("sin", (0,)), Value("sub", (8, 9)),
         Value("div", (10, 7)), Value("const", (), 1.0), Value("select", (5, 12, 11))]
    prog = Program(tuple(V), {"tau": (13,), "V": (3,)}, 2)
    lo, hi = np.array([-0.1, -0.5]), np.array([0.1, 0.5])       # column 0: d = y1 - y0; column 1: y1
    assert thresholds(prog, lo, hi, {0: 1})[0] == {1e-4, -1e-4}
    out = single_precision_bound(prog, lo=lo, hi=hi, differences={0: 1})
    assert out["tau"] and out["sided_boxes"] > 0 and out["tau"][0] < 1e-2
    rng = np.random.default_rng(0)
    d = np.concatenate([rng.uniform(-0.1, 0.1, 5000), 1e-4 * rng.uniform(0.5, 3.0, 5000)])
    y1 = rng.uniform(-0.5, 0.5, d.size)
    Y = np.stack([y1 - d, y1], axis=1).astype(np.float32)
    from lmict.codegen.kernel import single_program

    tf = single_program(prog).evaluate(Y, "single")["tau"][:, 0].astype(float)
    td = prog.evaluate(Y.astype(float), "double")["tau"][:, 0]
    dd = Y[:, 1].astype(float) - Y[:, 0].astype(float)
    ef = (Y[:, 1] - Y[:, 0]).astype(np.float32)
    same = (np.abs(ef) < np.float32(1e-4)) == (np.abs(dd) < 1e-4)
    assert np.max(np.abs(tf - td)[same]) <= out["tau"][0]
