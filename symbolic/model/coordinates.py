"""Coordinates named by the user: a list of names or indices resolved against a plant's coordinate names.

The smallest piece of the model: :mod:`.plant`, :mod:`.equilibrium` and the design problem
(:mod:`lmict.symbolic.problem.definition`) all name coordinates the same way, and all refuse a wrong name
with the same :class:`~lmict.symbolic.errors.SplitError`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import SplitError

#: a coordinate, by its index in q or by its name
Index = int | str

__all__ = ["Index", "resolve_coordinates"]


def resolve_coordinates(idx: Sequence[Index] | None, names: Sequence[str], what: str) -> tuple[int, ...]:
    """Coordinate indices from names or indices; each named once, all known (:class:`SplitError` else).

    Parameters
    ----------
    idx : sequence of int or str, or None
        The coordinates, each an index 0..n-1 into q or a name from ``names``, in any mix; None, a lone
        string or a non-sequence is refused (a list is always required, even for one coordinate).
    names : sequence of str
        The plant's coordinate names, in coordinate order (length n).
    what : str
        What the list is (``"actuated"``, ``"commanded"``, ``"equilibrium"``...): it opens every message.

    Returns
    -------
    tuple of int
        The indices into q, in the order given.

    Raises
    ------
    SplitError
        ``idx`` is not a list, names an unknown coordinate, holds an index out of range or something that is
        neither an int nor a str (a bool included), or names a coordinate twice.
    """
    if idx is None or isinstance(idx, (str, bytes)) or not isinstance(idx, Sequence):
        raise SplitError(f"{what}: give a list of coordinate names from {list(names)}, got {idx!r}")
    out: list[int] = []
    for k in idx:
        if isinstance(k, str):
            if k not in names:
                raise SplitError(f"{what}: unknown coordinate name {k!r}; the coordinates are {list(names)}")
            out.append(list(names).index(k))
        elif isinstance(k, (int, np.integer)) and not isinstance(k, bool):
            if not 0 <= int(k) < len(names):
                raise SplitError(f"{what}: index {k} is out of range 0..{len(names) - 1}")
            out.append(int(k))
        else:
            raise SplitError(f"{what}: entries must be coordinate indices or names, got {k!r}")
    if len(set(out)) != len(out):
        raise SplitError(f"{what}: {list(idx)} names a coordinate twice")
    return tuple(out)
