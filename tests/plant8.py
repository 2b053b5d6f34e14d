"""An 8-DOF test plant whose sector model stays small: seven carts in a spring chain (constant inertia),
the last one carrying a pendulum (the only nonlinearity: sin and cos of its angle).  All carts are
actuated, the pendulum is not; NX = 16, so the status needs bit 32 (a long long in the C)."""

from __future__ import annotations

import casadi as ca

from lmict import DesignProblem, DesignSpec, Plant, Split

N_CARTS = 7


def plant8() -> Plant:
    q = ca.SX.sym("q", N_CARTS + 1)
    dq = ca.SX.sym("dq", N_CARTS + 1)
    m, mp, l, inertia, k, g = 1.0, 0.2, 0.5, 0.01, 10.0, 9.81
    th, dth = q[N_CARTS], dq[N_CARTS]
    T = sum(0.5 * m * dq[i] ** 2 for i in range(N_CARTS)) + 0.5 * mp * dq[N_CARTS - 1] ** 2
    T = T + mp * l * ca.cos(th) * dq[N_CARTS - 1] * dth + 0.5 * (inertia + mp * l ** 2) * dth ** 2
    V = 0.5 * k * q[0] ** 2 + sum(0.5 * k * (q[i] - q[i - 1]) ** 2 for i in range(1, N_CARTS))
    V = V + mp * g * l * ca.cos(th)
    names = [f"x{i + 1}" for i in range(N_CARTS)] + ["theta"]
    units = {nm: "m" for nm in names[:-1]} | {"theta": "rad"}
    return Plant.from_lagrangian(q, dq, T, V, actuated=names[:-1], names=names, units=units, name="chain8",
                                 source="lmict test plant (tests/plant8.py)")


def problem8() -> DesignProblem:
    p = plant8()
    box = {f"e_x{i + 1}": 0.5 for i in range(N_CARTS)} | {"e_theta": 0.3}
    box |= {f"de_x{i + 1}": 2.0 for i in range(N_CARTS)} | {"de_theta": 3.0}
    return DesignProblem(p, Split(commanded=[f"x{i + 1}" for i in range(N_CARTS)]), box=box,
                         spec=DesignSpec(alpha=0.1))
