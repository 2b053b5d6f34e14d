"""Elementary operations for the interval evaluator of :mod:`symbolic.intervals.enclosure`.

Three families of elementwise kernels, one per evaluation mode, all keyed by CasADi op
code:

* interval kernels ``(ctx, x, y) -> (lo, hi)`` acting on batches of intervals (numpy arrays
  of shape ``(K,)``), rounded outward;
* float kernels ``(x, y) -> value`` reproducing CasADi's double semantics (used to sample
  attained values);
* arb kernels (python-flint balls) used as a rigorous high-precision reference, in
  :mod:`symbolic.intervals.arb`.

Rounding model
--------------
``+ - * /`` and ``sqrt`` are correctly rounded in IEEE 754, so their results are widened
outward by :data:`BASIC_ULPS` (one) ulp.  The transcendental functions of libm (``sin``,
``cos``, ``tan``, ``exp``, ``log``, ``atan``, ``tanh``, ``pow`` ...) are not guaranteed to be
correctly rounded; their results are widened by :data:`LIBM_ULPS` ulps.  Both are module
constants so the choice is checkable (and can be tightened or loosened in one place).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..errors import IntervalDomainError

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
Interval = tuple[FloatArray, FloatArray]

#: Outward widening (in ulps) of the correctly rounded IEEE operations + - * / sqrt.
BASIC_ULPS: int = 1
#: Outward widening (in ulps) of libm functions, which are not guaranteed correctly rounded.
LIBM_ULPS: int = 4

#: Float enclosures of pi/2 and pi (the true value lies between the _DN and _UP values).
HALF_PI_DN: float = float(np.nextafter(math.pi / 2, -np.inf))
HALF_PI_UP: float = float(np.nextafter(math.pi / 2, np.inf))
PI_UP: float = float(np.nextafter(math.pi, np.inf))
TWO_PI_UP: float = float(np.nextafter(2 * math.pi, np.inf))
#: Beyond this magnitude the multiple-of-pi/2 bookkeeping of sin/cos/tan is not attempted.
_TRIG_MAX_ABS: float = 1e15
#: Relative slack used when deciding whether a multiple of pi/2 lies in an interval.
_TRIG_SLACK: float = 1e-12

OP_NAMES: dict[int, str] = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}


def op_name(op: int) -> str:
    """Return the CasADi name (``OP_...``) of an op code.

    Parameters
    ----------
    op : int
        A CasADi op code (``casadi.OP_SIN``, ...).

    Returns
    -------
    str
        Its name ``"OP_..."``, or ``"op#<code>"`` for a code CasADi does not name.
    """
    return OP_NAMES.get(op, f"op#{op}")


def down(x: FloatArray, n: int | None = None) -> FloatArray:
    """Move every entry of ``x`` ``n`` (default :data:`BASIC_ULPS`) floats towards ``-inf``.

    Parameters
    ----------
    x : (K,) float64 ndarray
        The values to move (a scalar works as well).
    n : int or None
        How many floats to step; None means :data:`BASIC_ULPS`.

    Returns
    -------
    (K,) float64 ndarray
        ``x`` stepped ``n`` times by ``nextafter`` towards ``-inf``: a lower bound of any real within ``n`` ulps
        below ``x``; ``-inf`` stays ``-inf``, NaN stays NaN.
    """
    for _ in range(BASIC_ULPS if n is None else n):
        x = np.nextafter(x, -np.inf)
    return x


def up(x: FloatArray, n: int | None = None) -> FloatArray:
    """Move every entry of ``x`` ``n`` (default :data:`BASIC_ULPS`) floats towards ``+inf``.

    Parameters
    ----------
    x : (K,) float64 ndarray
        The values to move (a scalar works as well).
    n : int or None
        How many floats to step; None means :data:`BASIC_ULPS`.

    Returns
    -------
    (K,) float64 ndarray
        ``x`` stepped ``n`` times by ``nextafter`` towards ``+inf``: an upper bound of any real within ``n`` ulps
        above ``x``; ``inf`` stays ``inf``, NaN stays NaN.
    """
    for _ in range(BASIC_ULPS if n is None else n):
        x = np.nextafter(x, np.inf)
    return x


def fix_nan(lo: FloatArray, hi: FloatArray) -> Interval:
    """Replace NaN bounds by the conservative infinite bound.

    Parameters
    ----------
    lo, hi : (K,) float64 ndarray
        Lower and upper bounds, possibly NaN (``inf - inf``, ``0 * inf`` in a kernel).

    Returns
    -------
    Interval
        ``(lo, hi)`` with a NaN lower bound replaced by ``-inf`` and a NaN upper bound by ``inf`` (the same arrays
        when there is no NaN): an enclosure stays an enclosure.
    """
    if not (np.isnan(lo).any() or np.isnan(hi).any()):
        return lo, hi
    return np.where(np.isnan(lo), -np.inf, lo), np.where(np.isnan(hi), np.inf, hi)


@dataclass
class EvalContext:
    """Per-pass state of a batched interval evaluation.

    Parameters
    ----------
    size
        Batch size ``K``.
    strict
        If true, a domain failure on any row raises :class:`IntervalDomainError`; otherwise
        the row is flagged in :attr:`invalid` and its outputs become ``[-inf, inf]``.
    """

    size: int
    strict: bool = True
    invalid: NDArray[np.bool_] = field(init=False)
    #: the multiple-of-pi/2 bookkeeping of an argument, shared by its sin and cos in one pass (keyed by the
    #: identity of the endpoint arrays, which the entry keeps alive)
    trig: dict = field(init=False)

    def __post_init__(self) -> None:
        self.invalid = np.zeros(self.size, dtype=bool)
        self.trig = {}

    def fail(self, op: str, mask: NDArray[np.bool_], x: Interval, why: str) -> None:
        """Record (or raise for) a domain failure of ``op`` on the rows in ``mask``.

        Parameters
        ----------
        op : str
            The CasADi name of the failing operation (``"OP_DIV"``), for the message.
        mask : (K,) bool ndarray
            The batch rows on which the operation leaves its domain.
        x : Interval
            The operand, whose interval on the first failing row the message quotes.
        why : str
            The domain condition that fails, in words (``"division by an interval containing 0"``).

        Raises
        ------
        IntervalDomainError
            In a strict context, when ``mask`` has a true row (naming the first one); otherwise those rows are added
            to :attr:`invalid` and nothing is raised.
        """
        if not np.any(mask):
            return
        if self.strict:
            k = int(np.flatnonzero(mask)[0])
            raise IntervalDomainError(
                f"{op}: {why} for the interval [{float(x[0][k])!r}, {float(x[1][k])!r}] "
                f"(batch row {k}); no finite enclosure exists - shrink the box or "
                f"rewrite the expression"
            )
        self.invalid |= mask


# --------------------------------------------------------------------------- arithmetic


def i_add(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """Interval sum, rounded outward.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[x_lo + y_lo, x_hi + y_hi]``, the float result moved :data:`BASIC_ULPS` ulp
        outward, so it holds the exact real result for every point of the operands. ``inf - inf`` gives the infinite
        bound, not NaN.
    """
    lo, hi = x[0] + y[0], x[1] + y[1]
    if np.isnan(lo + hi).any():                      # inf - inf somewhere (rare): the careful path
        return fix_nan(down(lo), up(hi))
    return (np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)) if BASIC_ULPS == 1 else (down(lo), up(hi))


def i_sub(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """Interval difference, rounded outward.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[x_lo - y_hi, x_hi - y_lo]``, the float result moved :data:`BASIC_ULPS` ulp
        outward, so it holds the exact real result for every point of the operands. ``inf - inf`` gives the infinite
        bound, not NaN.
    """
    lo, hi = x[0] - y[1], x[1] - y[0]
    if np.isnan(lo + hi).any():
        return fix_nan(down(lo), up(hi))
    return (np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)) if BASIC_ULPS == 1 else (down(lo), up(hi))


def _products(a: FloatArray, b: FloatArray) -> FloatArray:
    """Elementwise a * b with 0 * inf = 0 (NaN only where an operand is NaN)."""
    p = a * b
    if np.isnan(p).any():
        p = np.where(np.isnan(p) & ~np.isnan(a) & ~np.isnan(b), 0.0, p)
    return p


def _i_mul_careful(x: Interval, y: Interval) -> Interval:
    x0, x1, y0, y1 = np.broadcast_arrays(x[0], x[1], y[0], y[1])
    p = _products(np.stack((x0, x0, x1, x1)), np.stack((y0, y1, y0, y1)))
    return fix_nan(down(np.minimum.reduce(p)), up(np.maximum.reduce(p)))


def i_mul(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """Interval product: hull of the four endpoint products (``0 * inf = 0``).

    The four products are formed once; np.minimum / np.maximum propagate NaN, so a single test on the hull
    sends the rare rows with ``0 * inf`` (or a NaN operand) to the careful path.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: the hull of the four endpoint products, the float result moved
        :data:`BASIC_ULPS` ulp outward, so it holds the exact real result for every point of the operands.
    """
    a, b = x
    c, d = y
    p1, p2, p3, p4 = a * c, a * d, b * c, b * d
    lo = np.minimum(np.minimum(p1, p2), np.minimum(p3, p4))
    hi = np.maximum(np.maximum(p1, p2), np.maximum(p3, p4))
    if np.isnan(lo + hi).any():
        return _i_mul_careful(x, y)
    return (np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)) if BASIC_ULPS == 1 else (down(lo), up(hi))


def i_mul_const(x: Interval, c: float) -> Interval:
    """``c * x`` for an exactly known float ``c`` (two products instead of four), rounded outward.

    Parameters
    ----------
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.
    c : float
        The factor, a float known exactly (not an enclosure).

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays holding ``c x`` for every point of ``x``, moved :data:`BASIC_ULPS` ulp
        outward; ``0 * inf = 0``.
    """
    p, q = c * x[0], c * x[1]
    lo, hi = (p, q) if c >= 0 else (q, p)
    if np.isnan(lo + hi).any():                      # 0 * inf, or a NaN: the careful path
        k = np.full_like(x[0], c)
        return _i_mul_careful(x, (k, k))
    return (np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)) if BASIC_ULPS == 1 else (down(lo), up(hi))


def i_div(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """Interval quotient; the divisor must exclude 0.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context: a row whose interval leaves the domain is raised (``strict``) or flagged in
        ``ctx.invalid``.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: the hull of the four endpoint quotients ``x / y``, the float result moved
        :data:`BASIC_ULPS` ulp outward, so it holds the exact real result for every point of the operands.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_DIV) in a strict context, when a row's divisor interval contains 0.  Not strict, such rows
        are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_DIV", (y[0] <= 0) & (y[1] >= 0), y, "division by an interval containing 0")
    a, b = x
    c, d = y
    q1, q2, q3, q4 = a / c, a / d, b / c, b / d
    lo = np.minimum(np.minimum(q1, q2), np.minimum(q3, q4))
    hi = np.maximum(np.maximum(q1, q2), np.maximum(q3, q4))
    if np.isnan(lo + hi).any():
        return fix_nan(down(lo), up(hi))
    return (np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)) if BASIC_ULPS == 1 else (down(lo), up(hi))


