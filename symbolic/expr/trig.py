"""Trigonometric normalization of a model: one canonical form for equal expressions.

A kinetic energy written from centre-of-mass velocities, :math:`\\sum \\tfrac12 m|v_c|^2 + \\tfrac12 I\\omega^2`,
gives inertia entries such as :math:`\\tfrac1{12} + \\tfrac14\\sin^2 q + \\tfrac14\\cos^2 q` and couplings such as
:math:`\\cos q_1\\cos(q_1+q_2) + \\sin q_1\\sin(q_1+q_2)`, where the textbook writes :math:`\\tfrac13` and
:math:`\\cos q_2`.  Bounding the former is slower and looser, and the sector model has more
nonlinearities.  :func:`normalize` rewrites an expression exactly:

1. angle sums and double angles are expanded, tan becomes sin/cos, so every trigonometric factor is a
   sine or cosine of one coordinate or of a multiple k q with |k| > 2 (kept whole: its expansion, a
   polynomial of degree |k| with coefficients up to 2^|k|, would cancel catastrophically when evaluated);
2. the polynomial in those factors (and the other symbols) is reduced modulo
   :math:`\\sin^2 q_k + \\cos^2 q_k - 1` (a Groebner basis, so the remainder is unique);
3. the result goes back to CasADi with every rational coefficient kept exact: a coefficient p/q with q
   not a power of two is written as a product by p divided by q, never as a rounded constant.

Equal trigonometric polynomials get the same canonical form, so the two ways of writing T give the same
M and N.  Expressions with other functions (sqrt, exp ...) are normalized in their trigonometric part;
an expression sympy cannot represent is returned unchanged.
"""

from __future__ import annotations

import logging

import casadi as ca
import sympy as sp

from .proofs import NotSymbolicError, to_sympy

log = logging.getLogger(__name__)


def _expand(e: sp.Expr) -> sp.Expr:
    """Products and powers multiplied out, but exp(a + b) and (a b)^k left alone: expanding inside a
    transcendental function changes nothing trigonometric and can create huge factors."""
    return sp.expand(e, power_exp=False, power_base=False, log=False)


#: integer multiples k q with 2 <= |k| <= MAX_MULTIPLE are expanded (sin 2q = 2 sin q cos q); larger ones stay
#: atoms: the expansion of sin(k q) is a polynomial of degree |k| in sin q, cos q whose coefficients (up to
#: ~2^|k|) cancel catastrophically in floating point (cos 60q: coefficients near 1e23 for a value <= 1)
MAX_MULTIPLE = 2


