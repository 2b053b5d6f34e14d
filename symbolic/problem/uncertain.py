"""The ``uncertain=`` intervals of a design problem: the parameters' true values lie in them (robust design).

A problem's input, parsed and checked here when the :class:`~lmict.symbolic.problem.definition.DesignProblem`
is made (and by the command line's ``--uncertain``); what a robust design does with them is
:mod:`lmict.symbolic.robust.synthesis`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

from ..errors import UncertaintyError
from ..model.plant import Plant

__all__ = ["normalize_uncertain", "parse_uncertain_arg"]

_REL = re.compile(r"^\s*(?:±|\+-|\+/-)\s*([0-9.eE+-]+)\s*%\s*$")


#: an interval end beyond this multiple of max(1, |nominal|) is refused (the float evaluation of the mismatch
#: would overflow long before a certificate could hold)
MAX_RELATIVE_SPAN = 1e6


def parse_uncertain_arg(text: str) -> tuple[str, Any]:
    """``NAME:LO:HI`` -> (NAME, (LO, HI)); ``NAME:±20%`` / ``NAME:+-20%`` -> (NAME, "±20%") (relative to the
    nominal value, resolved by :func:`normalize_uncertain`).

    Parameters
    ----------
    text : str
        One ``--uncertain`` argument of the command line.

    Returns
    -------
    tuple of (str, (float, float) or str)
        The parameter name and either the interval or the relative text ``"±PCT%"``.

    Raises
    ------
    UncertaintyError
        ``text`` is not a string with a colon, or is neither ``NAME:LO:HI`` with numbers nor ``NAME:±PCT%``.
    """
    if not isinstance(text, str) or ":" not in text:
        raise UncertaintyError(f"--uncertain {text!r}: write NAME:LO:HI or NAME:±PCT% (e.g. m_p:0.16:0.24, "
                               "m_p:+-20%)")
    name, _, rest = text.partition(":")
    name = name.strip()
    if _REL.match(rest):
        return name, rest.strip()
    lo, sep, hi = rest.partition(":")
    if not sep:
        raise UncertaintyError(f"--uncertain {text!r}: write NAME:LO:HI or NAME:±PCT%")
    try:
        return name, (float(lo), float(hi))
    except ValueError:
        raise UncertaintyError(f"--uncertain {text!r}: LO and HI must be numbers (NAME:LO:HI)") from None


def normalize_uncertain(uncertain: Mapping[str, Any] | Sequence[str], plant: Plant) -> dict[str, tuple[float, float]]:
    """``{name: (lo, hi) | "±20%"}`` (or a list of ``NAME:LO:HI`` texts) -> ``{name: (lo, hi)}``, checked.

    Every name must be a parameter of the plant, every interval finite with lo <= nominal <= hi and of positive
    width; a relative ``±p%`` means nominal (1 -+ p/100) (ordered).

    Parameters
    ----------
    uncertain : mapping of str to (float, float) or str, or sequence of str
        Parameter -> (lo, hi) or ``"±PCT%"`` (0 < PCT < 100), or the command line's ``NAME:LO:HI`` /
        ``NAME:±PCT%`` texts (:func:`parse_uncertain_arg`).
    plant : Plant
        The plant whose parameters (and nominal values) are meant.

    Returns
    -------
    dict of str to (float, float)
        Parameter -> (lo, hi) with lo <= nominal <= hi and lo < hi, in the order given.

    Raises
    ------
    UncertaintyError
        An unknown name, a malformed or empty interval, or one that does not contain the nominal value.
    """
    if isinstance(uncertain, Mapping):
        items = list(uncertain.items())
    elif isinstance(uncertain, (list, tuple)) and all(isinstance(t, str) for t in uncertain):
        items = [parse_uncertain_arg(t) for t in uncertain]
    else:
        raise UncertaintyError(f"uncertain must be a mapping parameter -> (lo, hi), got {type(uncertain).__name__}")
    out: dict[str, tuple[float, float]] = {}
    for name, v in items:
        if name not in plant.params:
            raise UncertaintyError(f"uncertain parameter {name!r} is not a parameter of {plant.name!r}; its "
                                   f"parameters are {sorted(plant.params)}")
        if name in out:
            raise UncertaintyError(f"uncertain parameter {name!r} is given twice; give one interval")
        nom = float(plant.params[name])
        if isinstance(v, str):
            mt = _REL.match(v)
            if not mt:
                raise UncertaintyError(f"uncertain {name!r} = {v!r}: give (lo, hi) or '±PCT%'")
            pct = float(mt.group(1))
            if not (math.isfinite(pct) and 0 < pct < 100):
                raise UncertaintyError(f"uncertain {name!r} = {v!r}: the percentage must be in (0, 100)")
            a, b = nom * (1 - pct / 100), nom * (1 + pct / 100)
            lo, hi = min(a, b), max(a, b)
        else:
            try:
                if isinstance(v, (str, bytes)) or len(v) != 2:
                    raise TypeError
                lo, hi = float(v[0]), float(v[1])
            except (TypeError, ValueError):
                raise UncertaintyError(f"uncertain {name!r} = {v!r}: give a pair (lo, hi)") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
            raise UncertaintyError(f"uncertain {name!r} = ({lo:g}, {hi:g}): give a finite interval lo < hi")
        if max(abs(lo), abs(hi)) > MAX_RELATIVE_SPAN * max(1.0, abs(nom)):
            raise UncertaintyError(f"uncertain {name!r} = [{lo:g}, {hi:g}] reaches beyond {MAX_RELATIVE_SPAN:g} x "
                                   f"max(1, |nominal {nom:g}|): no certificate covers that; give the interval the "
                                   "parameter can really take")
        if not lo <= nom <= hi:
            raise UncertaintyError(f"uncertain {name!r} = [{lo:g}, {hi:g}] does not contain the nominal value "
                                   f"{nom:g} the law computes with; give an interval around it (or change the "
                                   "plant's value)")
        out[name] = (lo, hi)
    return out
