"""Analysis of given gains (no solver): a composed candidate certifies, a bad one is refused."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lmict import Controller, analyze, compose, synthesize
from lmict.symbolic.design.certificate import certified_mu
from lmict.symbolic.design.lmis import ConstraintGroup
from lmict.symbolic.errors import DesignSpecError
from lmict.symbolic.library import plants
from lmict.symbolic.pipeline import polytope_of

K = 2


@pytest.fixture(scope="module")
def chain():
    """The 2-cart chain (p = 4), and the one-cart design placed on each copy."""
    whole = plants.chain_problem(K)
    poly = polytope_of(whole)
    mu, _ = certified_mu(poly, whole.spec.tau_max)
    one = plants.chain_problem(1)
    sub = synthesize(polytope_of(one), replace(one.spec, mu=min(mu)))
    assert sub.certificate.certified
    renames = [{name: name[:-1] + str(i + 1) for name in (*sub.polytope.sector.inversion.state_names, "x1")}
               for i in range(K)]
    X, F = compose(poly, [(sub, r) for r in renames])
    return whole, poly, sub, X, F, renames


def test_chain_has_the_nonlinearities_of_its_copies(chain):
    whole, poly, *_ = chain
    assert poly.sector.p == 2 * K and poly.r == 2 ** (2 * K)


def test_a_composed_candidate_is_certified_by_analysis(chain, claims_hold):
    whole, poly, sub, X, F, _ = chain
    d = analyze(poly, whole.spec, X, [F])
    cert = d.certificate
    assert cert.certified and cert.verified and cert.ellipsoid_in_box and cert.input_limit_guaranteed
    assert len([c for c in cert.checks if c.group == ConstraintGroup.STABILITY]) == poly.r     # one per vertex
    claims_hold(Controller(d))                    # dV/dt <= -2 alpha V and |tau| <= tau_max on the true chain


def test_analysis_refuses_what_does_not_hold(chain):
    whole, poly, sub, X, F, _ = chain
    assert not analyze(poly, whole.spec, X, [0.0 * F]).certificate.verified      # open loop: unstable
    assert not analyze(poly, whole.spec, X, [-F]).certificate.verified
    big = analyze(poly, whole.spec, 100.0 * X, [F]).certificate                  # ellipsoid leaves the box
    assert not big.certified and not big.ellipsoid_in_box


@pytest.mark.parametrize("mutate,phrase", [
    (lambda X, F: (X[:-1, :-1], [F]), r"must be 8 x 8, got shape \(7, 7\)"),
    (lambda X, F: ("abc", [F]), "arrays of numbers"),
    (lambda X, F: (X + np.triu(np.full_like(X, 1e-9), 1), [F]), "exactly symmetric"),
    (lambda X, F: (-X, [F]), "positive definite"),
    (lambda X, F: (X, [F, F]), "needs 1 finite gain"),
    (lambda X, F: (X, [np.full_like(F, np.nan)]), "needs 1 finite gain"),
    (lambda X, F: (np.where(X == X.max(), np.inf, X), [F]), "NaN or infinite"),
    (lambda X, F: (np.full_like(X, np.nan), [F]), "NaN or infinite"),
])
def test_bad_candidates_are_named_errors(chain, mutate, phrase):
    whole, poly, sub, X, F, _ = chain
    Xb, Fb = mutate(X.copy(), F.copy())
    with pytest.raises(DesignSpecError, match=phrase):
        analyze(poly, whole.spec, Xb, Fb)


def test_compose_refuses_gaps_and_overlaps(chain):
    whole, poly, sub, X, F, renames = chain
    with pytest.raises(DesignSpecError, match="no part covers"):
        compose(poly, [(sub, renames[0])])
    with pytest.raises(DesignSpecError, match="covers a coordinate"):
        compose(poly, [(sub, renames[0]), (sub, renames[0])])
    with pytest.raises(DesignSpecError, match="does not have"):
        compose(poly, [(sub, {**renames[0], "e_theta1": "e_bogus"}), (sub, renames[1])])


def test_a_design_too_large_to_assemble_is_refused_before_it_is_built():
    """p = 12 with 24 states: 4,096 LMIs of size 24 would need tens of GiB in the conic assembly; the
    design says so (and names the analysis) instead of running out of memory."""
    from lmict.symbolic.design.formulation import Formulation
    from lmict.symbolic.design.sdp import MAX_CONSTRUCTION_BYTES, construction_bytes
    from lmict.symbolic.errors import ProblemSizeError

    assert construction_bytes(Formulation("common", (), 12), 24, 6) > MAX_CONSTRUCTION_BYTES
    assert construction_bytes(Formulation("input", (0,), 9), 6, 1) < MAX_CONSTRUCTION_BYTES / 10
    whole = plants.chain_problem(5)                                       # p = 10, 20 states: too large too
    with pytest.raises(ProblemSizeError, match="lmict.analyze"):
        synthesize(polytope_of(whole), whole.spec)
