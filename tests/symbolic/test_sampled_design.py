"""Gains designed for the sampled loop (issue 25): lmict.symbolic.sampled.synthesis / sampled_lk.

The reaction wheel's design at h = 1 ms (a common gain, 2 vertices: a few seconds) is checked against what it
claims on the true plant: an independent zero-order-hold simulation (scipy's adaptive Runge–Kutta between the
samples, the torque held), the effective input's variation sampled against its enclosure, the exact check
failing where it must (a longer period, edited multipliers), and the design file's round trip.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lmict.cli import main
from lmict.symbolic.errors import DesignFileError, SampledDesignError
from lmict.symbolic.files.designfile import load_design
from lmict.symbolic.files.savefile import design_to_dict
from lmict.symbolic.library import plants
from lmict.symbolic.sampled.lk import LKMatrices, check_exact, input_variation, r_lower
from lmict.symbolic.sampled.synthesis import LKCertificate, certify_lk, design_sampled

H = 1e-3


@pytest.fixture(scope="module")
def rw():
    d = design_sampled(plants.problem("reaction_wheel"), H)
    assert isinstance(d.sampled, LKCertificate)
    return d


def test_the_design_is_certified_at_the_period(rw):
    s = rw.sampled
    assert s.certified and s.check.ok and s.check.count == rw.polytope.r       # a common gain: one LMI per vertex
    assert rw.certificate.certified and s.h == H and s.h_star == H
    assert s.in_region and s.c <= 2 * s.alpha
    assert s.gamma >= math.exp(-s.alpha * H)
    assert float(r_lower(s.alpha, H)) <= math.exp(-2 * s.alpha * H)
    # the verdict, the design's printout and the report say what it is (no emulation numbers for it)
    from types import SimpleNamespace

    from lmict.symbolic.files.report import sampled_rows
    from lmict.symbolic.files.verdict import verdict

    assert "gains designed for h = 1 ms" in verdict(rw, s) and "CERTIFIED for every h <= h* = 1 ms" in verdict(rw, s)
    assert "Sampled-data design at h = 1 ms" in str(rw)
    rows = dict(sampled_rows(SimpleNamespace(sampled=s)))
    assert rows["largest certified sample period h*"].startswith("1.0000e-03 s")


def test_zero_order_hold_on_the_true_plant_keeps_the_claims(rw):
    """scipy's RK45 (rtol 1e-10) of the user's dynamics with tau held for h: from starts on the ellipsoid's
    boundary, e'Pe(t) <= V(t_k) between samples and V(t_k+1) <= exp(-2 alpha h) V(t_k) (+ the rounding's c h)."""
    from lmict.symbolic.design.controller import Controller

    ctrl = Controller(rw)
    P = np.asarray(rw.P, float)
    f = ctrl.dynamics
    inv = ctrl.inversion
    rng = np.random.default_rng(4)
    L = np.linalg.cholesky(np.linalg.inv(P))
    s = rw.sampled
    for _ in range(4):
        d = rng.normal(size=P.shape[0])
        e0 = L @ (d / np.linalg.norm(d)) * (1 - 1e-9)           # on the boundary e'Pe = 1
        x = inv.x_of_e(e0)
        Vk = float(e0 @ P @ e0)
        for _k in range(150):
            tau = np.asarray(ctrl.tau(x), float).ravel()
            sol = solve_ivp(lambda _t, y, tau=tau: np.asarray(f(y, tau), float).ravel(), (0, H), x, rtol=1e-10,
                            atol=1e-12, dense_output=True)
            ts = np.linspace(0, H, 11)
            E = np.array([inv.e_of_x(sol.sol(t)) for t in ts])
            V = np.einsum("ti,ij,tj->t", E, P, E)
            assert np.all(V <= Vk * (1 + 1e-7) + 1e-12), (V.max(), Vk)
            x = sol.y[:, -1]
            assert V[-1] <= math.exp(-2 * s.alpha * H) * Vk * (1 + 1e-7) + s.c * H + 1e-12
            Vk = float(V[-1])


def test_the_input_variation_encloses_the_true_one(rw):
    """At random pairs (e, e_k) of the region and held torques |tau| <= tau_bar, the effective input's change
    phi(e; tau) - phi(e_k; tau) - M0 (e - e_k) is within a |e - e_k| (CasADi's graph of G and o, in floats)."""
    var = rw.sampled.variation
    inv = rw.polytope.sector.inversion
    e = inv.ebar
    G, o = inv.to_e(inv.gain), inv.to_e(inv.offset)
    ts = ca.SX.sym("t", inv.m)
    phi = ca.Function("phi", [e, ts], [ca.mtimes(ca.inv(G) if inv.m > 1 else 1 / G, ts - o)])
    lo, hi = np.array(var.lower), np.array(var.upper)
    tb = np.array(var.tau_bar)
    rng = np.random.default_rng(7)
    for _ in range(400):
        a_, b_ = lo + rng.random(lo.size) * (hi - lo), lo + rng.random(lo.size) * (hi - lo)
        b_ = a_ + (b_ - a_) * rng.random() ** 3                  # near and far pairs
        tau = (2 * rng.random(inv.m) - 1) * tb
        nu = np.asarray(phi(a_, tau), float).ravel() - np.asarray(phi(b_, tau), float).ravel() \
            - np.asarray(var.M0) @ (a_ - b_)
        bound = np.asarray(var.a) @ np.abs(a_ - b_)
        assert np.all(np.abs(nu) <= bound * (1 + 1e-9) + 1e-12)
    # the quadratic bound used in the LMIs: nu' nu <= delta' D delta for nu = a |delta| (Cauchy-Schwarz)
    d = rng.random(lo.size)
    assert float(np.sum((np.asarray(var.a) @ d) ** 2)) <= float(np.sum(np.array(var.D) * d * d)) * (1 + 1e-12)


def test_the_memberships_variation_bound_of_scheduled_gains():
    """sum_j |h_j(e) - h_j(e_k)| <= eta' |e - e_k|: the term scheduled gains add (the cart-pole, p = 2)."""
    from lmict.symbolic.pipeline import polytope_of

    poly = polytope_of(plants.problem("cartpole"))
    mu = (1.0,)
    plain = input_variation(poly, mu, 0.5, False, None)
    sched = input_variation(poly, mu, 0.5, True, None)
    eta = (np.asarray(sched.a) - np.asarray(plain.a))[0] / mu[0]          # a = R + mu eta (one actuator)
    lo, hi = np.array(sched.lower), np.array(sched.upper)
    rng = np.random.default_rng(3)
    pts_a = lo + rng.random((300, lo.size)) * (hi - lo)
    pts_b = lo + rng.random((300, lo.size)) * (hi - lo)
    Ha, Hb = poly.memberships(pts_a), poly.memberships(pts_b)
    lhs = np.sum(np.abs(Ha - Hb), axis=1)
    rhs = np.abs(pts_a - pts_b) @ eta
    assert np.all(lhs <= rhs * (1 + 1e-9) + 1e-12) and np.any(lhs > 0)


def test_the_exact_check_fails_where_it_must(rw):
    s = rw.sampled
    X, F = np.asarray(rw.X, float), tuple(rw.F)
    mu = float(rw.mu[0])
    assert not check_exact(rw.polytope, X, F, s.lk, s.variation, s.alpha, 50 * H, mu).ok        # a longer period
    bad = LKMatrices(-s.lk.U, s.lk.P2, s.lk.P3, s.lk.lam)
    assert not check_exact(rw.polytope, X, F, bad, s.variation, s.alpha, H, mu).ok
    half = tuple(0.5 * Fj for Fj in F)                                                          # other gains
    assert not check_exact(rw.polytope, X, half, s.lk, s.variation, s.alpha, H, mu).ok
    # a variation whose S-procedure term lambda D exceeds the Jensen term U / h in every direction
    big = 10 * float(np.linalg.eigvalsh(s.lk.U)[-1]) / (H * s.lk.lam)
    larger = replace(s.variation, D=tuple(big + d for d in s.variation.D))
    assert not check_exact(rw.polytope, X, F, s.lk, larger, s.alpha, H, mu).ok
    # a smaller period is proved by the same matrices (Phi is monotone in h)
    assert certify_lk(rw, H / 4, s.lk, s.gains, s.eps, s.variation.scale).certified


def test_the_design_file_records_and_rechecks_the_claim(rw, tmp_path):
    d = json.loads(json.dumps(design_to_dict(rw, "reaction_wheel")))
    assert d["sampled"]["method"] == "lk-design" and d["sampled"]["certified"] is True
    assert d["sampled"]["sample_period"] == H and d["relaxation"] == "common"
    back = load_design(d, plants.problem("reaction_wheel"))
    assert back.sampled.certified and back.sampled.check.ok_count == rw.sampled.check.ok_count
    for edit in (lambda s: s["lk"].update(U=[[-v for v in row] for row in s["lk"]["U"]]),
                 lambda s: s.update(sample_period=0.05),
                 lambda s: s["lk"].update(P2="x"),
                 lambda s: s["variation"].update(scale=2.0),
                 lambda s: s.update(c=-1.0),                   # numbers claiming more than proved (they were
                 lambda s: s.update(gamma=0.5),                #  ignored on loading)
                 lambda s: s.update(alpha=s["alpha"] * 2),
                 lambda s: s.update(c="0")):
        bad = json.loads(json.dumps(d))
        edit(bad["sampled"])
        with pytest.raises(DesignFileError, match="sampled"):
            load_design(bad, plants.problem("reaction_wheel"))


def test_bad_input_is_refused_by_name():
    pr = plants.problem("reaction_wheel")
    for h in (0.0, -1e-3, float("nan"), 11.0):
        with pytest.raises(SampledDesignError, match="sample period"):
            design_sampled(pr, h)
    with pytest.raises(SampledDesignError, match="tau-max"):
        design_sampled(replace(pr, spec=replace(pr.spec, tau_max=None)), H)


def test_the_command_line_designs_for_the_period(tmp_path, capsys):
    out = tmp_path / "d.json"
    rc = main(["design", "reaction_wheel", "--sample-period", "1e-3", "--sampled-method", "design", "--json",
               str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and "gains designed for h = 1 ms" in text and "CERTIFIED for every h <= h* = 1 ms" in text
    saved = json.loads(out.read_text())["sampled"]
    assert saved["method"] == "lk-design" and saved["certified"] is True and saved["sample_period"] == 1e-3


def test_max_sample_period_searches_h_star_and_the_file_rechecks_it(rw):
    """lk_h_star proves the design's own P and gains at a longer period h* (fresh multipliers, exact check);
    the file keeps them and loading re-proves h*; a saved h* beyond what they prove is refused."""
    from lmict.symbolic.sampled.period import lk_h_star

    d = lk_h_star(rw, factor=4.0, steps=2)
    s = d.sampled
    assert s.certified and s.h == H and s.h_star > H and s.lk.Te is not None
    assert np.array_equal(d.F[0], rw.F[0]) and np.array_equal(d.X, rw.X)              # the same design
    saved = json.loads(json.dumps(design_to_dict(d, "reaction_wheel")))
    assert saved["sampled"]["h_star"] == s.h_star
    back = load_design(saved, plants.problem("reaction_wheel"))
    assert back.sampled.certified and back.sampled.h_star == s.h_star
    saved["sampled"]["h_star"] = 50 * s.h_star
    with pytest.raises(DesignFileError, match="sampled"):
        load_design(saved, plants.problem("reaction_wheel"))


def test_the_functional_itself_decays_along_the_true_sampled_loop(rw):
    """The Lyapunov–Krasovskii functional V = e'Pe + (h - tau) int_{t_k}^t exp(2 alpha (s - t)) de'U de ds, evaluated
    along scipy ZOH trajectories of the true plant (de from the user's dynamics, the integral by the trapezoid rule
    on 81 points per period), satisfies V(t) <= exp(-2 alpha (t - t_k)) V(t_k) + c h: the derivation, not only its
    consequence e'Pe <= V(t_k)."""
    from lmict.symbolic.design.controller import Controller

    ctrl = Controller(rw)
    s = rw.sampled
    P = np.linalg.inv(0.5 * (rw.X + rw.X.T))
    U = s.lk.U
    f = ctrl.dynamics
    inv = ctrl.inversion
    rng = np.random.default_rng(11)
    L = np.linalg.cholesky(np.linalg.inv(P))
    ts = np.linspace(0, H, 81)
    for _ in range(2):
        d = rng.normal(size=P.shape[0])
        x = inv.x_of_e(L @ (d / np.linalg.norm(d)) * 0.999)
        for _k in range(20):
            tau = np.asarray(ctrl.tau(x), float).ravel()
            sol = solve_ivp(lambda _t, y, tau=tau: np.asarray(f(y, tau), float).ravel(), (0, H), x, rtol=1e-11,
                            atol=1e-13, dense_output=True)
            X = sol.sol(ts).T
            E = np.array([inv.e_of_x(xx) for xx in X])
            dE = np.array([inv.e_of_x(np.asarray(f(xx, tau), float).ravel()) for xx in X])  # e = -Pi x: linear
            q = np.einsum("ti,ij,tj->t", dE, U, dE)
            V = np.empty(len(ts))
            for i, t in enumerate(ts):
                w = np.exp(2 * s.alpha * (ts[:i + 1] - t)) * q[:i + 1]
                integral = float(np.trapezoid(w, ts[:i + 1])) if i else 0.0
                V[i] = float(E[i] @ P @ E[i]) + (H - t) * integral
            bound = np.exp(-2 * s.alpha * ts) * V[0] + s.c * H
            assert np.all(V <= bound * (1 + 1e-6) + 1e-12), float(np.max(V - bound))
            x = X[-1]
