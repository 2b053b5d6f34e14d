"""References checked at every instant (issue 15): the Hermite interpolant, its enclosures, expressions,
and what the certificate claims along a reference with a residual."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from lmict.symbolic.errors import InfeasibleReferenceError, SimulationError
from lmict.symbolic.library import plants
from lmict.symbolic.pipeline import design_tracking
from lmict.symbolic.tracking.design import TrackingController, TrackingProblem
from lmict.symbolic.tracking.refcheck import (
    ExpressionReference,
    ReferenceClassError,
    ReferenceEnclosure,
    _programs,
    enclose_reference,
    hermite_function,
    reference_claim,
)
from lmict.symbolic.tracking.reference import Reference, check_reference, plan_move
from lmict.symbolic.tracking.simulation import simulate_tracking

RANGES = {"qd_theta": 0.1, "dqd_theta": 0.5, "ddqd_theta": 2.0, "dqd_x": 0.5}


@pytest.fixture(scope="module")
def tp():
    return TrackingProblem(plants.problem("cartpole"), RANGES)


@pytest.fixture(scope="module")
def move(tp):
    return plan_move(tp.inversion, [0, 0, 0, 0], [0, 0.3, 0, 0], 2.0, ranges=tp.ranges, tau_max=[10.0])


def test_the_hermite_piece_meets_its_samples_and_reproduces_quintics():
    """At s = 0 and 1 the piece has the samples' q, dq, ddq; dq is q's derivative; a quintic is reproduced."""
    f = hermite_function(3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        h = float(rng.uniform(1e-4, 0.1))
        c = rng.standard_normal((6, 3))                       # q(t) = sum c_j t^j on [0, h]

        def poly(t, k=0, c=c):
            out = np.zeros(3)
            for j in range(k, 6):
                out += c[j] * np.prod(np.arange(j, j - k, -1)) * t ** (j - k)
            return out

        ends = [poly(0, 0), poly(0, 1), poly(0, 2), poly(h, 0), poly(h, 1), poly(h, 2)]
        for s in (0.0, 0.3, 0.71, 1.0):
            got = [np.array(v, dtype=float).ravel() for v in f(s, h, *ends)]
            want = [poly(s * h, k) for k in range(3)]
            for g, w, k in zip(got, want, range(3), strict=True):
                assert np.allclose(g, w, rtol=1e-9, atol=1e-9 * h ** -k), (s, k)
    s, hh = ca.SX.sym("s"), ca.SX.sym("h")
    syms = [ca.SX.sym(f"p{i}", 3) for i in range(6)]
    q, dq, ddq = f(s, hh, *syms)
    g = ca.Function("g", [s, hh, *syms], [ca.jacobian(q, s) / hh - dq, ca.jacobian(dq, s) / hh - ddq])
    r1, r2 = (np.abs(np.array(v, dtype=float)).max() for v in g(0.37, 0.01, *[rng.standard_normal(3)
                                                                             for _ in range(6)]))
    assert r1 <= 1e-9 and r2 <= 1e-6


def test_the_enclosures_contain_the_interpolant_at_dense_points(tp, move):
    """Sound, not sampled: the residual, defect and every reference symbol of the interpolant at 64 points of
    every piece lie inside what was proved for every t."""
    inv = tp.inversion
    enc = enclose_reference(inv, move, tp.ranges)
    assert enc.pieces >= move.t.size - 1 and enc.residual_rel <= 1e-8
    f = hermite_function(inv.n)
    h = move.dt
    s = np.linspace(0, 1, 64)
    K = move.t.size - 1
    S = np.tile(s, K)
    idx = np.repeat(np.arange(K), s.size)
    ends = [move.q[idx], move.dq[idx], move.ddq[idx], move.q[idx + 1], move.dq[idx + 1], move.ddq[idx + 1]]
    Q, V, A = (np.array(v, dtype=float).T for v in f.map(S.size)(S[None, :], h, *[e.T for e in ends]))
    from lmict.symbolic.tracking.reference import _unactuated_residual

    r = np.array(_unactuated_residual(inv).map(S.size)(np.hstack([Q, V]).T, A.T)[0], dtype=float)
    assert np.abs(r).max() <= enc.residual
    rho = np.hstack([Q, V, A[:, list(inv.cols_c)]])
    for i, nm in enumerate(inv.ref_names):
        lo, hi = enc.ranges[nm]
        assert lo <= rho[:, i].min() and rho[:, i].max() <= hi, nm
    assert enc.ranges["qd_x"][1] >= 0.3 - 1e-12


def test_a_reference_feasible_at_its_samples_but_not_between_them_is_refused(tp, move):
    """Every 250th sample of a feasible move: feasible at the samples (and consistent to a loose tolerance), not
    between them; every 50th is proved feasible between them too (the quintic interpolant is that good)."""
    inv = tp.inversion
    k = slice(0, None, 250)
    coarse = Reference(move.t[k], move.q[k], move.dq[k], move.ddq[k])
    check_reference(inv, coarse, consistency_tol=1.0, rigorous=False)      # the samples alone pass
    with pytest.raises(InfeasibleReferenceError, match="not feasible between its samples.*misses by at least"):
        check_reference(inv, coarse, consistency_tol=1.0)
    loose = check_reference(inv, coarse, consistency_tol=1.0, between_tol=1e-2).enclosure   # a looser bound
    assert 1e-4 < loose.residual_rel <= 1e-2
    k = slice(0, None, 50)
    every50 = Reference(move.t[k], move.q[k], move.dq[k], move.ddq[k])
    enc = check_reference(inv, every50, consistency_tol=0.1).enclosure
    assert enc.residual_rel <= 1e-4 and enc.pieces >= move.t[k].size - 1
    tight = check_reference(inv, every50, consistency_tol=0.1, between_tol=1e-8).enclosure
    assert tight.residual_rel <= 1e-8 and tight.pieces > enc.pieces       # proved by splitting pieces


def test_a_reference_that_leaves_its_class_between_samples_is_refused(tp, move):
    """The class's end at the samples' largest pole angle: the interpolant is not provably inside."""
    inv = tp.inversion
    top = float(move.q[:, 0].max())
    check_reference(inv, move, {**tp.ranges, "qd_theta": (-0.1, top)}, rigorous=False)
    with pytest.raises(ReferenceClassError, match="qd_theta"):
        check_reference(inv, move, {**tp.ranges, "qd_theta": (-0.1, top)})


def test_expression_references_are_checked_exactly(tp):
    """The cart cruising with the pole upright is feasible exactly (residual 0 for every t); a cart
    swinging sinusoidally is not, and the refusal is a proof (its midpoint value misses)."""
    inv = tp.inversion
    t = ca.SX.sym("t")
    cruise = ExpressionReference(t, ca.vertcat(0 * t, 0.2 * t), 2.0)
    enc = enclose_reference(inv, cruise, tp.ranges)
    assert enc.residual == 0.0 and enc.accel == (0.0,) and enc.kind.startswith("CasADi")
    assert enc.ranges["dqd_x"] == (0.2, 0.2)
    ref = cruise.samples(1e-3)
    assert ref.t.size == 2001 and np.allclose(ref.q[:, 1], 0.2 * ref.t) and np.all(ref.dq[:, 1] == 0.2)
    check_reference(inv, ref, tp.ranges)
    wobble = ExpressionReference(t, ca.vertcat(0 * t, 0.1 * ca.sin(3 * t)), 2.0)
    with pytest.raises(InfeasibleReferenceError, match=r"misses by at least .* at t = "):
        enclose_reference(inv, wobble)
    fast = ExpressionReference(t, ca.vertcat(0 * t, 0.6 * t), 1.0)
    with pytest.raises(ReferenceClassError, match="dqd_x"):
        enclose_reference(inv, fast, tp.ranges)
    y = ca.SX.sym("y")
    with pytest.raises(InfeasibleReferenceError, match="depend on"):
        ExpressionReference(t, ca.vertcat(y * t, t), 1.0)
    for bad in (float("nan"), -1.0, 1e9):
        with pytest.raises(InfeasibleReferenceError, match="duration"):
            ExpressionReference(t, ca.vertcat(t, t), bad)
    with pytest.raises(InfeasibleReferenceError, match="coordinates"):
        enclose_reference(inv, ExpressionReference(t, t, 1.0))


def test_the_plain_extension_is_used_for_non_smooth_functions():
    """|s - 0.3| has no second derivative at 0.3: the Taylor form would be wrong there, so it is not used."""
    s, p = ca.SX.sym("s"), ca.SX.sym("p")
    progs = _programs(ca.fabs(s - 0.3) + p, p, s, p)
    assert not progs.smooth
    lo, hi, _ = progs.taylor.evaluate(np.array([[0.0, 0.5, 0.0]]), np.array([[1.0, 0.5, 0.0]]))
    assert lo[0, 0] <= 0.0 and hi[0, 0] >= 0.7
    smooth = _programs(ca.sin(s) + p, p, s, p)
    assert smooth.smooth
    lo, hi, _ = smooth.taylor.evaluate(np.array([[0.0, 0.5, 0.0]]), np.array([[1.0, 0.5, 0.0]]))
    assert lo[0, 0] <= 0.0 and hi[0, 0] >= np.sin(1.0)


def test_the_claim_bounds_the_perturbation_and_refuses_one_too_large(tp):
    """W bounds ||P^(1/2) Pi [0; delta]|| over the defect's box (checked at its corners and inside), and a
    defect the decay rate cannot absorb, or an enclosure outside the design's class, is refused; the
    simulation's bound takes W / alpha."""
    inv = tp.inversion
    d = design_tracking(tp)
    ctrl = TrackingController(d)
    inside = {nm: (0.0, 0.0) for nm in inv.ref_names}
    enc = ReferenceEnclosure(1e-3, 1e-3, 0.0, (0.02,), inside, 1, "test")
    claim = reference_claim(ctrl, enc)
    rng = np.random.default_rng(3)
    L = np.linalg.cholesky(d.P)
    for delta in np.concatenate([[[-0.02], [0.02]], rng.uniform(-0.02, 0.02, (100, 1))]):
        w = np.zeros(2 * inv.n)
        w[inv.n + inv.cols_r[0]] = delta[0]
        assert np.linalg.norm(L.T @ (inv.Pi @ w)) <= claim.w
    assert claim.ratio == claim.w / d.spec.alpha and "stays in it" in str(claim)
    with pytest.raises(InfeasibleReferenceError, match="W / alpha"):
        reference_claim(ctrl, ReferenceEnclosure(1.0, 1.0, 0.0, (1e3,), inside, 1, "test"))
    with pytest.raises(InfeasibleReferenceError, match="not finite"):
        reference_claim(ctrl, ReferenceEnclosure(1.0, 1.0, 0.0, (np.nan,), inside, 1, "test"))
    for nm, bad in (("dqd_x", (0.0, 3.0)), ("qd_theta", (-np.inf, 0.0)), ("qd_x", (0.0, np.nan))):
        with pytest.raises(ReferenceClassError, match=nm):
            reference_claim(ctrl, ReferenceEnclosure(0.0, 0.0, 0.0, (0.0,), {**inside, nm: bad}, 1, "test"))
    far = {**inside, "qd_x": (1e300, 1e300)}                        # x is cyclic: feasible, but not computable
    with pytest.raises(InfeasibleReferenceError, match="qd_x reaches 1e.300.*resolves the error e_x"):
        reference_claim(ctrl, ReferenceEnclosure(0.0, 0.0, 0.0, (0.0,), far, 1, "test"))
    reference_claim(ctrl, ReferenceEnclosure(0.0, 0.0, 0.0, (0.0,), {**inside, "qd_x": (1e3, 1e3)}, 1, "test"))
    with pytest.raises(ReferenceClassError, match="enclosed in None"):
        reference_claim(ctrl, ReferenceEnclosure(0.0, 0.0, 0.0, (0.0,), {}, 1, "test"))
    ref = Reference(np.arange(5) * 1e-3, np.zeros((5, 2)), np.zeros((5, 2)), np.zeros((5, 2)))
    for bad in (-1e-3, 2.0, float("nan"), [0.0, 0.0], "x", [[0.1]] * 3):
        with pytest.raises(SimulationError, match="w_over_alpha"):
            simulate_tracking(ctrl, [ref], np.zeros((1, 4)), w_over_alpha=bad)
    run = simulate_tracking(ctrl, [ref, ref], np.zeros((2, 4)), np.array([0, 1]), w_over_alpha=[0.0, 0.5])
    assert run.n_violations == 0                                   # on the reference from zero error


