"""Rigorous interval arithmetic over CasADi SX expression graphs.

The module interprets the instruction list of an SX :class:`casadi.Function` in three
modes:

* :meth:`IntervalProgram.evaluate` - vectorized interval evaluation of a batch of ``K``
  boxes at once (one numpy array per work register), rounded outward;
* :meth:`IntervalProgram.evaluate_float` - plain double evaluation (for sampling);
* :meth:`IntervalProgram.evaluate_arb` - rigorous high-precision point evaluation with
  python-flint ``arb`` balls (a reference for testing).

On top of it, :func:`enclose` bounds the range of a scalar expression over a box by branch
and bound (natural interval extension intersected with the mean-value form, bisection of
the boxes that may still hold the extremum), and :func:`enclose_quotient` does the same for
``numerator / x`` with a removable singularity at ``x = 0``.

The rounding model is described in :mod:`symbolic.intervals.ops` (constants
:data:`BASIC_ULPS` and :data:`LIBM_ULPS`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..errors import BoxError, IntervalDomainError
from .ops import (
    BASIC_ULPS,
    LIBM_ULPS,
    SMOOTH_OPS,
    EvalContext,
    FloatArray,
    Interval,
    down,
    i_add,
    i_div,
    i_mul,
    op_name,
    up,
)

__all__ = [
    "BASIC_ULPS",
    "LIBM_ULPS",
    "Enclosure",
    "IntervalProgram",
    "enclose",
    "enclose_quotient",
    "interval_eval",
    "point_eval_arb",
]

from .bnb import MIN_REL_WIDTH, Enclosure, _branch_and_bound, _describe_box, _prepare_box  # noqa: E402,F401
from .program import IntervalProgram, interval_eval, point_eval_arb  # noqa: E402

logger = logging.getLogger(__name__)

# ============================================================================ enclosures


class _Bounder:
    """Natural interval extension of a scalar program intersected with its mean-value form."""

    def __init__(self, expr: ca.SX, x: ca.SX) -> None:
        # common subexpressions eliminated: each sin/cos of a coordinate is evaluated once per box; the
        # gradient dense, so that output j is the derivative in x_j even where it is a structural zero
        self.prog = IntervalProgram.from_function(ca.Function("g", [x], [ca.densify(expr)], {"cse": True}))
        self.grad: IntervalProgram | None = None
        if self.prog.is_smooth() and x.numel() > 0:
            self.grad = IntervalProgram.from_function(
                ca.Function("dg", [x], [ca.densify(ca.jacobian(expr, x).T)], {"cse": True}))

    def __call__(
        self, lo: np.ndarray, hi: np.ndarray
    ) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray]:
        """(lower, upper, split score, domain failure) over each box.

        A box on which an operation leaves its domain (a division by an interval containing 0, ...) is
        flagged, with bounds ``[-inf, inf]``: :func:`_branch_and_bound` splits it.

        The natural extension is intersected with the mean-value form, and each side with the same bound
        over the box reduced by the monotonicity test: where the gradient enclosure is >= 0 in x_j, the
        box's maximum lies on the face x_j = hi_j and its minimum on x_j = lo_j (and conversely), so the
        upper bound may be taken over the face.  The score of coordinate j is how much of the width it
        explains, :math:`\\max|\\partial f/\\partial x_j|\\,(hi_j - lo_j)` (the width itself without a gradient).
        """
        f_lo, f_hi, g_lo, g_hi, ok, fail = self._mean_value(lo, hi)
        if self.grad is None:
            return f_lo, f_hi, hi - lo, fail
        up_ = g_lo >= 0
        dn_ = g_hi <= 0
        ok2 = ok[:, None]
        mono = ok2 & (up_ | dn_)
        if np.any(mono):
            rows = np.flatnonzero(np.any(mono, axis=1))
            l, h = lo[rows], hi[rows]
            u_, d_ = (up_ & ok2)[rows], (dn_ & ok2)[rows]
            # face of the maximum: x_j = hi_j where increasing, lo_j where decreasing
            top = np.where(u_, h, np.where(d_, l, l)), np.where(u_, h, np.where(d_, l, h))
            bot = np.where(u_, l, np.where(d_, h, l)), np.where(u_, l, np.where(d_, h, h))
            n_r = rows.size                    # both faces in one evaluation (the cost is per operation)
            fb_lo, fb_hi, *_ = self._mean_value(np.vstack([top[0], bot[0]]), np.vstack([top[1], bot[1]]))
            t_hi, b_lo = fb_hi[:n_r], fb_lo[n_r:]
            f_hi[rows] = np.minimum(f_hi[rows], t_hi)
            f_lo[rows] = np.maximum(f_lo[rows], b_lo)
        with np.errstate(all="ignore"):
            score = np.maximum(np.abs(g_lo), np.abs(g_hi)) * (hi - lo)
        score = np.where(np.isfinite(score) & ok2, score, hi - lo)
        return f_lo, f_hi, score, fail

    def explain(self, lo: np.ndarray, hi: np.ndarray) -> str:
        """Why the first of the boxes fails its domain ('' when none does): the strict evaluation's message."""
        try:
            self.prog.evaluate(lo, hi)
        except IntervalDomainError as err:
            return str(err)
        return ""

    def _mean_value(self, lo: np.ndarray, hi: np.ndarray):
        if self.grad is None:
            f_lo, f_hi, fail = self.prog.evaluate(lo, hi, strict=False)
            return f_lo[:, 0], f_hi[:, 0], None, None, None, fail
        k = lo.shape[0]
        mid = lo + 0.5 * (hi - lo)
        mid = np.clip(mid, lo, hi)
        # the boxes and their midpoints in one evaluation; a box that fails its domain is flagged (bounds
        # [-inf, inf], no mean-value form) and left to the caller to split
        a_lo, a_hi, a_bad = self.prog.evaluate(np.vstack([lo, mid]), np.vstack([hi, mid]), strict=False)
        fail = a_bad[:k]
        f_lo, f_hi = a_lo[:k, 0], a_hi[:k, 0]
        m_lo, m_hi, bad_m = a_lo[k:], a_hi[k:], a_bad[k:]
        g_lo, g_hi, bad = self.grad.evaluate(lo, hi, strict=False)
        c: Interval = (m_lo[:, 0], m_hi[:, 0])
        ctx = EvalContext(lo.shape[0], strict=False)
        with np.errstate(all="ignore"):
            for j in range(lo.shape[1]):
                dx = (down(lo[:, j] - mid[:, j]), up(hi[:, j] - mid[:, j]))
                c = i_add(ctx, c, i_mul(ctx, (g_lo[:, j], g_hi[:, j]), dx))
        ok = ~(bad | bad_m | fail)
        lo_out = np.where(ok, np.maximum(f_lo, c[0]), f_lo)
        hi_out = np.where(ok, np.minimum(f_hi, c[1]), f_hi)
        return lo_out, hi_out, g_lo, g_hi, ok, fail


