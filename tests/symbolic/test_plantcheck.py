"""The simulated true plant is the user's own expressions, and a 256-bit spot check refuses one that double
cannot evaluate (issue 22)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from lmict import Plant
from lmict.symbolic.errors import SimulationError
from lmict.symbolic.evaluate.plantcheck import spot_check_dynamics
from lmict.symbolic.library import plants


def _pendulum_on_cart(normalize: bool, N_extra=None) -> Plant:
    q = ca.SX.sym("q", 2)
    dq = ca.SX.sym("dq", 2)
    # T from centre-of-mass velocities: the normalization rewrites sin^2 + cos^2, the user's form keeps them
    vx = dq[1] + 0.5 * ca.cos(q[0]) * dq[0]
    vy = -0.5 * ca.sin(q[0]) * dq[0]
    T = 0.5 * 1.0 * dq[1] ** 2 + 0.5 * 0.1 * (vx ** 2 + vy ** 2)
    V = 0.1 * 9.81 * 0.5 * ca.cos(q[0])
    return Plant.from_lagrangian(q, dq, T, V, actuated=[1], names=["phi", "s"], name="pc", normalize=normalize)


def test_the_true_plant_is_the_users_derivation_and_the_model_its_normal_form():
    p = _pendulum_on_cart(True)
    raw = _pendulum_on_cart(False)
    assert str(p.M_user) == str(raw.M_expr) and str(p.N_user) == str(raw.N_expr)
    assert str(p.M_expr) != str(raw.M_expr)                           # the model is the normalized form
    rng = np.random.default_rng(0)
    for _ in range(50):
        x, t = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 1)
        a = np.array(p.dynamics_function()(x, t)).ravel()
        b = np.array(raw.dynamics_function()(x, t)).ravel()
        assert np.allclose(a, b, rtol=1e-13, atol=1e-13)


def test_the_spot_check_passes_the_library_and_refuses_a_cancelling_plant():
    for name in ("cartpole", "acrobot", "furuta"):
        plant = plants.get(name) if hasattr(plants, "get") else getattr(plants, name)()
        rng = np.random.default_rng(1)
        X = rng.uniform(-0.3, 0.3, (4, 2 * plant.n))
        T = rng.uniform(-1, 1, (4, len(plant.actuated)))
        assert spot_check_dynamics(plant, plant.actuated, X, T) <= 1e-12
    q = ca.SX.sym("q", 2)
    dq = ca.SX.sym("dq", 2)
    M = ca.SX(np.diag([1.0, 2.0]))
    N = ca.vertcat(0.1 * q[0], ((q[1] + 1e16) * (q[1] + 1e16) - 1e32) / 4e16)   # 0.5 s + s^2/4e16; not in double
    bad = Plant.from_equations(q, dq, M, N, actuated=[1], names=["a", "s"], name="bad", normalize=False)
    with pytest.raises(SimulationError, match="evaluates inaccurately in double"):
        spot_check_dynamics(bad, [1], np.array([[0.1, 0.3, 0.0, 0.0]]), np.array([[0.2]]))
