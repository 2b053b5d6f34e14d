"""No sampled decision reaches a certificate: the adversarial cases of issue 10, items 1, 2 and 6."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lmict.symbolic import (
    DesignProblem,
    Nonlinearity,
    Plant,
    Split,
    UserFactorization,
    controller_for,
    factorize,
    partial_inversion,
    plants,
    polytope_of,
    sector_model,
)
from lmict.symbolic.errors import (
    EquilibriumError,
    FactorizationError,
    LmictError,
    NonSmoothPlantError,
    UnsupportedOperationError,
)
from lmict.symbolic.sector.factorization import exactness_residual
from lmict.symbolic.sector.paperform import cartpole_paper_factorization

BOX = {"e_theta": 0.2, "e_x": 0.4, "de_theta": 3.0, "de_x": 3.0}


def _cartpole_with(extra_N=None, extra_row: int = 0) -> Plant:
    """The library cart-pole's M, N with an extra term added to row ``extra_row`` of N (a function of theta)."""
    p = plants.cartpole()
    N = ca.SX(p.N_expr)
    if extra_N is not None:
        N[extra_row] = N[extra_row] + extra_N(p.q[0])
    return Plant.from_equations(p.q, p.dq, p.M_expr, N, actuated=["x"], params=dict(p.params),
                                names=list(p.names), name="bumped")


def _bump(c: float, w: float, a: float):
    """A smooth bump of width w at theta = c, times theta so that it vanishes exactly at the equilibrium."""
    def f(th):
        return a * th * ca.exp(-((th - c) / w) ** 2)
    return f


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(c=st.floats(-0.15, 0.15).filter(lambda v: abs(v) > 0.02), w=st.floats(0.004, 0.02),
       a=st.floats(0.01, 0.05), row=st.sampled_from([0, 1]))
def test_a_localized_term_is_in_the_sector_model_and_its_bounds(c, w, a, row):
    """A narrow bump anywhere in the box, in the unactuated or the actuated row: the sector model reproduces
    the dynamics right on the bump (not only at the code's own sample points), and the enclosures of z
    contain z there.  The decisions that could have dropped it are structural, so it cannot be dropped."""
    plant = _cartpole_with(_bump(c, w, a), row)
    problem = DesignProblem(plant, Split(("theta",)), BOX)
    poly = polytope_of(problem)
    sm = poly.sector
    inv = sm.inversion
    # points across the bump, other coordinates random in the box
    rng = np.random.default_rng()
    E = sm.box.sample(rng, 400)
    E[:, 0] = np.clip(-(c + w * rng.uniform(-3, 3, 400)), -0.2, 0.2)       # e = -q: the bump sits at e = -c
    U = rng.uniform(-5, 5, (400, inv.m))
    A, B = sm.functions["AB"].map(400)(E.T)
    A = np.array(A).reshape(4, 400, 4)
    B = np.array(B).reshape(4, 400, 1)
    model = np.einsum("ikj,kj->ki", A, E) + np.einsum("ikj,kj->ki", B, U)
    true = np.array(inv.functions["ebar_dot"].map(400)(E.T, U.T)).T
    assert np.abs(model - true).max() <= 1e-9 * (1 + np.abs(true).max())
    Z = sm.z_values(E)
    for j, b in enumerate(poly.bounds.z):
        assert b.lower <= Z[:, j].min() and Z[:, j].max() <= b.upper
    if row == 0:                                 # in the unactuated row the bump is a nonlinearity of (10)
        d = np.abs(np.array(inv.functions["ebar_dot"].map(400)(E.T, 0 * U.T)).T[:, 3])
        assert d.max() > 0


def test_a_compactly_supported_term_is_refused_not_dropped():
    """An if_else bump (compact support, non-smooth in the graph) cannot be divided safely: refused by name."""
    def compact(th):
        return ca.if_else(ca.fabs(th - 0.1) < 0.01, 0.05 * ca.exp(-1 / (1 - ((th - 0.1) / 0.01) ** 2)), 0)

    problem = DesignProblem(_cartpole_with(compact, 0), Split(("theta",)), BOX)
    with pytest.raises(NonSmoothPlantError, match="if_else"):
        sector_model(problem)


def test_sampled_exactness_search_is_fresh_each_call():
    sm = sector_model(plants.problem("cartpole"))
    _, p1 = exactness_residual(sm, sm.box, 50)
    _, p2 = exactness_residual(sm, sm.box, 50)
    assert not np.array_equal(p1, p2)


def _paper_inversion():
    pr = plants.problem("cartpole", "paper")
    inv = partial_inversion(pr.plant, pr.split)
    return inv, pr.box_for(inv)


def test_a_non_multilinear_user_factorization_is_refused():
    """Entries in w^2 with w = 1/sqrt(cos e): exact, but not multilinear, so the polytope would not hold."""
    inv, box = _paper_inversion()
    good = cartpole_paper_factorization(inv)
    e1 = inv.ebar[0]
    w = Nonlinearity("w", 1 / ca.sqrt(ca.cos(e1)), "1/sqrt(cos e)")
    ws = ca.SX.sym("w")
    A = ca.substitute(ca.SX(good.A_of_z), good.zsym[0], ws ** 2)
    B = ca.substitute(ca.SX(good.B_of_z), good.zsym[0], ws ** 2)
    user = UserFactorization((w, good.z[1]), ca.vertcat(ws, good.zsym[1]), A, B, "user")
    with pytest.raises(FactorizationError, match="not affine in w"):
        factorize(inv, box, user)


