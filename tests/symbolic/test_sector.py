"""Stage 3a: the factorization reproduces the error dynamics (10) exactly."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from lmict.symbolic.errors import FactorizationError
from lmict.symbolic.library import plants
from lmict.symbolic.pipeline import polytope_of, sector_model
from lmict.symbolic.sector.factorization import SAFE_DELTA, UserFactorization, exactness_residual, factorize, quotient
from lmict.symbolic.sector.inversion import partial_inversion
from lmict.symbolic.sector.paperform import cartpole_paper_factorization


@pytest.mark.parametrize("name", sorted(plants.LIBRARY))
def test_auto_factorization_is_exact_for_every_library_plant(name):
    sm = sector_model(plants.problem(name))
    # a fresh set of 10^4 points (zeros and 1e-9 values included) other than the one factorize used
    assert exactness_residual(sm, sm.box, 10_000, seed=99)[0] <= 1e-10
    assert sm.max_residual <= 1e-10
    # every entry of A(z), B(z) is affine in each z_j: second derivatives in one z vanish
    for j in range(sm.p):
        zj = sm.zsym[j]
        for M in (sm.A_of_z, sm.B_of_z):
            H = ca.jacobian(ca.jacobian(ca.vec(M), zj), zj)
            assert ca.Function("h", [sm.zsym], [H])(np.ones(sm.p)).full().any() == 0


def test_cartpole_auto_finds_two_nonlinearities():
    sm = sector_model(plants.problem("cartpole"))
    assert sm.p == 2
    e = np.array([[0.13, 0.0, 0.0, 0.0]])
    z = sm.z_values(e)[0]
    # the two are tan(e1)/e1 and 1/cos(e1), up to the order in which they are found
    assert sorted(z) == pytest.approx(sorted([np.tan(0.13) / 0.13, 1 / np.cos(0.13)]), rel=1e-14)


def test_paper_mode_reproduces_the_printed_vertices(paper_values):
    poly = polytope_of(plants.problem("cartpole", "paper"))
    assert poly.sector.mode == "paper"
    v = paper_values["vertices_printed"]
    for i in range(4):
        A, B = poly.A[i], poly.B[i]
        assert round(A[3, 0], 4) == pytest.approx(v["A41"][i], abs=1e-12)
        assert round(A[3, 2], 4) == pytest.approx(v["A43"][i], abs=1e-12)
        assert round(B[3, 0], 4) == pytest.approx(v["B4"][i], abs=1e-12)
        top = np.zeros((3, 4))
        top[0, 2] = top[1, 3] = 1
        assert np.array_equal(A[:3], top)
        assert B[2, 0] == 1 and B[0, 0] == 0 and B[1, 0] == 0
    assert [b.name for b in poly.bounds.z] == ["z1", "z2"]
    assert poly.bounds.z[0].lower == pytest.approx(1.0, abs=1e-15)
    assert round(poly.bounds.z[0].upper, 4) == 1.0203
    assert round(poly.bounds.z[1].lower, 4) == 0.9933


def test_wrong_user_factorization_is_refused():
    pr = plants.problem("cartpole")
    inv = partial_inversion(pr.plant, pr.split)
    box = pr.box_for(inv)
    good = cartpole_paper_factorization(inv)
    A = ca.SX(good.A_of_z)
    A[3, 0] = 9.0 * good.zsym[0] * good.zsym[1]     # g replaced by 9: no longer the dynamics
    bad = UserFactorization(good.z, good.zsym, A, good.B_of_z, "user")
    with pytest.raises(FactorizationError, match=r"A\[3,0\] does not reproduce the dynamics \(10\)"):
        factorize(inv, box, bad)
    with pytest.raises(FactorizationError, match="must be a UserFactorization"):
        factorize(inv, box, "magic")


def test_safe_quotient_is_continuous_and_exact_at_zero():
    e = ca.SX.sym("e", 2)
    nl = quotient("s", ca.sin(e[0]) * ca.cos(e[1]), e, 0)
    f = ca.Function("f", [e], [nl.expr])
    for x in [0.0, 1e-12, -1e-9, SAFE_DELTA * 0.999, SAFE_DELTA, SAFE_DELTA * 1.001, 0.3, -0.2]:
        for y in [0.0, 0.4]:
            exact = (np.sin(x) / x if x != 0 else 1.0) * np.cos(y)
            assert float(f([x, y])) == pytest.approx(exact, rel=1e-15, abs=1e-16)


def test_paper_factorization_refuses_other_plants():
    pr = plants.problem("acrobot")
    with pytest.raises(FactorizationError, match="paper factorization"):
        cartpole_paper_factorization(partial_inversion(pr.plant, pr.split))


def test_a_plant_named_cartpole_gets_no_special_treatment():
    """The paper's case is used only when asked for: a user plant called 'cartpole' resolves to the generic
    problem (collocated, no box), and the library's 'cartpole' to the paper's."""
    from lmict.symbolic import Plant, resolve

    p = plants.cartpole()
    mine = Plant.from_equations(p.q, p.dq, p.M_expr, p.N_expr, actuated=["x"], params=dict(p.params),
                                names=list(p.names), name="cartpole")
    pr = resolve(mine)
    assert pr.split.commanded == ("x",) and pr.box == {} and pr.spec.x0 is None and not pr.spec.outputs
    assert pr.factorization == "auto" and pr.spec.tau_max is None
    lib = resolve("cartpole")
    assert lib.split.commanded == ("theta",) and lib.spec.x0 == (-0.1, 0.1, 0.0, 0.0)


def test_the_paper_factorization_is_by_structure_not_by_the_library_object():
    """A cart-pole the user builds with Table 1's parameters and the split of (14) gets the paper's (15), as
    the library's does: the factorization reads the structure of the inversion, never which object it came
    from (a refactor once tied it to the library's cart-pole and refused an identical model)."""
    from lmict import sector_model
    from lmict.symbolic.library.lagrangians import SPECS

    paper = plants.problem("cartpole", mode="paper")
    own = paper.replace(plant=SPECS["cartpole"].build())
    assert own.plant is not paper.plant
    a, b = sector_model(paper), sector_model(own)
    assert a.mode == b.mode == "paper" and [z.name for z in a.z] == [z.name for z in b.z] == ["z1", "z2"]
