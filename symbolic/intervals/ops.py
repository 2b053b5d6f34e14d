"""The interval type, outward rounding and the correctly rounded arithmetic of the interval evaluator.

An interval is ``(lo, hi)``, two ``(K,)`` float64 arrays: one interval per row of a batch of ``K`` boxes
(:class:`~lmict.symbolic.intervals.program.IntervalProgram` evaluates a whole batch per instruction).  Every
kernel ``(ctx, x, y) -> (lo, hi)`` returns an enclosure: for every point of its operands' intervals, the exact
real result lies in ``[lo, hi]``.  Here: the arithmetic ``+ - * / 1/x``, negation, ``|x|``, ``x^2``, ``sqrt``,
min and max; the libm functions are in :mod:`.elementary`, the comparisons and logic in :mod:`.logic`, the
tables of every kernel by CasADi op code in :mod:`.kernels`, and the arb kernels of the rigorous reference in
:mod:`.arb`.

Rounding model
--------------
``+ - * /`` and ``sqrt`` are correctly rounded in IEEE 754, so their results are widened
outward by :data:`BASIC_ULPS` (one) ulp.  The transcendental functions of libm (``sin``,
``cos``, ``tan``, ``exp``, ``log``, ``atan``, ``tanh``, ``pow`` ...) are not guaranteed to be
correctly rounded; their results are widened by :data:`LIBM_ULPS` ulps.  Both are module
constants so the choice is checkable (and can be tightened or loosened in one place).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..errors import IntervalDomainError

FloatArray = NDArray[np.float64]
Interval = tuple[FloatArray, FloatArray]

#: Outward widening (in ulps) of the correctly rounded IEEE operations + - * / sqrt.
BASIC_ULPS: int = 1
#: Outward widening (in ulps) of libm functions, which are not guaranteed correctly rounded.
LIBM_ULPS: int = 4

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


def _op(name: str) -> int:
    return int(getattr(ca, name))


#: Unary interval kernels by op code.
SMOOTH_OPS: frozenset[int] = frozenset(
    _op(n) for n in (
        "OP_INPUT", "OP_OUTPUT", "OP_CONST", "OP_ADD", "OP_SUB", "OP_MUL", "OP_DIV", "OP_NEG",
        "OP_TWICE", "OP_INV", "OP_SQ", "OP_SQRT", "OP_EXP", "OP_EXPM1", "OP_LOG", "OP_LOG1P",
        "OP_SIN", "OP_COS", "OP_TAN", "OP_ATAN", "OP_ASIN", "OP_ACOS", "OP_TANH", "OP_SINH",
        "OP_COSH", "OP_ASINH", "OP_ACOSH", "OP_ATANH", "OP_CONSTPOW", "OP_POW", "OP_HYPOT",
    )
)  # not atan2: its branch cut (x < 0, y = 0) is a jump its finite derivative does not see
