"""Textbook display of model entries: angle sums recombined, terms grouped by velocity monomial.

The trigonometric normalization of :mod:`lmict.symbolic.expr.trig` writes every entry in sines and cosines of
single coordinates (a canonical form, good for bounding); a reader expects :math:`\\cos(q_2 + q_3)` and
the Coriolis terms grouped by :math:`\\dot q_i\\dot q_j`.  :func:`readable` rewrites an entry for display:

1. the entry as an exact sympy expression, expanded;
2. split into a polynomial in the velocities; each coefficient simplified by ``trigsimp`` (angle sums
   recombined) and its common factors pulled out;
3. the result is accepted only if its difference from the entry reduces to 0 modulo
   :math:`\\sin^2 + \\cos^2 = 1` (:func:`lmict.symbolic.expr.proofs.is_identically_zero`): a displayed entry
   is the entry, proved, not a look-alike.  Otherwise, or when the entry is too large, ``None``.

Float constants print with 6 significant digits.  Printing only: nothing here changes a model.
"""

from __future__ import annotations

import functools
import logging
import math
import re
from collections.abc import Sequence

import casadi as ca
import sympy as sp

from ..expr.proofs import NotSymbolicError, is_identically_zero, to_sympy

log = logging.getLogger(__name__)

#: entries whose sympy text is longer than this are left to the graph printer (simplification cost)
MAX_CHARS = 6000


def _symbols(exprs: Sequence[ca.SX]) -> dict[int, sp.Symbol]:
    syms = ca.symvar(ca.vertcat(*[ca.SX(e) for e in exprs])) if exprs else []
    return {s.element_hash(): sp.Symbol(s.name(), real=True) for s in syms}


#: an integer constant at least this large prints as a decimal
BIG_INTEGER = 10**6
#: significant digits of a displayed number
DIGITS = 6


def _digits(r: sp.Rational) -> int:
    """How many significant digits write the rational to a few units of its float's last place (99: more
    than 8).  A constant as the user wrote it, or a product of such constants rounded once or twice, needs
    few."""
    f = float(r)
    if not math.isfinite(f) or f == 0.0:
        return 99
    for d in range(1, 9):
        if abs(float(f"{f:.{d}g}") - f) <= 8 * math.ulp(f):
            return d
    return 99


def _nice_scale(d: sp.Expr) -> sp.Rational:
    """A factor s for which the sum s*d has moderate coefficients, preferably the decimals of the model.

    A float constant c enters the exact form as the rational c = m 2^-k, and sympy clears denominators:
    :math:`0.096\\cos q + 0.082` becomes :math:`3458764513820541\\cos q + 2954361355555046`.  Among the
    powers of two (times the coefficients' common denominator), s is the one whose coefficients need the
    fewest significant digits, at most :data:`DIGITS`; when none does, s makes the largest coefficient 1.
    """
    if not d.is_Add:
        return sp.Integer(1)
    coeffs = [c for c in (t.as_coeff_Mul()[0] for t in d.args) if c != 0]
    if not coeffs:
        return sp.Integer(1)
    big = max(abs(c) for c in coeffs)
    if all(abs(c.p) < BIG_INTEGER and c.q < 1000 for c in coeffs):
        return sp.Integer(1)
    lcm = sp.ilcm(*[c.q for c in coeffs]) if len(coeffs) > 1 else coeffs[0].q
    top = float(big * lcm)
    k0 = int(math.floor(math.log2(top))) if math.isfinite(top) and top > 0 else 0
    best: tuple[int, float, sp.Rational] | None = None
    for k in range(k0 - 30, k0 + 31):
        s = lcm * sp.Integer(2) ** -k
        need = max(_digits(c * s) for c in coeffs)
        if need <= DIGITS:
            cand = (need, abs(math.log10(float(big * s))), s)
            if best is None or cand[:2] < best[:2]:
                best = cand
    return best[2] if best is not None else 1 / big


def _scaled_factors(e: sp.Expr) -> tuple[sp.Rational, list[sp.Expr]]:
    """The factors of a product with every sum among them (or their integer powers) rescaled by
    :func:`_nice_scale`, and the factor c the product must be multiplied by to keep its value."""
    c = sp.Integer(1)
    out = []
    for f in sp.Mul.make_args(e):
        base, k = f.as_base_exp()
        if f.is_Number:
            c *= f
        elif base.is_Add and k.is_Integer and k > 0:
            sb = _nice_scale(base)
            c /= sb ** k
            out.append(sp.expand(base * sb) ** k)
        else:
            out.append(f)
    return c, out


