r"""A factored enclosure of the parameters' mismatch, tighter than enclosing its Jacobian as one expression.

With the nominal loop's accelerations :math:`\ddot q_n = -S\dot{\bar e}_n = -S(A(z)\bar e + B(z)u)` (S picks the
velocity slots of the error state, in coordinate order; :math:`A(z)`, :math:`B(z)` the exact sector model),

.. math::

    \Delta = M_\theta^{-1}[(M_n - M_\theta)\ddot q_n + N_n - N_\theta]
           = E\,(-S)(A(z)\bar e + B(z)u) + M_\theta^{-1}(N_n - N_\theta),
    \qquad E = M_\theta^{-1}M_n - I,

(per coordinate, :math:`-S A(z)\bar e` may also be written :math:`J_a(\xi)\bar e`, the mean-value form of the
nominal accelerations on the robust box: the tighter is used), and, by the mean-value theorem on
:math:`N_n - N_\theta` (zero at the origin, checked by the caller),
:math:`M_\theta^{-1}(N_n - N_\theta)(\bar e) = G\,\bar e` with :math:`G_{cb} \in` the enclosure of
:math:`(M_\theta^{-1}\partial(N_n - N_\theta)/\partial\bar e)_{cb}` over the robust box x the parameter box
(:math:`M_\theta^{-1}` at the point, the derivative on the segment: both in the box).  :math:`A(z)` and
:math:`B(z)` lie entrywise in the hull of the vertices with their error budget (:math:`h_i \ge 0`,
:math:`\sum h_i = 1`).  Hence :math:`J_1 \in -S^T\text{-rows of } [E](-S[A]) + [G]`,
:math:`J_2 \in [E](-S[B])`: interval matrix products evaluated in exact rationals, rounded outward.  No
factor is the derivative of a quotient, which is what makes the one-expression Jacobian's enclosure loose for
a coupled inertia matrix (the acrobot's).
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import casadi as ca
import numpy as np

from ..errors import IntervalDomainError, UncertaintyError
from ..intervals.enclosure import enclose
from ..problem.box import Box
from ..sector.inversion import sym_inverse
from ..sector.polytope import Polytope

#: the branch and bound of each factor's entries
REL_TOL = 0.02
MAX_BOXES = 1500


def _down(q: Fraction) -> float:
    f = float(q)
    return f if Fraction(f) <= q else math.nextafter(f, -math.inf)


def _up(q: Fraction) -> float:
    f = float(q)
    return f if Fraction(f) >= q else math.nextafter(f, math.inf)


def _interval_matmul(al: np.ndarray, ah: np.ndarray, bl: np.ndarray, bh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An enclosure of every product A B with al <= A <= ah, bl <= B <= bh entrywise (exact rationals, outward)."""
    n, k = al.shape
    m = bl.shape[1]
    lo, hi = np.zeros((n, m)), np.zeros((n, m))
    for i, j in itertools.product(range(n), range(m)):
        s_lo, s_hi = Fraction(0), Fraction(0)
        for t in range(k):
            a = (Fraction(float(al[i, t])), Fraction(float(ah[i, t])))
            b = (Fraction(float(bl[t, j])), Fraction(float(bh[t, j])))
            ps = [x * y for x in a for y in b]
            s_lo += min(ps)
            s_hi += max(ps)
        lo[i, j], hi[i, j] = _down(s_lo), _up(s_hi)
    return lo, hi


def _enclose_matrix(mat: ca.SX, syms: ca.SX, lo: np.ndarray, hi: np.ndarray, what: str, name: str
                    ) -> tuple[np.ndarray, np.ndarray]:
    L, H = np.zeros(mat.shape), np.zeros(mat.shape)
    for r, b in itertools.product(range(mat.shape[0]), range(mat.shape[1])):
        x = mat[r, b]
        if x.is_zero():
            continue
        try:
            enc = enclose(x, syms, lo, hi, rel_tol=REL_TOL, max_boxes=MAX_BOXES)
        except IntervalDomainError as err:
            raise UncertaintyError(f"{name!r}: {what} of the true plant cannot be bounded over the box x parameter "
                                   f"box: {err}") from None
        if not (math.isfinite(enc.lower) and math.isfinite(enc.upper)):
            raise UncertaintyError(f"{name!r}: entry ({r}, {b}) of {what} is unbounded over the box x parameter "
                                   "box; shrink the intervals or the box")
        L[r, b], H[r, b] = enc.lower, enc.upper
    return L, H


