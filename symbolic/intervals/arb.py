"""Arb (python-flint ball) kernels of the interval evaluator: the rigorous high-precision reference.

Beside the interval kernels (:mod:`.ops`, :mod:`.elementary`, :mod:`.logic`) and the float kernels of
:mod:`.kernels`, the third family, keyed by CasADi op code: each applies one operation to balls that are
guaranteed to contain the exact real values, and refuses (named error) a comparison it cannot decide at the
working precision.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..errors import IntervalDomainError
from .ops import op_name


def _arb_truth(c: Any, op: str) -> bool:
    if c.is_zero():
        return False
    if not c.contains(0):
        return True
    raise IntervalDomainError(f"{op}: cannot decide the truth of the ball {c} at this precision")


def _arb_cmp(op: str, x: Any, y: Any) -> Any:
    import flint

    if op == "OP_EQ":
        if x.is_exact() and y.is_exact():
            return flint.arb(1 if x == y else 0)
        if not x.overlaps(y):
            return flint.arb(0)
    elif op == "OP_NE":
        return flint.arb(1) - _arb_cmp("OP_EQ", x, y)
    else:
        strict = op == "OP_LT"
        if (x < y) if strict else (x <= y):
            return flint.arb(1)
        if (x >= y) if strict else (x > y):
            return flint.arb(0)
    raise IntervalDomainError(f"{op}: cannot decide {x} vs {y} at this precision")


def _arb_pow(x: Any, p: Any) -> Any:
    if p.is_exact() and p.is_integer():
        return x ** int(p.unique_fmpz())
    return x**p


def arb_unary(op: int, x: Any) -> Any:
    """Apply unary op ``op`` to the arb ball ``x``.

    Parameters
    ----------
    op : int
        A CasADi op code of a unary operation (``casadi.OP_SIN``, ...).
    x : flint.arb
        A ball containing the exact operand.

    Returns
    -------
    flint.arb
        A ball containing the exact result for every point of ``x`` (arb's own rigorous rounding, at the working
        precision of ``flint.ctx``); an infinite-radius or NaN ball where the operation is undefined on ``x``.

    Raises
    ------
    IntervalDomainError
        When ``op`` has no arb kernel here, or ``OP_NOT`` of a ball containing 0 that is not exactly 0 (undecided at
        this precision).
    """
    import flint

    name = op_name(op)
    table: dict[str, Callable[[Any], Any]] = {
        "OP_NEG": lambda t: -t, "OP_TWICE": lambda t: 2 * t, "OP_INV": lambda t: 1 / t,
        "OP_SQ": lambda t: t * t, "OP_SQRT": lambda t: t.sqrt(), "OP_FABS": abs,
        "OP_EXP": lambda t: t.exp(), "OP_EXPM1": lambda t: t.expm1(),
        "OP_LOG": lambda t: t.log(), "OP_LOG1P": lambda t: t.log1p(),
        "OP_SIN": lambda t: t.sin(), "OP_COS": lambda t: t.cos(), "OP_TAN": lambda t: t.tan(),
        "OP_ATAN": lambda t: t.atan(), "OP_ASIN": lambda t: t.asin(),
        "OP_ACOS": lambda t: t.acos(), "OP_TANH": lambda t: t.tanh(),
        "OP_SINH": lambda t: t.sinh(), "OP_COSH": lambda t: t.cosh(),
        "OP_ASINH": lambda t: t.asinh(), "OP_ACOSH": lambda t: t.acosh(),
        "OP_ATANH": lambda t: t.atanh(), "OP_SIGN": lambda t: t.sgn(),
        "OP_FLOOR": lambda t: t.floor(), "OP_CEIL": lambda t: t.ceil(),
        "OP_NOT": lambda t: flint.arb(0 if _arb_truth(t, "OP_NOT") else 1),
    }
    if name not in table:
        raise IntervalDomainError(f"{name}: unsupported operation in the arb point evaluator")
    return table[name](x)


def arb_binary(op: int, x: Any, y: Any) -> Any:
    """Apply binary op ``op`` to the arb balls ``x`` and ``y``.

    Parameters
    ----------
    op : int
        A CasADi op code of a binary operation.
    x, y : flint.arb
        Balls containing the exact operands (for ``OP_IF_ELSE_ZERO``, the condition and the value).

    Returns
    -------
    flint.arb
        A ball containing the exact result for every point of the operands; a comparison or logical operation
        gives the exact 0 or 1.

    Raises
    ------
    IntervalDomainError
        When ``op`` has no arb kernel here, or a comparison, ``and``, ``or`` or ``if_else_zero`` cannot be decided
        at this precision (overlapping balls, a condition ball containing 0).
    """
    import flint

    name = op_name(op)
    if name in ("OP_LT", "OP_LE", "OP_EQ", "OP_NE"):
        return _arb_cmp(name, x, y)
    table: dict[str, Callable[[Any, Any], Any]] = {
        "OP_ADD": lambda a, b: a + b, "OP_SUB": lambda a, b: a - b,
        "OP_MUL": lambda a, b: a * b, "OP_DIV": lambda a, b: a / b,
        "OP_FMIN": lambda a, b: a.min(b), "OP_FMAX": lambda a, b: a.max(b),
        "OP_POW": _arb_pow, "OP_CONSTPOW": _arb_pow,
        "OP_HYPOT": lambda a, b: (a * a + b * b).sqrt(),
        "OP_ATAN2": lambda a, b: flint.arb.atan2(a, b),
        "OP_AND": lambda a, b: flint.arb(int(_arb_truth(a, name) and _arb_truth(b, name))),
        "OP_OR": lambda a, b: flint.arb(int(_arb_truth(a, name) or _arb_truth(b, name))),
        "OP_IF_ELSE_ZERO": lambda c, b: b if _arb_truth(c, name) else flint.arb(0),
    }
    if name not in table:
        raise IntervalDomainError(f"{name}: unsupported operation in the arb point evaluator")
    return table[name](x, y)
