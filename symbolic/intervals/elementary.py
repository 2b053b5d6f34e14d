"""Interval kernels of the elementary functions: exp, log, the trigonometric and hyperbolic functions and
their inverses, powers, hypot and atan2.

Each returns an enclosure of the function over every interval of the batch, from its values at the
endpoints where it is monotone (the libm values moved :data:`~.ops.LIBM_ULPS` ulps outward, libm not being
correctly rounded), and with the extrema of sin and cos at the multiples of pi/2 inside an interval detected.
A kernel with a domain (log, asin, tan ...) reports the rows that leave it through the pass's
:class:`~.ops.EvalContext`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from .ops import (
    LIBM_ULPS,
    EvalContext,
    FloatArray,
    Interval,
    down,
    fix_nan,
    i_add,
    i_div,
    i_fabs,
    i_inv,
    i_mul,
    i_sq,
    i_sqrt,
    up,
)

#: Float enclosures of pi/2 and pi (the true value lies between the _DN and _UP values).
HALF_PI_DN: float = float(np.nextafter(math.pi / 2, -np.inf))
HALF_PI_UP: float = float(np.nextafter(math.pi / 2, np.inf))
PI_UP: float = float(np.nextafter(math.pi, np.inf))
TWO_PI_UP: float = float(np.nextafter(2 * math.pi, np.inf))
#: Beyond this magnitude the multiple-of-pi/2 bookkeeping of sin/cos/tan is not attempted.
_TRIG_MAX_ABS: float = 1e15
#: Relative slack used when deciding whether a multiple of pi/2 lies in an interval.
_TRIG_SLACK: float = 1e-12


def _monotone(
    fn: Callable[[FloatArray], FloatArray],
    x: Interval,
    increasing: bool = True,
    lo_clip: float = -np.inf,
    hi_clip: float = np.inf,
    ulps: int = LIBM_ULPS,
) -> Interval:
    with np.errstate(all="ignore"):
        fa, fb = fn(x[0]), fn(x[1])
    lo, hi = (fa, fb) if increasing else (fb, fa)
    lo, hi = fix_nan(down(lo, ulps), up(hi, ulps))
    return np.clip(lo, lo_clip, hi_clip), np.clip(hi, lo_clip, hi_clip)


def i_exp(ctx: EvalContext, x: Interval) -> Interval:
    """Exponential (monotone, libm-widened, lower end clipped at 0).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[exp(x_lo), exp(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval. The lower bound is clipped at 0.
    """
    return _monotone(np.exp, x, lo_clip=0.0)


def i_expm1(ctx: EvalContext, x: Interval) -> Interval:
    """``exp(x) - 1``.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[expm1(x_lo), expm1(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval. The lower bound is clipped at -1.
    """
    return _monotone(np.expm1, x, lo_clip=-1.0)


def i_log(ctx: EvalContext, x: Interval) -> Interval:
    """Natural logarithm; the interval must be strictly positive.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[log(x_lo), log(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_LOG) in a strict context, when a row's interval reaches 0 or below.  Not strict, such rows
        are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_LOG", x[0] <= 0, x, "logarithm of an interval reaching 0 or below")
    return _monotone(np.log, x)


def i_log1p(ctx: EvalContext, x: Interval) -> Interval:
    """``log(1 + x)``; the interval must lie above -1.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[log1p(x_lo), log1p(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_LOG1P) in a strict context, when a row's interval reaches -1 or below.  Not strict, such
        rows are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_LOG1P", x[0] <= -1, x, "log1p of an interval reaching -1 or below")
    return _monotone(np.log1p, x)


def i_atan(ctx: EvalContext, x: Interval) -> Interval:
    """Arc tangent (monotone).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[atan(x_lo), atan(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval. Clipped to ``[-pi/2, pi/2]`` (outward).
    """
    return _monotone(np.arctan, x, lo_clip=-HALF_PI_UP, hi_clip=HALF_PI_UP)


def i_tanh(ctx: EvalContext, x: Interval) -> Interval:
    """Hyperbolic tangent (monotone).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[tanh(x_lo), tanh(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval. Clipped to ``[-1, 1]``.
    """
    return _monotone(np.tanh, x, lo_clip=-1.0, hi_clip=1.0)


def i_sinh(ctx: EvalContext, x: Interval) -> Interval:
    """Hyperbolic sine (monotone).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[sinh(x_lo), sinh(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval.
    """
    return _monotone(np.sinh, x)


def i_asinh(ctx: EvalContext, x: Interval) -> Interval:
    """Inverse hyperbolic sine (monotone).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[asinh(x_lo), asinh(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval.
    """
    return _monotone(np.arcsinh, x)


def i_cosh(ctx: EvalContext, x: Interval) -> Interval:
    """Hyperbolic cosine (even, minimum 1 at 0).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: cosh over the range of ``|x|`` (so ``[1, ...]`` when the interval contains
        0), the libm values at the endpoints moved :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it
        holds the exact function over each interval.
    """
    a, b = i_fabs(ctx, x)
    return _monotone(np.cosh, (a, b), lo_clip=1.0)


def i_asin(ctx: EvalContext, x: Interval) -> Interval:
    """Arc sine; the interval must lie in [-1, 1].

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[asin(x_lo), asin(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval. Clipped to ``[-pi/2, pi/2]`` (outward).

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_ASIN) in a strict context, when a row's interval leaves [-1, 1].  Not strict, such rows
        are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_ASIN", (x[0] < -1) | (x[1] > 1), x, "arc sine outside [-1, 1]")
    return _monotone(np.arcsin, x, lo_clip=-HALF_PI_UP, hi_clip=HALF_PI_UP)


def i_acos(ctx: EvalContext, x: Interval) -> Interval:
    """Arc cosine (decreasing); the interval must lie in [-1, 1].

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[acos(x_hi), acos(x_lo)]`` (decreasing), the libm values at the endpoints
        moved :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval. Clipped to ``[0, pi]`` (outward).

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_ACOS) in a strict context, when a row's interval leaves [-1, 1].  Not strict, such rows
        are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_ACOS", (x[0] < -1) | (x[1] > 1), x, "arc cosine outside [-1, 1]")
    return _monotone(np.arccos, x, increasing=False, lo_clip=0.0, hi_clip=PI_UP)


def i_atanh(ctx: EvalContext, x: Interval) -> Interval:
    """Inverse hyperbolic tangent; the interval must lie inside (-1, 1).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[atanh(x_lo), atanh(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_ATANH) in a strict context, when a row's interval reaches -1 or 1.  Not strict, such rows
        are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_ATANH", (x[0] <= -1) | (x[1] >= 1), x, "atanh outside (-1, 1)")
    return _monotone(np.arctanh, x)


def i_acosh(ctx: EvalContext, x: Interval) -> Interval:
    """Inverse hyperbolic cosine; the interval must lie in [1, inf).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[acosh(x_lo), acosh(x_hi)]``, the libm values at the endpoints moved
        :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact function over each
        interval. The lower bound is never below 0.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_ACOSH) in a strict context, when a row's interval reaches below 1.  Not strict, such rows
        are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_ACOSH", x[0] < 1, x, "acosh of an interval reaching below 1")
    return _monotone(np.arccosh, x, lo_clip=0.0)


def _half_pi_multiples(x: Interval) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Integer range ``[k_lo, k_hi]`` of the k with ``k pi/2`` possibly in the interval.

    The range is computed with a relative slack so that a multiple lying within rounding
    error of an endpoint is always included (conservative).  The third output flags rows
    that are too wide / too large / not finite for this bookkeeping.
    """
    a, b = x
    wide = ~np.isfinite(a) | ~np.isfinite(b) | (np.maximum(np.abs(a), np.abs(b)) > _TRIG_MAX_ABS)
    with np.errstate(all="ignore"):
        ta = np.where(wide, 0.0, a) / (math.pi / 2)
        tb = np.where(wide, 0.0, b) / (math.pi / 2)
    k_lo = np.ceil(ta - (_TRIG_SLACK * np.abs(ta) + _TRIG_SLACK))
    k_hi = np.floor(tb + (_TRIG_SLACK * np.abs(tb) + _TRIG_SLACK))
    return k_lo, k_hi, wide


def _has_residue(k_lo: FloatArray, k_hi: FloatArray, r: int, m: int) -> NDArray[np.bool_]:
    """Whether some integer k with ``k = r (mod m)`` lies in ``[k_lo, k_hi]``."""
    first = k_lo + np.mod(r - k_lo, m)
    return first <= k_hi


def _trig_args(ctx: EvalContext | None, x: Interval) -> tuple:
    """(k_lo, k_hi, wide, a, b): the bookkeeping of :func:`_half_pi_multiples` and the endpoints to evaluate
    (0 where too wide), computed once per argument and pass."""
    key = (id(x[0]), id(x[1]))
    hit = None if ctx is None else ctx.trig.get(key)
    if hit is not None and hit[5] is x[0] and hit[6] is x[1]:
        return hit[:5]
    k_lo, k_hi, wide = _half_pi_multiples(x)
    wide |= (x[1] - x[0]) >= TWO_PI_UP
    entry = (k_lo, k_hi, wide, np.where(wide, 0.0, x[0]), np.where(wide, 0.0, x[1]), x[0], x[1])
    if ctx is not None:
        ctx.trig[key] = entry
    return entry[:5]


def _sin_cos(x: Interval, fn: Callable[[FloatArray], FloatArray], r_max: int,
             ctx: EvalContext | None = None) -> Interval:
    """Enclosure of sin (``r_max = 1``) or cos (``r_max = 0``).

    Maxima sit at ``k pi/2`` with ``k = r_max (mod 4)``, minima at ``k = r_max + 2``.
    """
    k_lo, k_hi, wide, a, b = _trig_args(ctx, x)
    has_max = wide | _has_residue(k_lo, k_hi, r_max, 4)
    has_min = wide | _has_residue(k_lo, k_hi, r_max + 2, 4)
    with np.errstate(all="ignore"):
        fa = fn(a)
        fb = fn(b)
    lo = np.where(has_min, -1.0, down(np.minimum(fa, fb), LIBM_ULPS))
    hi = np.where(has_max, 1.0, up(np.maximum(fa, fb), LIBM_ULPS))
    lo, hi = fix_nan(lo, hi)
    return np.clip(lo, -1.0, 1.0), np.clip(hi, -1.0, 1.0)


def i_sin(ctx: EvalContext, x: Interval) -> Interval:
    """Sine, tight: extrema at multiples of pi/2 inside the interval are detected.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context; it caches the multiple-of-pi/2 bookkeeping of ``x``, shared with ``cos(x)``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: -1 (1) where a minimum (maximum) ``k pi/2`` may lie in the interval (decided
        with a relative slack, so a multiple within rounding of an endpoint counts), else the endpoint values moved
        :data:`LIBM_ULPS` ulps outward; ``[-1, 1]`` for an interval wider than 2 pi or beyond 1e15.  Always within
        ``[-1, 1]``.
    """
    return _sin_cos(x, np.sin, 1, ctx)


def i_cos(ctx: EvalContext, x: Interval) -> Interval:
    """Cosine, tight: extrema at multiples of pi/2 inside the interval are detected.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context; it caches the multiple-of-pi/2 bookkeeping of ``x``, shared with ``sin(x)``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: -1 (1) where a minimum (maximum) ``k pi/2`` may lie in the interval (decided
        with a relative slack, so a multiple within rounding of an endpoint counts), else the endpoint values moved
        :data:`LIBM_ULPS` ulps outward; ``[-1, 1]`` for an interval wider than 2 pi or beyond 1e15.  Always within
        ``[-1, 1]``.
    """
    return _sin_cos(x, np.cos, 0, ctx)


def i_tan(ctx: EvalContext, x: Interval) -> Interval:
    """Tangent; the interval must not contain (or touch, up to rounding) a pole.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[tan(x_lo), tan(x_hi)]`` (tan is increasing between poles), the libm values
        at the endpoints moved :data:`LIBM_ULPS` ulps outward (libm is not correctly rounded), so it holds the exact
        function over each interval.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_TAN) in a strict context, when a row's interval may contain a pole pi/2 + k pi (with a
        relative slack), is wider than pi or beyond 1e15.  Not strict, such rows are flagged and the evaluator returns
        ``[-inf, inf]`` for them.
    """
    k_lo, k_hi, wide = _half_pi_multiples(x)
    pole = wide | ((x[1] - x[0]) >= PI_UP) | _has_residue(k_lo, k_hi, 1, 2)
    ctx.fail("OP_TAN", pole, x, "tangent over an interval containing a pole (pi/2 + k pi)")
    return _monotone(np.tan, x)


def _pow_int(ctx: EvalContext, x: Interval, n: int) -> Interval:
    """``x**n`` for an integer n, even powers handled like ``sq``."""
    if n == 0:
        return np.ones_like(x[0]), np.ones_like(x[0])
    if n < 0:
        ctx.fail("OP_CONSTPOW", (x[0] <= 0) & (x[1] >= 0), x,
                 f"negative power {n} of an interval containing 0")
        return i_inv(ctx, _pow_int(ctx, x, -n))
    if n == 1:
        return x
    with np.errstate(all="ignore"):
        if n % 2 == 0:
            a, b = i_fabs(ctx, x)
            return fix_nan(np.maximum(down(a**n, LIBM_ULPS), 0.0), up(b**n, LIBM_ULPS))
        return fix_nan(down(x[0] ** n, LIBM_ULPS), up(x[1] ** n, LIBM_ULPS))


def i_constpow(ctx: EvalContext, x: Interval, p: float) -> Interval:
    """``x**p`` for a constant exponent p (integer: any sign of x; real: x >= 0).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.
    p : float
        The exponent, a constant of the expression.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: for an integer ``p``: ``x**p`` with even powers as for ``sq`` and a negative
        one through the reciprocal; for a real ``p``: the monotone ``x**p`` over ``x >= 0``; moved :data:`LIBM_ULPS`
        ulps outward (``pow`` is libm), 1 exactly for ``p = 0``.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_CONSTPOW) in a strict context, when a row's interval contains 0 and ``p`` is a negative
        integer, reaches below 0 and ``p`` is a positive real, or reaches 0 and ``p`` is a negative real.  Not strict,
        such rows are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    if p == round(p) and abs(p) < 2**31:
        return _pow_int(ctx, x, int(round(p)))
    if p > 0:
        ctx.fail("OP_CONSTPOW", x[0] < 0, x, f"real power {p!r} of an interval reaching below 0")
        lo, hi = _monotone(lambda t: np.power(t, p), (np.maximum(x[0], 0.0), x[1]), lo_clip=0.0)
        return lo, hi
    ctx.fail("OP_CONSTPOW", x[0] <= 0, x, f"real power {p!r} of an interval reaching 0 or below")
    return _monotone(lambda t: np.power(t, p), x, increasing=False, lo_clip=0.0)


def i_pow(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """``x**y`` with a non-constant exponent: ``exp(y log x)``, x must be positive.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x : Interval
        ``(lo, hi)`` of the base, two ``(K,)`` float64 arrays.
    y : Interval
        ``(lo, hi)`` of the exponent, two ``(K,)`` float64 arrays.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``exp(y log x)`` by the kernels of exp, * and log, each outward-rounded.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_POW) in a strict context, when a row's base interval reaches 0 or below.  Not strict, such
        rows are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_POW", x[0] <= 0, x, "power with variable exponent of a non-positive base")
    return i_exp(ctx, i_mul(ctx, y, i_log(ctx, (np.maximum(x[0], 0.0), x[1]))))


def i_hypot(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """``sqrt(x^2 + y^2)``.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context, passed on to the kernels this one is built from; no row can fail its domain here
        (the sum of squares is clipped at 0 before its square root).
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``sqrt(x^2 + y^2)`` by the kernels of sq, + and sqrt, each outward-rounded.
    """
    s_lo, s_hi = i_add(ctx, i_sq(ctx, x), i_sq(ctx, y))
    return i_sqrt(ctx, (np.maximum(s_lo, 0.0), s_hi))  # a sum of squares is >= 0


def i_atan2(ctx: EvalContext, y: Interval, x: Interval) -> Interval:
    """``atan2(y, x)``: ``atan(y / x)`` where x > 0, else the conservative ``[-pi, pi]``.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context, passed on to the kernels this one is built from; no row can fail its domain here
        (the division is only taken where ``x > 0``).
    y : Interval
        ``(lo, hi)`` of the ordinate, two ``(K,)`` float64 arrays.
    x : Interval
        ``(lo, hi)`` of the abscissa, two ``(K,)`` float64 arrays.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``atan(y / x)`` (outward-rounded) on the rows where ``x > 0``; ``[-pi, pi]``
        (outward) on the others.
    """
    pos = x[0] > 0
    xs = (np.where(pos, x[0], 1.0), np.where(pos, x[1], 1.0))
    lo, hi = i_atan(ctx, i_div(ctx, y, xs))
    return np.where(pos, lo, -PI_UP), np.where(pos, hi, PI_UP)
