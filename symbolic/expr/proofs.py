"""Symbolic proofs of identities between CasADi expressions, and rigorous bounds of what is left.

A user-given factorization :math:`A(z(\\bar e))\\bar e + B(z(\\bar e))u` must reproduce the error
dynamics (10) *as functions*, which samples can refute but never establish.  Here:

* :func:`to_sympy` converts an SX expression to sympy with every float constant as the exact rational
  it is (so the identity is about the model lmict actually uses, float parameters and all);
* :func:`canonical` writes a trigonometric-rational expression as P/Q in the generators
  :math:`\\sin\\bar e_k, \\cos\\bar e_k` (after tan -> sin/cos and the angle-sum formulas) and the other
  symbols, with P reduced modulo :math:`\\sin^2 + \\cos^2 - 1`.  The ideal is prime and the generators of
  different angles are independent, so the reduced P is 0 **if and only if** the expression vanishes
  identically: :func:`is_identically_zero` is a proof either way;
* :func:`sup_abs` bounds :math:`|P/Q|` over a box rigorously with python-flint ``arb`` balls (exact
  rational constants, bisection), treating a plain-symbol factor of Q whose zero P shares by the mean
  value theorem.  It is used when float constants leave a residual of order 1e-16 that the LMI shift
  must then cover.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from fractions import Fraction
from typing import Any

import casadi as ca
import sympy as sp

from ..errors import FactorizationError

log = logging.getLogger(__name__)

_OPS: dict[int, str] = {int(getattr(ca, k)): k for k in dir(ca) if k.startswith("OP_")}
_UNARY = {"OP_SIN": sp.sin, "OP_COS": sp.cos, "OP_TAN": sp.tan, "OP_EXP": sp.exp, "OP_LOG": sp.log,
          "OP_SQRT": sp.sqrt, "OP_ATAN": sp.atan, "OP_ASIN": sp.asin, "OP_ACOS": sp.acos, "OP_TANH": sp.tanh,
          "OP_SINH": sp.sinh, "OP_COSH": sp.cosh, "OP_FABS": sp.Abs}


class NotSymbolicError(FactorizationError):
    """An expression uses an operation the symbolic proof cannot represent."""


def fold_graph(root: ca.SX, leaf: Callable[[ca.SX], Any], node: Callable[[ca.SX, list], Any],
               memo: dict[int, Any] | None = None) -> Any:
    """The value of an SX scalar graph computed bottom-up, each node once (iteratively: no recursion limit).

    ``leaf(x)`` gives the value of a node that is not descended into (None: descend); ``node(x, values)``
    combines the values of x's operands.  ``memo`` (element hash -> value) may hold values given in advance
    and collects every value computed.

    Parameters
    ----------
    root : casadi.SX (1, 1)
        The scalar graph to fold.
    leaf : callable
        ``leaf(x) -> value or None``: the value of node ``x`` without looking at its operands, or None to descend.
        Called once per distinct node reached; may raise to refuse a node.
    node : callable
        ``node(x, values) -> value``: the value of an operation node from its operands' values, in operand order.
    memo : dict of int to Any, or None
        Element hash -> value, read first and filled with every value computed; None starts empty.

    Returns
    -------
    Any
        The value of ``root``.
    """
    memo = {} if memo is None else memo
    stack = [(ca.SX(root), False)]
    while stack:
        x, ready = stack.pop()
        h = x.element_hash()
        if h in memo:
            continue
        if not ready:
            v = leaf(x)
            if v is not None:
                memo[h] = v
                continue
            stack.append((x, True))
            stack.extend((k, False) for k in (x.dep(i) for i in range(x.n_dep())) if k.element_hash() not in memo)
            continue
        memo[h] = node(x, [memo[x.dep(i).element_hash()] for i in range(x.n_dep())])
    return memo[ca.SX(root).element_hash()]


def to_sympy(expr: ca.SX, symbols: Mapping[int, sp.Symbol], replace: Mapping[int, sp.Expr] | None = None
             ) -> sp.Expr:
    """SX scalar -> sympy, constants exact.  ``symbols`` maps SX symbol element hashes to sympy symbols;
    ``replace`` maps element hashes of SX nodes to sympy expressions that stand for them.

    Parameters
    ----------
    expr : casadi.SX (1, 1)
        The scalar expression.
    symbols : mapping of int to sympy.Symbol
        Element hash of each SX symbol that may occur -> its sympy symbol.
    replace : mapping of int to sympy.Expr, or None
        Element hash of an SX node -> the sympy expression that stands for it (a nonlinearity's symbol); None
        replaces nothing.

    Returns
    -------
    sympy.Expr
        The same function, every float constant as the exact rational of its bits.

    Raises
    ------
    NotSymbolicError
        When a symbol is in neither mapping, a constant is infinite or NaN, or an operation has no sympy image
        (raised from the leaf and node rules).
    """

    def leaf(x: ca.SX) -> sp.Expr | None:
        if x.is_symbolic():
            h = x.element_hash()
            if h not in symbols:
                raise NotSymbolicError(f"symbol {x.name()!r} is neither an error coordinate nor a known nonlinearity")
            return symbols[h]
        if x.is_constant():
            v = float(x)
            if not math.isfinite(v):
                raise NotSymbolicError(f"non-finite constant {v} in an expression")
            return sp.Rational(Fraction(v).numerator, Fraction(v).denominator)
        return None

    return fold_graph(expr, leaf, lambda x, a: _node(_OPS.get(x.op(), str(x.op())), a, x), dict(replace or {}))


def _node(op: str, a: list[sp.Expr], x: ca.SX) -> sp.Expr:
    if op == "OP_ADD":
        return a[0] + a[1]
    if op == "OP_SUB":
        return a[0] - a[1]
    if op == "OP_MUL":
        return a[0] * a[1]
    if op == "OP_DIV":
        return a[0] / a[1]
    if op == "OP_NEG":
        return -a[0]
    if op == "OP_TWICE":
        return 2 * a[0]
    if op == "OP_INV":
        return 1 / a[0]
    if op == "OP_SQ":
        return a[0] ** 2
    if op in ("OP_CONSTPOW", "OP_POW"):
        return a[0] ** a[1]
    if op in _UNARY:
        return _UNARY[op](a[0])
    raise NotSymbolicError(f"operation {op} is not supported by the symbolic proof of a factorization")


def canonical(expr: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """(P, Q) with expr = P/Q, tan/sec/csc rewritten in sin, cos, angle sums expanded, P reduced modulo
    sin^2 + cos^2 - 1 for every angle that appears.

    Parameters
    ----------
    expr : sympy.Expr
        A rational expression in symbols and sin, cos, tan (sec, csc) of their combinations.

    Returns
    -------
    tuple of sympy.Expr
        ``(P, Q)`` with ``expr = P / Q`` as functions; ``P`` is the unique remainder modulo the Pythagorean
        identities, so ``P == 0`` proves ``expr`` identically zero (where ``Q`` does not vanish).

    Raises
    ------
    NotSymbolicError
        From the reduction, when the numerator has transcendental factors other than sin and cos (no canonical
        form, hence no proof).
    """
    e = expr.replace(sp.tan, lambda t: sp.sin(t) / sp.cos(t))
    e = sp.expand_trig(e)
    num, den = sp.fraction(sp.together(e))
    num = sp.expand(num, power_exp=False, power_base=False, log=False)
    den = sp.expand(den, power_exp=False, power_base=False, log=False)
    trig = sorted({f.args[0] for f in (num.atoms(sp.sin) | num.atoms(sp.cos) | den.atoms(sp.sin) | den.atoms(sp.cos))},
                  key=sp.default_sort_key)
    if trig:
        rules = [sp.sin(t) ** 2 + sp.cos(t) ** 2 - 1 for t in trig]
        gens = [g for t in trig for g in (sp.sin(t), sp.cos(t))]
        num = _reduce(num, rules, gens)
    return num, den


def _reduce(p: sp.Expr, rules: list[sp.Expr], gens: list[sp.Expr]) -> sp.Expr:
    """Remainder of p modulo the trig identities (s_k^2 -> 1 - c_k^2: the leading terms s_k^2 are coprime,
    so the rules form a Groebner basis and the remainder is unique)."""
    others = sorted(p.free_symbols, key=sp.default_sort_key)
    try:
        poly = sp.Poly(p, *gens, *others) if (gens or others) else None
    except sp.PolynomialError as err:      # other transcendental factors: no canonical form, no proof
        raise NotSymbolicError(f"no canonical form for {sp.sstr(p)[:120]}: {err}") from None
    if poly is None:
        return p
    _, rem = sp.reduced(poly.as_expr(), rules, *gens, *others, order="lex")
    return sp.expand(rem, power_exp=False, power_base=False, log=False)


def is_identically_zero(expr: sp.Expr) -> bool:
    """True iff the trigonometric-rational expression vanishes identically (see :func:`canonical`).

    Parameters
    ----------
    expr : sympy.Expr
        A trigonometric-rational expression, as for :func:`canonical`.

    Returns
    -------
    bool
        True when the canonical numerator is 0 (a proof); False when it is not (the expression is not identically
        zero).

    Raises
    ------
    NotSymbolicError
        From :func:`canonical`, when no canonical form exists.
    """
    num, _ = canonical(expr)
    return num == 0


# ------------------------------------------------------------------------------ rigorous bounds
def _arb(v: sp.Expr, env: Mapping[sp.Symbol, object]):
    import flint

    if v.is_Rational:
        return flint.arb(int(v.p)) / int(v.q)
    if v.is_Symbol:
        return env[v]
    if v.is_Add:
        out = flint.arb(0)
        for t in v.args:
            out += _arb(t, env)
        return out
    if v.is_Mul:
        out = flint.arb(1)
        for t in v.args:
            out *= _arb(t, env)
        return out
    if v.is_Pow:
        b, ex = v.args
        if ex.is_Integer:
            base = _arb(b, env)
            k = int(ex)
            return base ** k if k >= 0 else 1 / base ** (-k)
        return _arb(b, env) ** _arb(ex, env)
    funcs = {sp.sin: "sin", sp.cos: "cos", sp.exp: "exp", sp.log: "log", sp.atan: "atan", sp.sinh: "sinh",
             sp.cosh: "cosh", sp.tanh: "tanh", sp.asin: "asin", sp.acos: "acos"}
    for f, name in funcs.items():
        if isinstance(v, f):
            return getattr(_arb(v.args[0], env), name)()
    if isinstance(v, sp.Abs):
        return abs(_arb(v.args[0], env))
    if v is sp.pi:
        import flint as fl

        return fl.arb.pi()
    raise NotSymbolicError(f"cannot evaluate {v.func} in ball arithmetic")


def _ball(lo: float, hi: float):
    import flint

    return flint.arb(lo).union(flint.arb(hi))


def _upper_abs(b) -> float:
    """A float >= |b| for every point of the ball (inf when the ball is not finite)."""
    if not b.is_finite():
        return math.inf
    m = abs(float(b.mid())) + float(b.rad())
    return math.nextafter(math.nextafter(m, math.inf), math.inf)


def sup_abs(num: sp.Expr, den: sp.Expr, symbols: Sequence[sp.Symbol], lower: Sequence[float],
            upper: Sequence[float], *, target: float = 0.0, max_boxes: int = 4096, prec: int = 128) -> float:
    """A rigorous upper bound of :math:`|P/Q|` over the box (bisection with ``arb`` balls).

    Where a sub-box straddles the zero of a symbol x that divides Q while P vanishes at x = 0, the mean
    value theorem bounds :math:`P/x` by :math:`\\partial P/\\partial x` over the sub-box.  Stops when the
    bound is below ``target`` or the budget is spent; returns ``inf`` when Q cannot be bounded away from 0.

    Parameters
    ----------
    num, den : sympy.Expr
        Numerator P and denominator Q of the quotient.
    symbols : sequence of sympy.Symbol
        The variables of the box, in the order of ``lower`` and ``upper``.
    lower, upper : sequence of float
        The box, one interval per symbol (finite).
    target : float
        A sub-box whose bound is at most ``max(target, bound so far)`` is not split further; 0 splits until the
        budget.
    max_boxes : int
        The budget of evaluated sub-boxes.
    prec : int
        The working precision of the arb balls, in bits (restored on return).

    Returns
    -------
    float
        An upper bound of ``|P/Q|`` over the whole box, rounded up past the ball's radius; ``inf`` when Q (or a
        divisor that P does not vanish with) cannot be bounded away from 0 on some sub-box.
    """
    import flint

    old = flint.ctx.prec
    flint.ctx.prec = prec
    try:
        divisors = []
        q_rest = sp.factor_terms(den)
        for s in symbols:
            factors = list(sp.Mul.make_args(q_rest))
            if s in factors and canonical(num.subs(s, 0))[0] == 0:
                factors.remove(s)
                q_rest = sp.Mul(*factors)
                divisors.append((s, sp.diff(num, s)))
        boxes = [(list(lower), list(upper))]
        worst = 0.0
        n_eval = 0
        while boxes:
            lo, hi = boxes.pop()
            n_eval += 1
            env = {s: _ball(a, b) for s, a, b in zip(symbols, lo, hi, strict=True)}
            bound = _bound_box(num, q_rest, divisors, env, lo, hi, symbols)
            if bound <= max(target, worst) or n_eval >= max_boxes:
                worst = max(worst, bound)
                continue
            k = max(range(len(lo)), key=lambda i: hi[i] - lo[i])
            if hi[k] - lo[k] <= 1e-12 * max(1.0, abs(hi[k]), abs(lo[k])):
                worst = max(worst, bound)
                continue
            mid = 0.5 * (lo[k] + hi[k])
            boxes.append((lo[:k] + [mid] + lo[k + 1:], hi))
            boxes.append((lo, hi[:k] + [mid] + hi[k + 1:]))
        return worst
    finally:
        flint.ctx.prec = old


def _bound_box(num, q_rest, divisors, env, lo, hi, symbols) -> float:
    qb = _arb(q_rest, env)
    if qb.contains(0):
        return math.inf
    straddling = [(s, d) for s, d in divisors if lo[list(symbols).index(s)] <= 0 <= hi[list(symbols).index(s)]]
    plain = [s for s, _ in divisors if all(s is not t for t, _ in straddling)]
    val = None
    if len(straddling) == 1 and not plain:
        s, dnum = straddling[0]
        val = _arb(dnum, env) / qb
    elif not straddling:
        den_b = qb
        for s in plain:
            den_b = den_b * env[s]
        if den_b.contains(0):
            return math.inf
        val = _arb(num, env) / den_b
    if val is None:
        return math.inf
    return _upper_abs(val)
