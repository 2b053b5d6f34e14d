"""The Python law's contract (issue 10.3, 10.4): never a non-finite tau, status -1 / -2 with tau = 0, the
status an exact integer for large plants."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from lmict.symbolic import controller_for
from lmict.symbolic.design.controller import STATUS_NONFINITE_INPUT, STATUS_NONFINITE_LAW, quadratic_form

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from plant8 import problem8  # noqa: E402


def test_nonfinite_codes_and_zero_torque(cartpole_certified):
    c = cartpole_certified
    r = c.evaluate(np.array([[np.nan, 0, 0, 0], [0, np.inf, 0, 0], [-0.1, -1e308, 0, 0], [1e308, 0, 0, 0],
                             [0.01, 0, 0, 0]]))
    assert list(r["status"][:4]) == [STATUS_NONFINITE_INPUT] * 2 + [STATUS_NONFINITE_LAW] * 2
    assert np.all(r["tau"][:4] == 0) and r["status"][4] == 0 and r["tau"][4] != 0
    assert r["status"].dtype == np.int64


def test_random_extreme_states_never_give_a_nonfinite_tau(cartpole_certified):
    rng = np.random.default_rng()
    X = rng.choice([-1, 1], (30_000, 4)) * 10.0 ** rng.uniform(-320, 308, (30_000, 4))
    specials = np.array([0.0, -0.0, 5e-324, 1e308, -1e308, np.nan, np.inf, -np.inf])
    mask = rng.random(X.shape) < 0.2
    X[mask] = rng.choice(specials, mask.sum())
    r = cartpole_certified.evaluate(X)
    finite_in = np.all(np.isfinite(X), axis=1)
    assert np.all(np.isfinite(r["tau"]))
    assert np.all(r["tau"][r["status"] < 0] == 0)
    assert np.all((r["status"] == STATUS_NONFINITE_INPUT) == ~finite_in)
    assert np.any(r["status"] == STATUS_NONFINITE_LAW) and np.any(r["status"] > 0)


def test_quadratic_form_is_e_P_e(cartpole_certified):
    import casadi as ca

    P = cartpole_certified.design.P
    e = ca.SX.sym("e", 4)
    f = ca.Function("V", [e], [quadratic_form(P, e)])
    E = np.random.default_rng(0).normal(size=(100, 4))
    V = np.array([float(f(x)) for x in E])
    np.testing.assert_allclose(V, np.einsum("ki,ij,kj->k", E, P, E), rtol=1e-13)


def test_sixteen_states_status_is_exact_beyond_bit_31():
    """NX = 16: the ellipsoid bit is bit 32, set exactly (an int64), with every face bit below it."""
    c = controller_for(problem8())
    assert c.nx == 16 and c.ellipsoid_bit == 32
    box = c.sector.box
    x = c.inversion.x_of_e(np.array([box.hi[k] * 1.5 if k in (0, 15) else 0.0 for k in range(16)]))
    st = int(c.evaluate(x)["status"])
    assert st == (1 << 32) | (1 << 1) | (1 << 31)
    assert c.evaluate(np.zeros(16))["status"] == 0
