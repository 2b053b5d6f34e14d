"""Taylor coefficients of an SX expression in one variable by truncated power-series arithmetic.

The safe form of a removable singularity :math:`z = \\mathrm{num}/x`
(:func:`lmict.symbolic.sector.factorization.quotient`) evaluates :math:`\\sum_{k=0}^{K} c_k x^k` near
:math:`x = 0`, with :math:`c_k = \\mathrm{num}_{k+1}`, the Taylor coefficients of the numerator at
:math:`x = 0`.  Repeated ``jacobian`` calls give them as large expressions (the quotient rule applied K + 1
times); when they depend on other symbols (the reference of a tracking law: :math:`q_d, \\dot q_d,
\\ddot q_{1d}`) the law evaluates those expressions at run time.

Here the numerator's instruction list is evaluated once on truncated series :math:`a(x) = \\sum_{k<L} a_k x^k`
whose coefficients are SX expressions of the other symbols, with the classical recurrences (exact in the
reals; Griewank & Walther, *Evaluating Derivatives*, ch. 13):

=================  ================================================================================
:math:`a \\pm b`    :math:`a_k \\pm b_k`
:math:`a b`         :math:`\\sum_{j \\le k} a_j b_{k-j}`
:math:`q = a / b`   :math:`q_k = (a_k - \\sum_{j=1}^{k} b_j q_{k-j}) / b_0`
sin, cos           :math:`k s_k = \\sum_{j=1}^{k} j a_j c_{k-j}`, :math:`k c_k = -\\sum_{j=1}^{k} j a_j s_{k-j}`
exp                :math:`k e_k = \\sum_{j=1}^{k} j a_j e_{k-j}`
=================  ================================================================================

(and their special cases: negation, squares, reciprocals, integer powers).  The sin and cos of the base
point :math:`a_0` are the same nodes as in the numerator itself, so a law that evaluates both shares them.
An operation without a recurrence here returns ``None``: the caller falls back to differentiation.
"""

from __future__ import annotations

import casadi as ca

_OP = {n: int(getattr(ca, n)) for n in dir(ca) if n.startswith("OP_")}
Series = list  # of ca.SX, length L


def _mul(a: Series, b: Series) -> Series:
    return [sum((a[j] * b[k - j] for j in range(k + 1)), ca.SX(0)) for k in range(len(a))]


def _div(a: Series, b: Series) -> Series:
    q: Series = []
    for k in range(len(a)):
        acc = a[k]
        for j in range(1, k + 1):
            acc = acc - b[j] * q[k - j]
        q.append(acc / b[0])
    return q


def _sin_cos(a: Series) -> tuple[Series, Series]:
    s, c = [ca.sin(a[0])], [ca.cos(a[0])]
    for k in range(1, len(a)):
        s.append(sum((j * a[j] * c[k - j] for j in range(1, k + 1)), ca.SX(0)) / k)
        c.append(-sum((j * a[j] * s[k - j] for j in range(1, k + 1)), ca.SX(0)) / k)
    return s, c


def _exp(a: Series) -> Series:
    e = [ca.exp(a[0])]
    for k in range(1, len(a)):
        e.append(sum((j * a[j] * e[k - j] for j in range(1, k + 1)), ca.SX(0)) / k)
    return e


def _int_pow(a: Series, p: int) -> Series | None:
    if p == 0:
        return [ca.SX(1)] + [ca.SX(0)] * (len(a) - 1)
    if p < 0:
        one = [ca.SX(1)] + [ca.SX(0)] * (len(a) - 1)
        r = _int_pow(a, -p)
        return None if r is None else _div(one, r)
    r = a
    for _ in range(p - 1):
        r = _mul(r, a)
    return r


def taylor_coefficients(expr: ca.SX, x: ca.SX, length: int) -> list[ca.SX] | None:
    """:math:`[e_0, \\dots, e_{L-1}]`: the Taylor coefficients of the scalar ``expr`` in the symbol ``x`` at 0, as
    SX of the other symbols, or ``None`` when the expression uses an operation without a series rule here.

    Parameters
    ----------
    expr : casadi.SX (1, 1)
        The scalar expression (the numerator of a quotient).
    x : casadi.SX (1, 1)
        The symbol of the expansion, at 0.
    length : int
        ``L``, the number of coefficients (``L >= 1``).

    Returns
    -------
    list of casadi.SX (1, 1), or None
        ``[e_0, ..., e_{L-1}]`` with ``expr = sum_k e_k x^k + O(x^L)``, each an SX of the other symbols (exact
        recurrences, no truncation error in the coefficients); None when an operation has no series rule here.
    """
    syms = ca.symvar(expr)
    zero = [ca.SX(0)] * (length - 1)
    if not syms:
        return [expr] + zero
    f = ca.Function("series_of", syms, [expr], {"cse": True})
    w: dict[int, Series] = {}
    out: Series | None = None
    for k in range(f.n_instructions()):
        op = int(f.instruction_id(k))
        o = f.instruction_output(k)
        i = f.instruction_input(k)
        if op == _OP["OP_INPUT"]:
            s = syms[int(i[0])]
            w[o[0]] = [ca.SX(0), ca.SX(1)] + zero[1:] if ca.is_equal(s, x) else [s] + zero
        elif op == _OP["OP_CONST"]:
            w[o[0]] = [ca.SX(float(f.instruction_constant(k)))] + zero
        elif op == _OP["OP_OUTPUT"]:
            out = w[i[0]]
        else:
            r = _apply(op, [w[v] for v in i if v >= 0], float(f.instruction_constant(k)))
            if r is None:
                return None
            w[o[0]] = r
    return out


def _apply(op: int, a: list[Series], const: float) -> Series | None:
    x = a[0]
    if op == _OP["OP_ADD"]:
        return [p + q for p, q in zip(x, a[1], strict=True)]
    if op == _OP["OP_SUB"]:
        return [p - q for p, q in zip(x, a[1], strict=True)]
    if op == _OP["OP_MUL"]:
        return _mul(x, a[1])
    if op == _OP["OP_DIV"]:
        return _div(x, a[1])
    if op == _OP["OP_NEG"]:
        return [-p for p in x]
    if op == _OP["OP_TWICE"]:
        return [2 * p for p in x]
    if op == _OP["OP_SQ"]:
        return _mul(x, x)
    if op == _OP["OP_INV"]:
        return _div([ca.SX(1)] + [ca.SX(0)] * (len(x) - 1), x)
    if op in (_OP["OP_SIN"], _OP["OP_COS"]):
        s, c = _sin_cos(x)
        return s if op == _OP["OP_SIN"] else c
    if op == _OP["OP_EXP"]:
        return _exp(x)
    if op in (_OP["OP_CONSTPOW"], _OP["OP_POW"]) and len(a) == 2:
        p = a[1]
        if all(ca.SX(c).is_zero() for c in p[1:]) and p[0].is_constant():
            v = float(p[0])
            if v == round(v) and abs(v) <= 16:
                return _int_pow(x, int(v))
        return None
    return None
