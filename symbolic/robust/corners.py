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
from dataclasses import replace
from fractions import Fraction

import casadi as ca
import numpy as np

from ..errors import IntervalDomainError, UncertaintyError
from ..intervals.enclosure import enclose
from ..sector.polytope import Polytope
from .perturbation import ParameterBox, Perturbation, check_equilibrium, mismatch, robust_box

#: at most this many uncertain parameters get the corner form (2^k robust LMI sets); beyond, one scenario
MAX_CORNER_PARAMS = 5
#: the branch and bound of each residual entry: relative tolerance and budget of sub-boxes
REL_TOL = 0.05
MAX_BOXES = 20_000


def _down(q: Fraction) -> float:
    f = float(q)
    return f if Fraction(f) <= q else math.nextafter(f, -math.inf)


def _up(q: Fraction) -> float:
    f = float(q)
    return f if Fraction(f) >= q else math.nextafter(f, math.inf)


def _centre_radius(lo: float, hi: float) -> tuple[float, float]:
    """Floats c, r > 0 with c - r <= lo and c + r >= hi in exact rationals (so t = (theta - c)/r is in [-1, 1])."""
    c = 0.5 * (lo + hi)
    return c, _up(max(Fraction(c) - Fraction(lo), Fraction(hi) - Fraction(c)))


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
    plo, phi = np.array(pbox.lower), np.array(pbox.upper)
    k = th.numel()
    n2 = e.numel()
    syms = ca.vertcat(e, th)
    lo, hi = np.concatenate([rbox.lo, plo]), np.concatenate([rbox.hi, phi])
    J1e = ca.jacobian(w0, e)
    corner_form = 0 < k <= MAX_CORNER_PARAMS
    signs = list(itertools.product((-1, 1), repeat=k)) if corner_form else [()]
    subsets = list(itertools.product((0, 1), repeat=k)) if corner_form else []
    if corner_form:
        cr = [_centre_radius(float(a), float(b)) for a, b in zip(plo, phi, strict=True)]
        t = [(th[j] - cr[j][0]) / cr[j][1] for j in range(k)]
        theta_c = [[cr[j][0] + sg[j] * cr[j][1] for j in range(k)] for sg in signs]
        at0 = ca.Function("J0", [th], [ca.substitute(J1e, e, ca.DM.zeros(n2)),
                                       ca.substitute(J2e, e, ca.DM.zeros(n2))])
        vals = [tuple(np.array(v, float) for v in at0(tc)) for tc in theta_c]
        if not all(np.all(np.isfinite(v)) for pair in vals for v in pair):
            raise UncertaintyError(f"{inv.plant.name!r}: the mismatch's Jacobian at the origin is not finite at a "
                                   f"corner of the parameter box ({pbox.describe()}): M singular there? narrow the "
                                   "intervals")
    nc = len(signs)
    out = []
    for which, Je in enumerate((J1e, J2e)):
        shape = Je.shape
        Vl = [np.zeros(shape) for _ in range(nc)]
        Vh = [np.zeros(shape) for _ in range(nc)]
        for r, b in itertools.product(range(shape[0]), range(shape[1])):
            x = Je[r, b]
            if x.is_zero():
                continue
            Vq = [Fraction(0)] * nc
            P = ca.SX(0)
            if corner_form:
                a = _walsh(np.array([v[which][r, b] for v in vals]), signs, subsets)
                for aS, S in zip(a, subsets, strict=True):
                    if aS == 0.0:
                        continue
                    mon = ca.SX(aS)
                    for j, inS in enumerate(S):
                        if inS:
                            mon = mon * t[j]
                    P = P + mon
                Vq = [_corner_value(a, sg, subsets) for sg in signs]
            try:
                enc = enclose(x - P, syms, lo, hi, rel_tol=REL_TOL, max_boxes=MAX_BOXES)
            except IntervalDomainError as err:
                raise UncertaintyError(f"{inv.plant.name!r}: entry ({r}, {b}) of the mismatch's Jacobian cannot be "
                                       f"bounded over the box x parameter box: {err}") from None
            if not (math.isfinite(enc.lower) and math.isfinite(enc.upper)):
                raise UncertaintyError(f"{inv.plant.name!r}: entry ({r}, {b}) of the mismatch's Jacobian is "
                                       "unbounded over the box x parameter box; shrink the intervals or the box")
            for c in range(nc):
                Vl[c][r, b] = _down(Vq[c] + Fraction(enc.lower))
                Vh[c][r, b] = _up(Vq[c] + Fraction(enc.upper))
        out.append((Vl, Vh))
    (L1, H1), (L2, H2) = out
    seconds = time.perf_counter() - t0
    per = tuple(Perturbation(pbox, L1[c], H1[c], L2[c], H2[c], rbox, float(s), 0.0) for c in range(nc))
    hull = Perturbation(pbox, np.min(L1, axis=0), np.max(H1, axis=0), np.min(L2, axis=0), np.max(H2, axis=0),
                        rbox, float(s), seconds)
    return replace(hull, corners=per)