def test_only_twice_differentiable_expressions_are_references():
    """fabs, floor, if_else, fmin, atan2: their CasADi derivatives miss kinks and jumps (a cart at
    0.1 |t - 1| would be 'proved' with velocity sign(t - 1) and acceleration 0), so they are refused."""
    t = ca.SX.sym("t")
    for bad in (0.1 * ca.fabs(t - 1.0005), 0.3 * ca.floor(t), ca.if_else(t < 1, 0, 0.3), ca.fmin(t, 0.5),
                ca.atan2(t - 1, -1.0)):
        with pytest.raises(InfeasibleReferenceError, match="twice continuously differentiable"):
            ExpressionReference(t, ca.vertcat(0 * t, bad), 2.0)
    ExpressionReference(t, ca.vertcat(0 * t, ca.atan(t) + ca.sqrt(1 + t * t)), 2.0)      # smooth: accepted


def test_a_singularity_inside_a_piece_splits_it_instead_of_ending_the_check(tp):
    """A piece whose plain enclosure meets cos(theta) = 0 (theta in [0.2, 1.2] < pi/2) is split, not
    refused; a reference that reaches the singularity is refused by name."""
    inv = tp.inversion
    Q, V, A = np.array([[0.2, 0.0], [1.2, 1.0]]), np.array([[0.01, 0.0], [0.0, 2.0]]), np.zeros((2, 2))
    enc = enclose_reference(inv, Reference(np.array([0.0, 0.5]), Q, V, A), feasibility_tol=np.inf)
    lo, hi = enc.ranges["qd_theta"]
    assert enc.pieces > 1 and 0.1 <= lo <= 0.2 and 1.2 <= hi <= 1.3                # sound and not far off
    t = ca.SX.sym("t")
    with pytest.raises(InfeasibleReferenceError, match="not finite or leave their domain"):
        enclose_reference(inv, ExpressionReference(t, ca.vertcat(t, 0 * t), 2.0), feasibility_tol=np.inf)


