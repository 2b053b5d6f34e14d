"""The law as the machine computes it (issue 22.1): the proved rounding in the certificate, the plant of the issue
(V += 1e-3 (1 - cos 60 s)) certified and true on its own Lagrangian written in numpy, a law whose evaluation
cancels refused by name, and the claim's pieces checked against evaluations that share nothing with them."""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import lmict
from lmict.symbolic.design.controller import Controller
from lmict.symbolic.errors import RoundingBoundError
from lmict.symbolic.library import plants
from lmict.symbolic.machine.floating import ROUNDING_FRACTION, input_effect_bound, law_program
from lmict.symbolic.pipeline import load_user_object
from lmict.symbolic.sampled.emulation import SampledBounds

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from replay import mp_replay  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "data" / "plants"
MP = {"m": 0.1, "l": 0.5, "M": 1.0, "g": 9.81, "c": 0.01}


#: the plants of the issue: (file, coordinate carrying the extra potential term, its coefficient k); "poles" is
#: k (1/(0.3 - phi) + 1/(0.3 + phi)), the others k (1 - cos 60 q)
PLANTS = {"cos60": ("s", 1e-3), "pole60": ("phi", 1e-6), "poles": ("phi", 1e-5)}


def _rhs(x: np.ndarray, tau: float, where: str, k: float) -> np.ndarray:
    """The Euler-Lagrange equations of tests/data/plants/cos60.py (both functions) and poles.py, derived by hand from
    their T, V and D as written (q = (phi, s)): M = [[m l^2, m l cos phi], [m l cos phi, M + m]],
    N = (-m g l sin phi, -m l sin(phi) dphi^2 + c ds) + the extra term's gradient on q_where's row; the force on
    the cart row."""
    m, l, Mc, g, c = MP["m"], MP["l"], MP["M"], MP["g"], MP["c"]
    phi, s, dphi, ds = x
    Mq = np.array([[m * l * l, m * l * math.cos(phi)], [m * l * math.cos(phi), Mc + m]])
    N = np.array([-m * g * l * math.sin(phi), -m * l * math.sin(phi) * dphi ** 2 + c * ds])
    i = 0 if where == "phi" else 1
    if k == 1e-5:                                   # d/dphi of k (1/(0.3 - phi) + 1/(0.3 + phi))
        N[i] += k * (1 / (0.3 - x[i]) ** 2 - 1 / (0.3 + x[i]) ** 2)
    else:
        N[i] += 60 * k * math.sin(60 * x[i])
    qdd = np.linalg.solve(Mq, np.array([0.0, tau]) - N)
    return np.array([dphi, ds, qdd[0], qdd[1]])


#: plant name -> its reference in tests/data/plants
REFS = {"cos60": "cos60.py:problem", "pole60": "cos60.py:pole", "poles": "poles.py:problem"}


def _controller(name: str) -> Controller:
    return Controller(lmict.solve(load_user_object(str(DATA / REFS[name]), "plant")()))


@pytest.fixture(scope="module")
def cos60():
    return _controller("cos60")


def test_the_issue_plant_is_certified_with_a_small_proved_rounding(cos60):
    cert = cos60.design.certificate
    assert cert.certified and cert.rounding is not None and cert.rounding.ok
    assert cert.rounding.tau[0] < 1e-7 and cert.rounding.ultimate <= ROUNDING_FRACTION     # not 1.4e4 N
    assert "0.06*sin((60*s))" in str(cos60.plant.N_expr).replace(" ", "")   # the user's form, not a polynomial


