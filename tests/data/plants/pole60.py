import casadi as ca

from lmict import DesignProblem, DesignSpec, Plant, Split


def problem() -> DesignProblem:
    q = ca.SX.sym("q", 2)
    dq = ca.SX.sym("dq", 2)
    m, l, M, g, c = (ca.SX.sym(s) for s in ("m", "l", "M", "g", "c"))
    T = 0.5 * (M + m) * dq[1]**2 + m * l * ca.cos(q[0]) * dq[1] * dq[0] + 0.5 * m * l**2 * dq[0]**2
    V = m * g * l * ca.cos(q[0]) + 1e-6 * (1 - ca.cos(60 * q[0]))
    D = 0.5 * c * dq[1]**2
    plant = Plant.from_lagrangian(q, dq, T, V, dissipation=D, actuated=["s"],
        params={"m": 0.1, "l": 0.5, "M": 1.0, "g": 9.81, "c": 0.01},
        names=["phi", "s"], units={"phi": "rad", "s": "m"}, name="pole60")
    return DesignProblem(plant, Split(commanded=["phi"]),
                         box={"e_phi": 0.15, "e_s": 0.5, "de_phi": 3, "de_s": 3},
                         spec=DesignSpec(alpha=0.5))
