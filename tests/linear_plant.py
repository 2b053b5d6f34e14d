"""A linear test plant (issue 22.3): the cart-pole linearized at the upright pole.

Constant inertia M, forces N linear in (q, dq), one actuator on the cart: the error system (10) is linear,
so the sector model has no nonlinearity (p = 0) and the polytope is one vertex (r = 1, h_1 = 1).

Besides the lmict problem, the model is written a second time here in plain numpy (``M_NUM``, ``forces``,
``plant_rhs``, ``error_rhs``), straight from the Lagrangian below, so that the tests can check lmict
against an evaluation that shares nothing with its model, inversion or sector stages.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from lmict import DesignProblem, DesignSpec, Plant, Split

#: pole mass, pole length, cart mass, gravity, cart friction
PARAMS = {"m": 0.1, "l": 0.5, "M": 1.0, "g": 9.81, "c": 0.01}
BOX = {"e_phi": 0.15, "e_s": 0.5, "de_phi": 3.0, "de_s": 3.0}
ALPHA = 0.5
TAU_MAX = 15.0
#: a reference class for tracking (every symbol the model uses)
TRACKING_RANGES = {"qd_phi": (-0.05, 0.05), "qd_s": (-0.3, 0.3), "dqd_phi": (-0.5, 0.5), "dqd_s": (-0.5, 0.5),
                   "ddqd_phi": (-2.0, 2.0)}


def plant() -> Plant:
    """q = (phi, s): pole angle from upright, cart position; cos(phi) ~ 1 - phi^2 / 2 in V, cos(phi) ~ 1 in T."""
    q = ca.SX.sym("q", 2)
    dq = ca.SX.sym("dq", 2)
    m, l, M, g, c = (ca.SX.sym(s) for s in ("m", "l", "M", "g", "c"))
    T = 0.5 * (M + m) * dq[1] ** 2 + m * l * dq[1] * dq[0] + 0.5 * m * l ** 2 * dq[0] ** 2
    V = -0.5 * m * g * l * q[0] ** 2
    D = 0.5 * c * dq[1] ** 2
    return Plant.from_lagrangian(q, dq, T, V, dissipation=D, actuated=["s"], params=PARAMS,
                                 names=["phi", "s"], units={"phi": "rad", "s": "m"}, name="linpole",
                                 source="lmict test plant (tests/linear_plant.py)")


def problem() -> DesignProblem:
    """Non-collocated, as the paper: the pole angle commanded through the cart row."""
    return DesignProblem(plant(), Split(commanded=["phi"]), box=dict(BOX),
                         spec=DesignSpec(alpha=ALPHA, tau_max=(TAU_MAX,)))


# ------------------------------------------------------------- the same model, by hand, in numpy
_m, _l, _M, _g, _c = (PARAMS[k] for k in ("m", "l", "M", "g", "c"))
#: M of the Lagrangian above (constant)
M_NUM = np.array([[_m * _l ** 2, _m * _l], [_m * _l, _M + _m]])
#: E: the actuator acts on the cart row
E_NUM = np.array([[0.0], [1.0]])


def forces(x: np.ndarray) -> np.ndarray:
    """N(q, dq) at plant states x = (phi, s, dphi, ds), rows (k, 4) -> (k, 2): gravity on phi, friction on s."""
    x = np.atleast_2d(x)
    return np.stack([-_m * _g * _l * x[:, 0], _c * x[:, 3]], axis=1)


def plant_rhs(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """dx/dt of M q'' + N = E tau at states (k, 4) and torques (k, 1)."""
    x = np.atleast_2d(x)
    ddq = np.linalg.solve(M_NUM, (np.atleast_2d(tau) @ E_NUM.T - forces(x)).T).T
    return np.hstack([x[:, 2:], ddq])


def error_rhs(ebar: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(10) by hand: ebar = -x (phi is commanded and first, so Pi = I), the commanded acceleration
    d/dt de_phi = u (phi'' = -u), the cart's from the unactuated (pole) row M_11 phi'' + M_12 s'' + N_1 = 0."""
    e, u = np.atleast_2d(ebar), np.atleast_2d(u)
    x = -e
    ddphi = -u[:, 0]
    dds = -(forces(x)[:, 0] + M_NUM[0, 0] * ddphi) / M_NUM[0, 1]
    return -np.stack([x[:, 2], x[:, 3], ddphi, dds], axis=1)


def reference_rhs(rho: np.ndarray) -> np.ndarray:
    """d/dt x_d of a feasible reference at rho = (x_d, ddphi_d): the cart's acceleration from the pole row."""
    rho = np.atleast_2d(rho)
    xd, ddphi = rho[:, :4], rho[:, 4]
    dds = -(forces(xd)[:, 0] + M_NUM[0, 0] * ddphi) / M_NUM[0, 1]
    return np.stack([xd[:, 2], xd[:, 3], ddphi, dds], axis=1)
