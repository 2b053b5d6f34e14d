"""What the library suggests for tracking: per plant a reference class, the moves that exercise it, and
the equilibria those moves go through (plant knowledge, like :data:`~lmict.symbolic.library.plants.SUGGESTED`).

``lmict track NAME`` and the tracking benchmark start from :data:`SUGGESTED_TRACKING`; a move's goal must be an
equilibrium of the unactuated rows, which for a plant whose free joint carries gravity (the acrobot, the arm with
a free shoulder) is not q = 0 but the posture of :func:`acrobot_equilibrium` / :func:`arm3_paa_equilibrium`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from ..errors import InfeasibleReferenceError
from ..problem.definition import DesignProblem
from .lagrangians import ARM3_PARAMS, SPECS


@dataclass(frozen=True)
class TrackingSuggestion:
    """A library plant's reference class and the moves that exercise it (``lmict track NAME``).

    Attributes
    ----------
    ranges : Mapping of str to float or (float, float)
        The reference class: a half-width or (lower, upper) per reference symbol (``qd_<q>``, ``dqd_<q>``,
        ``ddqd_<commanded q>``), in the plant's units (rad, m, rad/s, m/s, rad/s², m/s²).
    moves : tuple of (Mapping of str to float, float)
        The moves planned one after the other from rest at q = 0: ({coordinate: goal value}, seconds);
        coordinates not named keep their previous goal.
    note : str
        What the moves do, in words (printed by the benchmark).
    box : Mapping of str to float
        Error-box entries (half-widths) that replace the stabilization problem's.
    """

    ranges: Mapping[str, float | tuple[float, float]]
    moves: tuple[tuple[Mapping[str, float], float], ...]
    note: str = ""
    #: a smaller error box leaves room for the feed-forward within tau_max
    box: Mapping[str, float] = field(default_factory=dict)

    def with_box(self, problem: DesignProblem) -> DesignProblem:
        """The problem with this suggestion's error-box entries in place of its own (as is without any).

        Parameters
        ----------
        problem : DesignProblem
            The library plant's stabilization problem (:func:`~lmict.symbolic.library.plants.problem`).

        Returns
        -------
        DesignProblem
            A copy whose box has :attr:`box`'s entries (half-widths, in the error coordinates' units) replaced.
        """
        return problem.replace(box={**problem.box, **self.box}) if self.box else problem


def arm3_paa_equilibrium(q1: float) -> dict[str, float]:
    r"""The equilibrium of the 3-link arm with a passive shoulder (:func:`~lmict.symbolic.library.plants.arm3_paa`)
    at shoulder angle q1 with the last link upright: zero gravity torque about the shoulder,
    :math:`(m_1 l_{c1} + (m_2 + m_3) l_1)\sin q_1 + (m_2 l_{c2} + m_3 l_2)\sin(q_1 + q_2) = 0`,
    :math:`q_1 + q_2 + q_3 = 0`.

    Parameters
    ----------
    q1 : float
        The free shoulder's angle (rad), with :data:`~lmict.symbolic.library.lagrangians.ARM3_PARAMS`.

    Returns
    -------
    dict of str to float
        ``{"q1": q1, "q2": q2, "q3": q3}`` in rad: the elbow angle solving the torque balance above (the branch
        through q2 = 0 at q1 = 0) and the wrist that makes the last link upright.

    Raises
    ------
    InfeasibleReferenceError
        No such equilibrium: the balance needs :math:`|\sin(q_1 + q_2)| > 1` (the rest of the arm cannot bring the
        centre of mass above the shoulder), or q1 is not finite.
    """
    p = ARM3_PARAMS
    k = (p["m_1"] * p["l_c1"] + (p["m_2"] + p["m_3"]) * p["l_1"]) / (p["m_2"] * p["l_c2"] + p["m_3"] * p["l_2"])
    q2 = math.asin(_equilibrium_sine(-k * math.sin(q1), "arm3_paa", "q1", q1)) - q1
    return {"q1": q1, "q2": q2, "q3": -(q1 + q2)}


def acrobot_equilibrium(theta1: float) -> dict[str, float]:
    r"""The acrobot's equilibrium (:func:`~lmict.symbolic.library.plants.acrobot`) with the passive shoulder at
    theta1: zero gravity torque about it,
    :math:`(m_1 l_{c1} + m_2 l_1)\sin\theta_1 + m_2 l_{c2}\sin(\theta_1 + \theta_2) = 0`.

    Parameters
    ----------
    theta1 : float
        The free shoulder's angle (rad), with the library acrobot's parameters.

    Returns
    -------
    dict of str to float
        ``{"theta1": theta1, "theta2": theta2}`` in rad, theta2 the branch through 0 at theta1 = 0.

    Raises
    ------
    InfeasibleReferenceError
        No such equilibrium (the balance needs a sine outside [-1, 1]), or theta1 is not finite.
    """
    p = SPECS["acrobot"].params
    k = (p["m_1"] * p["l_c1"] + p["m_2"] * p["l_1"]) / (p["m_2"] * p["l_c2"])
    return {"theta1": theta1,
            "theta2": math.asin(_equilibrium_sine(-k * math.sin(theta1), "acrobot", "theta1", theta1)) - theta1}


def _equilibrium_sine(v: float, plant: str, name: str, value: float) -> float:
    """``v`` if it is a sine (the equilibrium exists), else an :class:`InfeasibleReferenceError` naming it."""
    if not (math.isfinite(v) and -1.0 <= v <= 1.0):
        raise InfeasibleReferenceError(f"{plant} has no equilibrium with {name} = {value!r} (the rest of the arm "
                                       "cannot bring the centre of mass above the free joint)")
    return v


#: the reference classes and moves the library suggests (the cart-pole's is the issue's: 0.3 m in 2 s and back)
SUGGESTED_TRACKING: dict[str, TrackingSuggestion] = {
    "cartpole": TrackingSuggestion(
        {"qd_theta": 0.1, "dqd_theta": 0.5, "ddqd_theta": 2.0, "dqd_x": 0.5},
        (({"x": 0.3}, 2.0), ({"x": 0.0}, 2.0)),
        "the cart 0.3 m in 2 s and back while the pole balances"),
    "pendubot": TrackingSuggestion(
        {"qd_theta1": 0.05, "qd_theta2": 0.05, "dqd_theta1": 0.3, "dqd_theta2": 0.3, "ddqd_theta1": 1.0},
        (({"theta1": 0.04, "theta2": -0.04}, 2.0), ({"theta1": 0.0, "theta2": 0.0}, 2.0)),
        "a swing of the actuated shoulder along the equilibria (theta1, -theta1), the elbow link upright"),
    "furuta": TrackingSuggestion(
        {"qd_alpha": 0.03, "dqd_alpha": 0.2, "ddqd_alpha": 0.5, "dqd_phi": 0.3},
        (({"phi": 0.2}, 2.0), ({"phi": 0.0}, 2.0)),
        "the arm turned 0.2 rad and back while the pendulum balances", {"de_phi": 1.5, "de_alpha": 1.5}),
    "reaction_wheel": TrackingSuggestion(
        {"qd_theta": 0.05, "dqd_theta": 0.3, "dqd_phi": 2.0, "ddqd_phi": 3.0},
        (({"phi": 1.0}, 2.0), ({"phi": 0.0}, 2.0)), "the wheel turned 1 rad and back, the pendulum upright"),
    "double_cartpole": TrackingSuggestion(
        {"qd_theta1": 0.02, "qd_theta2": 0.02, "dqd_theta1": 0.1, "dqd_theta2": 0.1, "ddqd_theta1": 0.5},
        (({"x": 0.1}, 3.0), ({"x": 0.0}, 3.0)), "the cart moved 0.1 m and back, both poles balanced"),
    "arm3_aap": TrackingSuggestion(
        {**{f"qd_q{k}": 0.02 for k in (1, 2, 3)}, **{f"dqd_q{k}": 0.1 for k in (1, 2, 3)},
         "ddqd_q1": 0.3, "ddqd_q2": 0.3},
        (({"q1": 0.015, "q2": -0.005, "q3": -0.01}, 2.0), ({"q1": 0.0, "q2": 0.0, "q3": 0.0}, 2.0)),
        "shoulder and elbow moved along the equilibria q1 + q2 + q3 = 0, the free wrist's link upright"),
    "acrobot": TrackingSuggestion(
        {"qd_theta1": 0.02, "qd_theta2": 0.04, "dqd_theta1": 0.1, "dqd_theta2": 0.2, "ddqd_theta2": 0.5},
        ((acrobot_equilibrium(0.01), 3.0), ({"theta1": 0.0, "theta2": 0.0}, 3.0)),
        "the free shoulder moved to 0.01 rad and back along its equilibria (the centre of mass above it); on a "
        "smaller error box than stabilization's (on that one even the stability LMIs are infeasible over the class)",
        {"e_theta1": 0.05, "e_theta2": 0.1, "de_theta1": 1.0, "de_theta2": 2.0}),
    "arm3_paa": TrackingSuggestion(
        {**{f"qd_q{k}": 0.02 for k in (1, 2, 3)}, **{f"dqd_q{k}": 0.1 for k in (1, 2, 3)},
         "ddqd_q2": 0.3, "ddqd_q3": 0.3},
        ((arm3_paa_equilibrium(0.006), 2.0), ({"q1": 0.0, "q2": 0.0, "q3": 0.0}, 2.0)),
        "the free shoulder moved to 0.006 rad and back along its equilibria (the arm's centre of mass above it), "
        "the last link upright"),
}