def _ellipsoid_boundary(P: np.ndarray, k: int, rng) -> np.ndarray:
    L = np.linalg.cholesky(P)
    u = rng.standard_normal((k, len(P)))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return np.linalg.solve(L.T, u.T).T                                       # e' P e = 1


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_the_decay_holds_on_the_users_own_lagrangian_pointwise_and_in_simulation(name, cos60):
    """dV/dt + 2 alpha V <= 2 omega on the boundary of the certified ellipsoid, the torque from the compiled-law
    replay (what the C computes) and the dynamics from the hand derivation above; then a run from the boundary."""
    ctrl = cos60 if name == "cos60" else _controller(name)
    where, kk = PLANTS[name]
    rng = np.random.default_rng(int.from_bytes(os.urandom(4), "little"))
    d = ctrl.design
    assert d.certificate.certified
    P, alpha = np.asarray(d.P), float(d.spec.alpha)
    inv = ctrl.inversion
    prog = law_program(ctrl, check_contract=False)      # the poles law has no C (its contract), but runs here
    E = _ellipsoid_boundary(P, 400, rng)
    X = inv.x_of_e(E)
    tau = prog.evaluate(X, "double")["tau"][:, 0]
    worst = -np.inf
    for e, x, t in zip(E, X, tau, strict=True):
        edot = inv.e_of_x(_rhs(x, t, where, kk))                                  # e = -Pi x, linear
        worst = max(worst, 2 * e @ P @ edot + 2 * alpha * (e @ P @ e))
    assert worst <= 2 * d.certificate.rounding.omega + 1e-9, worst
    x = X[0].copy()
    V0, h = float(E[0] @ P @ E[0]), 1e-3
    for k in range(3000):                                                    # RK4 with the torque held per step
        t = float(prog.evaluate(x[None, :], "double")["tau"][0, 0])
        k1 = _rhs(x, t, where, kk)
        k2 = _rhs(x + h / 2 * k1, t, where, kk)
        k3 = _rhs(x + h / 2 * k2, t, where, kk)
        k4 = _rhs(x + h * k3, t, where, kk)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        e = inv.e_of_x(x)
        assert e @ P @ e <= V0 * math.exp(-2 * alpha * (k + 1) * h) * 1.05 + 1e-12, k


def test_a_law_that_cancels_in_double_is_refused_by_name():
    """5e-4 ((1e16 + s)^2 - 1e32 - 2e16 s) = 5e-4 s^2 exactly, but its gradient evaluates with an error of ~1e-3 N
    in double: the design is refused with the term and the size."""
    problem = load_user_object(f"{DATA / 'cancel.py'}:problem", "plant")()
    with pytest.raises(RoundingBoundError, match=r"offset N1 - M12 M22\^-1 N2 of \(9\).*error up to"):
        lmict.solve(problem)


def test_the_effect_bound_covers_the_input_map_at_states_of_the_box():
    """beta >= |P^(1/2) d(ebar dot)/d tau| at states of the box, d(ebar dot)/d tau = -Pi [0; M^-1 E] from the
    plant's M evaluated in numpy."""
    ctrl = lmict.controller_for(plants.problem("cartpole"))
    beta = input_effect_bound(ctrl.design)
    P = np.asarray(ctrl.design.P)
    L = np.linalg.cholesky(P)
    plant, inv = ctrl.plant, ctrl.inversion
    import casadi as ca

    Mf = ca.Function("M", [plant.q], [plant.numeric(plant.M_expr)])
    rng = np.random.default_rng(1)
    box = ctrl.sector.box
    n = plant.n
    Ecol = np.zeros((n, ctrl.nu))
    for j, row in enumerate(inv.rows_a):
        Ecol[row, j] = 1.0
    for _ in range(500):
        e = rng.uniform(box.lo, box.hi)
        x = inv.x_of_e(e)
        qdd = np.linalg.solve(np.array(Mf(x[:n])), Ecol)
        K = -(inv.Pi @ np.vstack([np.zeros((n, ctrl.nu)), qdd]))
        assert np.linalg.norm(L.T @ K, 2) <= beta


def test_the_python_law_is_within_the_bound_of_a_60_digit_replay():
    """The Python law (CasADi, libm's sin and cos) against the law's instructions in mpmath."""
    ctrl = lmict.controller_for(plants.problem("cartpole"))
    claim = ctrl.design.certificate.rounding
    prog = law_program(ctrl)
    from lmict.codegen.states import box_states

    X = box_states(ctrl, 30, seed=int.from_bytes(os.urandom(4), "little"))
    got = ctrl.evaluate(X)["tau"]
    for k, x in enumerate(X):
        ex = mp_replay(prog, [float(v) for v in x])
        assert abs(float(got[k, 0]) - float(ex["tau"][0])) <= claim.tau[0]


def test_the_sampled_certificate_pays_for_the_rounding():
    b = SampledBounds(nu=10.0, beta=1.0, a=2.0, kappa=3.0, alpha=1.0)
    assert b.certifies(1e-3)
    assert not SampledBounds(nu=10.0, beta=1.0, a=2.0, kappa=3.0, alpha=1.0, drift=2.0).certifies(1e-3)
    ctrl = lmict.controller_for(plants.problem("cartpole"))
    from lmict.symbolic.sampled.emulation import sampled_bounds

    assert sampled_bounds(ctrl).drift > 0
