"""The link between a nonlinearity's expr (what the law evaluates) and its numerator / e_var (what the exactness
proof and the bounds use) is proved or rigorously covered, never sampled (issue 22, section 1)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import casadi as ca
import numpy as np
import pytest

from lmict.symbolic.errors import FactorizationError, ZLinkError
from lmict.symbolic.library import plants
from lmict.symbolic.pipeline import solve
from lmict.symbolic.sector import zlink
from lmict.symbolic.sector.factorization import Nonlinearity, UserFactorization, factorize
from lmict.symbolic.sector.inversion import Inversion, partial_inversion
from lmict.symbolic.sector.paperform import cartpole_paper_factorization
from lmict.symbolic.sector.zlink import prove_link


def _base():
    return dataclasses.replace(plants.problem("cartpole"), factorization=cartpole_paper_factorization)


def _with_z2(make: Callable[[Inversion, Nonlinearity], ca.SX]):
    """The paper's (15) with z2's expr replaced by make(inv, z2); numerator, var and A(z), B(z) unchanged."""
    def fact(inv: Inversion) -> UserFactorization:
        good = cartpole_paper_factorization(inv)
        z1, z2 = good.z
        bad = Nonlinearity("z2", make(inv, z2), z2.label, numerator=z2.numerator, var=z2.var, order=z2.order,
                           series=z2.series)
        return UserFactorization((z1, bad), good.zsym, good.A_of_z, good.B_of_z, mode="user")
    return fact


def _inv_box():
    pr = _base()
    inv = partial_inversion(pr.plant, pr.split)
    return inv, pr.box_for(inv)


@pytest.fixture(scope="module")
def good_design():
    return solve(_base())


def test_the_papers_quotient_is_linked_structurally(good_design):
    sm = good_design.polytope.sector
    assert sm.z_deviation == (0.0, 0.0)
    assert "z2 structural" in sm.proof
    assert good_design.certificate.certified


@pytest.mark.parametrize("search", [True, False])
def test_a_constant_inside_the_certified_ellipsoid_is_refused(good_design, search, monkeypatch):
    """The issue's attack: z2's expr a constant inside V < 0.05 (the good design's P), the safe form outside.
    Refused by name, by the quick search for a counterexample or, with that search switched off (it only ever
    refutes), by the rigorous enclosure."""
    if not search:
        monkeypatch.setattr(zlink, "_counterexample", lambda nl, safe, e, box: (0.0, np.zeros(4), 1.0))
    P = ca.DM(np.asarray(good_design.P, float))

    def attack(inv: Inversion, z2: Nonlinearity) -> ca.SX:
        e = inv.ebar
        return ca.if_else(ca.mtimes([e.T, P, e]) < 0.05, ca.SX(0.5), z2.expr)

    inv, box = _inv_box()
    what = "may differ from numerator / e_theta .* up to" if not search else "differs from numerator / e_theta"
    with pytest.raises(ZLinkError, match=rf"z2 = .*{what}.*lmict\.quotient"):
        factorize(inv, box, _with_z2(attack)(inv))


def test_a_constant_in_a_small_ball_off_the_probes_is_refused(monkeypatch):
    """A ball of radius 1e-2 away from the origin and from the coordinate probes: no sample hits it."""
    centre = ca.DM([0.05, 0.1, 1.0, -1.0])

    def attack(inv: Inversion, z2: Nonlinearity) -> ca.SX:
        return ca.if_else(ca.sumsqr(inv.ebar - centre) < 1e-4, ca.SX(0.5), z2.expr)

    inv, box = _inv_box()
    with pytest.raises(ZLinkError, match=r"up to .* over the box \(rigorous enclosure\)"):
        factorize(inv, box, _with_z2(attack)(inv))


def test_a_perturbation_too_large_for_the_budget_is_refused():
    """expr = safe form + 1e-3 e^8: up to 2.6e-9 of max |z2| = 1, above 1e-9: refused, naming z2 and the size."""
    inv, box = _inv_box()
    fact = _with_z2(lambda inv, z2: z2.expr + 1e-3 * inv.ebar[0] ** 8)(inv)
    with pytest.raises(ZLinkError, match=r"z2 .* by 2\.5\d*e-09"):
        factorize(inv, box, fact)


def test_a_tiny_perturbation_is_covered_and_the_shift_grows(good_design):
    """expr = safe form + 1e-6 e^8 (at most 2.56e-12): certified, with that deviation in eps_2 and a larger shift."""
    d = solve(dataclasses.replace(_base(), factorization=_with_z2(lambda inv, z2: z2.expr + 1e-6 * inv.ebar[0] ** 8)))
    sm = d.polytope.sector
    assert sm.z_deviation[0] == 0.0
    assert 2.56e-12 <= sm.z_deviation[1] < 2.6e-12                   # 1e-6 * 0.2^8, rigorous and tight
    assert "z2 covered" in sm.proof
    eps0, eps1 = good_design.polytope.bounds.z_error, d.polytope.bounds.z_error
    assert eps1[0] == eps0[0] and eps1[1] - eps0[1] > 2.55e-12
    assert (d.polytope.bounds.entry_error_A >= good_design.polytope.bounds.entry_error_A).all()
    assert d.polytope.bounds.entry_error_A.max() > good_design.polytope.bounds.entry_error_A.max()
    shift0 = max(c.error_bound for c in good_design.certificate.checks)
    shift1 = max(c.error_bound for c in d.certificate.checks)
    assert shift1 > shift0
    assert d.certificate.certified


def test_an_elementary_expr_equal_to_the_quotient_is_linked_symbolically():
    """No safe form, but expr * e - numerator = 0 identically: proved with exact rationals."""
    inv, box = _inv_box()
    e = inv.ebar[0]
    nl = Nonlinearity("w", 2 * ca.sin(e) / (2 * e), "sin(e)/e", numerator=ca.sin(e), var=0)
    assert prove_link(nl, inv, box, "test").how == "symbolic"


def test_an_own_safe_form_that_is_not_lmicts_is_refused():
    """A hand-written safe form (other threshold): equal up to its Taylor error, but not proved: refused with the
    advice to build it with lmict.quotient."""
    inv, box = _inv_box()
    e = inv.ebar[0]
    small = ca.fabs(e) < 1e-3
    own = ca.if_else(small, 1 - e**2 / 6, ca.sin(e) / ca.if_else(small, 1, e))
    nl = Nonlinearity("w", own, "sin(e)/e", numerator=ca.sin(e), var=0)
    with pytest.raises(ZLinkError, match="lmict.quotient"):
        prove_link(nl, inv, box, "test")


def test_a_numerator_without_var_is_refused_by_name():
    inv, box = _inv_box()
    e = inv.ebar[0]
    nl = Nonlinearity("w", ca.sin(e) / e, "sin(e)/e", numerator=ca.sin(e))
    with pytest.raises(ZLinkError, match="var = None"):
        prove_link(nl, inv, box, "test")
    assert issubclass(ZLinkError, FactorizationError) and issubclass(ZLinkError, ValueError)


def test_a_correct_factorization_has_an_unchanged_budget(good_design):
    """Structural links add nothing: the budget equals the one computed without any link deviation."""
    from lmict.symbolic.sector.errorbudget import entry_errors

    sm = good_design.polytope.sector
    bounds = good_design.polytope.bounds
    eA, eB, eps = entry_errors(dataclasses.replace(sm, z_deviation=()), bounds.z)
    assert eps == bounds.z_error
    assert np.array_equal(eA, bounds.entry_error_A) and np.array_equal(eB, bounds.entry_error_B)