def _sin_cos_of(arg: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """(sin arg, cos arg) with the angle sums and the small multiples of ``arg`` expanded."""
    terms = sp.Add.make_args(sp.expand(arg))
    if len(terms) > 1:
        s1, c1 = _sin_cos_of(terms[0])
        s2, c2 = _sin_cos_of(sp.Add(*terms[1:]))
        return s1 * c2 + c1 * s2, c1 * c2 - s1 * s2
    t = terms[0]
    k, rest = t.as_coeff_Mul()
    if k.is_Integer and k < 0:
        s, c = _sin_cos_of(-t)
        return -s, c
    if k.is_Integer and 2 <= k <= MAX_MULTIPLE and rest != 1:
        s, c = _sin_cos_of((k - 1) * rest)
        s1, c1 = _sin_cos_of(rest)
        return s * c1 + c * s1, c * c1 - s * s1
    return sp.sin(t), sp.cos(t)


def _expand_angles(e: sp.Expr) -> sp.Expr:
    """Every sine and cosine of ``e`` written in sines and cosines of single angles (:func:`_sin_cos_of`):
    sympy's expand_trig without the expansion of large multiples."""
    if isinstance(e, (sp.sin, sp.cos)):
        s, c = _sin_cos_of(_expand_angles(e.args[0]))
        return s if isinstance(e, sp.sin) else c
    if e.args:
        return e.func(*[_expand_angles(a) for a in e.args])
    return e


def _reduce_trig(p: sp.Expr) -> sp.Expr:
    """Angles expanded (:func:`_expand_angles`), then the remainder modulo sin^2 + cos^2 - 1 of every angle
    (p a polynomial in them)."""
    e = _expand(_expand_angles(p.replace(sp.tan, lambda t: sp.sin(t) / sp.cos(t))))
    args = sorted({f.args[0] for f in e.atoms(sp.sin, sp.cos)}, key=sp.default_sort_key)
    if not args:
        return e
    num, den = sp.fraction(sp.together(e))
    if den.free_symbols or den.atoms(sp.sin, sp.cos):
        return e                              # a rational function: leave the trig part as expanded
    gens = [g for t in args for g in (sp.sin(t), sp.cos(t))]
    rules = [sp.sin(t) ** 2 + sp.cos(t) ** 2 - 1 for t in args]
    if _non_polynomial(num, args):
        return e                              # other transcendental factors: only the expansion is applied
    others = sorted(num.free_symbols, key=sp.default_sort_key)
    _, rem = sp.reduced(_expand(num), rules, *gens, *others, order="lex")
    return _expand(rem) / den


def _non_polynomial(num: sp.Expr, args) -> bool:
    """True when ``num`` is not a polynomial in sin/cos of ``args`` and the free symbols."""
    gens = [g for t in args for g in (sp.sin(t), sp.cos(t))] + sorted(num.free_symbols, key=sp.default_sort_key)
    try:
        sp.Poly(num, *gens)
    except sp.PolynomialError:
        return True
    return False


def from_sympy(e: sp.Expr, symbols: dict[sp.Symbol, ca.SX]) -> ca.SX:
    """sympy -> SX, rational coefficients exact (p * term / q when q is not a power of two).

    Parameters
    ----------
    e : sympy.Expr
        A sympy expression of rationals, symbols, + * powers and sin, cos, exp, log, atan, sinh, cosh, tanh, asin,
        acos, Abs.
    symbols : dict of sympy.Symbol to casadi.SX
        The CasADi symbol of each sympy symbol in ``e``.

    Returns
    -------
    casadi.SX (1, 1)
        The same function; sums and products in sympy's sort order (deterministic), a coefficient p/q kept as
        ``p * term / q`` (never a rounded constant) when both fit in 53 bits.

    Raises
    ------
    NotSymbolicError
        When ``e`` holds a function outside the table above.
    """
    if e.is_Rational:
        return _rational(e)
    if e.is_Symbol:
        return symbols[e]
    if e.is_Add:
        out = ca.SX(0)
        for t in sorted(e.args, key=sp.default_sort_key):
            out = out + from_sympy(t, symbols)
        return out
    if e.is_Mul:
        coef, rest = e.as_coeff_Mul()
        body = ca.SX(1)
        for t in sorted(sp.Mul.make_args(rest), key=sp.default_sort_key):
            body = body * from_sympy(t, symbols)
        return _scale(coef, body)
    if e.is_Pow:
        b, x = e.args
        if x.is_Integer:
            k = int(x)
            base = from_sympy(b, symbols)
            return base ** k if k > 0 else 1 / base ** (-k)
        return from_sympy(b, symbols) ** from_sympy(x, symbols)
    table = {sp.sin: ca.sin, sp.cos: ca.cos, sp.exp: ca.exp, sp.log: ca.log, sp.atan: ca.atan, sp.sinh: ca.sinh,
             sp.cosh: ca.cosh, sp.tanh: ca.tanh, sp.asin: ca.asin, sp.acos: ca.acos, sp.Abs: ca.fabs}
    for f, g in table.items():
        if isinstance(e, f):
            return g(from_sympy(e.args[0], symbols))
    raise NotSymbolicError(f"cannot write {e.func} back as a CasADi expression")


def _rational(r: sp.Rational) -> ca.SX:
    """A lone rational constant: exact when the denominator is a power of two, else correctly rounded (as
    CasADi folds constants anyway); coefficients of non-constant terms go through :func:`_scale`."""
    return ca.SX(int(r.p) / int(r.q))


def _scale(coef: sp.Expr, body: ca.SX) -> ca.SX:
    if coef == 1:
        return body
    if coef.is_Rational:
        p, q = int(coef.p), int(coef.q)
        if abs(p) < 2 ** 53 and abs(q) < 2 ** 53:
            num = body if p == 1 else (-body if p == -1 else float(p) * body)
            return num if q == 1 else num / float(q)
    return from_sympy(coef, {}) * body


def normalize(expr: ca.SX) -> ca.SX:
    """The canonical form of every entry of ``expr`` (see the module docstring); unchanged on failure.

    Parameters
    ----------
    expr : casadi.SX
        A matrix (any shape) of expressions.

    Returns
    -------
    casadi.SX
        Of the same shape: each non-constant entry replaced by its canonical form (steps 1-3 of the module
        docstring), equal to it as a function; the input itself, unchanged, when an entry cannot be represented
        (logged at INFO).
    """
    x = ca.SX(expr)
    syms = list(ca.symvar(x))
    names = {s.element_hash(): sp.Symbol(f"s{k}", real=True) for k, s in enumerate(syms)}
    back = {names[s.element_hash()]: s for s in syms}
    out = ca.SX(x.shape[0], x.shape[1])
    try:
        for i in range(x.shape[0]):
            for j in range(x.shape[1]):
                if x[i, j].is_constant():
                    out[i, j] = x[i, j]
                    continue
                out[i, j] = from_sympy(_reduce_trig(to_sympy(x[i, j], names)), back)
    except (NotSymbolicError, sp.PolynomialError, RecursionError) as err:
        log.info("trigonometric normalization skipped: %s", err)
        return x
    return out
