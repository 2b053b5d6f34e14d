"""The constraint groups of a design, and the LMIs (12)–(13) written directly as cvxpy expressions.

:class:`ConstraintGroup` names the groups for the builder, the diagnosis and the report.

:func:`build_lmis` states the paper's LMIs literally, block by block, for cvxpy expressions or numpy
arrays.  lmict solves its designs through the vectorized conic assembly of :mod:`lmict.symbolic.design.sdp`
(thousands of LMIs in milliseconds); this builder is the independent, textbook form that the tests
use to cross-check that assembly (same optimum on the same problem).

With :math:`\\Gamma_{ij} = A_iX + B_iM_j + (A_iX + B_iM_j)^T + 2\\alpha X` (decay rate, Remark 3):

* Tuan et al. (2001), as printed in (12): :math:`-(\\tfrac{2}{r-1}\\Gamma_{ii} + \\Gamma_{ij} + \\Gamma_{ji}) \\succ 0`
  for all i, j (i = j gives :math:`\\Gamma_{ii} \\prec 0`); for r = 1, :math:`-\\Gamma_{11} \\succ 0`.
* Wang, Tanaka & Griffin (1996): :math:`-\\Gamma_{ii} \\succ 0`, :math:`-(\\Gamma_{ij} + \\Gamma_{ji}) \\succ 0`, i < j.
* Input (13), per actuator k: :math:`\\begin{bmatrix} X & M_{j,k}^T \\\\ M_{j,k} & \\mu_k^2\\end{bmatrix} \\succeq 0`
  gives :math:`|u_k| \\le \\mu_k` on :math:`\\{\\bar e^TX^{-1}\\bar e \\le 1\\}`.
* Initial condition (13): :math:`\\begin{bmatrix}1 & x_0^T\\\\ x_0 & X\\end{bmatrix} \\succeq 0`.
* Output (13), per output row: :math:`\\begin{bmatrix} X & XC^T\\\\ CX & \\lambda^2\\end{bmatrix} \\succeq 0`.
* Ellipsoid in box (lmict, certified mode): :math:`b_k^2 - X_{kk} \\ge 0` for every bounded coordinate,
  so :math:`\\{\\bar e^TP\\bar e \\le 1\\} \\subset \\{|\\bar e_k| \\le b_k\\}` where the sector model holds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from ..errors import DesignSpecError


class ConstraintGroup(StrEnum):
    """The groups of LMIs of a design: shared by the builder, the diagnosis of infeasibility and the report."""

    POSITIVITY = "X > 0"
    STABILITY = "stability (12)"
    INPUT = "input (13)"
    INITIAL = "initial condition (13)"
    OUTPUT = "output (13)"
    IN_BOX = "ellipsoid in box"
    #: not a group of LMIs but a term of STABILITY (2 alpha X): dropped to diagnose an infeasible design
    DECAY = "decay rate"

#: groups that a diagnosis may drop one at a time to find what makes a design infeasible
RELAXABLE = (ConstraintGroup.DECAY, ConstraintGroup.INPUT, ConstraintGroup.INITIAL, ConstraintGroup.OUTPUT,
             ConstraintGroup.IN_BOX)


@dataclass(frozen=True)
class LMI:
    """One matrix inequality ``matrix >= 0`` (strict when ``strict``), with its group and name."""

    group: ConstraintGroup
    name: str
    matrix: Any
    strict: bool


@dataclass(frozen=True)
class Algebra:
    """The few operations the builder needs: for cvxpy, numpy floats, or exact rationals."""

    bmat: Callable[[list[list[Any]]], Any]
    num: Callable[[float], Any]
    const: Callable[[np.ndarray], Any]


NUMPY = Algebra(bmat=np.block, num=float, const=lambda a: np.asarray(a, float))


def cvxpy_algebra() -> Algebra:
    """The :class:`Algebra` of cvxpy expressions (imported only when asked for: cvxpy is for the tests).

    Returns
    -------
    Algebra
        ``cp.bmat`` for blocks, floats for numbers, float arrays for constants.
    """
    import cvxpy as cp

    return Algebra(bmat=cp.bmat, num=float, const=lambda a: np.asarray(a, float))


def _stability_lmis(alg: Algebra, A: Sequence[np.ndarray], B: Sequence[np.ndarray], X: Any, M: Sequence[Any],
                    alpha: float, relaxation: str) -> list[LMI]:
    """The stability LMIs (12) of the relaxation on the :math:`\\Gamma_{ij}` (Tuan's as printed, or Wang's)."""
    r = len(A)
    A = [alg.const(a) for a in A]
    B = [alg.const(b) for b in B]
    two_alpha = 2 * alg.num(alpha)
    out: list[LMI] = []

    def gamma(i: int, j: int):
        G = A[i] @ X + B[i] @ M[j]
        return G + G.T + two_alpha * X

    if relaxation == "tuan":
        if r == 1:
            out.append(LMI(ConstraintGroup.STABILITY, "-Gamma_11", -gamma(0, 0), True))
        else:
            c = alg.num(2.0) / (r - 1)
            for i in range(r):
                gii = gamma(i, i)
                for j in range(r):
                    S = c * gii + gamma(i, j) + gamma(j, i)
                    name = f"-(2/(r-1) G{i + 1}{i + 1} + G{i + 1}{j + 1} + G{j + 1}{i + 1})"
                    out.append(LMI(ConstraintGroup.STABILITY, name, -S, True))
    elif relaxation == "wang":
        for i in range(r):
            out.append(LMI(ConstraintGroup.STABILITY, f"-G{i + 1}{i + 1}", -gamma(i, i), True))
            for j in range(i + 1, r):
                out.append(LMI(ConstraintGroup.STABILITY, f"-(G{i + 1}{j + 1} + G{j + 1}{i + 1})",
                               -(gamma(i, j) + gamma(j, i)), True))
    else:
        raise DesignSpecError(f"unknown relaxation {relaxation!r}; use 'tuan' or 'wang'")
    return out


def build_lmis(
    alg: Algebra,
    A: Sequence[np.ndarray],
    B: Sequence[np.ndarray],
    X: Any,
    M: Sequence[Any],
    *,
    alpha: float,
    relaxation: str,
    mu: Sequence[float] | None,
    x0: np.ndarray | None,
    outputs: Sequence[tuple[np.ndarray, float]],
    box_halfwidths: Sequence[tuple[int, float]],
) -> list[LMI]:
    """All LMIs of the design as ``S >= 0`` blocks (see the module docstring for the maths).

    Parameters
    ----------
    alg : Algebra
        How blocks, numbers and constants are formed (:data:`NUMPY`, :func:`cvxpy_algebra`).
    A : sequence of (n, n) ndarray
        The r vertex matrices :math:`A_i`.
    B : sequence of (n, m) ndarray
        The r vertex matrices :math:`B_i`.
    X : (n, n) expression
        The decision variable X (or a value of it).
    M : sequence of (m, n) expression
        The r variables :math:`M_j = F_jX` (one gain per vertex).
    alpha : float
        The decay rate of :math:`\\Gamma_{ij}` [1/s].
    relaxation : {"tuan", "wang"}
        The relaxation of (12).
    mu : sequence of float or None
        The input bound of (13) per actuator; None: no input LMIs.
    x0 : (n,) ndarray or None
        The initial error state of (13); None: no initial-condition LMI.
    outputs : sequence of (C, lambda)
        The output constraints :math:`|C\\bar e| \\le \\lambda` of (13), C of shape (rows, n).
    box_halfwidths : sequence of (int, float)
        The ellipsoid-in-box rows: coordinate k and its half-width :math:`b_k`.

    Returns
    -------
    list of LMI
        X > 0, the stability LMIs (strict), then the input, initial, output and in-box LMIs (non-strict).

    Raises
    ------
    DesignSpecError
        A relaxation other than ``tuan`` or ``wang``.
    """
    r = len(A)
    nx = A[0].shape[0]
    m = B[0].shape[1]
    out = [LMI(ConstraintGroup.POSITIVITY, "X", X, True), *_stability_lmis(alg, A, B, X, M, alpha, relaxation)]
    if mu is not None:
        for j in range(r):
            for k in range(m):
                row = M[j][k:k + 1, :]
                out.append(LMI(ConstraintGroup.INPUT, f"[X, M{j + 1}[{k}]'; M{j + 1}[{k}], mu{k}^2]",
                               alg.bmat([[X, row.T], [row, alg.const([[1.0]]) * alg.num(mu[k]) ** 2]]), False))
    if x0 is not None:
        x0c = alg.const(np.asarray(x0, float).reshape(nx, 1))
        out.append(LMI(ConstraintGroup.INITIAL, "[1, x0'; x0, X]",
                       alg.bmat([[alg.const(np.ones((1, 1))), x0c.T], [x0c, X]]), False))
    for k, (C, lam) in enumerate(outputs):
        C = np.atleast_2d(np.asarray(C, float))
        for row in range(C.shape[0]):
            c = alg.const(C[row:row + 1, :])
            out.append(LMI(ConstraintGroup.OUTPUT, f"[X, X C{k}[{row}]'; C X, lambda{k}^2]",
                           alg.bmat([[X, X @ c.T], [c @ X, alg.const([[1.0]]) * alg.num(lam) ** 2]]), False))
    for k, b in box_halfwidths:
        bk2 = alg.const([[1.0]]) * alg.num(b) ** 2
        out.append(LMI(ConstraintGroup.IN_BOX, f"b{k}^2 - X[{k},{k}]", bk2 - X[k:k + 1, k:k + 1], False))
    return out
