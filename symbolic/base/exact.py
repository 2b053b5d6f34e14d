"""Exact rationals rounded to floats outward: the step every rigorous bound that is summed in
:class:`fractions.Fraction` takes last."""

from __future__ import annotations

import math
from fractions import Fraction


def float_down(q: Fraction) -> float:
    """The largest float <= q (q finite, within the float range).

    Parameters
    ----------
    q : Fraction
        An exact rational.

    Returns
    -------
    float
        ``float(q)`` when it is not above q, else the float below it.
    """
    f = float(q)
    return f if Fraction(f) <= q else math.nextafter(f, -math.inf)


def float_up(q: Fraction) -> float:
    """The smallest float >= q (q finite, within the float range).

    Parameters
    ----------
    q : Fraction
        An exact rational.

    Returns
    -------
    float
        ``float(q)`` when it is not below q, else the float above it.
    """
    f = float(q)
    return f if Fraction(f) >= q else math.nextafter(f, math.inf)
