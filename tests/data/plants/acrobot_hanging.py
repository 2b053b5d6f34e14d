"""The acrobot as a robot description puts it (issue 24): angles zero where the links hang, damping 0.1 on
both joints, Drake's numbers (m1 = m2 = 1, l1 = 1, lc1 = 0.5, lc2 = 1, I1 = 0.083, I2 = 0.33, g = 9.81).

The target posture is the shoulder at pi (both links up): ``lmict design
tests/data/plants/acrobot_hanging.py:plant --actuated elbow --equilibrium shoulder=pi ...``.
"""

import casadi as ca

from lmict import Plant


def plant() -> Plant:
    """T from the centre-of-mass velocities, V = m g z_c with z measured up, angles from hanging."""
    q = ca.SX.sym("q", 2)
    dq = ca.SX.sym("dq", 2)
    m1, m2, l1, lc1, lc2, I1, I2, g, b = (ca.SX.sym(s) for s in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g", "b"))
    sh, el = q[0], q[1]
    x1, z1 = lc1 * ca.sin(sh), -lc1 * ca.cos(sh)
    x2, z2 = l1 * ca.sin(sh) + lc2 * ca.sin(sh + el), -l1 * ca.cos(sh) - lc2 * ca.cos(sh + el)

    def rate(f: ca.SX) -> ca.SX:
        return ca.jtimes(f, q, dq)

    T = (0.5 * m1 * (rate(x1) ** 2 + rate(z1) ** 2) + 0.5 * I1 * dq[0] ** 2
         + 0.5 * m2 * (rate(x2) ** 2 + rate(z2) ** 2) + 0.5 * I2 * (dq[0] + dq[1]) ** 2)
    V = g * (m1 * z1 + m2 * z2)
    D = 0.5 * b * (dq[0] ** 2 + dq[1] ** 2)
    return Plant.from_lagrangian(
        q, dq, T, V, dissipation=D, actuated=["elbow"],
        params={"m1": 1.0, "m2": 1.0, "l1": 1.0, "lc1": 0.5, "lc2": 1.0, "I1": 0.083, "I2": 0.33, "g": 9.81, "b": 0.1},
        names=["shoulder", "elbow"], units={"shoulder": "rad", "elbow": "rad"}, name="acrobot_hanging")
