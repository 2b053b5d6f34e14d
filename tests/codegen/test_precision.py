"""The rigorous single-vs-double analysis (lmict.symbolic.machine.rounding) on small programs written by hand."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from lmict.symbolic.library import plants

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from replay import mp_replay  # noqa: E402

from lmict.symbolic.machine.errorrules import _analyse
from lmict.symbolic.machine.program import Program, Value
from lmict.symbolic.machine.rounding import single_precision_bound, thresholds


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
    from lmict.symbolic.machine.program import single_program

    tf = single_program(prog).evaluate(Y, "single")["tau"][:, 0].astype(float)
    td = prog.evaluate(Y.astype(float), "double")["tau"][:, 0]
    dd = Y[:, 1].astype(float) - Y[:, 0].astype(float)
    ef = (Y[:, 1] - Y[:, 0]).astype(np.float32)
    same = (np.abs(ef) < np.float32(1e-4)) == (np.abs(dd) < 1e-4)
    assert np.max(np.abs(tf - td)[same]) <= out["tau"][0]


GROUPED = [pytest.param(p, marks=pytest.mark.xdist_group(p)) for p in sorted(plants.LIBRARY)]


@pytest.mark.parametrize("name", GROUPED)
def test_the_double_bound_holds_against_a_60_digit_replay(name, library_controllers):
    """|tau_C - tau_exact| <= the proved bound at states of the box, tau_C from the program as the C computes it
    (bit for bit: test_sources) and tau_exact from mpmath; the bound is a claim rounded up (3 digits)."""
    from lmict.codegen.states import box_states
    from lmict.symbolic.machine.floating import law_program
    from lmict.symbolic.machine.rounding import double_precision_bound

    ctrl = library_controllers[name]
    prog = law_program(ctrl)
    b = double_precision_bound(prog, ctrl)
    assert b["tau"] is not None and all(0 < t < 1e-6 for t in b["tau"]), b
    X = box_states(ctrl, 40, seed=int.from_bytes(os.urandom(4), "little"))
    got = prog.evaluate(X, "double")
    for k, x in enumerate(X):
        ex = mp_replay(prog, [float(v) for v in x])
        for j, t in enumerate(ex["tau"]):
            assert abs(float(got["tau"][k, j]) - float(t)) <= b["tau"][j], (name, x)
        assert abs(float(got["V"][k, 0]) - float(ex["V"][0])) <= b["V"]


@pytest.mark.needs_cc
def test_the_compiled_c_is_the_replayed_program(lib, ctrl):
    """The replay that the bound is checked on is what the compiled C returns (so the bound covers the C)."""
    from lmict.codegen.states import box_states
    from lmict.symbolic.machine.floating import law_program

    X = box_states(ctrl, 2000, seed=3)
    tau_c, status = lib.control_batch(X)
    tau_p = law_program(ctrl).evaluate(X, "double")["tau"]
    assert np.all(np.asarray(status) >= 0)
    assert np.array_equal(np.asarray(tau_c).reshape(tau_p.shape), tau_p)


@pytest.mark.parametrize("name", GROUPED)
def test_the_readme_quotes_each_library_designs_rounding_claim(name, library_controllers):
    """The README's table of proved rounding bounds is what lmict proves for each suggested design."""
    import re

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    rows = {m[0]: (m[1], m[2]) for m in re.findall(r"^\| (\w+) \| ([0-9.e, +-]+) \| ([0-9.e+-]+) \|$", readme, re.M)}
    assert set(rows) == set(plants.LIBRARY)
    claim = library_controllers[name].design.certificate.rounding
    assert claim.ok
    tau, ultimate = rows[name]
    assert tau == ", ".join(f"{t:.3g}" for t in claim.tau) and ultimate == f"{claim.ultimate:.3g}"
