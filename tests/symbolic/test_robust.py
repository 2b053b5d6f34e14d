"""Robust certificates over parameter intervals (lmict.symbolic.robust.perturbation, .corners and .synthesis,
issue 26).

The references are independent of the code under test: the true plant is re-derived from its Lagrangian with
the true parameter values (lagrangians.SPECS, not the robust module's substitution), its dynamics evaluated by
CasADi from the user's expressions, and the generated C law (compiled) is closed around it."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from lmict.symbolic.errors import DesignFileError, UncertainCertificateError, UncertaintyError
from lmict.symbolic.library import lagrangians, plants
from lmict.symbolic.problem.uncertain import normalize_uncertain
from lmict.symbolic.robust import corners as cn
from lmict.symbolic.robust import perturbation as pt
from lmict.symbolic.robust import synthesis as rb

#: the issue's cart-pole intervals: they certify at the default alpha and tau_max on the robust box s = 0.25
ISSUE = {"m_p": (0.16, 0.24), "m_c": (2.07, 2.53), "l": (0.34, 0.38), "d": (0.0, 0.01)}


def _scaled(s: float) -> dict:
    p = plants.cartpole().params
    return {k: (p[k] - s * (p[k] - lo), p[k] + s * (hi - p[k])) for k, (lo, hi) in ISSUE.items()}


def _true_cartpole(values: dict):
    """The cart-pole derived afresh from its Lagrangian with other parameter values (independent reference)."""
    spec = lagrangians.SPECS["cartpole"]
    return replace(spec, params={**spec.params, **values}).build()


@pytest.fixture(scope="module")
def robust_design():
    old = rb.ROBUST_SCALES
    rb.ROBUST_SCALES = (0.25,)
    try:
        problem = plants.problem("cartpole").replace(uncertain=ISSUE)
        from lmict.symbolic.pipeline import solve

        yield problem, solve(problem)
    finally:
        rb.ROBUST_SCALES = old


def test_intervals_parsed_and_refused_by_name():
    p = plants.cartpole()
    assert normalize_uncertain(["m_p:0.16:0.24", "l:+-5%", "m_c:±10%"], p) == {
        "m_p": (0.16, 0.24), "l": pytest.approx((0.342, 0.378)), "m_c": pytest.approx((2.07, 2.53))}
    for bad, what in ((["x:0:1"], "not a parameter"), (["m_p:0.21:0.3"], "does not contain the nominal"),
                      (["m_p:0.3:0.1"], "lo < hi"), (["m_p"], "NAME:LO:HI"), (["m_p:1:2:3"], "numbers"),
                      (["m_p:+-150%"], "percentage"), (["m_p:+-5%", "m_p:+-6%"], "twice"),
                      (["m_p:0.1:1e308"], "reaches beyond"), (["m_p:-1e308:0.3"], "reaches beyond"),
                      (["m_p:nan:0.3"], "finite interval")):
        with pytest.raises(UncertaintyError, match=what):
            normalize_uncertain(bad, p)
    with pytest.raises(UncertaintyError):
        plants.problem("cartpole").replace(uncertain={"nope": (0, 1)})


def test_mismatch_is_the_true_plant_minus_the_nominal():
    import casadi as ca

    from lmict.symbolic.pipeline import polytope_of

    problem = plants.problem("cartpole")
    inv = polytope_of(problem).sector.inversion
    pbox = pt.ParameterBox.of(normalize_uncertain(ISSUE, problem.plant), problem.plant)
    w0, J2, th = pt.mismatch(inv, pbox)
    f = ca.Function("w", [inv.ebar, th, inv.u], [w0 + ca.mtimes(J2, inv.u)])
    rng = np.random.default_rng(4)
    for _ in range(5):
        e = rng.uniform(-1, 1, 4) * np.array([0.2, 0.4, 10, 10])
        vals = {k: rng.uniform(lo, hi) for k, (lo, hi) in ISSUE.items()}
        u = rng.normal(0, 5)
        x = inv.x_of_e(e[None])[0]
        tau = inv.tau(x, [u])
        true = _true_cartpole(vals)
        dx_t = np.array(true.dynamics_function(inv.rows_a)(x, tau)).ravel()
        dx_n = np.array(problem.plant.dynamics_function(inv.rows_a)(x, tau)).ravel()
        want = -(inv.Pi @ dx_t) + inv.Pi @ dx_n
        got = np.array(f(e, [vals[k] for k in pbox.names], u)).ravel()
        assert np.allclose(got, want, rtol=1e-9, atol=1e-10)
        assert np.max(np.abs(want)) > 1e-6          # the parameters do change the loop


def _lambda(pbox, theta) -> np.ndarray:
    """The corner weights prod_j (1 + s_j t_j) / 2 of a parameter vector (written here from the definition)."""
    import itertools

    lo, hi = np.array(pbox.lower), np.array(pbox.upper)
    t = (2 * np.asarray(theta) - (lo + hi)) / (hi - lo)
    return np.array([np.prod([(1 + sj * tj) / 2 for sj, tj in zip(sg, t, strict=True)])
                     for sg in itertools.product((-1, 1), repeat=len(t))])


def test_enclosure_holds_the_true_mismatch_over_box_and_corners():
    """w(e, u) = J1 e + J2 u with J in the corners' convex combination sum_c lambda_c(theta) [V_c + R] (the corner
    form): the interval product contains the true plant's mismatch, computed from the Lagrangian re-derived with
    the true values, at random states of the robust box and parameters inside and at the corners; and the hull
    holds it too."""
    from lmict.symbolic.pipeline import polytope_of

    problem = plants.problem("cartpole")
    poly = polytope_of(problem)
    inv = poly.sector.inversion
    pbox = pt.ParameterBox.of(normalize_uncertain(ISSUE, problem.plant), problem.plant)
    hull = cn.enclose_perturbation(poly, pbox, 0.25)
    assert len(hull.corners) == 2 ** 4
    rbox = hull.box
    rng = np.random.default_rng(5)
    corners = pbox.corners()
    width_hull = np.max(hull.J1_upper - hull.J1_lower)
    width_corner = max(np.max(c.J1_upper - c.J1_lower) for c in hull.corners)
    assert width_corner < 0.7 * width_hull          # the corner form keeps the parameters' correlation
    for j in range(24):
        e = rbox.lo + (rbox.hi - rbox.lo) * rng.random(4)
        vals = corners[j % len(corners)] if j % 2 else np.array(pbox.lower) + (
            np.array(pbox.upper) - np.array(pbox.lower)) * rng.random(len(pbox.names))
        true = _true_cartpole(dict(zip(pbox.names, vals, strict=True)))
        x = inv.x_of_e(e[None])[0]
        w = []
        for u in (0.0, 1.0):
            tau = inv.tau(x, [u])
            dx_t = np.array(true.dynamics_function(inv.rows_a)(x, tau)).ravel()
            dx_n = np.array(problem.plant.dynamics_function(inv.rows_a)(x, tau)).ravel()
            w.append(-(inv.Pi @ dx_t) + inv.Pi @ dx_n)
        w0, j2 = w[0], w[1] - w[0]
        lam = _lambda(pbox, vals)
        assert np.all(lam >= -1e-15) and abs(lam.sum() - 1) < 1e-12
        for J1l, J1u, J2l, J2u in ((sum(lc * c.J1_lower for lc, c in zip(lam, hull.corners, strict=True)),
                                    sum(lc * c.J1_upper for lc, c in zip(lam, hull.corners, strict=True)),
                                    sum(lc * c.J2_lower for lc, c in zip(lam, hull.corners, strict=True)),
                                    sum(lc * c.J2_upper for lc, c in zip(lam, hull.corners, strict=True))),
                                   (hull.J1_lower, hull.J1_upper, hull.J2_lower, hull.J2_upper)):
            lo = np.where(e >= 0, J1l * e, J1u * e).sum(axis=1)
            hi = np.where(e >= 0, J1u * e, J1l * e).sum(axis=1)
            slack = 1e-9 * (1 + np.abs(w0))
            assert np.all(lo - slack <= w0) and np.all(w0 <= hi + slack)
            assert np.all(J2l[:, 0] - 1e-9 <= j2) and np.all(j2 <= J2u[:, 0] + 1e-9)
    # and the folded radii of every scenario cover its enclosure about the vertices' shifted centres
    for sc, c in zip(rb.scenarios_of(poly, hull), hull.corners, strict=True):
        rad = {(r, b): rho for r, b, rho in sc.entries}
        for (r, b), rho in rad.items():
            if b < 4:
                assert rho >= 0.5 * (c.J1_upper[r, b] - c.J1_lower[r, b]) * (1 - 1e-12)


def test_outward_rounding_of_exact_rationals():
    """float_down(q) <= q <= float_up(q), each the nearest float on its side (no float strictly between)."""
    import math
    from fractions import Fraction

    from lmict.symbolic.base.exact import float_down, float_up

    rng = np.random.default_rng(3)
    for _ in range(500):
        q = Fraction(int(rng.integers(-10**18, 10**18)), int(rng.integers(1, 10**18))) * Fraction(10) ** int(
            rng.integers(-30, 30))
        lo, hi = float_down(q), float_up(q)
        assert Fraction(lo) <= q <= Fraction(hi)
        assert hi == lo or hi == math.nextafter(lo, math.inf)
        assert (lo == hi) == (Fraction(lo) == q)


def test_corner_interval_of_the_walsh_form_covers_the_box():
    """The corner form's t = (theta - c) / r lies in [-1, 1] over the interval in exact rationals (so every
    corner weight is >= 0), whatever the rounding of the centre and radius."""
    from fractions import Fraction

    rng = np.random.default_rng(11)
    for _ in range(200):
        lo = float(rng.uniform(-10, 10))
        hi = float(np.nextafter(lo, np.inf)) if rng.random() < 0.2 else lo + float(rng.uniform(1e-12, 5))
        c, r = cn._centre_radius(lo, hi)
        assert Fraction(c) - Fraction(r) <= Fraction(lo) and Fraction(c) + Fraction(r) >= Fraction(hi)


def test_robust_design_generated_c_keeps_every_claim_on_the_true_plant(robust_design, tmp_path):
    """The issue's intervals certify; the generated C (the nominal law, rendered from the saved design file, whose
    loading re-proves the certificate: the file round trip) closed around the true plant at every corner of the
    intervals and inside them; and the design file records the intervals and refuses them widened by hand."""
    from lmict.codegen import build_shared, load, write_tree
    from lmict.codegen.tree import design_text, load_saved, render_saved
    from lmict.symbolic.design.controller import Controller
    from lmict.symbolic.evaluate.montecarlo import monte_carlo
    from lmict.symbolic.robust.simulation import TrueLoop, parameter_draws

    problem, design = robust_design
    c = design.certificate
    assert c.certified and c.verified and c.input_limit_guaranteed and c.ellipsoid_in_box
    assert all(ch.ok and ch.min_eig > ch.error_bound for ch in c.checks)
    assert any(ch.name.startswith("robust") for ch in c.checks)
    ctrl = Controller(design)
    text = design_text(ctrl, "cartpole", "auto")
    rendered = render_saved(load_saved(text, ctrl.plant))
    write_tree(rendered, tmp_path / "src")
    header = (tmp_path / "src" / "cartpole.h").read_text()
    assert "Robust certificate" in header and "m_p in [0.16, 0.24]" in header
    lib = load(build_shared(tmp_path / "src", tmp_path / "build"))

    def law(X):
        return lib.control_batch(np.ascontiguousarray(X))[0]

    pbox = rb.robust_of(design).params
    draws = parameter_draws(pbox, 2, seed=1)
    assert len(draws) == 2 ** 4 + 2
    for j, vals in enumerate(draws):
        true = _true_cartpole(dict(zip(pbox.names, vals, strict=True)))
        loop = TrueLoop(design, true)
        x = np.array([0.05, -0.1, 0.3, -0.2])
        assert not np.allclose(np.array(loop.dynamics(x, [1.0])), np.array(ctrl.dynamics(x, [1.0])))
        rep = monte_carlo(loop, n=4, t_final=0.5, dt=2e-3, seed=j, law=law)
        assert rep.n_violations == 0, (vals, rep)
        assert rep.worst["max_tau"] <= 20.0 and rep.worst["monotone_ratio"] <= 1.0 + 1e-6
    # the same design's file (one test: the robust design is the expensive part, and xdist would make it twice)
    _design_file_records_and_rechecks_the_intervals(problem, design)


def _design_file_records_and_rechecks_the_intervals(problem, design):
    """The saved file records the intervals and multipliers; loading re-proves them; widened by hand: refused."""
    from lmict.symbolic.files.savefile import design_to_dict, jsonable

    d = json.loads(json.dumps(jsonable(design_to_dict(design, "cartpole"))))
    assert d["uncertain"]["params"]["m_p"] == pytest.approx([0.16, 0.24], rel=1e-15)
    lams = d["uncertain"]["multipliers"]
    assert len(lams) == 16 and all(np.array(m).shape[0] == design.formulation.stability.count for m in lams)
    d["uncertain"]["params"]["m_c"] = [1.8, 2.8]            # widened by hand
    from lmict.symbolic.files.designfile import load_design

    with pytest.raises(DesignFileError, match="does not hold for the saved intervals"):
        load_design(d, problem.plant)


def test_uncertifiable_intervals_refused_with_the_largest_that_certify(monkeypatch):
    monkeypatch.setattr(rb, "ROBUST_SCALES", (0.25,))
    monkeypatch.setattr(rb, "BISECT_STEPS", 1)
    from lmict.symbolic.pipeline import solve

    with pytest.raises(UncertainCertificateError, match=r"scaled by 0\.5.*--uncertain m_c:1\.725:2\.875"):
        solve(plants.problem("cartpole").replace(uncertain={"m_c": (1.15, 3.45)}))      # the cart's mass +-50 %


def test_cli_refused_intervals_exit_3_not_certified(monkeypatch, capsys, tmp_path):
    """A robust certificate refused is 'not certified' (exit 3, as the exit-code table says), not a usage error,
    and writes no design file."""
    from lmict.cli import main

    monkeypatch.setattr(rb, "ROBUST_SCALES", (0.25,))
    monkeypatch.setattr(rb, "BISECT_STEPS", 1)
    out = tmp_path / "d.json"
    assert main(["design", "cartpole", "--uncertain", "m_c:+-50%", "--json", str(out)]) == 3
    err = capsys.readouterr().err
    assert "NOT CERTIFIED" in err and "UncertainCertificateError" in err and "--uncertain m_c:" in err
    assert not out.exists()


def test_cli_uncertain_option(capsys):
    from lmict.cli import main

    assert main(["design", "cartpole", "--uncertain", "m_q:0:1"]) == 2
    assert "not a parameter of 'cartpole'" in capsys.readouterr().err
    assert main(["design", "cartpole", "--uncertain", "m_p:+-10%", "--sample-period", "0.001"]) == 2


def test_hostile_robust_design_files_are_refused_by_name(monkeypatch):
    """A robust design file edited by hand: a negative, an overflowing or a missing set of multipliers, no
    intervals at all, or an interval on which the inertia matrix turns singular: each a DesignFileError (never a
    traceback, never a certificate)."""
    import copy

    from lmict.symbolic.files.designfile import load_design
    from lmict.symbolic.files.savefile import design_to_dict, jsonable
    from lmict.symbolic.pipeline import solve

    monkeypatch.setattr(rb, "ROBUST_SCALES", (0.25,))
    problem = plants.problem("cartpole").replace(uncertain={"m_c": (2.185, 2.415)})
    good = json.loads(json.dumps(jsonable(design_to_dict(solve(problem), "cartpole"))))
    assert load_design(copy.deepcopy(good), problem.plant).certificate.certified

    def edited(fn):
        d = copy.deepcopy(good)
        fn(d["uncertain"])
        return d

    def first(u, v):
        u["multipliers"][0][0][0] = v

    cases = {
        "negative multiplier": (edited(lambda u: first(u, -1.0)), "finite and non-negative"),
        "overflowing multiplier": (edited(lambda u: first(u, 1e308)), "does not hold for the saved intervals"),
        "one corner missing": (edited(lambda u: u["multipliers"].pop()), "shapes"),
        "multipliers not a list": (edited(lambda u: u.__setitem__("multipliers", 3.0)), "must be a list"),
        "no intervals": (edited(lambda u: u.__setitem__("params", {})), "at least one"),
        "a singular inertia": (edited(lambda u: u["params"].__setitem__("m_c", [-2.3, 2.415])), "cannot be re-proved"),
    }
    for d, match in cases.values():
        with pytest.raises(DesignFileError, match=match):
            load_design(d, problem.plant)


def test_robust_bound_refuses_a_relaxation_with_mixed_signs():
    """The robust LMIs bound the Gammas' perturbations with |c_t|: that holds when every weight of an LMI has one
    sign (every relaxation today: -1); one with both signs is refused, not bounded wrongly."""
    from types import SimpleNamespace

    from lmict.symbolic.design.certificate import formulation_of
    from lmict.symbolic.errors import DesignSpecError
    from lmict.symbolic.pipeline import polytope_of
    from lmict.symbolic.robust.lmis import weights

    problem = plants.problem("cartpole")
    st = formulation_of(polytope_of(problem), problem.spec).stability
    assert np.all(weights(st) > 0)
    bm, ax, x = np.array(st.bm_c, copy=True), np.array(st.ax_c, copy=True), np.array(st.x_c, copy=True)
    t = int(np.flatnonzero(bm[0])[0])
    bm[0, t] = -bm[0, t]                 # same absolute weights, one sign flipped
    with pytest.raises(DesignSpecError, match="both signs"):
        weights(SimpleNamespace(bm_c=bm, ax_c=ax, x_c=x))
