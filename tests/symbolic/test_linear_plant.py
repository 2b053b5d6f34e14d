"""A linear plant, p = 0 (issue 22.3): one vertex, the true Jacobian, through every stage of the design.

The plant (tests/linear_plant.py) is the cart-pole linearized at the upright pole: constant M, N linear.
Every check is against the plant as written there in numpy, not through lmict's model or sector stages.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from lmict import Controller, analyze, synthesize
from lmict.cli import main
from lmict.symbolic import controller_for
from lmict.symbolic.pipeline import design_tracking, polytope_of
from lmict.symbolic.sampled.emulation import certify_sampled
from lmict.symbolic.sector.polytope import _h_names, corner_bits
from lmict.symbolic.tracking.design import TrackingController, TrackingProblem
from lmict.symbolic.tracking.simulation import ellipsoid_starts

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import linear_plant as lp  # noqa: E402

REF = f"{Path(lp.__file__)}:problem"


@pytest.fixture(scope="module")
def poly():
    return polytope_of(lp.problem())


@pytest.fixture(scope="module")
def ctrl():
    return controller_for(lp.problem())


def _box_points(box, rng, k):
    return rng.uniform(box.lo, box.hi, size=(k, box.lo.size))


def _V(P, E):
    return np.einsum("ki,ij,kj->k", E, P, E)


def test_corner_bits_are_the_paper_order_and_one_empty_corner_for_p_0():
    assert corner_bits(0).shape == (1, 0)
    assert corner_bits(2).tolist() == [[0, 0], [0, 1], [1, 0], [1, 1]]
    assert corner_bits(5).shape == (32, 5)
    assert [int("".join(map(str, b)), 2) for b in corner_bits(4)] == list(range(16))     # z_1 the MSB
    assert _h_names(0) == ["h1 = 1"] and _h_names(1) == ["h1 = w0^1", "h2 = w1^1"]


def test_one_vertex_equal_to_the_jacobian_of_the_true_error_dynamics(poly):
    sm = poly.sector
    assert sm.p == 0 and poly.r == 1
    assert np.array_equal(sm.inversion.Pi, np.eye(4))              # error_rhs assumes ebar = -x
    n2 = 4
    # the Jacobian of (10) as written by hand, column by column (the dynamics are linear: central
    # differences of step 1 are exact up to rounding)
    J_A = np.stack([(lp.error_rhs(np.eye(n2)[j], [0.0]) - lp.error_rhs(-np.eye(n2)[j], [0.0]))[0] / 2
                    for j in range(n2)], axis=1)
    J_B = ((lp.error_rhs(np.zeros(n2), [1.0]) - lp.error_rhs(np.zeros(n2), [-1.0]))[0] / 2)[:, None]
    np.testing.assert_allclose(poly.A[0], J_A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(poly.B[0], J_B, rtol=0, atol=1e-12)
    # ... and the vertex is the dynamics everywhere in the box, with h_1 = 1
    rng = np.random.default_rng(1)
    E = _box_points(sm.box, rng, 500)
    U = rng.uniform(-10, 10, (500, 1))
    np.testing.assert_allclose(E @ poly.A[0].T + U @ poly.B[0].T, lp.error_rhs(E, U), rtol=0, atol=1e-12)
    assert np.array_equal(poly.memberships(E), np.ones((500, 1)))
    assert "h order: h1 = 1" in str(poly)
    dA, dB = poly.perturbation(0)
    assert dA.shape == (4, 4) and dB.shape == (4, 1) and np.all(dA >= 0) and np.all(dB >= 0)


@pytest.mark.parametrize("relaxation", ["tuan", "wang", "input", "common"])
def test_every_relaxation_certifies_one_gain(poly, relaxation, claims_hold):
    from dataclasses import replace

    d = synthesize(poly, replace(lp.problem().spec, relaxation=relaxation))
    assert d.certificate.certified and len(d.F) == 1
    claims_hold(Controller(d), k=2000)


def test_the_law_is_the_computed_torque_on_the_plant_as_written(ctrl):
    """tau of (9) applied to the numpy plant gives the commanded acceleration phi'' = -u, and the
    certified decay holds pointwise on the ellipsoid for the plant as written."""
    rng = np.random.default_rng(2)
    E = ellipsoid_starts(ctrl.design.P, 2000, rng)
    X = -E
    out = ctrl.evaluate(X)
    assert np.all(out["status"] == 0) and np.array_equal(out["h"], np.ones((2000, 1)))
    xdot = lp.plant_rhs(X, out["tau"])
    np.testing.assert_allclose(xdot[:, 2], -out["u"][:, 0], rtol=0, atol=1e-9)
    Edot = -xdot
    P, alpha = ctrl.design.P, ctrl.design.spec.alpha
    assert np.max(2 * np.einsum("ki,ij,kj->k", E, P, Edot) + 2 * alpha * _V(P, E)) <= 1e-12
    assert np.abs(out["tau"]).max() <= lp.TAU_MAX


def _rk4(f, x, dt):
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_closed_loop_on_the_plant_as_written_decays_continuous_and_sampled(ctrl):
    """From the ellipsoid's boundary: V(t) <= V(0) e^{-2 alpha t} in continuous time (RK4, 2 ms), and
    V(t_k+1) <= V(t_k) with tau held for the certified period (zero-order hold)."""
    P, alpha = ctrl.design.P, ctrl.design.spec.alpha
    rng = np.random.default_rng(3)
    x = -ellipsoid_starts(P, 16, rng, boundary=1.0)
    dt, steps = 2e-3, 1000                                      # 2 s
    V0 = _V(P, x)
    for k in range(1, steps + 1):
        x = _rk4(lambda y: lp.plant_rhs(y, ctrl.evaluate(y)["tau"]), x, dt)
        if k % 50 == 0:
            assert np.all(_V(P, x) <= V0 * np.exp(-2 * alpha * k * dt) * (1 + 1e-6))
    assert np.all(_V(P, x) <= 0.2 * V0)

    cert = certify_sampled(ctrl, 1e-3)
    assert cert.certified and cert.h_star >= 1e-3
    assert not certify_sampled(ctrl, 2 * cert.h_star, cert.bounds).certified
    h = cert.h_star
    x = -ellipsoid_starts(P, 16, rng, boundary=1.0)
    V = _V(P, x)
    for _ in range(200):
        tau = ctrl.evaluate(x)["tau"]                           # held over the period
        for _ in range(10):
            x = _rk4(lambda y, t=tau: lp.plant_rhs(y, t), x, h / 10)
        Vn = _V(P, x)
        assert np.all(Vn <= V * (1 + 1e-9))
        V = Vn


def test_analysis_certifies_the_design_and_refuses_the_open_loop(poly, ctrl):
    d = ctrl.design
    again = analyze(poly, d.spec, d.X, d.F)
    assert again.certificate.certified
    assert not analyze(poly, d.spec, d.X, [0.0 * d.F[0]]).certificate.verified     # the pole falls


def test_tracking_of_the_linear_plant_is_one_vertex_and_holds_on_the_plant_as_written():
    tp = TrackingProblem(lp.problem(), lp.TRACKING_RANGES)
    tc = TrackingController(design_tracking(tp))
    poly = tc.design.polytope
    assert poly.sector.p == 0 and poly.r == 1 and tc.design.certificate.certified
    rng = np.random.default_rng(4)
    k = 2000
    E = ellipsoid_starts(tc.design.P, k, rng)
    lo = np.array([tp.ranges.get(n, (0.0, 0.0))[0] for n in tc.inversion.ref_names])
    hi = np.array([tp.ranges.get(n, (0.0, 0.0))[1] for n in tc.inversion.ref_names])
    Rho = rng.uniform(lo, hi, (k, lo.size))
    Xd = Rho[:, :4]
    X = Xd - E                                                    # ebar = Pi (x_d - x), Pi = I
    out = tc.evaluate(X, Rho)
    assert np.all(out["status"] == 0)
    Edot = lp.reference_rhs(Rho) - lp.plant_rhs(X, out["tau"])
    P, alpha = tc.design.P, tc.design.spec.alpha
    assert np.max(2 * np.einsum("ki,ij,kj->k", E, P, Edot) + 2 * alpha * _V(P, E)) <= 1e-12
    assert np.abs(out["tau"]).max() <= lp.TAU_MAX


def test_the_command_line_designs_samples_and_tracks_it(tmp_path, capsys):
    d = tmp_path / "d.json"
    assert main(["design", REF, "--sample-period", "0.001", "--json", str(d)]) == 0
    out = capsys.readouterr().out
    assert "r = 1 vertices" in out and ": CERTIFIED (" in out and "at h = 1 ms: CERTIFIED" in out
    assert main(["design", REF, "--max-sample-period"]) == 0
    assert "largest certified sample period h*" in capsys.readouterr().out
    assert main(["-q", "simulate", REF, "--design", str(d), "--t-final", "2"]) == 0
    assert "inside the certified set" in capsys.readouterr().out
    ranges = [a for n, (lo, hi) in lp.TRACKING_RANGES.items() for a in ("--range", f"{n}:{lo}:{hi}")]
    j = tmp_path / "track.json"
    assert main(["-q", "track", REF, *ranges, "--move", "s=0.2:2", "--hold", "0.5", "-n", "6", "--refs", "1",
                 "--json", str(j)]) == 0
    capsys.readouterr()
    res = json.loads(j.read_text())
    assert res["certified"] and res["monte_carlo"]["n"] == 6 and res["monte_carlo"]["violations"] == 0


FACTORIZATION = '''
import casadi as ca
from lmict import UserFactorization


def linear(inv) -> UserFactorization:
    """No nonlinearity: A, B constant (the hand-derived error dynamics of tests/linear_plant.py)."""
    g, l = inv.plant.params["g"], inv.plant.params["l"]
    A = ca.SX.zeros(4, 4)
    A[0, 2] = A[1, 3] = 1
    A[3, 0] = g
    B = ca.SX.zeros(4, 1)
    B[2, 0] = 1
    B[3, 0] = -l
    return UserFactorization((), ca.SX.sym("z", 0), A, B)


def wrong(inv) -> UserFactorization:
    f = linear(inv)
    A = ca.SX(f.A_of_z)
    A[3, 0] = 0                                   # gravity left out
    return UserFactorization((), f.zsym, A, f.B_of_z)
'''


def test_a_user_factorization_without_nonlinearity_certifies_and_a_wrong_one_is_refused(tmp_path, capsys):
    f = tmp_path / "lin_fac.py"
    f.write_text(FACTORIZATION)
    assert main(["design", REF, "--factorization", f"{f}:linear"]) == 0
    out = capsys.readouterr().out
    assert "r = 1 vertices" in out and ": CERTIFIED (" in out
    assert main(["design", REF, "--factorization", f"{f}:wrong"]) == 2
    err = capsys.readouterr().err
    assert "FactorizationError" in err and "A[3,0]" in err and len(err.strip().splitlines()) == 1
