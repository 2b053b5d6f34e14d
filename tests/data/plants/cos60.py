"""The README's cart-pole written as a user plant, with k (1 - cos 60 q) added to its potential (issue 22): on
the cart (``problem``, k = 1e-3, |e_s| <= 0.05) or on the pole (``pole``, k = 1e-6).  Expanded into a polynomial
in cos q, cos 60q has coefficients near 1e23 that cancel catastrophically in double."""

import casadi as ca

from lmict import DesignProblem, DesignSpec, Plant, Split


def _problem(on: int, k: float, e_s: float, name: str) -> DesignProblem:
    q = ca.SX.sym("q", 2)
    dq = ca.SX.sym("dq", 2)
    m, l, M, g, c = (ca.SX.sym(s) for s in ("m", "l", "M", "g", "c"))
    T = 0.5 * (M + m) * dq[1]**2 + m * l * ca.cos(q[0]) * dq[1] * dq[0] + 0.5 * m * l**2 * dq[0]**2
    V = m * g * l * ca.cos(q[0]) + k * (1 - ca.cos(60 * q[on]))
    D = 0.5 * c * dq[1]**2
    plant = Plant.from_lagrangian(q, dq, T, V, dissipation=D, actuated=["s"],
        params={"m": 0.1, "l": 0.5, "M": 1.0, "g": 9.81, "c": 0.01},
        names=["phi", "s"], units={"phi": "rad", "s": "m"}, name=name)
    return DesignProblem(plant, Split(commanded=["phi"]),
                         box={"e_phi": 0.15, "e_s": e_s, "de_phi": 3, "de_s": 3},
                         spec=DesignSpec(alpha=0.5))


def problem() -> DesignProblem:
    """k = 1e-3 on the cart coordinate s."""
    return _problem(1, 1e-3, 0.05, "mypole")


def pole() -> DesignProblem:
    """k = 1e-6 on the pole angle phi (1e-3 there makes the LMIs infeasible)."""
    return _problem(0, 1e-6, 0.5, "pole60")
