"""The relaxations of (12): each certifies, its claims hold on the true plant, the conic assembly equals the
textbook LMIs, and a refused size names options that exist and work."""

from __future__ import annotations

from dataclasses import replace

import cvxpy as cp
import numpy as np
import pytest

from lmict.cli import build_parser
from lmict.symbolic.design.certificate import formulation_of, half_widths_for
from lmict.symbolic.design.controller import Controller
from lmict.symbolic.design.formulation import MAX_LMIS, formulation_for
from lmict.symbolic.design.lmis import build_lmis, cvxpy_algebra
from lmict.symbolic.design.sdp import solve_conic, unsvec_x
from lmict.symbolic.design.solve import _scaled_problem, input_bound, scaling
from lmict.symbolic.design.synthesis import synthesize
from lmict.symbolic.errors import ProblemSizeError
from lmict.symbolic.library import plants
from lmict.symbolic.pipeline import polytope_of


@pytest.fixture(scope="module")
def pendubot():
    problem = plants.problem("pendubot")
    return problem, polytope_of(problem)


@pytest.mark.parametrize("relaxation", ["tuan", "wang", "input", "common"])
def test_each_relaxation_certifies_and_holds_on_the_true_plant(pendubot, relaxation, claims_hold):
    """pendubot: p = 4 and B depends on one premise, so 'input' schedules 2 gains and 'common' one."""
    problem, poly = pendubot
    spec = replace(problem.spec, relaxation=relaxation)
    design = synthesize(poly, spec)
    assert design.certificate.certified, design.certificate.notes
    f = design.formulation
    assert f.kind == relaxation
    assert f.r_gains == {"tuan": 16, "wang": 16, "input": 2, "common": 1}[relaxation]
    assert len(design.M) == f.r_gains
    claims_hold(Controller(design), k=4000, seed=11)


def test_auto_says_what_it_chose_and_why(pendubot):
    problem, poly = pendubot
    f = formulation_of(poly, problem.spec)
    assert problem.spec.relaxation == "auto" and f.kind == "tuan" and f.reason.startswith("auto:")
    big = formulation_for("auto", 9, (8,), "double_cartpole")
    assert big.kind == "input" and "Tuan would need 262144 LMIs" in big.reason
    assert formulation_for("auto", 9, tuple(range(9)), "x").kind == "common"


def test_refused_size_names_options_that_exist_and_work():
    with pytest.raises(ProblemSizeError) as err:
        formulation_for("tuan", 9, (8,), "double_cartpole")
    msg = str(err.value)
    named = [w for w in ("wang", "input", "common", "auto") if w in msg.split("use --relaxation", 1)[1]]
    assert set(named) >= {"input", "common", "auto"}
    parser = build_parser()
    for option in named:
        args = parser.parse_args(["design", "double_cartpole", "--relaxation", option])
        assert args.relaxation == option
        assert formulation_for(option, 9, (8,), "double_cartpole").n_stability() <= MAX_LMIS
    with pytest.raises(ProblemSizeError, match="--commanded.*--factorization FILE.py:FUNC"):
        formulation_for("auto", 13, (0,), "huge")
    for flag in ("--commanded", "--factorization"):
        assert flag in parser.format_help() or any(flag in a.format_help()
                                                     for a in parser._subparsers._group_actions[0].choices.values())


def test_size_is_checked_before_the_bounding(monkeypatch):
    """The refusal of a too-large relaxation comes before the (expensive) rigorous bounding."""
    from lmict.symbolic import pipeline

    def no_bounding(*_a, **_k):
        raise AssertionError("bounded before the size check")

    monkeypatch.setattr(pipeline, "bound_sector", no_bounding, raising=False)
    problem = plants.problem("double_cartpole")
    problem = replace(problem, spec=replace(problem.spec, relaxation="tuan"))
    with pytest.raises(ProblemSizeError, match="262144 stability LMIs"):
        polytope_of(problem)


@pytest.mark.parametrize("name,relaxation", [("cartpole", "tuan"), ("cartpole", "wang"), ("pendubot", "wang")])
def test_conic_assembly_equals_the_textbook_lmis(name, relaxation):
    """Same problem, two independent statements: lmict's vectorized clarabel assembly and the paper's LMIs
    written block by block in cvxpy (lmis.build_lmis).  Maximizing trace X gives the same optimum."""
    problem = plants.problem(name)
    poly = polytope_of(problem)
    spec = replace(problem.spec, relaxation=relaxation)
    f = formulation_of(poly, spec)
    mu, _ = input_bound(poly, spec)
    hw = half_widths_for(poly, spec)
    d, su = scaling(poly, mu)
    pr = _scaled_problem(poly, spec, f, mu, hw, frozenset(), d, su)
    eps = 1e-6
    sol = solve_conic(pr, frozenset(), eps, "trace", d, su)
    assert sol.status == "solved"
    X1 = unsvec_x(sol.x[:pr.nX], pr.n2)
    t1 = float(np.sum(d ** 2 * np.diag(X1)))

    n2, m, r = pr.n2, pr.m, f.r_gains
    X = cp.Variable((n2, n2), symmetric=True)
    M = [cp.Variable((m, n2)) for _ in range(r)]
    lmis = build_lmis(cvxpy_algebra(), list(pr.A), list(pr.B), X, M, alpha=pr.alpha, relaxation=relaxation,
                      mu=None if pr.mu is None else list(pr.mu), x0=pr.x0, outputs=pr.outputs,
                      box_halfwidths=pr.in_box)
    cons = []
    for lmi in lmis:
        S = lmi.matrix
        k = S.shape[0]
        cons.append(S >> (eps if lmi.strict else eps * 1e-3) * np.eye(k))
    prob = cp.Problem(cp.Maximize(cp.sum(cp.multiply(d ** 2, cp.diag(X)))), cons)
    prob.solve(solver=cp.CLARABEL)
    assert prob.status == "optimal"
    for lmi in lmis:                                     # >> saw the symmetric part: the blocks are symmetric
        S = np.asarray(lmi.matrix.value)
        assert np.allclose(S, S.T, atol=1e-9)
    t2 = float(prob.value)
    assert abs(t1 - t2) <= 1e-5 * max(1.0, abs(t2)), (t1, t2)
