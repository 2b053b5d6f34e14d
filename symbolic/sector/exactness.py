"""The proof that a user factorization reproduces the error dynamics (10) over the box.

For each unactuated row r of (10) the residual :math:`R_r = \\sum_j A_{rj}(z(\\bar e))\\bar e_j - \\phi_r(\\bar e)`
is shown to vanish identically (:func:`lmict.symbolic.expr.proofs.is_identically_zero`, exact rationals).
When it does not — typically because the model's float constants differ from the user's by rounding,
:math:`0.70632/0.072 \\ne 9.81` in double — it is split by columns against the exact telescoping
entries of :func:`lmict.symbolic.sector.nonlinearity.telescope`,
:math:`R_r = \\sum_j d_{rj}(\\bar e)\\bar e_j`, and each :math:`|d_{rj}|` is bounded
rigorously over the box (:func:`~lmict.symbolic.expr.proofs.sup_abs`).  The bounds become per-entry deviations
that the LMI shift covers; a deviation larger than :data:`MAX_DEVIATION` (relative) means the factorization
is simply not exact, and it is refused.  The entries of B are compared with :math:`B_4 = -M_{22}^{-1}M_{21}`
the same way.
"""

from __future__ import annotations

import logging
import math

import casadi as ca
import numpy as np
import sympy as sp

from ..errors import FactorizationError
from ..expr.proofs import NotSymbolicError, canonical, is_identically_zero, sup_abs, to_sympy
from ..problem.box import Box
from .inversion import Inversion
from .nonlinearity import telescope

log = logging.getLogger(__name__)

#: a per-entry deviation above this (relative to 1 + the entry's size) refutes the factorization
MAX_DEVIATION = 1e-9


def prove_user_factorization(inv: Inversion, box: Box, user, A: ca.SX, B: ca.SX, what: str
                             ) -> tuple[np.ndarray, np.ndarray, str]:
    """(deviation bounds of A, of B, how it was proved); raises FactorizationError when not exact.

    Row by row of (10): the user's row :math:`\\sum_j A_{rj}(z(\\bar e))\\bar e_j` against :math:`\\phi_k`, and
    :math:`B_{rj}` against :math:`B_4`, in sympy with the float constants as exact rationals.  A row equal
    identically costs nothing; otherwise each entry's difference from the telescoping one
    (:func:`lmict.symbolic.sector.nonlinearity.telescope`) is bounded rigorously over the box.

    Parameters
    ----------
    inv : Inversion
        The partial inversion (10).
    box : Box
        Where the identity must hold.
    user : UserFactorization
        The factorization's nonlinearities (their ``exact`` definitions are substituted for z).
    A, B : casadi.SX
        A(z) (2n, 2n) and B(z) (2n, m) of the factorization, in the z symbols.
    what : str
        Which factorization, for the messages.

    Returns
    -------
    tuple of (ndarray, ndarray, str)
        Rigorous bounds of the per-entry deviation of A (2n, 2n) and of B (2n, m) (0 where exact), and the
        proof text.

    Raises
    ------
    FactorizationError
        An expression is not symbolic (sympy cannot read it), a deviation depends on a coordinate the box
        leaves unbounded, or a deviation exceeds :data:`MAX_DEVIATION` (relative): the factorization is not
        exact.
    """
    e = inv.ebar
    n, m = inv.n, inv.m
    n2 = 2 * n
    E = [sp.Symbol(str(e[i]), real=True) for i in range(n2)]
    syms = {e[i].element_hash(): E[i] for i in range(n2)}
    try:
        zdefs = {}
        for j, zj in enumerate(user.z):
            z = to_sympy(zj.exact, syms)
            zdefs[ca.SX(user.zsym)[j].element_hash()] = z / E[zj.var] if zj.numerator is not None else z
        dev_A, dev_B = np.zeros((n2, n2)), np.zeros((n2, m))
        exact_rows = 0
        for k in range(n - m):
            r = n + m + k
            user_row = [to_sympy(A[r, j], syms, zdefs) for j in range(n2)]
            phi = to_sympy(inv.phi[k], syms)
            if is_identically_zero(sum(u * x for u, x in zip(user_row, E, strict=True)) - phi):
                exact_rows += 1
            else:
                for j, (a, q) in enumerate(telescope(inv.phi[k], e, "d")):
                    auto = to_sympy(q.numerator, syms) / E[j] if q is not None else to_sympy(a, syms)
                    dev_A[r, j] = _deviation(user_row[j] - auto, auto, E, box, f"{what}: A[{r},{j}]")
            for j in range(m):
                b4 = to_sympy(inv.B4[k, j], syms)
                d = to_sympy(B[r, j], syms, zdefs) - b4
                if not is_identically_zero(d):
                    dev_B[r, j] = _deviation(d, b4, E, box, f"{what}: B[{r},{j}]")
    except NotSymbolicError as err:
        raise FactorizationError(f"{what} cannot be proved exact: {err}; write z and A(z), B(z) with +, -, *, /, "
                                 "powers and elementary functions") from None
    worst = max(float(dev_A.max(initial=0.0)), float(dev_B.max(initial=0.0)))
    proof = ("symbolic identity with the model's constants as exact rationals (sympy, modulo sin^2 + cos^2 = 1)"
             + ("" if worst == 0.0 else f"; what the float constants leave is bounded rigorously per entry (largest "
                                        f"{worst:.2e}, covered by the LMI shift)"))
    log.info("%s: %d of %d rows exact, largest deviation %.3e", what, exact_rows, n - m, worst)
    return dev_A, dev_B, proof


def _deviation(d: sp.Expr, entry: sp.Expr, E: list[sp.Symbol], box: Box, where: str) -> float:
    """A rigorous bound of |d| over the box; refuses when it is not tiny (the identity does not hold)."""
    P, Q = canonical(d)
    if P == 0:
        return 0.0
    lo = [float(v) for v in box.lower]
    hi = [float(v) for v in box.upper]
    used = P.free_symbols | Q.free_symbols
    for s, a, b in zip(E, lo, hi, strict=True):
        if s in used and not (math.isfinite(a) and math.isfinite(b)):
            raise FactorizationError(f"{where} differs from the dynamics by an expression of {s}, which the box "
                                     "leaves unbounded; bound it with --box")
    num, den = sp.fraction(sp.together(entry))
    scale = 1.0 + _sampled_size(num, den, E, lo, hi)
    bound = sup_abs(P, Q, E, lo, hi, target=MAX_DEVIATION * 1e-3 * scale)
    if not bound <= MAX_DEVIATION * scale:
        gap = sp.sstr(sp.N(P / Q, 6))[:300]
        raise FactorizationError(f"{where} does not reproduce the dynamics (10): it differs by {gap} "
                                 f"(up to {_sampled_size(P, Q, E, lo, hi):.3e} at sampled points of the box)")
    return bound


def _sampled_size(P: sp.Expr, Q: sp.Expr, E: list[sp.Symbol], lo: list[float], hi: list[float]) -> float:
    """The largest |P/Q| at random box points: only a scale for messages and tolerances, never a proof."""
    f = sp.lambdify(E, P / Q, "numpy")
    rng = np.random.default_rng(0)
    a = np.where(np.isfinite(lo), lo, -1.0)
    b = np.where(np.isfinite(hi), hi, 1.0)
    pts = rng.uniform(a, b, (256, len(E)))
    with np.errstate(all="ignore"):
        v = np.abs(np.asarray(f(*pts.T), dtype=float))
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else 0.0