def _column(syms: ca.SX) -> ca.SX:
    return ca.SX(syms)


def enclose(
    expr: ca.SX,
    syms: ca.SX,
    lower: Sequence[float],
    upper: Sequence[float],
    *,
    rel_tol: float = 0.005,
    max_boxes: int = 200_000,
    abs_tol: float | None = None,
    mag_tol: float = 0.0,
) -> Enclosure:
    """Rigorous range of a scalar SX expression over a box, by branch and bound.

    Parameters
    ----------
    expr
        Scalar SX expression.
    syms
        Column SX of ``d`` symbols.
    lower, upper
        Box bounds per symbol; may be infinite for symbols ``expr`` does not depend on.
    rel_tol
        Stop when ``upper - lower <= (1 + rel_tol) * (inner_upper - inner_lower) + abs_tol``.
    max_boxes
        Budget of evaluated sub-boxes; when exhausted the current (valid, looser) bounds are
        returned and a warning is logged.
    abs_tol
        Absolute slack of the stopping rule; default ``1e-12 * max(1, |f|)``.
    mag_tol
        Slack relative to the magnitude ``max(1, |f|)`` (for a bound whose use needs relative accuracy
        in the value, not in the range).

    Returns
    -------
    Enclosure
        ``lower <= expr <= upper`` at every point of the box, outward-rounded (a constant expression: its value,
        exactly), with the inner range of values attained at samples and the number of sub-boxes evaluated.

    Raises
    ------
    IntervalDomainError
        If ``expr`` depends on an unbounded symbol, or an operation leaves its domain on
        the box (division by an interval containing 0, tan across a pole, ...).
    BoxError
        If the box is malformed.
    """
    expr = ca.SX(expr)
    if expr.numel() != 1:
        raise BoxError(f"enclose: expr must be scalar, got shape {expr.shape}")
    if expr.is_constant():
        v = float(ca.DM(expr))
        return Enclosure(v, v, v, v, 0)
    syms = _column(syms)
    full = IntervalProgram.from_function(ca.Function("f_full", [syms], [expr]))
    active, lo0, hi0 = _prepare_box(syms, lower, upper, full.used_inputs(), "enclose")
    x = ca.vertcat(*[syms[i] for i in active]) if active else ca.SX(0, 1)
    bounder = _Bounder(expr, x)
    if not active:
        lo, hi, _, fail = bounder(np.zeros((1, 0)), np.zeros((1, 0)))
        if fail[0]:
            raise IntervalDomainError(bounder.explain(np.zeros((1, 0)), np.zeros((1, 0))))
        v = float(bounder.prog.evaluate_float(np.zeros((1, 0)))[0, 0])
        return Enclosure(float(lo[0]), float(hi[0]), v, v, 1)

    def sample(pts: np.ndarray) -> FloatArray:
        return bounder.prog.evaluate_float(pts)[:, 0]

    return _branch_and_bound(bounder, sample, lo0, hi0, rel_tol, max_boxes, abs_tol, mag_tol=mag_tol,
                             explain=bounder.explain, names=[syms[i].name() for i in active])


