"""Strict numbers in the JSON data files lmict reads (design files, references).

:func:`strict_loads` parses JSON whose every number is a finite double: an integer literal whose float
overflows (more than ~309 digits) and a float literal beyond the double range (``1e400``) are refused by
name, with the line and column where they stand, instead of an ``OverflowError`` later or a silent
``inf``.  :func:`number_array` turns a nested list of JSON numbers into a float array and refuses
strings, booleans and nulls (which ``numpy.asarray(..., dtype=float)`` would convert without a word).
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

import numpy as np

#: an integer literal with more digits than this cannot be a finite double (10**309 > 1.8e308)
_MAX_DIGITS = 310


def _where(text: str, literal: str) -> str:
    """``line L column C`` of the first occurrence of a number literal in ``text`` (the parser reads in
    text order, so the first bad literal it meets is the first occurrence of its string)."""
    m = re.search(r"(?<![0-9.eE+\-])" + re.escape(literal) + r"(?![0-9.eE])", text)
    if m is None:
        return "somewhere"
    line = text.count("\n", 0, m.start()) + 1
    col = m.start() - (text.rfind("\n", 0, m.start()) + 1) + 1
    return f"line {line} column {col}"


def _short(literal: str) -> str:
    return literal if len(literal) <= 24 else f"{literal[:10]}...{literal[-6:]} ({len(literal)} characters)"


def strict_loads(text: str, where: str, error: type[Exception]) -> Any:
    """``json.loads(text)`` with every number a finite double; NaN, Infinity and numbers out of the double
    range raise ``error`` naming ``where``, the literal and its line.  Integers stay ``int``.

    Parameters
    ----------
    text : str
        The JSON text.
    where : str
        What the text is (a file name, ``"design file x.json"``), the head of every message.
    error : type of Exception
        The error class to raise (a subclass of :class:`lmict.symbolic.errors.LmictError` chosen by the caller,
        e.g. the design-file error).

    Returns
    -------
    Any
        The parsed value as :func:`json.loads` gives it, except that every number is a finite ``float`` or an
        ``int`` whose float is finite.

    Raises
    ------
    error
        When a number literal is NaN, Infinity or -Infinity, a float literal rounds to an infinite double, or an
        integer literal has more than 310 digits or overflows a double; the message names the literal and its line
        and column.  Malformed JSON raises :class:`json.JSONDecodeError` as ``json.loads`` does.
    """

    def refuse(literal: str, why: str) -> Exception:
        return error(f"{where}: the number {_short(literal)} at {_where(text, literal)} {why}; write a finite "
                     "number within the double range (|x| <= 1.8e308)")

    def parse_int(literal: str) -> int:
        digits = literal.lstrip("-")
        if len(digits) > _MAX_DIGITS:
            raise refuse(literal, f"has {len(digits)} digits and overflows a double")
        v = int(literal)
        try:
            float(v)
        except OverflowError:
            raise refuse(literal, "overflows a double") from None
        return v

    def parse_float(literal: str) -> float:
        v = float(literal)
        if not math.isfinite(v):
            raise refuse(literal, "overflows a double")
        return v

    def parse_constant(name: str) -> float:
        raise error(f"{where}: non-finite number {name} at {_where(text, name)} (NaN or infinite numbers are "
                    "refused); write a finite number")

    return json.loads(text, parse_int=parse_int, parse_float=parse_float, parse_constant=parse_constant)


def number_array(v: Any, what: str, error: type[Exception]) -> np.ndarray:
    """The float array of a nested list of JSON numbers; a string, boolean, null or object anywhere in it
    raises ``error`` naming ``what`` and the index of the first such entry.

    Parameters
    ----------
    v : Any
        A parsed JSON value: a number or a nested list of numbers.
    what : str
        Its name in messages (``"K"``, ``"box.lo"``), followed by the index of a bad entry.
    error : type of Exception
        The error class to raise.

    Returns
    -------
    ndarray of float64
        ``numpy.asarray(v, dtype=float)``, of the nesting's shape (``()`` for a number).

    Raises
    ------
    error
        When an entry anywhere is a string, boolean, null or object (naming its index, e.g. ``K[1][0]``), when the
        lists are ragged, or when an integer is beyond the double range.
    """
    stack: list[tuple[Any, tuple[int, ...]]] = [(v, ())]
    while stack:
        x, idx = stack.pop()
        if isinstance(x, list):
            if all(type(y) is float or type(y) is int for y in x):    # a row of numbers (bool is not int)
                continue
            stack.extend((y, (*idx, i)) for i, y in reversed(list(enumerate(x))))
        elif isinstance(x, bool) or not isinstance(x, (int, float)):
            at = "".join(f"[{i}]" for i in idx)
            raise error(f"{what}{at} is {json.dumps(x)[:40]} ({type(x).__name__}), not a number: write the "
                        "value as a JSON number")
    try:
        return np.asarray(v, dtype=float)
    except (ValueError, OverflowError) as err:   # ragged lists; an int beyond the double range
        raise error(f"{what} is not a numeric array ({err})") from None


__all__ = ["number_array", "strict_loads"]