def i_inv(ctx: EvalContext, x: Interval) -> Interval:
    """Interval reciprocal; the interval must exclude 0.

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
        ``(lo, hi)``, two ``(K,)`` arrays: ``[1 / x_hi, 1 / x_lo]``, the float result moved :data:`BASIC_ULPS` ulp
        outward, so it holds the exact real result for every point of the operands.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_INV) in a strict context, when a row's interval contains 0.  Not strict, such rows are
        flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_INV", (x[0] <= 0) & (x[1] >= 0), x, "reciprocal of an interval containing 0")
    return fix_nan(down(1.0 / x[1]), up(1.0 / x[0]))


def i_neg(ctx: EvalContext, x: Interval) -> Interval:
    """Interval negation (exact).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[-x_hi, -x_lo]``, exact.
    """
    return -x[1], -x[0]


def i_twice(ctx: EvalContext, x: Interval) -> Interval:
    """``2 x`` (exact up to overflow, which gives inf and stays rigorous).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[2 x_lo, 2 x_hi]``, exact (an overflow gives inf, which still encloses).
    """
    return 2.0 * x[0], 2.0 * x[1]


def _abs_hull(x: Interval) -> Interval:
    """Range of ``|x|``: ``[0, max]`` when the interval contains 0."""
    a, b = np.abs(x[0]), np.abs(x[1])
    lo = np.where((x[0] <= 0) & (x[1] >= 0), 0.0, np.minimum(a, b))
    return lo, np.maximum(a, b)


def i_fabs(ctx: EvalContext, x: Interval) -> Interval:
    """Range of ``|x|`` (exact).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[0, max |x|]`` where the interval contains 0, else ``[min |x|, max |x|]``;
        exact.
    """
    return _abs_hull(x)


def i_sq(ctx: EvalContext, x: Interval) -> Interval:
    """Range of ``x**2``: ``[0, ...]`` for intervals containing 0 (not the product rule).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[min |x|^2, max |x|^2]`` (0 at the bottom when the interval contains 0,
        tighter than ``x * x``), the float result moved :data:`BASIC_ULPS` ulp outward, so it holds the exact real
        result for every point of the operands.
    """
    a, b = _abs_hull(x)
    return np.maximum(down(a * a), 0.0), up(b * b)


def i_sqrt(ctx: EvalContext, x: Interval) -> Interval:
    """Square root; the interval must not reach below 0.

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
        ``(lo, hi)``, two ``(K,)`` arrays: ``[sqrt(x_lo), sqrt(x_hi)]``, the float result moved :data:`BASIC_ULPS` ulp
        outward, so it holds the exact real result for every point of the operands. The lower bound is never below 0.

    Raises
    ------
    IntervalDomainError
        From ``ctx.fail`` (OP_SQRT) in a strict context, when a row's interval reaches below 0.  Not strict, such rows
        are flagged and the evaluator returns ``[-inf, inf]`` for them.
    """
    ctx.fail("OP_SQRT", x[0] < 0, x, "square root of an interval reaching below 0")
    with np.errstate(invalid="ignore"):
        lo = np.maximum(down(np.sqrt(np.maximum(x[0], 0.0))), 0.0)
        hi = up(np.sqrt(np.maximum(x[1], 0.0)))
    return fix_nan(lo, hi)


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
    a, b = _abs_hull(x)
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


def i_fmin(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """Elementwise minimum (exact).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[min(x_lo, y_lo), min(x_hi, y_hi)]``, exact (no rounding is involved), the
        range of the function over each interval.
    """
    return np.minimum(x[0], y[0]), np.minimum(x[1], y[1])


def i_fmax(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """Elementwise maximum (exact).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[max(x_lo, y_lo), max(x_hi, y_hi)]``, exact (no rounding is involved), the
        range of the function over each interval.
    """
    return np.maximum(x[0], y[0]), np.maximum(x[1], y[1])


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
            a, b = _abs_hull(x)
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
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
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
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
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


# ------------------------------------------------------------------ logic / branching


def _truth(c: Interval) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(certainly nonzero, certainly zero) masks of a condition interval."""
    true = (c[0] > 0) | (c[1] < 0)
    false = (c[0] == 0) & (c[1] == 0)
    return true, false


