"""The error budget of a sector model: every way the polytope may differ from what the plant does.

The LMIs are solved for the vertices :math:`A_i, B_i`; the true error dynamics under the implemented law
differ from :math:`\\sum_i h_i (A_i\\bar e + B_i u)` by entry perturbations :math:`\\Delta A(\\bar e)\\bar e +
\\Delta B(\\bar e) u`, bounded here entry by entry and covered by the shift of the stability LMIs
(:func:`lmict.symbolic.design.certificate.stability_shift`):

1. **coefficient rounding** (automatic factorization): the exact rational coefficients of
   :math:`\\gamma + \\sum_t L_t z_t` are stored as doubles, :math:`|\\gamma - fl(\\gamma)| + \\sum_t
   |L_t - fl(L_t)|\\max|z_t|`;
2. **the user's residual** (user factorization): the rigorous per-entry deviation of
   :mod:`lmict.symbolic.sector.exactness`;
3. **the safe form of a quotient**, and, for a user factorization, the rigorous bound of how far its
   ``expr`` is from that safe form (:mod:`lmict.symbolic.sector.zlink`; 0 when proved equal); the Taylor part:
   for :math:`|x| < \\delta` the law evaluates a Taylor polynomial of
   :math:`z = \\mathrm{num}/x`; the Lagrange remainder is bounded by
   :math:`\\sup|\\mathrm{num}^{(K+2)}|\\,\\delta^{K+1}/(K+2)!` over the part of the box with :math:`|x| \\le \\delta`;
4. **floating-point evaluation of the law**: the implemented z, h, u differ from their exact values by
   rounding.  This is an *assumption*, kept in one constant: relative error at most
   :data:`IMPLEMENTATION_REL_ERROR` of each quantity's largest magnitude over the box.  Doubles give
   about 1e-15 for plain expressions; a quotient evaluated as num/x just above the safe-form threshold
   :math:`\\delta = 10^{-4}` can lose a factor :math:`C/\\delta` to cancellation (C the ratio of the
   numerator's terms to its slope), so the budget is 1e-9, room for C up to about 400.

Items 3-4 perturb the scheduling variables by :math:`\\varepsilon_t`; since every entry is affine in each
:math:`z_t`, the entry moves by at most :math:`\\sup|\\partial A_{kj}/\\partial z_t|\\,\\varepsilon_t`, and the
memberships, clamped to [0, 1], stay those of a point of the z-box (so the polytope identity holds for
the implemented law).  The same relative budget on u enters the shift as a gain error.
"""

from __future__ import annotations

import logging
import math
from fractions import Fraction

import casadi as ca
import numpy as np

from ..errors import IntervalDomainError, UnboundedNonlinearityError
from ..intervals.enclosure import IntervalProgram, enclose
from .nonlinearity import SAFE_DELTA

log = logging.getLogger(__name__)

#: assumed relative error of the floating-point evaluation of the law (z, memberships, u, tau)
IMPLEMENTATION_REL_ERROR = 1e-9


def _up(x: Fraction | float) -> float:
    """A float >= x (x >= 0)."""
    f = float(x)
    return f if Fraction(f) >= Fraction(x) else math.nextafter(f, math.inf)