def _denominators(e: sp.Expr) -> sp.Expr:
    """e with every product written over sums of moderate coefficients (each sum factor rescaled and the
    scale moved to the product's number: the value is unchanged)."""
    if e.is_Atom:
        return e
    if e.is_Mul or (e.is_Pow and e.exp.is_negative):
        n, d = sp.fraction(e)
        cd, dfac = _scaled_factors(d)
        cn, nfac = _scaled_factors(n)
        num = sp.Mul(*[_denominators(f) for f in nfac])
        c = cn / cd
        num = sp.expand(c * num) if num.is_Add else c * num
        return num / sp.Mul(*[_denominators(f) for f in dfac])
    return e.func(*[_denominators(a) for a in e.args])


def decimal_form(e: sp.Expr) -> sp.Expr:
    """The display form of an exact expression: fractions over moderate denominators, numbers as floats.

    Integers below :data:`BIG_INTEGER` and small rationals stay exact; every other rational becomes a
    15-digit float (printed to :data:`DIGITS` by :func:`decimal_text`).  Like terms merge as sympy forms
    the sums.  Printing only: the value is the exact one up to the floats' rounding.

    Parameters
    ----------
    e : sympy.Expr
        An exact expression (rational constants).

    Returns
    -------
    sympy.Expr
        The expression with its denominators pulled out; integers below :data:`BIG_INTEGER` and rationals with
        numerator and denominator below 1000 kept exact, every other rational a 15-digit float (an integer when
        it prints as one).  For display only.
    """
    e = _denominators(e)

    def show(r: sp.Rational) -> sp.Expr:
        if r.is_Integer and abs(r) < BIG_INTEGER:
            return r
        if r.q < 1000 and abs(r.p) < 1000:
            return r
        f = float(f"{float(r):.{DIGITS}g}")
        if f == int(f) and abs(f) < BIG_INTEGER:       # 0.99999999999999989 prints as 1, and as a 1
            return sp.Integer(int(f))
        return sp.Float(r, 15)

    return e.xreplace({r: show(r) for r in e.atoms(sp.Rational)})


def decimal_text(e: sp.Expr) -> str:
    """Text of an exact expression in decimals (:func:`decimal_form`), ``^`` for powers.

    Parameters
    ----------
    e : sympy.Expr
        An exact expression.

    Returns
    -------
    str
        ``sympy.sstr`` of :func:`decimal_form` with every float printed to :data:`DIGITS` significant digits and
        ``**`` written ``^``.
    """
    s = sp.sstr(decimal_form(e), full_prec=False).replace("**", "^")
    return re.sub(r"\d+\.\d*(?:e[-+]?\d+)?", lambda m: f"{float(m.group()):.{DIGITS}g}", s)


def readable(exprs: Sequence[ca.SX], velocities: Sequence[ca.SX]) -> list[str] | None:
    """Display texts of scalar SX entries (see the module docstring), or None when any is not provable.

    Each entry's text is a function of the entry alone (its exact serialization: every constant to the
    last bit, the symbols by name) and of the velocity names, so it is computed once per process
    (:func:`_entry_text`): a design's printout, its files and its report show the same entries.

    Parameters
    ----------
    exprs : sequence of casadi.SX (1, 1)
        The entries to display.
    velocities : sequence of casadi.SX (1, 1)
        The velocity symbols whose monomials group the terms (those absent from the entries are ignored).

    Returns
    -------
    list of str, or None
        One text per entry, each proved equal to its entry modulo :math:`\\sin^2 + \\cos^2 = 1`; None when any
        entry is too large (:data:`MAX_CHARS`), has no sympy image, or its rewriting cannot be proved.
    """
    names = _symbols(exprs)
    vel = tuple(names[v.element_hash()].name for v in velocities if v.element_hash() in names)
    out = []
    for x in exprs:
        text = _entry_text(ca.SX(x).serialize(), vel)
        if text is None:
            return None
        out.append(text)
    return out


@functools.lru_cache(maxsize=1024)   # keys are serialized entries: bounded memory
def _entry_text(blob: str, vel_names: tuple[str, ...]) -> str | None:
    """The display text of one serialized scalar entry (:func:`readable`), None when not provable."""
    x = ca.SX.deserialize(blob)
    names = _symbols([x])
    vel = [sp.Symbol(v, real=True) for v in vel_names]
    try:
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
        return decimal_text(shown)
    except (NotSymbolicError, sp.PolynomialError, RecursionError, TypeError, ValueError) as err:
        log.info("textbook display skipped: %s", err)
        return None
