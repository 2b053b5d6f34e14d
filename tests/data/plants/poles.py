"""The cart-pole written as a user plant (``mypole``) with a bounded rational term in its potential (issue 22.1).

V += 1e-5 (1/(0.3 - phi) + 1/(0.3 + phi)) is smooth and bounded on |phi| <= 0.15, but the plain
interval enclosure of its normalized denominator over the whole box contains 0: the bounding must
split the box before it refuses anything.
"""

import casadi as ca

from lmict import DesignProblem, DesignSpec, Plant, Split


def problem() -> DesignProblem:
    """The worked example's cart-pole with the rational potential term."""
    q = ca.SX.sym("q", 2)
    dq = ca.SX.sym("dq", 2)
    m, l, M, g, c = (ca.SX.sym(s) for s in ("m", "l", "M", "g", "c"))
    T = 0.5 * (M + m) * dq[1] ** 2 + m * l * ca.cos(q[0]) * dq[1] * dq[0] + 0.5 * m * l**2 * dq[0] ** 2
    V = m * g * l * ca.cos(q[0]) + 1e-5 * (1 / (0.3 - q[0]) + 1 / (0.3 + q[0]))
    D = 0.5 * c * dq[1] ** 2
    plant = Plant.from_lagrangian(
        q, dq, T, V, dissipation=D, actuated=["s"],
        params={"m": 0.1, "l": 0.5, "M": 1.0, "g": 9.81, "c": 0.01},
        names=["phi", "s"], units={"phi": "rad", "s": "m"}, name="poles")
    return DesignProblem(plant, Split(commanded=["phi"]),
                         box={"e_phi": 0.15, "e_s": 0.5, "de_phi": 3, "de_s": 3},
                         spec=DesignSpec(alpha=0.5, tau_max=(15.0,)))