def taylor_remainder(nl, ebar: ca.SX, lower, upper) -> float:
    """Rigorous bound of |safe form - exact quotient| over the box (0 when the box keeps |x| >= delta).

    Item 3 of the module docstring: the Lagrange remainder
    :math:`\\sup|\\mathrm{num}^{(K+2)}|\\,\\delta^{K+1}/(K+2)!` over the slab of the box where
    :math:`|\\bar e_{var}| \\le \\delta` (:data:`~lmict.symbolic.sector.nonlinearity.SAFE_DELTA`), rounded up.

    Parameters
    ----------
    nl : Nonlinearity
        The nonlinearity; one without a numerator has no safe form (0).
    ebar : casadi.SX
        The variables the numerator depends on (the error state, and the reference when tracking).
    lower, upper : sequence of float
        The box, one bound per entry of ``ebar`` (infinite where unbounded).

    Returns
    -------
    float
        An upper bound of :math:`|\\mathrm{expr} - \\mathrm{num}/x|` over the box (a double >= the real bound).

    Raises
    ------
    UnboundedNonlinearityError
        The derivative depends on a coordinate the box leaves unbounded, or cannot be enclosed near
        :math:`\\bar e_{var} = 0`.
    """
    if nl.numerator is None:
        return 0.0
    k = nl.var
    lo, hi = list(lower), list(upper)
    if not (lo[k] < SAFE_DELTA and hi[k] > -SAFE_DELTA):
        return 0.0
    lo[k], hi[k] = max(lo[k], -SAFE_DELTA), min(hi[k], SAFE_DELTA)
    d = nl.numerator
    for _ in range(nl.order + 2):
        d = ca.jacobian(d, ebar[k])
    # one natural interval evaluation over the thin slab |x| <= delta: crude, rigorous, and ample since the
    # remainder is multiplied by delta^(K+1)/(K+2)! ~ 1e-23; subdivided only when that is not finite
    # common subexpressions shared (an exact rewrite of the same graph: 547 instead of 3,307 operations for the
    # cart-pole's sixth derivative), so the one interval evaluation is cheap
    prog = IntervalProgram.from_function(ca.Function("d", [ebar], [ca.densify(d)], {"cse": True}))
    lo_a, hi_a = np.array(lo, float), np.array(hi, float)
    used = sorted(prog.used_inputs())
    if any(not (math.isfinite(lo_a[i]) and math.isfinite(hi_a[i])) for i in used):
        raise UnboundedNonlinearityError(f"the safe form of {nl.name} depends on a coordinate the box leaves "
                                         "unbounded; bound it with --box")
    lo_a = np.where(np.isfinite(lo_a), lo_a, 0.0)
    hi_a = np.where(np.isfinite(hi_a), hi_a, 0.0)
    f_lo, f_hi, bad = prog.evaluate(lo_a[None, :], hi_a[None, :], strict=False)
    m = max(abs(float(f_lo[0, 0])), abs(float(f_hi[0, 0])))
    if bad[0] or not math.isfinite(m):
        try:
            enc = enclose(d, ebar, lo, hi, rel_tol=1.0, max_boxes=4000)
        except IntervalDomainError as err:
            raise UnboundedNonlinearityError(f"the Taylor remainder of the safe form of {nl.name} cannot be "
                                             f"bounded near {ebar[k]} = 0: {err}") from None
        m = max(abs(enc.lower), abs(enc.upper))
    rem = Fraction(m) * Fraction(SAFE_DELTA) ** (nl.order + 1) / math.factorial(nl.order + 2)
    return _up(rem)


def z_perturbations(sector, z_bounds) -> list[float]:
    """eps_t: how far the implemented z_t may be from the exact one (safe form + the proved deviation of a user's
    expr from its quotient, :mod:`lmict.symbolic.sector.zlink` + float budget).

    :math:`\\varepsilon_t = \\text{Taylor remainder} + \\text{link deviation} + `
    :data:`IMPLEMENTATION_REL_ERROR` :math:`\\cdot \\max|z_t|`, rounded up.

    Parameters
    ----------
    sector : SectorModel
        The sector model (its nonlinearities, box and ``z_deviation``).
    z_bounds : sequence of ScalarBound
        The enclosures of the z_t over the box (:func:`lmict.symbolic.sector.bounds.bound_sector`).

    Returns
    -------
    list of float
        :math:`\\varepsilon_t`, one per z_t.
    """
    e, box = sector.inversion.variables, sector.box
    links = tuple(getattr(sector, "z_deviation", ()) or ()) or (0.0,) * len(sector.z)
    out = []
    for nl, b, link in zip(sector.z, z_bounds, links, strict=True):
        taylor = taylor_remainder(nl, e, box.lower, box.upper)
        out.append(_up(Fraction(taylor) + Fraction(link) + Fraction(IMPLEMENTATION_REL_ERROR)
                       * Fraction(max(abs(b.lower), abs(b.upper)))))
    return out


