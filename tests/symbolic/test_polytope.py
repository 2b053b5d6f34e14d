"""Stage 3b: enclosures are enclosures, memberships are convex weights, the polytope is exact."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from lmict.symbolic.errors import UnboundedNonlinearityError
from lmict.symbolic.library import plants
from lmict.symbolic.pipeline import polytope_of
from lmict.symbolic.sector.polytope import polytope_residual

LIBRARY_SMALL = ["cartpole", "acrobot", "pendubot", "furuta", "reaction_wheel"]


@pytest.fixture(scope="module")
def polys():
    return {name: polytope_of(plants.problem(name)) for name in LIBRARY_SMALL}


def _samples(box, rng, k):
    E = box.sample(rng, k)
    # faces and corners too
    E[: k // 10] = np.where(rng.random((k // 10, E.shape[1])) < 0.5, box.lo, box.hi)
    return np.where(np.isfinite(E), E, 0.0)


@pytest.mark.parametrize("name", LIBRARY_SMALL)
def test_enclosures_contain_samples_and_are_tight(polys, name):
    poly = polys[name]
    sm = poly.sector
    rng = np.random.default_rng(5)
    E = _samples(sm.box, rng, 100_000)
    Z = sm.z_values(E)
    for j, b in enumerate(poly.bounds.z):
        assert Z[:, j].min() >= b.lower and Z[:, j].max() <= b.upper, b.name
        assert b.lower <= b.inner_lower <= b.inner_upper <= b.upper
        inner = b.inner_upper - b.inner_lower
        # the documented tolerance: 1e-5 of the attained range or 1e-6 of the magnitude, whichever is larger
        slack = 2e-6 * max(1.0, abs(b.lower), abs(b.upper))
        assert (b.upper - b.lower) <= 1.01 * inner + slack, (b.name, b.overestimate)
    inv = sm.inversion
    X = inv.x_of_e(E)
    G = np.array(inv.functions["gain"].map(E.shape[0])(X.T), dtype=float).reshape(inv.m, -1, inv.m)
    O = np.array(inv.functions["offset"].map(E.shape[0])(X.T), dtype=float)
    assert (G.transpose(1, 0, 2) >= poly.bounds.gain_lower).all()
    assert (G.transpose(1, 0, 2) <= poly.bounds.gain_upper).all()
    assert (O.T >= poly.bounds.offset_lower).all() and (O.T <= poly.bounds.offset_upper).all()


def test_paper_offset_bound_is_not_an_enclosure(polys, paper_values):
    """The paper's 5.3120 upper bound of N1 - M12 M22^-1 N2 is exceeded inside its own box."""
    poly = polys["cartpole"]
    printed_hi = paper_values["input_map_bounds_printed"]["offset_N1_minus_M12_M22inv_N2"][1]
    inv = poly.sector.inversion
    e = np.array([-0.2, 0.0, 6.19, -10.0])          # inside |e1| <= 0.2, |de| <= 10
    off = float(inv.functions["offset"](inv.x_of_e(e)))
    assert off > printed_hi + 0.2
    assert poly.bounds.offset_upper[0] >= off


@pytest.mark.parametrize("name", LIBRARY_SMALL)
def test_memberships_and_vertices_reproduce_the_dynamics(polys, name):
    poly = polys[name]
    assert poly.r == 2 ** poly.sector.p
    assert polytope_residual(poly, 10_000, seed=11) <= 1e-10
    H = poly.memberships(_samples(poly.sector.box, np.random.default_rng(2), 20_000))
    assert np.abs(H.sum(axis=1) - 1).max() <= 1e-12
    assert H.min() >= 0 and H.max() <= 1


def test_membership_order_is_the_papers(polys):
    poly = polytope_of(plants.problem("cartpole", "paper"))
    lo, hi = poly.z_lower, poly.z_upper
    # at z = (lower, upper): h2 = w0^1 w1^2 = 1
    z = ca.SX.sym("z", 2)
    h = ca.Function("h", [z], [poly.membership_expr(z)])
    assert np.allclose(np.array(h([lo[0], hi[1]])).ravel(), [0, 1, 0, 0])
    assert np.allclose(np.array(h([hi[0], lo[1]])).ravel(), [0, 0, 1, 0])


def test_unbounded_nonlinearity_names_the_face():
    import casadi as ca

    from lmict.symbolic import DesignProblem, Plant, Split

    q, dq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    M = ca.SX(ca.DM([[2.0, 0.3], [0.3, 1.0]]))            # constant M22 = 0.3: no coupling singularity
    N = ca.vertcat(-3.0 * ca.tan(q[0]), 0)                # but tan(a)/a blows up at |a| = pi/2
    p = Plant.from_equations(q, dq, M, N, actuated=[1], names=["a", "b"], name="tanplant")
    pr = DesignProblem(p, Split(("a",)), {"e_a": (-1.6, 1.0), "e_b": 1, "de_a": 1, "de_b": 1})
    with pytest.raises(UnboundedNonlinearityError, match=r"e_a = -1.6 \(lower face\)") as info:
        polytope_of(pr)
    assert "upper face" not in str(info.value)


def test_singular_coupling_over_the_box_names_a_point():
    from lmict.symbolic.errors import CouplingSingularError

    with pytest.raises(CouplingSingularError, match="det M22") as info:
        pr = plants.problem("cartpole")
        polytope_of(pr.replace(box={**pr.box, "e_theta": (-1.6, 1.6)}))
    assert "ebar = [" in str(info.value) and "other commanded coordinates" in str(info.value)


def test_nonlinearity_on_unbounded_coordinate_is_refused():
    pr = plants.problem("cartpole").replace(box={"e_x": 0.4, "de_theta": 10, "de_x": 10})
    with pytest.raises(UnboundedNonlinearityError, match="e_theta"):
        polytope_of(pr)
