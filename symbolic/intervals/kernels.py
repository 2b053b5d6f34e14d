"""Every kernel of the evaluator by CasADi op code: interval (rounded outward) and float (CasADi's doubles).

The interval kernels of :mod:`.ops`, :mod:`.elementary` and :mod:`.logic`, and the float kernels that sample
attained values, as :class:`~lmict.symbolic.intervals.program.IntervalProgram` dispatches them.
``OP_CONSTPOW`` (and ``OP_POW`` with a constant exponent) goes to :func:`~.elementary.i_constpow` and a product
by a constant to :func:`~.ops.i_mul_const` before these tables are consulted.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from .elementary import (
    i_acos,
    i_acosh,
    i_asin,
    i_asinh,
    i_atan,
    i_atan2,
    i_atanh,
    i_cos,
    i_cosh,
    i_exp,
    i_expm1,
    i_hypot,
    i_log,
    i_log1p,
    i_pow,
    i_sin,
    i_sinh,
    i_tan,
    i_tanh,
)
from .logic import i_and, i_ceil, i_eq, i_floor, i_if_else_zero, i_le, i_lt, i_ne, i_not, i_or, i_sign
from .ops import (
    EvalContext,
    FloatArray,
    Interval,
    i_add,
    i_div,
    i_fabs,
    i_fmax,
    i_fmin,
    i_inv,
    i_mul,
    i_neg,
    i_sq,
    i_sqrt,
    i_sub,
    i_twice,
)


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