def test_hostile_arguments_are_named_errors(tp, move):
    inv = tp.inversion
    t = ca.SX.sym("t")
    cruise = ExpressionReference(t, ca.vertcat(0 * t, 0.2 * t), 1.0)
    for tol in (-1.0, float("nan"), "1e-8", True, None):
        with pytest.raises(InfeasibleReferenceError, match="feasibility_tol"):
            enclose_reference(inv, cruise, feasibility_tol=tol)
    for ranges, phrase in (({"qd_x": (1.0, -1.0)}, "lo <= hi"), ({"qd_x": (0.0, float("nan"))}, "lo <= hi"),
                           ({"qd_x": "ab"}, "two numbers"), ({"qd_x": 3}, "two numbers"), ([("qd_x", 1)], "map"),
                           ({"bogus": (0, 1)}, "not a reference symbol")):
        with pytest.raises(ReferenceClassError, match=phrase):
            enclose_reference(inv, cruise, ranges)
    for dt in (0.0, -1e-3, float("nan"), "1e-3", True, 1e-12):
        with pytest.raises(InfeasibleReferenceError, match="dt"):
            cruise.samples(dt)
    for dur in (True, float("inf"), 2e4, "1"):
        with pytest.raises(InfeasibleReferenceError, match="duration"):
            ExpressionReference(t, ca.vertcat(t, t), dur)
    with pytest.raises(InfeasibleReferenceError, match="not finite"):
        enclose_reference(inv, ExpressionReference(t, ca.vertcat(0 * t, ca.inf + 0 * t), 1.0))
    with pytest.raises(InfeasibleReferenceError, match="cannot enclose"):
        ExpressionReference(t, ca.vertcat(0 * t, ca.erf(t)), 1.0)
    for k in (0, -3, 2.5, True):
        with pytest.raises(InfeasibleReferenceError, match="pieces"):
            enclose_reference(inv, cruise, pieces=k)
    with pytest.raises(InfeasibleReferenceError, match="Reference or an ExpressionReference"):
        enclose_reference(inv, {"t": [0, 1]})
    odd = ExpressionReference(t, ca.vertcat(0 * t, 0.2 * t), 1.0005).samples(1e-3)
    assert odd.t.size == 1001 and odd.t[-1] == 1.0              # samples inside what is proved