def _difference(F_true: ca.SX, th: ca.SX, nominal: np.ndarray, syms: ca.SX, lo: np.ndarray, hi: np.ndarray,
                what: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    r"""An enclosure of :math:`F(\bar e, \theta_n) - F(\bar e, \theta)` (``F_true`` in the symbols ``th``) whose
    width vanishes with the parameter box: the direct one intersected with the mean-value form in theta,
    :math:`-\sum_p \partial F/\partial\theta_p(\bar e, \xi)(\theta_p - \theta_{n,p})` (:math:`\xi` on the segment
    from :math:`\theta_n`, inside the box), both enclosures of the same function."""
    F_nom = ca.substitute(F_true, th, ca.DM(list(nominal)))
    Dl, Dh = _enclose_matrix(F_nom - F_true, syms, lo, hi, what, name)
    k = th.numel()
    plo, phi = lo[-k:], hi[-k:]
    Ml, Mh = np.zeros(F_true.shape), np.zeros(F_true.shape)
    for p in range(k):
        dl, dh = _enclose_matrix(ca.jacobian(ca.vec(F_true), th[p]).reshape(F_true.shape) if F_true.numel() > 1
                                 else ca.jacobian(F_true, th[p]), syms, lo, hi, f"d({what})/d{th[p].name()}", name)
        nom = Fraction(float(nominal[p]))
        a = (nom - Fraction(float(phi[p])), nom - Fraction(float(plo[p])))
        for idx in itertools.product(range(F_true.shape[0]), range(F_true.shape[1])):
            ps = [Fraction(float(x)) * y for x in (dl[idx], dh[idx]) for y in a]
            Ml[idx] = _down(Fraction(float(Ml[idx])) + min(ps))
            Mh[idx] = _up(Fraction(float(Mh[idx])) + max(ps))
    return np.maximum(Dl, Ml), np.minimum(Dh, Mh)


def factored_enclosure(poly: Polytope, th: ca.SX, true_of, rbox: Box, plo: np.ndarray, phi: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(J1 lower, J1 upper, J2 lower, J2 upper) by the factored form of the module docstring; ``true_of``
    substitutes the certain parameters' values into an expression of the plant (the uncertain ones stay ``th``).

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope (vertices with their error budget, the inversion's permutation and drift).
    th : casadi.SX (k, 1)
        The symbols of the uncertain parameters.
    true_of : callable
        casadi.SX -> casadi.SX: the certain parameters replaced by their values.
    rbox : Box
        The robust box the enclosures hold over (:func:`~lmict.symbolic.robust.perturbation.robust_box`).
    plo : (k,) ndarray
        The parameters' lower ends.
    phi : (k,) ndarray
        Their upper ends.

    Returns
    -------
    J1_lower, J1_upper : (2n, 2n) ndarray
        The enclosure of :math:`J_1` (rows of the velocity slots; the others 0), outward rounded.
    J2_lower, J2_upper : (2n, m) ndarray
        The enclosure of :math:`J_2`.
    """
    inv = poly.sector.inversion
    plant = inv.plant
    n, n2, m = plant.n, 2 * plant.n, inv.m
    e = inv.ebar
    syms = ca.vertcat(e, th)
    lo = np.concatenate([rbox.lo, plo])
    hi = np.concatenate([rbox.hi, phi])
    Mt = inv.to_e(true_of(plant.M_expr))
    Mi = sym_inverse(Mt)
    Mt_e = inv.to_e(true_of(plant.M_expr))
    E = ca.mtimes(Mi, inv.to_e(plant.numeric(plant.M_expr) - true_of(plant.M_expr)))    # M_t^-1 M_n - I
    dN = inv.to_e(plant.numeric(plant.N_expr) - true_of(plant.N_expr))
    G = ca.mtimes(Mi, ca.jacobian(dN, e))
    El, Eh = _enclose_matrix(E, syms, lo, hi, "M_true^-1 (M_nominal - M_true)", plant.name)
    Gl, Gh = _enclose_matrix(G, syms, lo, hi, "M_true^-1 d(N_nominal - N_true)/de", plant.name)
    # the same functions as products of their factors' enclosures (the differences M_n - M_t and
    # d(N_n - N_t)/de by the mean-value form in theta too): each entrywise intersection encloses them as well
    nominal = np.array([plant.params[str(t)] for t in ca.vertsplit(th)])
    Mil, Mih = _enclose_matrix(Mi, syms, lo, hi, "M_true^-1", plant.name)
    dMl, dMh = _difference(Mt_e, th, nominal, syms, lo, hi, "M", plant.name)
    Pl, Ph = _interval_matmul(Mil, Mih, dMl, dMh)
    El, Eh = np.maximum(El, Pl), np.minimum(Eh, Ph)
    Nt_e = inv.to_e(true_of(plant.N_expr))
    Dl, Dh = _difference(ca.jacobian(Nt_e, e), th, nominal, syms, lo, hi, "dN/de", plant.name)
    Pl, Ph = _interval_matmul(Mil, Mih, Dl, Dh)
    Gl, Gh = np.maximum(Gl, Pl), np.minimum(Gh, Ph)
    # the hull of the vertices with their error budget, then -S (rows of the velocity slots, coordinate order)
    pA = [Polytope.perturbation(poly, i) for i in range(poly.r)]
    Alo = np.min([A - p[0] for A, p in zip(poly.A, pA, strict=True)], axis=0)
    Ahi = np.max([A + p[0] for A, p in zip(poly.A, pA, strict=True)], axis=0)
    Blo = np.min([B - p[1] for B, p in zip(poly.B, pA, strict=True)], axis=0)
    Bhi = np.max([B + p[1] for B, p in zip(poly.B, pA, strict=True)], axis=0)
    slot = {inv.perm[k] - n: k for k in range(n, n2)}
    SAl = np.array([-Ahi[slot[c]] for c in range(n)])
    SAh = np.array([-Alo[slot[c]] for c in range(n)])
    # or the mean-value form of a0 = -S drift on the robust box (the vertices' hull is the whole box's): per
    # coordinate c, the representation a0_c = row . e whose radii weigh least over the robust box
    Ja = -ca.jacobian(ca.vertcat(*[inv.drift[slot[c]] for c in range(n)]), e)
    Jal, Jah = _enclose_matrix(Ja, e, rbox.lo, rbox.hi, "the nominal accelerations' Jacobian", plant.name)
    hw = np.maximum(-rbox.lo, rbox.hi)
    for c in range(n):
        if np.sum((Jah[c] - Jal[c]) * hw) < np.sum((SAh[c] - SAl[c]) * hw):
            SAl[c], SAh[c] = Jal[c], Jah[c]
    SBl = np.array([-Bhi[slot[c]] for c in range(n)])
    SBh = np.array([-Blo[slot[c]] for c in range(n)])
    P1l, P1h = _interval_matmul(El, Eh, SAl, SAh)
    D1l, D1h = np.zeros((n, n2)), np.zeros((n, n2))
    for c, b in itertools.product(range(n), range(n2)):       # + G, outward
        D1l[c, b] = _down(Fraction(float(P1l[c, b])) + Fraction(float(Gl[c, b])))
        D1h[c, b] = _up(Fraction(float(P1h[c, b])) + Fraction(float(Gh[c, b])))
    D2l, D2h = _interval_matmul(El, Eh, SBl, SBh)
    J1l, J1h, J2l, J2h = np.zeros((n2, n2)), np.zeros((n2, n2)), np.zeros((n2, m)), np.zeros((n2, m))
    for k in range(n, n2):                 # w = -Delta in the velocity slots
        c = inv.perm[k] - n
        J1l[k], J1h[k] = -D1h[c], -D1l[c]
        J2l[k], J2h[k] = -D2h[c], -D2l[c]
    return J1l, J1h, J2l, J2h
