"""The plant library: standard underactuated benchmarks with cited parameter values.

Every entry returns a :class:`~lmict.symbolic.model.plant.Plant` derived from its Lagrangian.  Separately,
:data:`SUGGESTED` holds, per library entry, a design problem known to certify: the commanded coordinates,
a box on the error state, a decay rate and an actuator limit (for the cart-pole, the paper's own
problem).  Library plants are looked up by the name the user typed, never by a plant's ``name``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import casadi as ca

from ..errors import PlantDefinitionError
from ..model.plant import Plant
from ..problem.definition import DesignProblem, Split
from ..problem.spec import DesignSpec
from .lagrangians import SPECS, LagrangianSpec, _cartpole_energies
from .paper import PAPER, PaperCase

__all__ = [
    "LIBRARY", "SPECS", "SUGGESTED", "LagrangianSpec", "Suggestion", "acrobot", "cartpole", "cartpole_chain",
    "chain_problem", "double_cartpole",
    "furuta", "get", "pendubot", "problem", "reaction_wheel",
]


def cartpole() -> Plant:
    """Inverted pendulum on a cart, the paper's plant (Table 1, Feedback Instruments 2015).

    q = (theta, x): theta the pole angle from upright, x the cart position.  Pole centre of mass at
    distance l from the pivot, moment of inertia I about its centre of mass:

    .. math::

        T = \\tfrac12 (m_c + m_p)\\dot x^2 + m_p l\\cos\\theta\\,\\dot x\\dot\\theta
            + \\tfrac12 (I + m_p l^2)\\dot\\theta^2,\\quad V = m_p g l\\cos\\theta,\\quad
        D = \\tfrac12 b\\dot x^2 + \\tfrac12 d\\dot\\theta^2.

    The cart row carries the actuator.  The suggested problem is the paper's: the pole angle commanded
    (non-collocated), as in (14), on |e1| <= 0.2 (Table 2), |e2| <= 0.4 (rail), |de1|, |de2| <= 10.

    Returns
    -------
    Plant
        q = (theta, x) with Table 1's parameters, the cart row actuated (the structure the paper's factorization
        (15), :func:`~lmict.symbolic.sector.paperform.cartpole_paper_factorization`, is written for).
    """
    return SPECS["cartpole"].build()


def acrobot() -> Plant:
    """The Acrobot: a two-link pendulum actuated at the elbow (Spong 1995).

    q = (theta1, theta2): theta1 the first link from upright, theta2 the elbow angle relative to the
    first link.  With Spong's :math:`d_{ij}`,

    .. math::

        T = \\tfrac12 d_{11}\\dot\\theta_1^2 + d_{12}\\dot\\theta_1\\dot\\theta_2
        + \\tfrac12 d_{22}\\dot\\theta_2^2,
        \\quad V = (m_1 l_{c1} + m_2 l_1) g\\cos\\theta_1 + m_2 l_{c2} g \\cos(\\theta_1 + \\theta_2),

    :math:`d_{11} = m_1 l_{c1}^2 + m_2(l_1^2 + l_{c2}^2 + 2 l_1 l_{c2}\\cos\\theta_2) + I_1 + I_2`,
    :math:`d_{12} = m_2(l_{c2}^2 + l_1 l_{c2}\\cos\\theta_2) + I_2`, :math:`d_{22} = m_2 l_{c2}^2 + I_2`.
    Values of Spong, "The swing up control problem for the Acrobot", IEEE CSM 15(1), 1995:
    m1 = m2 = 1 kg, l1 = 1 m, lc1 = 0.5 m, lc2 = 1 m, I1 = 0.083, I2 = 0.33 kg m^2, g = 9.8 (no friction).

    Split: the elbow row is actuated and theta2 commanded (collocated, Spong's partial feedback
    linearization); M22 = d11 is a principal block of M.  (The non-collocated split, theta1 commanded,
    has :math:`M_{22} = d_{12} \\geq 0.33` but no common quadratic Lyapunov function on this box.)
    Box: |e_theta1| <= 0.2, |e_theta2| <= 0.3, |de_theta1| <= 5, |de_theta2| <= 10.

    Returns
    -------
    Plant
        The Acrobot, q = (theta1, theta2), the elbow actuated, with the parameters above.
    """
    return SPECS["acrobot"].build()


def pendubot() -> Plant:
    """The Pendubot: a two-link pendulum actuated at the shoulder (Block & Spong).

    q = (theta1, theta2) as for the Acrobot.  Lumped parameters :math:`p_1..p_5` (Block's
    :math:`\\theta_1..\\theta_5`):

    .. math::

        T = \\tfrac12 (p_1 + p_2 + 2p_3\\cos\\theta_2)\\dot\\theta_1^2 + (p_2 + p_3\\cos\\theta_2)
        \\dot\\theta_1\\dot\\theta_2 + \\tfrac12 p_2\\dot\\theta_2^2,\\quad
        V = g\\,(p_4\\cos\\theta_1 + p_5\\cos(\\theta_1+\\theta_2)).

    Identified values of D. J. Block's Pendubot (M.S. thesis, UIUC 1996; Block & Spong 1995):
    p = (0.0308, 0.0106, 0.0095, 0.2086, 0.0630) (kg m^2, kg m), g = 9.81.

    Split: the shoulder row is actuated and theta1 commanded (collocated); M22 = p2 is constant.
    (The non-collocated split, theta2 commanded, has :math:`M_{22} = p_2 + p_3\\cos\\theta_2 \\geq 0.0011`
    but its LMIs are infeasible on this box with a decay rate.)
    Box: |e_theta1|, |e_theta2| <= 0.2, |de_theta1| <= 5, |de_theta2| <= 10.

    Returns
    -------
    Plant
        The Pendubot, q = (theta1, theta2), the shoulder actuated, with the parameters above.
    """
    return SPECS["pendubot"].build()


def furuta() -> Plant:
    """The Furuta (rotary inverted) pendulum (Cazzolato & Prime 2011).

    q = (phi, alpha): phi the horizontal arm angle, alpha the pendulum angle from upright
    (:math:`\\alpha = \\theta_2 - \\pi` in the paper's convention, where theta2 = 0 hangs down).  With
    :math:`\\hat J_0 = J_1 + m_1 l_1^2 + m_2 L_1^2` and :math:`\\hat J_2 = J_2 + m_2 l_2^2`,

    .. math::

        T = \\tfrac12(\\hat J_0 + \\hat J_2\\sin^2\\alpha)\\dot\\phi^2
        - m_2 L_1 l_2\\cos\\alpha\\,\\dot\\phi\\dot\\alpha
        + \\tfrac12\\hat J_2\\dot\\alpha^2,\\quad V = m_2 g l_2\\cos\\alpha,\\quad
        D = \\tfrac12 b_1\\dot\\phi^2 + \\tfrac12 b_2\\dot\\alpha^2.

    Values of the paper's example: m1 = 0.300, m2 = 0.075 kg, L1 = 0.278, l1 = 0.150, l2 = 0.148 m,
    J1 = 2.48e-2, J2 = 3.86e-3 kg m^2, b1 = 1.0e-4, b2 = 2.8e-4 N m s.

    Split: the arm row is actuated, alpha commanded (non-collocated, like the cart-pole);
    :math:`M_{22} = -m_2 L_1 l_2\\cos\\alpha`, singular only at |alpha| = pi/2, far outside the box.
    Box: |e_phi| <= 0.5, |e_alpha| <= 0.2, |de_phi|, |de_alpha| <= 3.

    Returns
    -------
    Plant
        The rotary (Furuta) pendulum, q = (phi, alpha), the arm actuated, with the parameters above.
    """
    return SPECS["furuta"].build()


def double_cartpole() -> Plant:
    """Double inverted pendulum on a cart (Bogdanov 2004).

    q = (x, theta1, theta2): cart position and the absolute angles of the two poles from upright.
    Uniform rods of length L_i (centre of mass at L_i/2, inertia m_i L_i^2 / 12):

    .. math::

        T = \\tfrac12 d_1\\dot x^2 + d_2\\cos\\theta_1\\dot x\\dot\\theta_1
        + d_3\\cos\\theta_2\\dot x\\dot\\theta_2
        + \\tfrac12 d_4\\dot\\theta_1^2 + d_5\\cos(\\theta_1-\\theta_2)\\dot\\theta_1\\dot\\theta_2
        + \\tfrac12 d_6\\dot\\theta_2^2,\\quad V = f_1\\cos\\theta_1 + f_2\\cos\\theta_2,

    with Bogdanov's :math:`d_i, f_i`.  Values of Bogdanov's Table 1: m0 = 1.5, m1 = 0.5, m2 = 0.75 kg,
    L1 = 0.5, L2 = 0.75 m, g = 9.8 (friction neglected, as in the report).

    Split: the cart row is actuated, theta1 commanded (non-collocated).  M22 = M[(theta1, theta2),
    (x, theta2)] has :math:`\\det = d_2 d_6\\cos\\theta_1 - d_3 d_5\\cos\\theta_2\\cos(\\theta_1-\\theta_2)`,
    0.031 at upright and bounded away from 0 on the box.
    Box: |e_x| <= 0.5, |e_theta1|, |e_theta2| <= 0.2, |de_x| <= 5, |de_theta1|, |de_theta2| <= 10.

    Returns
    -------
    Plant
        The double inverted pendulum on a cart, q = (x, theta1, theta2), the cart actuated, with the parameters above.
    """
    return SPECS["double_cartpole"].build()


def reaction_wheel() -> Plant:
    """Reaction-wheel (inertia-wheel) inverted pendulum (Åström, Block & Spong 2007).

    q = (theta, phi): theta the pendulum angle from upright, phi the wheel angle relative to the
    pendulum (the motor acts on phi).  Pendulum mass m1 with centre of mass at l_c1 and inertia I1,
    wheel of mass m2 at distance l1 with axial inertia I2:

    .. math::

        T = \\tfrac12 (m_1 l_{c1}^2 + m_2 l_1^2 + I_1)\\dot\\theta^2
        + \\tfrac12 I_2(\\dot\\theta + \\dot\\phi)^2,\\quad V = (m_1 l_{c1} + m_2 l_1) g\\cos\\theta,

        D = \\tfrac12 b_1\\dot\\theta^2 + \\tfrac12 b_2\\dot\\phi^2.

    The model is that of Åström, Block & Spong, "The Reaction Wheel Pendulum" (Morgan & Claypool,
    2007), ch. 2.  The values (m1 = 0.1, m2 = 0.2 kg, l1 = 0.2, l_c1 = 0.1 m, I1 = 3.33e-4,
    I2 = 2.5e-4 kg m^2, b1 = 1e-4, b2 = 2e-5 N m s) are representative of a bench-top unit of that
    size (a 0.2 m rod and a 0.2 kg, 0.05 m radius disc), not the book's identified numbers.

    Split: the wheel row is actuated and phi commanded (collocated); M22 is the pendulum's inertia.
    (Commanding theta through the wheel makes M22 = I2 and the wheel accelerations of order 10^3.)
    Box: |e_theta| <= 0.2, |e_phi| <= pi, |de_theta| <= 5, |de_phi| <= 10.

    Returns
    -------
    Plant
        The reaction-wheel pendulum, q = (theta, phi), the wheel actuated, with the parameters above.
    """
    return SPECS["reaction_wheel"].build()


def arm3_paa() -> Plant:
    """Planar 3-link arm in a vertical plane, the first joint passive (PAA), q = (q1, q2, q3) relative
    angles from the upright; uniform rods of 1 kg and 1 m
    (:data:`~lmict.symbolic.library.lagrangians.ARM3_PARAMS`).  The shoulder is free, the elbow and the wrist
    are driven.

    Returns
    -------
    Plant
        The three-link arm with a free shoulder (q1 passive, q2 and q3 actuated), with the parameters above.
    """
    return SPECS["arm3_paa"].build()


def arm3_aap() -> Plant:
    """Planar 3-link arm in a vertical plane, the last joint passive (AAP): shoulder and elbow driven,
    the wrist free; otherwise as :func:`arm3_paa`.

    Returns
    -------
    Plant
        The three-link arm with a free wrist (q1 and q2 actuated, q3 passive), with the parameters above.
    """
    return SPECS["arm3_aap"].build()


LIBRARY: dict[str, Callable[[], Plant]] = {
    "cartpole": cartpole,
    "acrobot": acrobot,
    "pendubot": pendubot,
    "furuta": furuta,
    "double_cartpole": double_cartpole,
    "reaction_wheel": reaction_wheel,
    "arm3_paa": arm3_paa,
    "arm3_aap": arm3_aap,
}


#: spring constant between neighbouring carts of :func:`cartpole_chain`, N/m
CHAIN_SPRING = 5.0


def cartpole_chain(k: int = 6) -> Plant:
    """``k`` copies of the paper's cart-pole on one rail, neighbouring carts joined by springs.

    A benchmark of scale, not a library entry with a suggested design: every cart is actuated, every
    pole free, q = (theta_1, x_1, ..., theta_k, x_k), and

    .. math::

        T = \\sum_i T_{cp}(\\theta_i, x_i),\\quad V = \\sum_i V_{cp}(\\theta_i)
        + \\tfrac12 \\kappa\\sum_{i>1}(x_i - x_{i-1})^2,\\quad D = \\sum_i D_{cp}

    with the cart-pole's T, V, D (Table 1) and :math:`\\kappa` = :data:`CHAIN_SPRING`.  The springs act on
    the actuated rows only, so the computed torque (9) cancels them: the error system (10) is k copies of
    the cart-pole's, with p = 2k nonlinearities (p = 12, 4,096 vertices, for k = 6), and a cart-pole
    design placed block-diagonally is a candidate for the whole chain (:func:`lmict.symbolic.design.assembly.analyze`).

    Parameters
    ----------
    k : int
        The number of cart-poles, 1 to 8.

    Returns
    -------
    Plant
        q = (theta_1, x_1, ..., theta_k, x_k), every cart actuated, the springs' kappa among the parameters.

    Raises
    ------
    PlantDefinitionError
        k is not an integer from 1 to 8.
    """
    if not isinstance(k, int) or isinstance(k, bool) or not 1 <= k <= 8:
        raise PlantDefinitionError(f"cartpole_chain: k = {k!r} must be an integer from 1 to 8")
    spec = SPECS["cartpole"]
    coords = [f"{c}{i + 1}" for i in range(k) for c in spec.coords]
    q = [ca.SX.sym(c) for c in coords]
    dq = [ca.SX.sym(f"d{c}") for c in coords]
    p = {key: ca.SX.sym(key) for key in (*spec.params, "kappa")}
    T = V = D = 0
    for i in range(k):
        Ti, Vi, Di = _cartpole_energies(q[2 * i:2 * i + 2], dq[2 * i:2 * i + 2], p, ca)
        T, V, D = T + Ti, V + Vi, D + Di
        if i:
            V = V + 0.5 * p["kappa"] * (q[2 * i + 1] - q[2 * i - 1]) ** 2
    return Plant.from_lagrangian(
        ca.vertcat(*q), ca.vertcat(*dq), T, V, dissipation=D, actuated=[f"x{i + 1}" for i in range(k)],
        params={**spec.params, "kappa": CHAIN_SPRING}, names=coords, name=f"cartpole_chain{k}",
        units={c: ("m" if c.startswith("x") else "rad") for c in coords},
        source=f"{k} x the paper's cart-pole (Table 1), carts joined by springs of {CHAIN_SPRING:g} N/m (lmict "
               "benchmark plant)")


#: box of every cart-pole of the chain: the paper's |e_theta| <= 0.2, |e_x| <= 0.4, velocities up to 1
CHAIN_BOX = {"e_theta": 0.2, "e_x": 0.4, "de_theta": 1.0, "de_x": 1.0}


def chain_problem(k: int = 6, alpha: float = 0.1, tau_max: float = 20.0) -> DesignProblem:
    """The design problem of :func:`cartpole_chain`: every pole commanded through its cart, the common
    gain ('common' relaxation: one LMI per vertex), the box :data:`CHAIN_BOX` on every copy.

    Parameters
    ----------
    k : int
        The number of cart-poles (:func:`cartpole_chain`).
    alpha : float
        The decay rate [1/s].
    tau_max : float
        The force limit of every cart [N].

    Returns
    -------
    DesignProblem
        Every pole commanded, the box :data:`CHAIN_BOX` on every copy, the common relaxation, feasibility objective.
    """
    box = {f"{c}{i + 1}": (-h, h) for i in range(k) for c, h in CHAIN_BOX.items()}
    spec = DesignSpec(alpha=alpha, tau_max=(tau_max,) * k, objective="feasibility", relaxation="common")
    return DesignProblem(cartpole_chain(k), Split(tuple(f"theta{i + 1}" for i in range(k))), box, spec)


def get(name: str) -> Plant:
    """Build a library plant by name.

    Parameters
    ----------
    name : str
        A key of :data:`LIBRARY`.

    Returns
    -------
    Plant
        A fresh plant (derived anew on each call).

    Raises
    ------
    PlantDefinitionError
        ``name`` is not in the library (the message lists the entries).
    """
    if not isinstance(name, str) or name not in LIBRARY:
        raise PlantDefinitionError(f"no plant {name!r} in the library; available: {sorted(LIBRARY)}")
    return LIBRARY[name]()


@dataclass(frozen=True)
class Suggestion:
    """A design problem a library plant certifies with: split, box, decay rate and actuator limit."""

    commanded: tuple[str, ...]
    box: Mapping[str, tuple[float, float]]
    alpha: float
    tau_max: tuple[float, ...]
    note: str = ""

    def problem(self, plant: Plant, mode: str = "certified") -> DesignProblem:
        """The suggested problem for ``plant``: its split, box, alpha and tau_max, objective feasibility.

        Parameters
        ----------
        plant : Plant
            The library plant (its coordinate names are those of the split and the box).
        mode : {"certified", "paper"}
            The spec's mode.

        Returns
        -------
        DesignProblem
            The problem, automatic factorization.
        """
        spec = DesignSpec(mode=mode, alpha=self.alpha, tau_max=self.tau_max, objective="feasibility")
        return DesignProblem(plant, Split(self.commanded), dict(self.box), spec)


#: the suggested problems; the cart-pole's is the paper's own (in paper mode exactly as printed: the
#: Table 2 factorization and mu = 21.6009 included)
SUGGESTED: dict[str, Suggestion | PaperCase] = {
    "cartpole": PAPER,
    "acrobot": Suggestion(("theta2",), {"e_theta1": (-0.2, 0.2), "e_theta2": (-0.3, 0.3),
                                        "de_theta1": (-5.0, 5.0), "de_theta2": (-10.0, 10.0)}, 0.5, (50.0,),
                          "collocated (Spong's partial feedback linearization); N m at the elbow"),
    "pendubot": Suggestion(("theta1",), {"e_theta1": (-0.2, 0.2), "e_theta2": (-0.2, 0.2),
                                         "de_theta1": (-5.0, 5.0), "de_theta2": (-10.0, 10.0)}, 0.5, (1.0,),
                           "collocated; N m at the shoulder"),
    "furuta": Suggestion(("alpha",), {"e_phi": (-0.5, 0.5), "e_alpha": (-0.2, 0.2),
                                      "de_phi": (-3.0, 3.0), "de_alpha": (-3.0, 3.0)}, 0.5, (0.5,),
                         "non-collocated, like the cart-pole; N m at the arm"),
    "double_cartpole": Suggestion(("theta1",), {"e_x": (-0.5, 0.5), "e_theta1": (-0.1, 0.1),
                                                "e_theta2": (-0.1, 0.1), "de_x": (-1.0, 1.0),
                                                "de_theta1": (-2.0, 2.0), "de_theta2": (-2.0, 2.0)},
                                  0.1, (100.0,), "non-collocated; N on the cart; p = 9 (512 vertices): the "
                                  "'input' relaxation (on the default 'auto'); with |dtheta_i| <= 10 not even "
                                  "alpha = 0 is feasible"),
    "arm3_aap": Suggestion(("q1", "q2"), {**{f"e_q{k}": (-0.1, 0.1) for k in (1, 2, 3)},
                                           **{f"de_q{k}": (-0.5, 0.5) for k in (1, 2, 3)}}, 0.3, (20.0,),
                           "collocated, the wrist free; N m at shoulder and elbow; p = 7"),
    "arm3_paa": Suggestion(("q2", "q3"), {**{f"e_q{k}": (-0.1, 0.1) for k in (1, 2, 3)},
                                           **{f"de_q{k}": (-0.5, 0.5) for k in (1, 2, 3)}}, 0.3, (5.0,),
                           "collocated, the shoulder free; N m at elbow and wrist; p = 8"),
    "reaction_wheel": Suggestion(("phi",), {"e_theta": (-0.2, 0.2), "e_phi": (-math.pi, math.pi),
                                            "de_theta": (-5.0, 5.0), "de_phi": (-10.0, 10.0)}, 0.5, (0.5,),
                                 "collocated; N m on the wheel"),
}


def problem(name: str, mode: str = "certified") -> DesignProblem:
    """The suggested design problem of library entry ``name`` (see :data:`SUGGESTED`).

    Parameters
    ----------
    name : str
        A key of :data:`SUGGESTED` (every library plant).
    mode : {"certified", "paper"}
        The spec's mode (for the cart-pole, paper mode is the paper's problem as printed).

    Returns
    -------
    DesignProblem
        The library plant with its suggested split, box and spec.

    Raises
    ------
    KeyError
        ``name`` is not a key of :data:`SUGGESTED` (every library plant is; :func:`get` names the entries).
    """
    return SUGGESTED[name].problem(get(name), mode)