def test_the_papers_factorization_is_proved_exact_up_to_its_float_constants():
    inv, box = _paper_inversion()
    sm = factorize(inv, box, cartpole_paper_factorization(inv))
    assert "symbolic identity" in sm.proof
    assert 0 < sm.deviation_A.max() < 1e-13 and sm.deviation_B.max() < 1e-15     # 9.81 vs 0.70632/0.072
    bounds = polytope_of(plants.problem("cartpole", "paper")).bounds
    assert (bounds.entry_error_A >= sm.deviation_A).all()                           # and the shift covers it


def test_a_user_factorization_with_a_wrong_structure_row_is_refused():
    inv, box = _paper_inversion()
    good = cartpole_paper_factorization(inv)
    A = ca.SX(good.A_of_z)
    A[0, 2] = 2
    with pytest.raises(FactorizationError, match=r"A\[0,2\] must be 1"):
        factorize(inv, box, UserFactorization(good.z, good.zsym, A, good.B_of_z))


def test_an_auto_entry_constant_only_in_value_is_still_exact():
    """sin^2 + cos^2 in the coupling: not constant in the graph; either proved constant or bounded, never
    declared constant on samples, and the model stays exact."""
    p = plants.cartpole()
    M = ca.SX(p.M_expr)
    M[1, 1] = M[1, 1] * (ca.sin(p.q[0]) ** 2 + ca.cos(p.q[0]) ** 2)
    plant = Plant.from_equations(p.q, p.dq, M, p.N_expr, actuated=["x"], params=dict(p.params),
                                 names=list(p.names), name="pythagoras")
    sm = sector_model(DesignProblem(plant, Split(("theta",)), BOX))
    assert exactness_residual(sm, sm.box, 5000)[0] <= 1e-12


def test_the_equilibrium_must_be_exact():
    p = plants.cartpole()
    N = ca.SX(p.N_expr)
    N[0] = N[0] + 1e-13                              # a constant force of 1e-13: not an equilibrium any more
    plant = Plant.from_equations(p.q, p.dq, p.M_expr, N, actuated=["x"], params=dict(p.params),
                                 names=list(p.names), name="offset")
    with pytest.raises(EquilibriumError, match="not an exact equilibrium"):
        partial_inversion(plant, Split(("theta",)))


def test_unsupported_operations_are_named():
    p = plants.cartpole()
    N = ca.SX(p.N_expr)
    N[0] = N[0] + 0.01 * ca.erf(p.q[0]) * p.q[0]
    plant = Plant.from_equations(p.q, p.dq, p.M_expr, N, actuated=["x"], params=dict(p.params),
                                 names=list(p.names), name="erfy")
    with pytest.raises(UnsupportedOperationError, match="erf"):
        sector_model(DesignProblem(plant, Split(("theta",)), BOX))


def test_a_design_file_never_runs_code(tmp_path, cartpole_certified):
    """A design file naming a Python file as its plant: loading it for the library plant imports nothing."""
    from lmict.symbolic.files.designfile import load_design
    from lmict.symbolic.files.savefile import design_to_dict

    marker = tmp_path / "ran"
    evil = tmp_path / "evil.py"
    evil.write_text(f"open({str(marker)!r}, 'w').write('x')\ndef plant():\n    raise SystemExit\n")
    d = design_to_dict(cartpole_certified.design)
    d["plant"]["ref"] = f"{evil}:plant"
    d["factorization"] = f"{evil}:plant"
    with pytest.raises(LmictError, match="pass it"):
        load_design(d, plants.cartpole())
    d["factorization"] = "auto"
    assert load_design(d, plants.cartpole()).certificate.certified
    assert not marker.exists()


def test_a_tampered_certified_flag_is_not_trusted(cartpole_certified):
    from lmict.symbolic.files.designfile import load_design
    from lmict.symbolic.files.savefile import design_to_dict

    d = design_to_dict(cartpole_certified.design)
    d["X"] = (2 * np.array(d["X"])).tolist()
    d["P"] = (0.5 * np.array(d["P"])).tolist()
    d["certificate"]["certified"] = True
    assert not load_design(d, plants.cartpole()).certificate.certified
    d = design_to_dict(cartpole_certified.design)
    d["F"].append(d["F"][0])
    with pytest.raises(LmictError, match="5 gains F for 4 gains of the formulation"):
        load_design(d, plants.cartpole())


def test_certified_designs_cover_their_error_budget(cartpole_certified):
    """The stability LMIs hold with a margin above the shift that covers every entry error."""
    from lmict.symbolic.design.certificate import stability_shift
    from lmict.symbolic.design.lmis import ConstraintGroup

    d = cartpole_certified.design
    shift = stability_shift(d.polytope, d.spec, d.X, d.M, d.formulation)
    stab = [c for c in d.certificate.checks if c.group == ConstraintGroup.STABILITY]
    assert len(stab) == len(shift) == 16 and (shift > 0).all()
    assert all(c.error_bound == s and c.min_eig > s and c.ok for c, s in zip(stab, shift, strict=True))
    assert controller_for(plants.problem("cartpole")).design.certificate.certified
