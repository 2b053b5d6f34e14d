"""The numbers of a design file: JSON arrays of a given shape, and how far a saved enclosure may differ.

Shared by the design file (:mod:`lmict.symbolic.files.designfile`) and the saved torque box
(:mod:`lmict.symbolic.files.savedbox`).  A design file's numbers are JSON numbers only: a string, a boolean or
null where a number belongs is refused by name, never converted.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import DesignFileError

#: a saved enclosure may be wider than a fresh one by this much (relative): the few ulps by which another
#: machine's libm, hence the outward-rounded enclosure, may differ
BOUND_REL_TOL = 1e-9


def only_numbers(v: Any) -> bool:
    """Whether ``v`` is a number or nested lists of numbers (a string or a boolean is not a number).

    Parameters
    ----------
    v : Any
        A value parsed from JSON.

    Returns
    -------
    bool
        True for an int or float (not a bool), or a list, at any depth, of only such numbers.
    """
    if isinstance(v, list):
        return all(only_numbers(x) for x in v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def matrix(v: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``v`` as a finite float array of ``shape``: JSON numbers only (a string, boolean or null is refused).

    Parameters
    ----------
    v : Any
        Nested lists of JSON numbers (a number for ``shape = ()``).
    shape : tuple of int
        The shape the array must have, e.g. ``(n, n)`` for X or ``(m, n)`` for a gain.
    what : str
        Where the value is in the file (``"design.json: X"``), the start of every message.

    Returns
    -------
    ndarray
        The float array of ``shape``, every entry finite.

    Raises
    ------
    DesignFileError
        ``v`` holds something that is not a JSON number, is ragged, has another shape, or a non-finite entry.
    """
    if not only_numbers(v):
        raise DesignFileError(f"{what} holds something that is not a JSON number (a string, a boolean or null); "
                              "write numbers")
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise DesignFileError(f"{what} is not a numeric array") from None
    if a.shape != shape:
        raise DesignFileError(f"{what} has shape {a.shape}; expected {shape}")
    if not np.all(np.isfinite(a)):
        raise DesignFileError(f"{what} has non-finite entries")
    return a


__all__ = ["BOUND_REL_TOL", "matrix", "only_numbers"]