def _auto_errors(sector, z_bounds, eps) -> tuple[np.ndarray, np.ndarray]:
    """Items 1 and 3-4 for an automatic factorization: coefficient rounding plus |c_t| eps_t, per entry."""
    n2, m = sector.A_of_z.shape[0], sector.B_of_z.shape[1]
    eA, eB = np.zeros((n2, n2)), np.zeros((n2, m))
    zmax = [Fraction(max(abs(b.lower), abs(b.upper))) for b in z_bounds]
    for (which, row, col), form in sector.forms.items():
        err = abs(form.beta - Fraction(float(form.beta)))
        for t, c in form.terms:
            cf = Fraction(float(c))
            err += abs(c - cf) * zmax[t] + abs(cf) * Fraction(eps[t])
        (eA if which == "A" else eB)[row, col] = _up(err)
    return eA, eB


def _partial_bounds(M: ca.SX, zsym: ca.SX, z_bounds) -> np.ndarray:
    """sup over the z-box of |dM/dz_t| for every entry and t: shape (entries, p)."""
    p = zsym.numel()
    J = ca.jacobian(ca.vec(M), zsym)
    prog = IntervalProgram.from_function(ca.Function("dM", [zsym], [ca.vec(J)]))
    lo = np.array([[b.lower for b in z_bounds]])
    hi = np.array([[b.upper for b in z_bounds]])
    glo, ghi, _ = prog.evaluate(lo, hi)
    out = np.zeros(J.numel())
    nz = J.sparsity().find()                     # structural nonzeros of vec(J), column-major
    out[nz] = np.maximum(np.abs(glo[0]), np.abs(ghi[0]))
    return out.reshape(p, -1).T if p else np.zeros((M.numel(), 0))


def _user_errors(sector, z_bounds, eps) -> tuple[np.ndarray, np.ndarray]:
    """Items 2-4 for a user factorization: the proved deviation plus sup |dA/dz_t| eps_t, per entry."""
    n2, m = sector.A_of_z.shape[0], sector.B_of_z.shape[1]
    eA = np.array(sector.deviation_A, float) if sector.deviation_A is not None else np.zeros((n2, n2))
    eB = np.array(sector.deviation_B, float) if sector.deviation_B is not None else np.zeros((n2, m))
    if sector.p:
        ev = np.asarray(eps, float)
        dA = _partial_bounds(sector.A_of_z, sector.zsym, z_bounds) @ ev
        dB = _partial_bounds(sector.B_of_z, sector.zsym, z_bounds) @ ev
        eA = eA + dA.reshape(n2, n2, order="F") * (1 + 1e-12)
        eB = eB + dB.reshape(n2, m, order="F") * (1 + 1e-12)
    return eA, eB


def entry_errors(sector, z_bounds) -> tuple[np.ndarray, np.ndarray, tuple[float, ...]]:
    """(bounds of |Delta A|, of |Delta B|, eps_t) over the box (see the module docstring).

    Automatic factorization: coefficient rounding plus :math:`|c_t|\\varepsilon_t` per entry; user
    factorization: the proved deviation plus :math:`\\sup|\\partial A_{kj}/\\partial z_t|\\,\\varepsilon_t`.

    Parameters
    ----------
    sector : SectorModel
        The sector model.
    z_bounds : sequence of ScalarBound
        The enclosures of the z_t over the box.

    Returns
    -------
    tuple of (ndarray, ndarray, tuple of float)
        Entry bounds of :math:`|\\Delta A|` (2n, 2n) and :math:`|\\Delta B|` (2n, m), and the
        :math:`\\varepsilon_t`.
    """
    eps = z_perturbations(sector, z_bounds)
    if sector.forms:
        eA, eB = _auto_errors(sector, z_bounds, eps)
    else:
        eA, eB = _user_errors(sector, z_bounds, eps)
    log.debug("entry error budget: max |dA| %.3e, max |dB| %.3e", float(eA.max(initial=0)), float(eB.max(initial=0)))
    return eA, eB, tuple(eps)
