"""A user's two-link arm (issue 28): passive shoulder, unequal links, viscous friction on both joints.

T is written from the links' centre-of-mass velocities (sum of 1/2 m |v_c|^2 + 1/2 I omega^2), angles
from upright, the elbow relative to the first link; the split is non-collocated (the passive shoulder
commanded through the elbow's torque).
"""

import casadi as ca

from lmict import DesignProblem, DesignSpec, Plant, Split


def problem() -> DesignProblem:
    """The arm, its non-collocated split and a small box about upright."""
    q = ca.SX.sym("q", 2)
    dq = ca.SX.sym("dq", 2)
    m1, m2, l1, lc1, lc2, I1, I2, g, b1, b2 = (
        ca.SX.sym(s) for s in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g", "b1", "b2"))
    sh, el = q[0], q[1]
    x1, y1 = lc1 * ca.sin(sh), lc1 * ca.cos(sh)
    x2, y2 = l1 * ca.sin(sh) + lc2 * ca.sin(sh + el), l1 * ca.cos(sh) + lc2 * ca.cos(sh + el)

    def rate(f: ca.SX) -> ca.SX:
        return ca.jtimes(f, q, dq)

    T = (0.5 * m1 * (rate(x1) ** 2 + rate(y1) ** 2) + 0.5 * I1 * dq[0] ** 2
         + 0.5 * m2 * (rate(x2) ** 2 + rate(y2) ** 2) + 0.5 * I2 * (dq[0] + dq[1]) ** 2)
    V = g * (m1 * y1 + m2 * y2)
    D = 0.5 * b1 * dq[0] ** 2 + 0.5 * b2 * dq[1] ** 2
    plant = Plant.from_lagrangian(
        q, dq, T, V, dissipation=D, actuated=["el"],
        params={"m1": 1.2, "m2": 0.8, "l1": 0.6, "lc1": 0.3, "lc2": 0.2, "I1": 0.04, "I2": 0.05,
                "g": 9.81, "b1": 0.05, "b2": 0.08},
        names=["sh", "el"], units={"sh": "rad", "el": "rad"}, name="arm2_user")
    return DesignProblem(plant, Split(commanded=["sh"]),
                         box={"e_sh": 0.1, "e_el": 0.2, "de_sh": 1, "de_el": 2},
                         spec=DesignSpec(alpha=0.5, tau_max=(20.0,)))