class _TaylorAtZero:
    """Taylor form of :math:`n(x)/x_v` about the hyperplane :math:`x_v = 0`, free of the division.

    With :math:`n = 0` on the hyperplane, Taylor's theorem in :math:`x_v` with the Lagrange remainder gives,
    with :math:`a_k(x') = \\partial_v^k n(x', 0)` and some :math:`\\xi` between 0 and :math:`x_v`,

    .. math:: \\frac{n(x)}{x_v} = \\underbrace{\\sum_{k=1}^{K} \\frac{a_k(x')\\,x_v^{k-1}}{k!}}_{P(x)}
              + \\frac{x_v^{K}}{(K+1)!}\\,\\partial_v^{K+1} n(x', \\xi).

    P is a smooth expression without the division, bounded by the natural extension intersected with the
    mean-value form (second order in the box width, with moderate coefficients), and the remainder by one
    natural evaluation over the box widened in :math:`x_v` to contain 0.  The quotient's own extensions
    suffer cancellation near the hyperplane (:math:`\\nabla(n/x_v)` contains :math:`n/x_v^2`); this form
    does not.  The factorials divide (outward-rounded): 1/k! is never a rounded constant.  Where the
    remainder has no finite enclosure the result is +-inf (ignored by the caller).
    """

    ORDER = 3

    def __init__(self, numerator: ca.SX, x: ca.SX, jv: int) -> None:
        xv = x[jv]
        self.jv = jv
        d = numerator
        poly = ca.SX(0)
        for k in range(1, self.ORDER + 1):
            d = ca.jacobian(d, xv)
            a_k = ca.substitute(d, xv, ca.SX(0))
            poly = poly + (a_k * xv ** (k - 1) if k > 1 else a_k) / float(math.factorial(k))
        self.poly = _Bounder(poly, x)
        self.rem = IntervalProgram.from_function(
            ca.Function("rem", [x], [ca.densify(ca.jacobian(d, xv))], {"cse": True}))
        self.rem_den = float(math.factorial(self.ORDER + 1))

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(lower, upper, split score); +-inf where the form does not apply."""
        jv = self.jv
        p_lo, p_hi, score, p_fail = self.poly(lo, hi)
        hlo, hhi = lo.copy(), hi.copy()                 # xi lies between 0 and x_v
        hlo[:, jv] = np.minimum(lo[:, jv], 0.0)
        hhi[:, jv] = np.maximum(hi[:, jv], 0.0)
        r_lo, r_hi, bad = self.rem.evaluate(hlo, hhi, strict=False)
        ctx = EvalContext(lo.shape[0], strict=False)
        with np.errstate(all="ignore"):
            xv: Interval = (lo[:, jv], hi[:, jv])
            pw = xv
            for _ in range(self.ORDER - 1):
                pw = i_mul(ctx, pw, xv)
            den = np.full(lo.shape[0], self.rem_den)
            r = i_div(ctx, i_mul(ctx, pw, (r_lo[:, 0], r_hi[:, 0])), (den, den))
            t_lo, t_hi = i_add(ctx, (p_lo, p_hi), r)
            score = score + np.where(np.arange(lo.shape[1]) == jv, 1.0, 0.0)[None, :] * (r[1] - r[0])[:, None]
        ok = ~(bad | p_fail) & np.isfinite(t_lo) & np.isfinite(t_hi)
        score = np.where(ok[:, None] & np.isfinite(score), score, hi - lo)
        return np.where(ok, t_lo, -np.inf), np.where(ok, t_hi, np.inf), score


class _QuotientBounder:
    """Bounds, sampler and explanation of ``numerator / x[jv]`` for :func:`_branch_and_bound`.

    A sub-box whose ``x[jv]`` interval contains 0 is bounded by the derivative ``d numerator / d x[jv]`` (the
    mean value theorem: ``numerator / x = d numerator / d x (xi)`` with ``xi`` between 0 and ``x``), any other
    by the quotient itself; both are intersected with the division-free :class:`_TaylorAtZero` form.
    """

    def __init__(self, numerator: ca.SX, x: ca.SX, jv: int) -> None:
        xv = x[jv]
        self.jv = jv
        self.q_bound = _Bounder(numerator / xv, x)
        self.d_bound = _Bounder(ca.jacobian(numerator, xv), x)
        self.taylor = _TaylorAtZero(numerator, x, jv)

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray]:
        """(lower, upper, split score, domain failure) over each of the ``(k, d)`` boxes."""
        jv = self.jv
        at0 = (lo[:, jv] <= 0) & (hi[:, jv] >= 0)
        out_lo = np.empty(lo.shape[0])
        out_hi = np.empty(lo.shape[0])
        score = np.empty(lo.shape)
        fail = np.zeros(lo.shape[0], dtype=bool)
        # near the hyperplane the quotient's own extensions suffer cancellation: the Taylor form holds for
        # every x_v (with xi between 0 and x_v), so it is intersected everywhere; the split score is that of
        # the tighter form
        for rows, other in ((at0, self.d_bound), (~at0, self.q_bound)):
            if not np.any(rows):
                continue
            o_lo, o_hi, o_s, o_f = other(lo[rows], hi[rows])
            t_lo, t_hi, t_s = self.taylor(lo[rows], hi[rows])
            # a box on which the quotient (or the derivative) fails its domain is split, not bounded by the
            # Taylor form alone
            out_lo[rows] = np.where(o_f, -np.inf, np.maximum(o_lo, t_lo))
            out_hi[rows] = np.where(o_f, np.inf, np.minimum(o_hi, t_hi))
            fail[rows] = o_f
            with np.errstate(invalid="ignore"):
                tighter = (t_hi - t_lo) < (o_hi - o_lo)
            score[rows] = np.where(tighter[:, None], t_s, o_s)
        return out_lo, out_hi, score, fail

    def explain(self, lo: np.ndarray, hi: np.ndarray) -> str:
        """Why the first box fails its domain, by the bound that applies to it ('' when none fails)."""
        at0 = lo[0, self.jv] <= 0 <= hi[0, self.jv]
        return (self.d_bound if at0 else self.q_bound).explain(lo, hi)

    def sample(self, pts: np.ndarray) -> FloatArray:
        """The quotient at the ``(m, d)`` points in double, the derivative where ``x[jv] = 0`` exactly."""
        vals = self.q_bound.prog.evaluate_float(pts)[:, 0]
        zero = pts[:, self.jv] == 0
        if np.any(zero):
            vals[zero] = self.d_bound.prog.evaluate_float(pts[zero])[:, 0]
        return vals


def _quotient_box(
    numerator: ca.SX, syms: ca.SX, var: int, lower: Sequence[float], upper: Sequence[float]
) -> tuple[list[int], np.ndarray, np.ndarray]:
    """The symbols the quotient depends on (the divisor always) and their bounds; refuses a malformed call."""
    n = syms.numel()
    if numerator.numel() != 1:
        raise BoxError(f"enclose_quotient: numerator must be scalar, got {numerator.shape}")
    if not 0 <= var < n:
        raise BoxError(f"enclose_quotient: var={var} out of range for {n} symbols")
    used = set()
    if not numerator.is_constant():
        used = set(IntervalProgram.from_function(
            ca.Function("n_full", [syms], [numerator])).used_inputs())
    used.add(var)
    return _prepare_box(syms, lower, upper, frozenset(used), "enclose_quotient")


def _require_smooth(numerator: ca.SX, x: ca.SX, name: str) -> None:
    """Refuse a numerator with a non-smooth operation: the mean value theorem at ``name = 0`` needs it smooth."""
    n_prog = IntervalProgram.from_function(ca.Function("n", [x], [numerator]))
    if not n_prog.is_smooth():
        bad = sorted(op_name(o) for o in n_prog.ops() - SMOOTH_OPS)
        raise IntervalDomainError(
            f"enclose_quotient: the numerator uses non-smooth operations {bad}, so the mean "
            f"value theorem behind the bound at {name} = 0 does not apply"
        )


def enclose_quotient(
    numerator: ca.SX,
    syms: ca.SX,
    var: int,
    lower: Sequence[float],
    upper: Sequence[float],
    *,
    rel_tol: float = 0.005,
    max_boxes: int = 200_000,
    abs_tol: float | None = None,
    mag_tol: float = 0.0,
) -> Enclosure:
    """Rigorous range of ``numerator / syms[var]`` where the numerator vanishes at ``syms[var] = 0``.

    On sub-boxes whose ``var`` interval excludes 0 the quotient is bounded directly; on a
    sub-box whose ``var`` interval contains 0 the mean value theorem gives
    ``numerator / x = d numerator / d x (xi)`` with ``xi`` between 0 and ``x``, so the
    derivative is bounded over the sub-box instead.  Branch and bound as in :func:`enclose`.

    Parameters
    ----------
    numerator
        Scalar SX expression with ``numerator = 0`` whenever ``syms[var] = 0``.
    syms
        Column SX of symbols.
    var
        Index of the divisor symbol in ``syms``.
    lower, upper, rel_tol, max_boxes, abs_tol, mag_tol
        As in :func:`enclose`.

    Returns
    -------
    Enclosure
        ``lower <= numerator / syms[var] <= upper`` on the whole box (outward-rounded; at ``syms[var] = 0`` the
        bound holds for the continuous extension, the limit of the quotient), with the inner range of values
        attained at samples.

    Raises
    ------
    IntervalDomainError
        If the numerator cannot be proved to vanish at ``syms[var] = 0`` (see
        :func:`_check_vanishes`), uses a non-smooth operation (fabs, fmin, if_else,
        ...), depends on an unbounded symbol, or on a domain failure that splitting cannot remove.
    BoxError
        If the numerator is not scalar, ``var`` is not an index of ``syms``, or the box is malformed.

    Notes
    -----
    The rigour of the bound on sub-boxes containing ``syms[var] = 0`` rests on the
    numerator vanishing on that whole hyperplane, which is proved symbolically.
    """
    numerator = ca.SX(numerator)
    syms = _column(syms)
    active, lo0, hi0 = _quotient_box(numerator, syms, var, lower, upper)
    x = ca.vertcat(*[syms[i] for i in active])
    jv = active.index(var)
    _require_smooth(numerator, x, syms[var].name())
    _check_vanishes(numerator, x, jv, lo0, hi0, syms[var].name())
    quotient = _QuotientBounder(numerator, x, jv)
    return _branch_and_bound(quotient, quotient.sample, lo0, hi0, rel_tol, max_boxes, abs_tol, mag_tol=mag_tol,
                             explain=quotient.explain, names=[syms[i].name() for i in active])


def _sp_symbol(i: int):
    """The sympy symbol standing for input i in the proofs of :func:`_check_vanishes`.

    Parameters
    ----------
    i : int
        The input's index in the column ``x`` of :func:`_check_vanishes`.

    Returns
    -------
    sympy.Symbol
        ``x<i>``, real.
    """
    import sympy as sp

    return sp.Symbol(f"x{i}", real=True)


def _check_vanishes(
    numerator: ca.SX, x: ca.SX, jv: int, lo0: np.ndarray, hi0: np.ndarray, name: str
) -> None:
    """Raise unless ``numerator`` provably vanishes on the hyperplane ``x[jv] = 0`` of the box.

    The proof is, in order: CasADi's structural zero; an exact linear form over structurally shared atoms
    that is identically zero (``3 X - 3 X`` with two copies of the same X); the canonical form of the
    sympy image modulo :math:`\\sin^2 + \\cos^2 = 1` being 0.  Samples only look for a counterexample to
    name (a genuine pole); they never stand in for the proof.
    """
    from ..expr.atoms import Interner, linear_form
    from ..expr.proofs import NotSymbolicError, is_identically_zero, to_sympy

    if not (lo0[jv] <= 0 <= hi0[jv]):
        return  # the singular hyperplane is outside the box: plain quotient bounds apply
    at0 = ca.substitute(numerator, x[jv], ca.SX(0))
    if at0.is_zero():
        return
    form = linear_form(at0, Interner())
    if form.is_constant and form.beta == 0:
        return
    syms = {x[i].element_hash(): _sp_symbol(i) for i in range(x.numel())}
    try:
        if is_identically_zero(to_sympy(at0, syms)):
            return
        why = "its value there has a nonzero canonical form"
    except NotSymbolicError as err:
        why = f"no symbolic proof applies ({err})"
    prog = IntervalProgram.from_function(ca.Function("n", [x], [numerator]))
    rng = np.random.default_rng(7)
    pts = lo0 + rng.random((64, lo0.size)) * (hi0 - lo0)
    scale = float(np.nanmax(np.abs(prog.evaluate_float(pts)[:, 0]), initial=0.0))
    pts[:, jv] = 0.0
    vals = prog.evaluate_float(pts)[:, 0]
    bad = ~(np.abs(vals) <= 1e-10 * max(1.0, scale))
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise IntervalDomainError(
            f"enclose_quotient: the numerator does not vanish at {name} = 0 "
            f"(value {vals[k]!r} at {pts[k].tolist()}), so numerator/{name} has a genuine "
            f"pole there, not a removable singularity"
        )
    raise IntervalDomainError(
        f"enclose_quotient: cannot prove that the numerator vanishes at {name} = 0 ({why}); a removable "
        f"singularity must be proved, not sampled. Write the numerator so that it is exactly zero there "
        f"(e.g. f(x) - f(x with {name} = 0)) or bound the quotient without the division")
