"""The paper's sector model (15) as a factorization by structure: Table 2's nonlinearities for the split of (14).

It reads only the structure of the inversion (the parameters g, l, m_p, I, d and the split q = (theta, x), x
actuated, theta commanded), never a plant's name, so it serves any plant of that structure; whether its A(z),
B(z) reproduce the error dynamics is proved by :func:`~lmict.symbolic.sector.factorization.factorize`, like
any user factorization. ``DesignProblem(factorization="paper")`` names it
(:func:`lmict.symbolic.design.stages.user_factorization`). It sits above :mod:`.nonlinearity` and
:mod:`.sectormodel`, whose types it builds, and below :mod:`.factorization`.
"""

from __future__ import annotations

import casadi as ca

from ..errors import FactorizationError
from .inversion import Inversion
from .nonlinearity import Nonlinearity, quotient
from .sectormodel import UserFactorization

#: what a plant whose inversion does not have the structure of (14) is told
NOT_SUPPLIED = ("the paper factorization (15) is defined for the paper's cart-pole split only (q = (theta, x) with "
                "parameters g, l, m_p, I, d; x actuated, theta commanded); use factorization 'auto' for other plants")


def cartpole_paper_factorization(inv: Inversion) -> UserFactorization:
    """The paper's sector model (15) with Table 2's nonlinearities, for the cart-pole split of (14).

    The plant must have the parameters of Table 1 (g, l, m_p, I, d) and the split of (14): q = (theta, x),
    the x row actuated and theta commanded.  Whether A(z), B(z) reproduce the plant's error dynamics is
    then checked by :func:`~lmict.symbolic.sector.factorization.factorize`, like any user factorization.

    Parameters
    ----------
    inv : Inversion
        The partial inversion (8)-(10) of a plant with Table 1's parameters and the split of (14).

    Returns
    -------
    UserFactorization
        :math:`z_1, z_2` with their expressions and labels, the symbols, A(z) (4, 4) and B(z) (4, 1) of (15),
        mode ``"paper"``.

    Raises
    ------
    FactorizationError
        The plant lacks a parameter of Table 1 or the split is not (14) (the message of
        :data:`NOT_SUPPLIED`).
    """
    p = inv.plant
    needed = {"g", "l", "m_p", "I", "d"}
    if not needed <= set(p.params) or inv.n != 2 or inv.cols_c != (0,) or inv.rows_a != (1,):
        raise FactorizationError(NOT_SUPPLIED)
    g, l, mp, I, d = (p.params[k] for k in ("g", "l", "m_p", "I", "d"))
    e1 = inv.ebar[0]
    z1 = Nonlinearity("z1", 1 / ca.cos(e1), f"1/cos({e1})")
    z2 = quotient("z2", ca.sin(e1), inv.ebar, 0, label=f"sin({e1})/{e1}")
    zs = ca.vertcat(ca.SX.sym("z1"), ca.SX.sym("z2"))
    A = ca.SX.zeros(4, 4)
    A[0, 2] = 1
    A[1, 3] = 1
    A[3, 0] = g * zs[0] * zs[1]
    A[3, 2] = -d / (mp * l) * zs[0]
    B = ca.SX.zeros(4, 1)
    B[2, 0] = 1
    B[3, 0] = -(I + mp * l**2) / (mp * l) * zs[0]
    return UserFactorization((z1, z2), zs, A, B, mode="paper")


__all__ = ["NOT_SUPPLIED", "cartpole_paper_factorization"]