def test_track_takes_an_expression_reference_from_a_python_function(tmp_path, capsys):
    """`--reference FILE.py:FUNC`: checked exactly before the design, tracked, the claim in the JSON; a function
    that returns something else, or raises, is one clear line."""
    import json

    from lmict.cli import main

    (tmp_path / "refs.py").write_text(
        "import casadi as ca\nfrom lmict.symbolic.tracking.refcheck import ExpressionReference\n\n"
        "def cruise():\n    t = ca.SX.sym('t')\n    return ExpressionReference(t, ca.vertcat(0 * t, 0.2 * t), 1.0)\n\n"
        "def wobble():\n    t = ca.SX.sym('t')\n"
        "    return ExpressionReference(t, ca.vertcat(0 * t, 0.1 * ca.sin(3 * t)), 1.0)\n\n"
        "def wrong():\n    return [1, 2]\n\n"
        "def broken():\n    raise RuntimeError('oops')\n")
    out = tmp_path / "o.json"
    assert main(["track", "cartpole", "-n", "6", "--refs", "0", "--reference", f"{tmp_path / 'refs.py'}:cruise",
                 "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "CasADi expressions of t" in text and "Monte Carlo: 6 runs" in text and "0 violations" in text
    got = json.loads(out.read_text())
    # an exact reference leaves no residual: W is the law's proved rounding omega alone (tiny, not 0)
    assert got["reference_check"]["enclosure"]["residual"] == 0.0
    assert 0.0 < got["reference_claim"]["W"] <= 1e-4 * got["reference_claim"]["alpha"]
    for func, phrase in (("wobble", "misses by at least"), ("wrong", "not an lmict.symbolic.tracking.refcheck"),
                         ("broken", "RuntimeError: oops"), ("missing", "no function 'missing'")):
        assert main(["track", "cartpole", "-n", "0", "--reference", f"{tmp_path / 'refs.py'}:{func}"]) == 2
        err = capsys.readouterr().err
        assert phrase in err and "Traceback" not in err, err


def _interpolant_dq(ref: Reference, j: int, s) -> list:
    """The interpolant's dq_j at s (a Fraction) of every piece, in exact rational arithmetic (the module docstring's
    formulas on the samples as the doubles they are)."""
    from fractions import Fraction

    out = []
    for k in range(ref.t.size - 1):
        h = Fraction(ref.t[k + 1]) - Fraction(ref.t[k])
        q0, v0, a0, q1, v1, a1 = (Fraction(float(a[i, j])) for i in (k, k + 1) for a in (ref.q, ref.dq, ref.ddq))
        D, hh = q1 - q0, h * h / 2
        c1, c2 = h * v0, hh * a0
        c3 = 10 * D - h * (6 * v0 + 4 * v1) - hh * (3 * a0 - a1)
        c4 = -15 * D + h * (8 * v0 + 7 * v1) + hh * (3 * a0 - 2 * a1)
        c5 = 6 * D - 3 * h * (v0 + v1) - hh * (a0 - a1)
        out.append((c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))) / h)
    return out


