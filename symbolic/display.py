"""Textbook display of model entries: angle sums recombined, terms grouped by velocity monomial.

The trigonometric normalization of :mod:`lmict.symbolic.trig` writes every entry in sines and cosines of
single coordinates (a canonical form, good for bounding); a reader expects :math:`\\cos(q_2 + q_3)` and
the Coriolis terms grouped by :math:`\\dot q_i\\dot q_j`.  :func:`readable` rewrites an entry for display:

1. the entry as an exact sympy expression, expanded;
2. split into a polynomial in the velocities; each coefficient simplified by ``trigsimp`` (angle sums
   recombined) and its common factors pulled out;
3. the result is accepted only if its difference from the entry reduces to 0 modulo
   :math:`\\sin^2 + \\cos^2 = 1` (:func:`lmict.symbolic.proofs.is_identically_zero`): a displayed entry
   is the entry, proved, not a look-alike.  Otherwise, or when the entry is too large, ``None``.

Float constants print with 6 significant digits.  Printing only: nothing here changes a model.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence

import casadi as ca
import sympy as sp

from .proofs import NotSymbolicError, is_identically_zero, to_sympy

log = logging.getLogger(__name__)

#: entries whose sympy text is longer than this are left to the graph printer (simplification cost)
MAX_CHARS = 6000


def _symbols(exprs: Sequence[ca.SX]) -> dict[int, sp.Symbol]:
    syms = ca.symvar(ca.vertcat(*[ca.SX(e) for e in exprs])) if exprs else []
    return {s.element_hash(): sp.Symbol(s.name(), real=True) for s in syms}


def _text(e: sp.Expr) -> str:
    def short(r: sp.Rational) -> sp.Expr:
        return r if r.q < 1000 else sp.Float(r, 6)

    e = e.xreplace({r: short(r) for r in e.atoms(sp.Rational)})
    s = sp.sstr(e, full_prec=False)
    s = s.replace("**", "^")
    return re.sub(r"\d+\.\d*(?:e[-+]?\d+)?", lambda m: f"{float(m.group()):.6g}", s)


def readable(exprs: Sequence[ca.SX], velocities: Sequence[ca.SX]) -> list[str] | None:
    """Display texts of scalar SX entries (see the module docstring), or None when any is not provable."""
    names = _symbols(exprs)
    vel = [names[v.element_hash()] for v in velocities if v.element_hash() in names]
    out = []
    try:
        for x in exprs:
            x = ca.SX(x)
            e = sp.expand(to_sympy(x, names), power_exp=False, power_base=False, log=False)
            if len(sp.sstr(e)) > MAX_CHARS:
                return None
            terms = sp.Poly(e, *vel).terms() if vel and e.free_symbols & set(vel) else [((), e)]
            shown = sp.Integer(0)
            for mon, c in terms:
                mono = sp.Mul(*[v ** k for v, k in zip(vel, mon, strict=False)])
                shown += mono * sp.factor_terms(sp.trigsimp(c))
            if not is_identically_zero(shown - e):
                log.info("display of an entry not proved equal; printing it as built")
                return None
            out.append(_text(shown))
    except (NotSymbolicError, sp.PolynomialError, RecursionError, TypeError, ValueError) as err:
        log.info("textbook display skipped: %s", err)
        return None
    return out
