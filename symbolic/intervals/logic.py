"""Interval kernels of the comparisons, the logical operations and the branching of an expression graph.

A truth value is an interval too: ``[1, 1]`` certainly true, ``[0, 0]`` certainly false, ``[0, 1]`` undecided
over the box (a nonzero operand counts as true, as in CasADi).  These kernels are exact: they compare endpoints,
no rounding is involved.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .ops import EvalContext, Interval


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