def test_a_coordinate_far_from_its_origin_keeps_the_verdict_and_the_rounding_of_its_samples_is_named(tp):
    """Issue 22.4: the cart 1e12 m from its origin (x enters neither M nor N).  A feasible reference whose samples
    are exact there (a cruise at 0.25 m/s, h = 2^-10 s; a rest) gets the verdict it gets at the origin, with the
    same bounds; the law's refusal to resolve the error there is reference_claim's, by name.  The planned move
    written at 1e12 m has its positions rounded to 1.2e-4 m: the interpolant of those samples really leaves the
    class (dq_x = 0.58 > 0.5, exactly, in rationals), so it stays refused, and the refusal names that rounding;
    an infeasible reference near the origin is refused without that note."""
    from fractions import Fraction

    inv = tp.inversion
    k, h = 3001, 2.0**-10
    t = h * np.arange(k)
    zero = np.zeros(k)
    verdicts, cruise = {}, {}
    for shift in (0.0, 1e12):
        x = shift + 0.25 * t                                  # exact: 1e12 is a multiple of 2^-13, steps 2^-12
        assert np.all(np.diff(x) == 2.0**-12)
        cruise[shift] = Reference(t, np.column_stack([zero, x]), np.column_stack([zero, zero + 0.25]),
                                  np.zeros((k, 2)))
        rest = Reference(t, np.column_stack([zero, zero + shift]), np.zeros((k, 2)), np.zeros((k, 2)))
        e, r = (check_reference(inv, ref, tp.ranges).enclosure for ref in (cruise[shift], rest))
        assert e.ranges["qd_x"][0] <= shift <= shift + 0.25 * t[-1] <= e.ranges["qd_x"][1]
        verdicts[shift] = (e.residual, e.accel, e.pieces, {nm: v for nm, v in e.ranges.items() if nm != "qd_x"},
                           r.residual, r.accel)
        tt = ca.SX.sym("t")
        expr = enclose_reference(inv, ExpressionReference(tt, ca.vertcat(0 * tt, shift + 0.2 * tt), 2.0), tp.ranges)
        assert expr.residual == 0.0 and expr.accel == (0.0,) and expr.ranges["dqd_x"] == (0.2, 0.2)
    assert verdicts[0.0] == verdicts[1e12]
    assert verdicts[0.0][0] <= 1e-10

    d = design_tracking(tp)
    ctrl = TrackingController(d)
    near, far = (check_reference(inv, cruise[shift], tp.ranges).enclosure for shift in (0.0, 1e12))
    assert reference_claim(ctrl, near).w <= 1e-6
    with pytest.raises(InfeasibleReferenceError, match=r"not certified in double precision: qd_x reaches 1e\+12"):
        reference_claim(ctrl, far)

    move = plan_move(inv, [0, 0, 0, 0], [0, 0.3, 0, 0], 2.0, ranges=tp.ranges, tau_max=[10.0])
    shifted = Reference(move.t, move.q + [0.0, 1e12], move.dq, move.ddq)
    check_reference(inv, shifted, tp.ranges, rigorous=False)            # the samples themselves pass
    with pytest.raises(ReferenceClassError, match=r"dqd_x = 0\.58.*x reaches 1e\+12, where doubles are 0\.000122 "
                                                  r"apart.*shift x's origin"):
        check_reference(inv, shifted, tp.ranges)
    assert max(_interpolant_dq(shifted, 1, Fraction(1, 2))) > 0.58           # genuinely outside [-0.5, 0.5]
    assert max(abs(v) for v in _interpolant_dq(move, 1, Fraction(1, 2))) < 0.5
    with pytest.raises(InfeasibleReferenceError, match=r"misses by at least .*x reaches 1e\+09.*shift x's origin"):
        check_reference(inv, Reference(move.t, move.q + [0.0, 1e9], move.dq, move.ddq), tp.ranges)
    coarse = Reference(move.t[::250], move.q[::250], move.dq[::250], move.ddq[::250])
    with pytest.raises(InfeasibleReferenceError, match="misses by at least") as err:
        check_reference(inv, coarse, consistency_tol=1.0)
    assert "doubles are" not in str(err.value) and "sample it finer" in str(err.value)
