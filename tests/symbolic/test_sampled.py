"""The sampled-data certificate: sound enclosures, the continuous limit, a refused period, h* as the edge,
Monte Carlo with the torque held, the design-file claim re-checked, and a period where it really fails."""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest

from lmict.cli import main
from lmict.symbolic.errors import DesignFileError
from lmict.symbolic.evaluate.montecarlo import monte_carlo
from lmict.symbolic.files.designfile import load_design
from lmict.symbolic.files.savefile import save_design
from lmict.symbolic.library import plants
from lmict.symbolic.sampled.emulation import H_STAR_REL_TOL, certify_sampled, jacobian_enclosures


@pytest.fixture(scope="module")
def cert(cartpole_certified):
    return certify_sampled(cartpole_certified)


def _inside(ball, M: np.ndarray) -> bool:
    lo = np.array([[float(ball[i, j].mid() - ball[i, j].rad()) for j in range(ball.ncols())]
                   for i in range(ball.nrows())])
    hi = np.array([[float(ball[i, j].mid() + ball[i, j].rad()) for j in range(ball.ncols())]
                   for i in range(ball.nrows())])
    return bool(np.all(M >= lo - 1e-9 * np.abs(lo)) and np.all(M <= hi + 1e-9 * np.abs(hi)))


def test_enclosures_contain_the_true_jacobians(cartpole_certified):
    """At random states of the box around the ellipsoid, the Jacobians of the law and of the closed loop
    (CasADi, exact graph) and the torque-to-state map lie in their ball enclosures."""
    ctrl = cartpole_certified
    enc = jacobian_enclosures(ctrl)
    inv = ctrl.inversion
    e = inv.ebar
    tau = ca.substitute(ctrl.expressions["tau"], ctrl.expressions["x"], inv.x_of_e(e))
    u = ca.substitute(ctrl.expressions["u"], ctrl.expressions["x"], inv.x_of_e(e))
    phi = inv.drift + ca.mtimes(inv.input_map, u)
    jac = ca.Function("j", [e], [ca.jacobian(tau, e), ca.jacobian(phi, e)])
    lo, hi = enc["box"]
    rng = np.random.default_rng(9)
    for _ in range(300):
        pt = lo + rng.random(lo.size) * (hi - lo)
        T, A = (np.array(m, float) for m in jac(pt))
        assert _inside(enc["T"], T) and _inside(enc["A"], A)


def test_small_periods_agree_with_the_continuous_certificate(cert):
    """Same ellipsoid (the sampled certificate is stated on the continuous P), and as h -> 0 the per-sample
    decay tends to the continuous alpha: gamma(h) = 1 - alpha h + O(h^2), never below exp(-alpha h)."""
    b = cert.bounds
    for h in (1e-8, 1e-7, 1e-6):
        g = b.gamma_upper(h)
        assert g >= math.exp(-b.alpha * h) * (1 - 1e-15)
        assert -math.log(g) / h == pytest.approx(b.alpha, rel=2e-3)


@pytest.mark.parametrize("h", [1e-15, 1e-20, 1e-100, 1e-300, 5e-324])
def test_tiny_periods_are_decided_on_gamma_minus_one_not_on_gamma_rounded(cartpole_certified, cert, h):
    """gamma(h) = 1 - alpha h + O(h^2) rounds to 1 in double below h ~ 1e-16: the decision is the sign of a
    ball of gamma(h) - 1 (expm1, 128 bits), so every h <= h* is certified, the decrement and the decay
    rate proved from it."""
    b = cert.bounds
    assert b.certifies(h)
    d = b.gamma_minus_one_upper(h)
    assert d <= -b.alpha * h * (1 - 1e-6) or (h < 1e-307 and d <= 0)   # ~ -alpha h, to the double it rounds to
    c = certify_sampled(cartpole_certified, h, cert.bounds)
    assert c.certified and c.gamma >= 1 - 2 * b.alpha * h               # gamma itself: an upper bound, kept
    assert c.alpha_h == pytest.approx(b.alpha, rel=1e-6) and c.alpha_h <= b.alpha
    assert "CERTIFIED" in str(c) and "NOT" not in str(c)


def test_a_tiny_period_on_the_command_line_is_certified(capsys):
    assert main(["design", "cartpole", "--sample-period", "1e-20"]) == 0
    out = capsys.readouterr().out
    assert "at h = 1e-17 ms: CERTIFIED" in out and "exp(-2 h)" in out


def test_h_star_is_the_edge_of_the_certificate(cert):
    b = cert.bounds
    assert cert.h_star >= 1e-3, "the paper's cart-pole at 1 kHz"
    assert b.certifies(cert.h_star)
    assert not b.certifies(cert.h_star * (1 + 2 * H_STAR_REL_TOL))
    hs = np.linspace(cert.h_star / 50, cert.h_star, 20)
    assert all(b.gamma_upper(h) < 1 for h in hs)


def test_a_large_period_is_refused(cartpole_certified, cert, capsys):
    big = 20 * cert.h_star
    c = certify_sampled(cartpole_certified, big, cert.bounds)
    assert not c.certified and c.gamma >= 1 and "NOT certified" in str(c)
    assert main(["design", "cartpole", "--sample-period", f"{big:.6g}", "--sampled-method", "emulation"]) == 3
    assert "is NOT certified" in capsys.readouterr().err


def test_monte_carlo_with_the_torque_held_at_h_star(cartpole_certified, cert):
    h = cert.h_star
    c = certify_sampled(cartpole_certified, h, cert.bounds)
    rep = monte_carlo(cartpole_certified, n=200, t_final=2.0, dt=h / 2, sample_period=h, gamma=c.gamma)
    assert rep.sample_period == h and rep.n_violations == 0, str(rep)
    assert rep.worst["monotone_ratio"] <= 1.0


def test_the_certificate_is_not_vacuous_a_long_period_breaks_it(cartpole_certified, cert):
    """Honest limits: at 0.1 s (about 60 x h*) trajectories leave the ellipsoid between samples."""
    rep = monte_carlo(cartpole_certified, n=100, t_final=2.0, dt=1e-3, sample_period=0.1)
    assert rep.n_violations > 0 and rep.worst["monotone_ratio"] > 1.0


def test_the_sampled_claim_in_a_design_file_is_rechecked(tmp_path, cartpole_certified, cert):
    from dataclasses import replace

    d = replace(cartpole_certified.design, sampled=certify_sampled(cartpole_certified, 1e-3, cert.bounds))
    path = save_design(d, tmp_path / "d.json", "cartpole")
    back = load_design(path, plants.cartpole())
    assert back.sampled is not None and back.sampled.certified and back.sampled.h == 1e-3
    raw = json.loads(path.read_text())
    for key, value in (("h_star", raw["sampled"]["h_star"] * 2), ("certified", False), ("sample_period", -1.0)):
        bad = json.loads(path.read_text())
        bad["sampled"][key] = value
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(DesignFileError, match="sampled"):
            load_design(tmp_path / "bad.json", plants.cartpole())
