r"""The mismatch as a polytope over the parameter box's corners plus a small residual: the correlation the
parameters impose on the mismatch's entries is kept, not thrown away entry by entry.

With the mean-value form :math:`w = J_1(\xi, \theta)\bar e + J_2(\bar e, \theta)u` of
:mod:`lmict.symbolic.robust.perturbation` (:math:`\xi` on the segment :math:`[0, \bar e]`, row by row), write the
parameters as :math:`t_j = (\theta_j - c_j)/r_j \in [-1, 1]` (:math:`c_j`, :math:`r_j` floats, checked in exact
rationals to cover the interval) and take the multilinear polynomial :math:`P(t)` that interpolates
:math:`J(0, \theta)` at the :math:`2^k` corners, written in its Walsh form
:math:`P(t) = \sum_{S} a_S \prod_{j \in S} t_j` (float coefficients).  Then, exactly,

.. math::

    J(\xi, \theta) = \sum_c \lambda_c(t)\,V_c + R(\xi, \theta), \qquad
    \lambda_c(t) = \prod_j \tfrac12(1 + s_{c,j}t_j) \ge 0, \quad \sum_c\lambda_c = 1,

with :math:`V_c = P(s_c)` (:math:`s_c \in \{-1, 1\}^k` the corner, evaluated in exact rationals from the float
:math:`a_S`, so the identity :math:`P = \sum_c\lambda_cV_c` holds exactly) and the residual
:math:`R = J - P` enclosed rigorously over the robust box x the parameter box
(:func:`~lmict.symbolic.intervals.enclosure.enclose` of the one expression :math:`J - P`, outward rounded).  The
true loop is then a convex combination over the corners c of the loops with
:math:`J \in [V_c + \underline R, V_c + \overline R]`: the robust LMIs of :mod:`lmict.symbolic.robust.lmis` hold
at every corner (one set per corner, with its own multipliers, a common X and common gains), hence for the true
loop, whatever :math:`\lambda(\theta)`.

Beyond :data:`MAX_CORNER_PARAMS` uncertain parameters the corners would be too many: then one scenario, the
enclosure of J itself (:math:`P = 0`), as before this form existed.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from fractions import Fraction

import casadi as ca
import numpy as np

from ..base.exact import float_down, float_up
from ..errors import IntervalDomainError, UncertaintyError
from ..intervals.enclosure import enclose
from ..sector.polytope import Polytope
from .perturbation import ParameterBox, Perturbation, check_equilibrium, mismatch, robust_box

#: at most this many uncertain parameters get the corner form (2^k robust LMI sets); beyond, one scenario
MAX_CORNER_PARAMS = 5
#: the branch and bound of each residual entry: relative tolerance and budget of sub-boxes
REL_TOL = 0.05
MAX_BOXES = 20_000


def _centre_radius(lo: float, hi: float) -> tuple[float, float]:
    """Floats c, r > 0 with c - r <= lo and c + r >= hi in exact rationals (so t = (theta - c)/r is in [-1, 1])."""
    c = 0.5 * (lo + hi)
    return c, float_up(max(Fraction(c) - Fraction(lo), Fraction(hi) - Fraction(c)))


def _walsh(values: np.ndarray, signs: list[tuple[int, ...]], subsets: list[tuple[int, ...]]) -> list[float]:
    """The Walsh coefficients a_S (floats) of the multilinear interpolant of the corner values."""
    n = len(signs)
    out = []
    for S in subsets:
        acc = Fraction(0)
        for c in range(n):
            sgn = 1
            for j, inS in enumerate(S):
                if inS:
                    sgn *= signs[c][j]
            acc += sgn * Fraction(float(values[c]))
        out.append(float(acc / n))
    return out


def _corner_value(a: list[float], s: tuple[int, ...], subsets: list[tuple[int, ...]]) -> Fraction:
    """P(s) in exact rationals from the float Walsh coefficients."""
    acc = Fraction(0)
    for aS, S in zip(a, subsets, strict=True):
        sgn = 1
        for j, inS in enumerate(S):
            if inS:
                sgn *= s[j]
        acc += sgn * Fraction(aS)
    return acc


@dataclass(frozen=True)
class CornerSetup:
    """What every corner-form enclosure of one problem shares: the symbols, the box, t and the corners."""

    name: str
    syms: ca.SX
    lo: np.ndarray
    hi: np.ndarray
    e: ca.SX
    th: ca.SX
    signs: tuple[tuple[int, ...], ...]
    subsets: tuple[tuple[int, ...], ...]
    t: tuple[ca.SX, ...]
    theta_c: tuple[tuple[float, ...], ...]


def corner_setup(name: str, e: ca.SX, th: ca.SX, rbox, pbox: ParameterBox) -> CornerSetup:
    """The shared set-up of :func:`corner_enclose` (the corner form beyond :data:`MAX_CORNER_PARAMS` parameters:
    one corner, P = 0).

    Parameters
    ----------
    name : str
        The plant's name, for messages.
    e : casadi.SX
        The error state's symbols.
    th : casadi.SX
        The uncertain parameters' symbols (``pbox`` order).
    rbox : Box
        The robust box.
    pbox : ParameterBox
        The intervals.

    Returns
    -------
    CornerSetup
        Symbols, the box x parameter box, and the corners (sign order of ``itertools.product((-1, 1))``).
    """
    plo, phi = np.array(pbox.lower), np.array(pbox.upper)
    k = th.numel()
    corner_form = 0 < k <= MAX_CORNER_PARAMS
    signs = tuple(itertools.product((-1, 1), repeat=k)) if corner_form else ((),)
    subsets = tuple(itertools.product((0, 1), repeat=k)) if corner_form else ()
    t, theta_c = (), ((),)
    if corner_form:
        cr = [_centre_radius(float(a), float(b)) for a, b in zip(plo, phi, strict=True)]
        t = tuple((th[j] - cr[j][0]) / cr[j][1] for j in range(k))
        theta_c = tuple(tuple(cr[j][0] + sg[j] * cr[j][1] for j in range(k)) for sg in signs)
    return CornerSetup(name, ca.vertcat(e, th), np.concatenate([rbox.lo, plo]), np.concatenate([rbox.hi, phi]),
                       e, th, signs, subsets, t, theta_c)


def corner_enclose(cs: CornerSetup, mat: ca.SX, what: str) -> tuple[list[list[list[Fraction]]], np.ndarray,
                                                                        np.ndarray]:
    """The corner form of a matrix expression in (e, theta): per corner c the exact values :math:`V_c` of the
    interpolant at the origin, and the residual's enclosure over box x parameter box (module docstring).

    Parameters
    ----------
    cs : CornerSetup
        The shared set-up (:func:`corner_setup`).
    mat : casadi.SX
        The matrix expression.
    what : str
        What it is, for messages.

    Returns
    -------
    V : list of nested lists of Fraction
        Per corner, the matrix :math:`V_c` in exact rationals (zeros without the corner form).
    R_lower, R_upper : ndarray
        The residual :math:`mat - P` enclosed over box x parameter box, outward rounded (structural zeros 0).

    Raises
    ------
    UncertaintyError
        An entry cannot be bounded, or is not finite at a corner.
    """
    nr, nb = mat.shape
    nc = len(cs.signs)
    V = [[[Fraction(0)] * nb for _ in range(nr)] for _ in range(nc)]
    Rl, Rh = np.zeros((nr, nb)), np.zeros((nr, nb))
    at0 = None
    if cs.subsets:
        f0 = ca.Function("at0", [cs.th], [ca.substitute(mat, cs.e, ca.DM.zeros(cs.e.numel()))])
        at0 = [np.array(f0(list(tc)), float).reshape(nr, nb) for tc in cs.theta_c]
        if not all(np.all(np.isfinite(v)) for v in at0):
            raise UncertaintyError(f"{cs.name!r}: {what} at the origin is not finite at a corner of the parameter "
                                   "box (the inertia matrix singular there, or the values too large for floating "
                                   "point); narrow the intervals")
    for r, b in itertools.product(range(nr), range(nb)):
        x = mat[r, b]
        if x.is_zero():
            continue
        P = ca.SX(0)
        if cs.subsets:
            a = _walsh(np.array([v[r, b] for v in at0]), list(cs.signs), list(cs.subsets))
            for aS, S in zip(a, cs.subsets, strict=True):
                if aS == 0.0:
                    continue
                mon = ca.SX(aS)
                for j, inS in enumerate(S):
                    if inS:
                        mon = mon * cs.t[j]
                P = P + mon
            for c, sg in enumerate(cs.signs):
                V[c][r][b] = _corner_value(a, sg, list(cs.subsets))
        try:
            enc = enclose(x - P, cs.syms, cs.lo, cs.hi, rel_tol=REL_TOL, max_boxes=MAX_BOXES)
        except IntervalDomainError as err:
            raise UncertaintyError(f"{cs.name!r}: entry ({r}, {b}) of {what} cannot be bounded over the box x "
                                   f"parameter box: {err}") from None
        if not (math.isfinite(enc.lower) and math.isfinite(enc.upper)):
            raise UncertaintyError(f"{cs.name!r}: entry ({r}, {b}) of {what} is unbounded over the box x "
                                   "parameter box; shrink the intervals or the box")
        Rl[r, b], Rh[r, b] = enc.lower, enc.upper
    return V, Rl, Rh


def enclose_perturbation(poly: Polytope, pbox: ParameterBox, s: float = 1.0) -> Perturbation:
    """The mismatch over the robust box x the parameter box in the corner form (module docstring): the hull
    enclosure of J1, J2 with one :class:`Perturbation` per corner in ``corners``.

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope (its sector model's inversion and box).
    pbox : ParameterBox
        The declared intervals of the uncertain parameters.
    s : float
        The factor in (0, 1] on the velocities' half-widths (:func:`~.perturbation.robust_box`).

    Returns
    -------
    Perturbation
        J1, J2 enclosed over the whole parameter box (the hull of the corners' enclosures), the robust box, s, the
        seconds it took, and ``corners``: per corner c the enclosure :math:`[V_c + \\underline R, V_c + \\overline
        R]` (one corner, :math:`V = 0`, beyond :data:`MAX_CORNER_PARAMS` parameters).

    Raises
    ------
    UncertaintyError
        The equilibrium moves with the parameters, the box leaves out a coordinate the mismatch depends on, or
        an entry cannot be bounded (M singular for some parameters).
    """
    import time

    t0 = time.perf_counter()
    inv = poly.sector.inversion
    if inv.tracking:
        raise UncertaintyError("robust certificates are for stabilization designs; tracking with uncertain "
                               "parameters is not supported")
    e = inv.ebar
    w0, J2e, th = mismatch(inv, pbox)
    check_equilibrium(w0, e, th, pbox, inv.plant.name)
    rbox = robust_box(poly, s)
    cs = corner_setup(inv.plant.name, e, th, rbox, pbox)
    nc = len(cs.signs)
    out = []
    for Je in (ca.jacobian(w0, e), J2e):
        V, Rl, Rh = corner_enclose(cs, Je, "the mismatch's Jacobian")
        Vl = [np.array([[float_down(v + Fraction(float(lo))) for v, lo in zip(Vr, Rr, strict=True)]
                        for Vr, Rr in zip(V[c], Rl, strict=True)]).reshape(Rl.shape) for c in range(nc)]
        Vh = [np.array([[float_up(v + Fraction(float(hi))) for v, hi in zip(Vr, Rr, strict=True)]
                        for Vr, Rr in zip(V[c], Rh, strict=True)]).reshape(Rh.shape) for c in range(nc)]
        out.append((Vl, Vh))
    (L1, H1), (L2, H2) = out
    seconds = time.perf_counter() - t0
    per = tuple(Perturbation(pbox, L1[c], H1[c], L2[c], H2[c], rbox, float(s), 0.0) for c in range(nc))
    hull = Perturbation(pbox, np.min(L1, axis=0), np.max(H1, axis=0), np.min(L2, axis=0), np.max(H2, axis=0),
                        rbox, float(s), seconds)
    return replace(hull, corners=per)