def _boolean(true: NDArray[np.bool_], false: NDArray[np.bool_]) -> Interval:
    return np.where(false, 0.0, np.where(true, 1.0, 0.0)), np.where(true, 1.0, np.where(false, 0.0, 1.0))


def i_lt(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """``x < y`` as a 0/1 interval.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[1, 1]`` where the relation certainly holds over the two intervals, ``[0,
        0]`` where it certainly fails, ``[0, 1]`` where it is undecided.
    """
    return _boolean(x[1] < y[0], x[0] >= y[1])


def i_le(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """``x <= y`` as a 0/1 interval.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[1, 1]`` where the relation certainly holds over the two intervals, ``[0,
        0]`` where it certainly fails, ``[0, 1]`` where it is undecided.
    """
    return _boolean(x[1] <= y[0], x[0] > y[1])


def i_eq(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """``x == y`` as a 0/1 interval.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[1, 1]`` where the relation certainly holds over the two intervals, ``[0,
        0]`` where it certainly fails, ``[0, 1]`` where it is undecided.  Equality is certain only for two equal point
        intervals.
    """
    same = (x[0] == x[1]) & (y[0] == y[1]) & (x[0] == y[0])
    return _boolean(same, (x[1] < y[0]) | (x[0] > y[1]))


def i_ne(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """``x != y`` as a 0/1 interval.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays each: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: one minus the result of :func:`i_eq`: ``[1, 1]`` where the relation certainly
        holds over the two intervals, ``[0, 0]`` where it certainly fails, ``[0, 1]`` where it is undecided.
    """
    lo, hi = i_eq(ctx, x, y)
    return 1.0 - hi, 1.0 - lo


def i_not(ctx: EvalContext, x: Interval) -> Interval:
    """Logical not.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)`` of a truth value (nonzero is true), two ``(K,)`` float64 arrays.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[1, 1]`` where the result is certainly true (a truth value is nonzero),
        ``[0, 0]`` where certainly false, ``[0, 1]`` otherwise.
    """
    true, false = _truth(x)
    return _boolean(false, true)


def i_and(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """Logical and.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)`` of two truth values (nonzero is true), two ``(K,)`` float64 arrays each.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[1, 1]`` where the result is certainly true (a truth value is nonzero),
        ``[0, 0]`` where certainly false, ``[0, 1]`` otherwise.
    """
    tx, fx = _truth(x)
    ty, fy = _truth(y)
    return _boolean(tx & ty, fx | fy)


def i_or(ctx: EvalContext, x: Interval, y: Interval) -> Interval:
    """Logical or.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x, y : Interval
        ``(lo, hi)`` of two truth values (nonzero is true), two ``(K,)`` float64 arrays each.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[1, 1]`` where the result is certainly true (a truth value is nonzero),
        ``[0, 0]`` where certainly false, ``[0, 1]`` otherwise.
    """
    tx, fx = _truth(x)
    ty, fy = _truth(y)
    return _boolean(tx | ty, fx & fy)


def i_if_else_zero(ctx: EvalContext, c: Interval, x: Interval) -> Interval:
    """``c ? x : 0``; hull of x and 0 when the condition is undecided.

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    c : Interval
        ``(lo, hi)`` of the condition (nonzero is true), two ``(K,)`` float64 arrays.
    x : Interval
        ``(lo, hi)`` of the value taken where the condition holds, two ``(K,)`` float64 arrays.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``x`` where the condition is certainly true, ``[0, 0]`` where certainly
        false, the hull of ``x`` and 0 where undecided; exact.
    """
    true, false = _truth(c)
    lo = np.where(false, 0.0, np.where(true, x[0], np.minimum(x[0], 0.0)))
    hi = np.where(false, 0.0, np.where(true, x[1], np.maximum(x[1], 0.0)))
    return lo, hi


def i_sign(ctx: EvalContext, x: Interval) -> Interval:
    """Sign function (monotone, exact).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[sign(x_lo), sign(x_hi)]``, exact (no rounding is involved), the range of
        the function over each interval.
    """
    return np.sign(x[0]), np.sign(x[1])


def i_floor(ctx: EvalContext, x: Interval) -> Interval:
    """Floor (monotone, exact).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[floor(x_lo), floor(x_hi)]``, exact (no rounding is involved), the range of
        the function over each interval.
    """
    return np.floor(x[0]), np.floor(x[1])


def i_ceil(ctx: EvalContext, x: Interval) -> Interval:
    """Ceil (monotone, exact).

    Parameters
    ----------
    ctx : EvalContext
        The pass's context (batch size ``K``); not read: this operation has no domain condition.
    x : Interval
        ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per batch row.

    Returns
    -------
    Interval
        ``(lo, hi)``, two ``(K,)`` arrays: ``[ceil(x_lo), ceil(x_hi)]``, exact (no rounding is involved), the range of
        the function over each interval.
    """
    return np.ceil(x[0]), np.ceil(x[1])


def _op(name: str) -> int:
    return int(getattr(ca, name))


#: Unary interval kernels by op code.
INTERVAL_UNARY: dict[int, Callable[[EvalContext, Interval], Interval]] = {
    _op("OP_NEG"): i_neg, _op("OP_TWICE"): i_twice, _op("OP_INV"): i_inv,
    _op("OP_SQ"): i_sq, _op("OP_SQRT"): i_sqrt, _op("OP_FABS"): i_fabs,
    _op("OP_EXP"): i_exp, _op("OP_EXPM1"): i_expm1, _op("OP_LOG"): i_log,
    _op("OP_LOG1P"): i_log1p, _op("OP_SIN"): i_sin, _op("OP_COS"): i_cos,
    _op("OP_TAN"): i_tan, _op("OP_ATAN"): i_atan, _op("OP_ASIN"): i_asin,
    _op("OP_ACOS"): i_acos, _op("OP_TANH"): i_tanh, _op("OP_SINH"): i_sinh,
    _op("OP_COSH"): i_cosh, _op("OP_ASINH"): i_asinh, _op("OP_ACOSH"): i_acosh,
    _op("OP_ATANH"): i_atanh, _op("OP_NOT"): i_not, _op("OP_SIGN"): i_sign,
    _op("OP_FLOOR"): i_floor, _op("OP_CEIL"): i_ceil,
}
#: Binary interval kernels by op code (OP_CONSTPOW / OP_POW are dispatched separately).
INTERVAL_BINARY: dict[int, Callable[[EvalContext, Interval, Interval], Interval]] = {
    _op("OP_ADD"): i_add, _op("OP_SUB"): i_sub, _op("OP_MUL"): i_mul, _op("OP_DIV"): i_div,
    _op("OP_FMIN"): i_fmin, _op("OP_FMAX"): i_fmax, _op("OP_POW"): i_pow,
    _op("OP_HYPOT"): i_hypot, _op("OP_ATAN2"): i_atan2, _op("OP_LT"): i_lt,
    _op("OP_LE"): i_le, _op("OP_EQ"): i_eq, _op("OP_NE"): i_ne, _op("OP_AND"): i_and,
    _op("OP_OR"): i_or, _op("OP_IF_ELSE_ZERO"): i_if_else_zero,
}

#: Ops whose functions are smooth (C^1 where defined), so the mean-value (centered) form
#: is valid for expressions built only from them.
SMOOTH_OPS: frozenset[int] = frozenset(
    _op(n) for n in (
        "OP_INPUT", "OP_OUTPUT", "OP_CONST", "OP_ADD", "OP_SUB", "OP_MUL", "OP_DIV", "OP_NEG",
        "OP_TWICE", "OP_INV", "OP_SQ", "OP_SQRT", "OP_EXP", "OP_EXPM1", "OP_LOG", "OP_LOG1P",
        "OP_SIN", "OP_COS", "OP_TAN", "OP_ATAN", "OP_ASIN", "OP_ACOS", "OP_TANH", "OP_SINH",
        "OP_COSH", "OP_ASINH", "OP_ACOSH", "OP_ATANH", "OP_CONSTPOW", "OP_POW", "OP_HYPOT",
    )
)  # not atan2: its branch cut (x < 0, y = 0) is a jump its finite derivative does not see

# ------------------------------------------------------------------------ float kernels


def _b(v: Any) -> FloatArray:
    return np.asarray(v, dtype=float)


#: Unary float kernels (CasADi double semantics) by op code.
FLOAT_UNARY: dict[int, Callable[[FloatArray], FloatArray]] = {
    _op("OP_NEG"): np.negative, _op("OP_TWICE"): lambda x: 2.0 * x,
    _op("OP_INV"): lambda x: 1.0 / x, _op("OP_SQ"): lambda x: x * x, _op("OP_SQRT"): np.sqrt,
    _op("OP_FABS"): np.abs, _op("OP_EXP"): np.exp, _op("OP_EXPM1"): np.expm1,
    _op("OP_LOG"): np.log, _op("OP_LOG1P"): np.log1p, _op("OP_SIN"): np.sin,
    _op("OP_COS"): np.cos, _op("OP_TAN"): np.tan, _op("OP_ATAN"): np.arctan,
    _op("OP_ASIN"): np.arcsin, _op("OP_ACOS"): np.arccos, _op("OP_TANH"): np.tanh,
    _op("OP_SINH"): np.sinh, _op("OP_COSH"): np.cosh, _op("OP_ASINH"): np.arcsinh,
    _op("OP_ACOSH"): np.arccosh, _op("OP_ATANH"): np.arctanh,
    _op("OP_NOT"): lambda x: _b(x == 0), _op("OP_SIGN"): np.sign,
    _op("OP_FLOOR"): np.floor, _op("OP_CEIL"): np.ceil,
}
#: Binary float kernels by op code.
FLOAT_BINARY: dict[int, Callable[[FloatArray, FloatArray], FloatArray]] = {
    _op("OP_ADD"): np.add, _op("OP_SUB"): np.subtract, _op("OP_MUL"): np.multiply,
    _op("OP_DIV"): np.divide, _op("OP_FMIN"): np.fmin, _op("OP_FMAX"): np.fmax,
    _op("OP_POW"): np.power, _op("OP_CONSTPOW"): np.power, _op("OP_HYPOT"): np.hypot,
    _op("OP_ATAN2"): np.arctan2, _op("OP_LT"): lambda x, y: _b(x < y),
    _op("OP_LE"): lambda x, y: _b(x <= y), _op("OP_EQ"): lambda x, y: _b(x == y),
    _op("OP_NE"): lambda x, y: _b(x != y),
    _op("OP_AND"): lambda x, y: _b((x != 0) & (y != 0)),
    _op("OP_OR"): lambda x, y: _b((x != 0) | (y != 0)),
    _op("OP_IF_ELSE_ZERO"): lambda c, x: np.where(c != 0, x, 0.0),
}
