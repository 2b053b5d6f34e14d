"""The Lagrangian specifications of the plant library: per entry its coordinates, cited parameters,
energies and actuated rows, written once for CasADi and sympy symbols.

Below :mod:`lmict.symbolic.library.plants` in the library's order (``paper``, ``lagrangians``, ``plants``,
``tracking``): the plants are built from :data:`SPECS` here, and this module imports no other module of the
library.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca

from ..model.plant import Plant

__all__ = ["ARM3_PARAMS", "ARM3_SOURCE", "SPECS", "Energies", "LagrangianSpec"]


Energies = Callable[[Sequence[Any], Sequence[Any], Mapping[str, Any], Any], tuple[Any, Any, Any]]


@dataclass(frozen=True)
class LagrangianSpec:
    """A backend-neutral description of a library plant.

    The energy function is written once and evaluated with CasADi symbols (for lmict) or with
    sympy symbols (for the benchmark against ``sympy.physics.mechanics``), so both derive the
    equations of motion from the same Lagrangian.

    Attributes
    ----------
    name : str
        Library name of the plant.
    coords : tuple of str
        Coordinate names; every coordinate is 0 at the upright target.
    params : dict
        Parameter name -> cited value.
    energies : callable
        ``energies(q, dq, p, ops) -> (T, V, D)`` with ``ops`` a namespace providing ``cos`` and
        ``sin`` (the ``casadi`` or ``sympy`` module) and ``p`` a mapping name -> symbol.
        ``D`` is the Rayleigh dissipation function (0 when there is none).
    actuated : tuple of str
        Rows of (5) that carry an actuator.
    units : dict
        Unit of each coordinate.
    source : str
        The reference the model and the values follow.
    """

    name: str
    coords: tuple[str, ...]
    params: Mapping[str, float]
    energies: Energies
    actuated: tuple[str, ...]
    units: Mapping[str, str]
    source: str

    def velocity_names(self) -> tuple[str, ...]:
        """Names of the velocity symbols, ``d<coordinate>``.

        Returns
        -------
        tuple of str
            ``d<coordinate>`` for each coordinate, in order.
        """
        return tuple(f"d{c}" for c in self.coords)

    def build(self) -> Plant:
        """Derive the plant with :meth:`Plant.from_lagrangian` (CasADi symbols, symbolic parameters).

        Returns
        -------
        Plant
            The plant of (5) derived from the energies, with this entry's parameters, names, units and source.
        """
        q = [ca.SX.sym(c) for c in self.coords]
        dq = [ca.SX.sym(v) for v in self.velocity_names()]
        p = {k: ca.SX.sym(k) for k in self.params}
        T, V, D = self.energies(q, dq, p, ca)
        diss = None if (isinstance(D, (int, float)) and D == 0) else D
        return Plant.from_lagrangian(
            ca.vertcat(*q), ca.vertcat(*dq), T, V, dissipation=diss, actuated=list(self.actuated),
            params=dict(self.params), names=list(self.coords), name=self.name, units=dict(self.units),
            source=self.source)


def _cartpole_energies(q, dq, p, ops):
    th, _x = q
    dth, dx = dq
    T = (0.5 * (p["m_c"] + p["m_p"]) * dx**2 + p["m_p"] * p["l"] * ops.cos(th) * dx * dth
         + 0.5 * (p["I"] + p["m_p"] * p["l"] ** 2) * dth**2)
    V = p["m_p"] * p["g"] * p["l"] * ops.cos(th)
    D = 0.5 * p["b"] * dx**2 + 0.5 * p["d"] * dth**2
    return T, V, D


def _acrobot_energies(q, dq, p, ops):
    # Spong (1995), eqs. (1)-(4), with theta1 measured from the upright vertical.
    th1, th2 = q
    dth1, dth2 = dq
    m1, m2, l1, lc1, lc2, I1, I2, g = (p[k] for k in ("m_1", "m_2", "l_1", "l_c1", "l_c2", "I_1", "I_2", "g"))
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * ops.cos(th2)) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * ops.cos(th2)) + I2
    d22 = m2 * lc2**2 + I2
    T = 0.5 * d11 * dth1**2 + d12 * dth1 * dth2 + 0.5 * d22 * dth2**2
    V = (m1 * lc1 + m2 * l1) * g * ops.cos(th1) + m2 * lc2 * g * ops.cos(th1 + th2)
    return T, V, 0


def _pendubot_energies(q, dq, p, ops):
    # Block (1996) / Block & Spong (1995): the five lumped parameters p1..p5 (their theta_1..theta_5).
    th1, th2 = q
    dth1, dth2 = dq
    p1, p2, p3, p4, p5, g = (p[k] for k in ("p_1", "p_2", "p_3", "p_4", "p_5", "g"))
    T = (0.5 * (p1 + p2 + 2 * p3 * ops.cos(th2)) * dth1**2 + (p2 + p3 * ops.cos(th2)) * dth1 * dth2
         + 0.5 * p2 * dth2**2)
    V = g * (p4 * ops.cos(th1) + p5 * ops.cos(th1 + th2))
    return T, V, 0


def _furuta_energies(q, dq, p, ops):
    # Cazzolato & Prime (2011), simplified model (slender pendulum, principal axes), alpha = theta2 - pi.
    _phi, al = q
    dphi, dal = dq
    m1, m2, L1, l1, l2, J1, J2, b1, b2, g = (
        p[k] for k in ("m_1", "m_2", "L_1", "l_1", "l_2", "J_1", "J_2", "b_1", "b_2", "g"))
    J0h = J1 + m1 * l1**2 + m2 * L1**2
    J2h = J2 + m2 * l2**2
    T = (0.5 * (J0h + J2h * ops.sin(al) ** 2) * dphi**2 - m2 * L1 * l2 * ops.cos(al) * dphi * dal
         + 0.5 * J2h * dal**2)
    V = m2 * g * l2 * ops.cos(al)
    D = 0.5 * b1 * dphi**2 + 0.5 * b2 * dal**2
    return T, V, D


def _double_cartpole_energies(q, dq, p, ops):
    # Bogdanov (2004), eqs. (2)-(5): uniform rods, centres of mass at L_i / 2, inertias m_i L_i^2 / 12.
    _x, th1, th2 = q
    dx, dth1, dth2 = dq
    m0, m1, m2, L1, L2, g = (p[k] for k in ("m_0", "m_1", "m_2", "L_1", "L_2", "g"))
    l1, l2 = L1 / 2, L2 / 2
    I1, I2 = m1 * L1**2 / 12, m2 * L2**2 / 12
    T = (0.5 * (m0 + m1 + m2) * dx**2
         + (m1 * l1 + m2 * L1) * ops.cos(th1) * dx * dth1
         + m2 * l2 * ops.cos(th2) * dx * dth2
         + 0.5 * (m1 * l1**2 + I1 + m2 * L1**2) * dth1**2
         + m2 * L1 * l2 * ops.cos(th1 - th2) * dth1 * dth2
         + 0.5 * (m2 * l2**2 + I2) * dth2**2)
    V = g * ((m1 * l1 + m2 * L1) * ops.cos(th1) + m2 * l2 * ops.cos(th2))
    return T, V, 0


def _reaction_wheel_energies(q, dq, p, ops):
    # Block, Astrom & Spong (2007), ch. 2: pendulum angle theta, wheel angle phi relative to the pendulum.
    th, _phi = q
    dth, dphi = dq
    m1, m2, l1, lc1, I1, I2, b1, b2, g = (
        p[k] for k in ("m_1", "m_2", "l_1", "l_c1", "I_1", "I_2", "b_1", "b_2", "g"))
    T = 0.5 * (m1 * lc1**2 + m2 * l1**2 + I1) * dth**2 + 0.5 * I2 * (dth + dphi) ** 2
    V = (m1 * lc1 + m2 * l1) * g * ops.cos(th)
    D = 0.5 * b1 * dth**2 + 0.5 * b2 * dphi**2
    return T, V, D


def _arm3_energies(q, dq, p, ops):
    # a planar 3-link arm in a vertical plane, relative joint angles from the upright; T written, as most
    # people do, from the centre-of-mass velocities (the normalization of lmict.symbolic.expr.trig reduces it)
    a1, a2, a3 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    w1, w2, w3 = dq[0], dq[0] + dq[1], dq[0] + dq[1] + dq[2]
    l1, l2 = p["l_1"], p["l_2"]
    lc = (p["l_c1"], p["l_c2"], p["l_c3"])
    vx = [lc[0] * ops.cos(a1) * w1, l1 * ops.cos(a1) * w1 + lc[1] * ops.cos(a2) * w2,
          l1 * ops.cos(a1) * w1 + l2 * ops.cos(a2) * w2 + lc[2] * ops.cos(a3) * w3]
    vy = [-lc[0] * ops.sin(a1) * w1, -l1 * ops.sin(a1) * w1 - lc[1] * ops.sin(a2) * w2,
          -l1 * ops.sin(a1) * w1 - l2 * ops.sin(a2) * w2 - lc[2] * ops.sin(a3) * w3]
    yc = [lc[0] * ops.cos(a1), l1 * ops.cos(a1) + lc[1] * ops.cos(a2),
          l1 * ops.cos(a1) + l2 * ops.cos(a2) + lc[2] * ops.cos(a3)]
    m = (p["m_1"], p["m_2"], p["m_3"])
    inertia = (p["I_1"], p["I_2"], p["I_3"])
    w = (w1, w2, w3)
    T = sum(0.5 * m[k] * (vx[k] ** 2 + vy[k] ** 2) + 0.5 * inertia[k] * w[k] ** 2 for k in range(3))
    V = p["g"] * sum(m[k] * yc[k] for k in range(3))
    return T, V, 0


#: uniform slender rods of 1 kg and 1 m (centre of mass at mid-length, I = m L^2 / 12)
ARM3_PARAMS = {"m_1": 1.0, "m_2": 1.0, "m_3": 1.0, "l_1": 1.0, "l_2": 1.0, "l_c1": 0.5, "l_c2": 0.5, "l_c3": 0.5,
               "I_1": 1.0 / 12.0, "I_2": 1.0 / 12.0, "I_3": 1.0 / 12.0, "g": 9.81}
ARM3_SOURCE = ("planar n-link arm with relative joint angles, M. W. Spong, S. Hutchinson and M. Vidyasagar, Robot "
               "Modeling and Control, Wiley 2006, sec. 7.4 (the two-link case, extended to three links); uniform "
               "rods of 1 kg, 1 m (representative values, not an identified robot)")

SPECS: dict[str, LagrangianSpec] = {
    "cartpole": LagrangianSpec(
        name="cartpole", coords=("theta", "x"),
        params={"g": 9.81, "l": 0.36, "m_c": 2.3, "m_p": 0.2, "I": 0.0099, "b": 0.00005, "d": 0.005},
        energies=_cartpole_energies, actuated=("x",), units={"theta": "rad", "x": "m"},
        source="paper Table 1 (Feedback Instruments 2015)",
    ),
    "acrobot": LagrangianSpec(
        name="acrobot", coords=("theta1", "theta2"),
        params={"m_1": 1.0, "m_2": 1.0, "l_1": 1.0, "l_c1": 0.5, "l_c2": 1.0, "I_1": 0.083, "I_2": 0.33,
                "g": 9.8},
        energies=_acrobot_energies, actuated=("theta2",), units={"theta1": "rad", "theta2": "rad"},
        source='M. W. Spong, "The swing up control problem for the Acrobot", IEEE Control Systems '
               "Magazine 15(1):49-55, 1995 (model eqs. (1)-(4), parameters of the simulations)",
    ),
    "pendubot": LagrangianSpec(
        name="pendubot", coords=("theta1", "theta2"),
        params={"p_1": 0.0308, "p_2": 0.0106, "p_3": 0.0095, "p_4": 0.2086, "p_5": 0.0630, "g": 9.81},
        energies=_pendubot_energies, actuated=("theta1",), units={"theta1": "rad", "theta2": "rad"},
        source='D. J. Block, "Mechanical design and control of the Pendubot", M.S. thesis, UIUC, 1996; '
               'D. J. Block and M. W. Spong, "Mechanical design and control of the Pendubot", '
               "SAE Earthmoving "
               "Industry Conf., 1995 (lumped parameters theta_1..theta_5, identified)",
    ),
    "furuta": LagrangianSpec(
        name="furuta", coords=("phi", "alpha"),
        params={"m_1": 0.300, "m_2": 0.075, "L_1": 0.278, "l_1": 0.150, "l_2": 0.148, "J_1": 2.48e-2,
                "J_2": 3.86e-3, "b_1": 1.0e-4, "b_2": 2.8e-4, "g": 9.81},
        energies=_furuta_energies, actuated=("phi",), units={"phi": "rad", "alpha": "rad"},
        source='B. S. Cazzolato and Z. Prime, "On the dynamics of the Furuta pendulum", J. Control Science '
               "and Engineering 2011, 528341 (simplified model eq. (33), parameter table of the example)",
    ),
    "double_cartpole": LagrangianSpec(
        name="double_cartpole", coords=("x", "theta1", "theta2"),
        params={"m_0": 1.5, "m_1": 0.5, "m_2": 0.75, "L_1": 0.5, "L_2": 0.75, "g": 9.8},
        energies=_double_cartpole_energies, actuated=("x",), units={"x": "m", "theta1": "rad", "theta2": "rad"},
        source='A. Bogdanov, "Optimal control of a double inverted pendulum on a cart", Tech. Rep. '
               "CSE-04-006, OGI School of Science and Engineering, OHSU, 2004 (eqs. (2)-(5), Table 1)",
    ),
    "arm3_paa": LagrangianSpec(
        name="arm3_paa", coords=("q1", "q2", "q3"), params=ARM3_PARAMS, energies=_arm3_energies,
        actuated=("q2", "q3"), units={"q1": "rad", "q2": "rad", "q3": "rad"}, source=ARM3_SOURCE,
    ),
    "arm3_aap": LagrangianSpec(
        name="arm3_aap", coords=("q1", "q2", "q3"), params=ARM3_PARAMS, energies=_arm3_energies,
        actuated=("q1", "q2"), units={"q1": "rad", "q2": "rad", "q3": "rad"}, source=ARM3_SOURCE,
    ),
    "reaction_wheel": LagrangianSpec(
        name="reaction_wheel", coords=("theta", "phi"),
        params={"m_1": 0.1, "m_2": 0.2, "l_1": 0.2, "l_c1": 0.1, "I_1": 3.33e-4, "I_2": 2.5e-4,
                "b_1": 1.0e-4, "b_2": 2.0e-5, "g": 9.81},
        energies=_reaction_wheel_energies, actuated=("phi",), units={"theta": "rad", "phi": "rad"},
        source='K. J. Astrom, D. J. Block and M. W. Spong, "The Reaction Wheel Pendulum", Morgan & Claypool, '
               "2007, ch. 2 (model); values representative of a bench-top unit of that size, not the book's "
               "identified numbers",
    ),
}
