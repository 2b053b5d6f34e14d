"""Readable printing of matrices: numbers, and CasADi expressions in the user's symbol names.

CasADi prints a shared subexpression as ``@1=...`` walls.  :func:`format_expressions` walks the
expression graph instead and writes infix text with minimal parentheses, naming a subexpression
``w1, w2, ...`` once when it is used more than once and is not short, so that a 3-DOF inertia matrix
reads like a textbook.  Printing only: nothing here changes an expression.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

_BIN = {"OP_ADD": ("+", 1), "OP_SUB": ("-", 1), "OP_MUL": ("*", 2), "OP_DIV": ("/", 2)}
_FUN = {"OP_SIN": "sin", "OP_COS": "cos", "OP_TAN": "tan", "OP_EXP": "exp", "OP_LOG": "log", "OP_SQRT": "sqrt",
        "OP_ATAN": "atan", "OP_ASIN": "asin", "OP_ACOS": "acos", "OP_TANH": "tanh", "OP_SINH": "sinh",
        "OP_COSH": "cosh", "OP_FABS": "abs", "OP_SIGN": "sign", "OP_FLOOR": "floor", "OP_CEIL": "ceil",
        "OP_EXPM1": "expm1", "OP_LOG1P": "log1p", "OP_ASINH": "asinh", "OP_ACOSH": "acosh", "OP_ATANH": "atanh",
        "OP_ERF": "erf", "OP_ERFINV": "erfinv"}
_FUN2 = {"OP_FMIN": "fmin", "OP_FMAX": "fmax", "OP_ATAN2": "atan2", "OP_HYPOT": "hypot", "OP_FMOD": "fmod",
         "OP_REMAINDER": "remainder", "OP_COPYSIGN": "copysign"}
_CMP = {"OP_LT": "<", "OP_LE": "<=", "OP_EQ": "==", "OP_NE": "!=", "OP_AND": "&&", "OP_OR": "||"}
_NAMES = {int(getattr(ca, k)): k for k in dir(ca) if k.startswith("OP_")}
#: a repeated subexpression longer than this many characters gets a name
NAME_ABOVE = 24


def _num(v: float) -> str:
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return f"{v:.6g}"


class _Printer:
    def __init__(self, exprs: Sequence[ca.SX], prefix: str = "w") -> None:
        self.prefix = prefix
        self.uses: dict[int, int] = {}
        self.nodes: dict[int, ca.SX] = {}
        self.order: list[int] = []
        for e in exprs:
            self._count(e)
        self.text: dict[int, tuple[str, int]] = {}
        self.named: dict[int, str] = {}
        self.defs: list[tuple[str, str]] = []

    def _count(self, e: ca.SX) -> None:
        stack = [e]
        while stack:
            x = stack.pop()
            h = x.element_hash()
            self.uses[h] = self.uses.get(h, 0) + 1
            if h in self.nodes:
                continue
            self.nodes[h] = x
            if not (x.is_symbolic() or x.is_constant()):
                stack.extend(x.dep(i) for i in range(x.n_dep()))

    def render(self, e: ca.SX) -> str:
        return self._text(e)[0]

    def _text(self, e: ca.SX) -> tuple[str, int]:
        h = e.element_hash()
        if h in self.named:
            return self.named[h], 9
        if h in self.text:
            return self.text[h]
        # post-order without recursion limits: render the children first
        stack = [(e, False)]
        while stack:
            x, done = stack.pop()
            hx = x.element_hash()
            if hx in self.text or hx in self.named:
                continue
            if done or x.is_symbolic() or x.is_constant():
                self.text[hx] = self._node(x)
                self._maybe_name(x)
            else:
                stack.append((x, True))
                stack.extend((x.dep(i), False) for i in range(x.n_dep()))
        return self.named.get(h) and (self.named[h], 9) or self.text[h]

    def _maybe_name(self, x: ca.SX) -> None:
        h = x.element_hash()
        s, _ = self.text[h]
        if self.uses.get(h, 0) > 1 and len(s) > NAME_ABOVE and not (x.is_symbolic() or x.is_constant()):
            nm = f"{self.prefix}{len(self.defs) + 1}"
            self.defs.append((nm, s))
            self.named[h] = nm

    def _child(self, x: ca.SX, prec: int, right: bool = False) -> str:
        s, p = self._text(x)
        return f"({s})" if p < prec or (right and p == prec) else s

    def _node(self, x: ca.SX) -> tuple[str, int]:
        if x.is_symbolic():
            return x.name(), 9
        if x.is_constant():
            v = float(x)
            return (_num(v), 9) if v >= 0 else (_num(v), 3)
        op = _NAMES.get(x.op(), f"op{x.op()}")
        d = [x.dep(i) for i in range(x.n_dep())]
        if op in _BIN:
            sym, p = _BIN[op]
            return f"{self._child(d[0], p)} {sym} {self._child(d[1], p, right=sym in '-/')}", p
        if op == "OP_NEG":
            return f"-{self._child(d[0], 3)}", 3
        if op == "OP_TWICE":
            return f"2*{self._child(d[0], 2, right=True)}", 2
        if op == "OP_INV":
            return f"1/{self._child(d[0], 2, right=True)}", 2
        if op == "OP_SQ":
            return f"{self._child(d[0], 5)}^2", 4
        if op in ("OP_CONSTPOW", "OP_POW"):
            return f"{self._child(d[0], 5)}^{self._child(d[1], 5)}", 4
        if op in _FUN:
            return f"{_FUN[op]}({self._text(d[0])[0]})", 9
        if op in _FUN2:
            return f"{_FUN2[op]}({self._text(d[0])[0]}, {self._text(d[1])[0]})", 9
        if op in _CMP:
            return f"{self._child(d[0], 1)} {_CMP[op]} {self._child(d[1], 1)}", 0
        if op == "OP_NOT":
            return f"!{self._child(d[0], 5)}", 3
        if op == "OP_IF_ELSE_ZERO":
            return f"({self._text(d[0])[0]} ? {self._text(d[1])[0]} : 0)", 9
        return f"{op.lower()[3:]}({', '.join(self._text(c)[0] for c in d)})", 9


def format_expressions(exprs: Sequence[ca.SX]) -> tuple[list[str], list[tuple[str, str]]]:
    """Infix text of scalar SX expressions sharing named intermediates: (texts, [(name, definition)]).

    Parameters
    ----------
    exprs : sequence of casadi.SX (1, 1)
        The expressions, printed with the symbols' own names.

    Returns
    -------
    tuple of (list of str, list of (str, str))
        One infix text per expression, and the ``(name, definition)`` of every repeated long subexpression they
        use (``w1``, ``w2``, ...), a definition using only earlier names.
    """
    pr = _Printer(exprs)
    texts = [pr.render(e) for e in exprs]
    return texts, pr.defs


def graph_text(e: ca.SX) -> str:
    """The graph text of one scalar expression, self-contained: its named subexpressions defined after it,
    ``TEXT where w1 = ...; w2 = ...`` (no simplification; :func:`standalone_text` is the readable form).

    Parameters
    ----------
    e : casadi.SX (1, 1)
        A scalar expression.

    Returns
    -------
    str
        Its infix text, with ``" where name = definition; ..."`` appended when subexpressions are named (the
        prefix chosen by :func:`_free_prefix` so that no name clashes with a symbol of ``e``).
    """
    e = ca.SX(e)
    pr = _Printer([e], _free_prefix(e))
    text = pr.render(e)
    return text + (" where " + "; ".join(f"{nm} = {s}" for nm, s in pr.defs) if pr.defs else "")


def quotient_label(num: ca.SX, x: ca.SX, text: str | None = None) -> str:
    """``[num]/x`` with the numerator's text (``text``, else :func:`graph_text`) and its definitions after.

    Parameters
    ----------
    num : casadi.SX (1, 1)
        The numerator.
    x : casadi.SX (1, 1)
        The divisor symbol.
    text : str or None
        The numerator's text, with its own ``" where ..."`` tail if any; None computes :func:`graph_text`.

    Returns
    -------
    str
        ``[head]/x``, and the numerator's ``where`` definitions after it.
    """
    head, sep, tail = (graph_text(num) if text is None else text).partition(" where ")
    return f"[{head}]/{x}" + (f" where {tail}" if sep else "")


def display_expressions(exprs: Sequence[ca.SX], velocities: Sequence[ca.SX] = ()
                        ) -> tuple[list[str], list[tuple[str, str]]]:
    """Display texts of scalar SX expressions and the definitions of the names they use.

    The textbook form of :func:`lmict.symbolic.text.entries.readable` (decimals, like terms merged, each text
    proved equal to its entry; no names to define) when it succeeds, else the graph text of
    :func:`format_expressions` with its ``w1, w2, ...`` and their definitions.

    Parameters
    ----------
    exprs : sequence of casadi.SX
        Scalar expressions.
    velocities : sequence of casadi.SX, optional
        Symbols by whose monomials the textbook form groups terms.

    Returns
    -------
    tuple of (list of str, list of (str, str))
        The texts, and the (name, definition) pairs the texts use (empty for the textbook form).
    """
    from .entries import readable

    texts = readable(list(exprs), list(velocities)) if len(exprs) else []
    if texts is not None:
        return texts, []
    return format_expressions(exprs)


def _rebuild(e: ca.SX, repl: dict[int, ca.SX]) -> ca.SX:
    """``e`` with the nodes keyed (by element hash) in ``repl`` replaced, the same operations elsewhere."""
    done: dict[int, ca.SX] = {}
    stack = [(e, False)]
    while stack:
        x, ready = stack.pop()
        h = x.element_hash()
        if h in done:
            continue
        if h in repl:
            done[h] = repl[h]
        elif x.is_symbolic() or x.is_constant():
            done[h] = x
        elif not ready:
            stack.append((x, True))
            stack.extend((x.dep(i), False) for i in range(x.n_dep()))
        else:
            d = [done[x.dep(i).element_hash()] for i in range(x.n_dep())]
            done[h] = ca.SX.unary(x.op(), d[0]) if len(d) == 1 else ca.SX.binary(x.op(), d[0], d[1])
    return done[e.element_hash()]


def _free_prefix(e: ca.SX) -> str:
    """A name prefix ``w`` (else ``v``, ``s``, ...) that no symbol of ``e`` uses followed by digits."""
    names = {v.name() for v in ca.symvar(e)}
    for pre in ("w", "v", "s", "c", "t"):
        if not any(re.fullmatch(rf"{pre}\d+", n) for n in names):
            return pre
    return "sub_w"


def standalone_text(e: ca.SX, velocities: Sequence[ca.SX] = ()) -> str:
    """One self-contained display text of a scalar expression: every symbol in it is a symbol of ``e``.

    The textbook form (:func:`lmict.symbolic.text.entries.readable`: decimals, like terms merged, proved equal)
    when it succeeds; else the graph text with each repeated long subexpression named once and defined
    after the text, ``TEXT where w1 = ...; w2 = ...`` (a definition uses only earlier names), each part
    in textbook form where that succeeds.

    Parameters
    ----------
    e : casadi.SX (1, 1)
        A scalar expression.
    velocities : sequence of casadi.SX (1, 1)
        The velocity symbols whose monomials group the textbook form (empty: no grouping).

    Returns
    -------
    str
        The text; every name in it is a symbol of ``e`` or defined in its ``where`` tail.
    """
    from .entries import readable

    e = ca.SX(e)
    vel = list(velocities)
    shown = readable([e], vel)
    if shown is not None:
        return shown[0]
    pr = _Printer([e], _free_prefix(e))
    text = pr.render(e)
    if not pr.defs:
        return text
    nodes = {h: pr.nodes[h] for h in pr.named}
    syms = {h: ca.SX.sym(nm) for h, nm in pr.named.items()}

    def part(x: ca.SX, fallback: str) -> str:
        h = x.element_hash()
        r = readable([_rebuild(x, {k: v for k, v in syms.items() if k != h})], vel)
        return fallback if r is None else r[0]

    body = part(e, text)
    defs = [f"{nm} = {part(nodes[h], s)}" for (h, nm), (_, s) in zip(pr.named.items(), pr.defs, strict=True)]
    return f"{body} where " + "; ".join(defs)


def nonlinearity_texts(z: Sequence[Any], ebar: ca.SX) -> list[str]:
    """Self-contained display texts of the nonlinearities z_j of a sector model (what files and printouts quote).

    A quotient :math:`z = \\mathrm{num}/\\bar e_k` (a removable singularity at 0) is written
    ``[num]/e_k`` with the numerator displayed; any other z_j its expression; each by
    :func:`standalone_text` (grouped by the error rates, the second half of ``ebar``), so that every
    symbol of a text is a state, a parameter, a function or a name the same text defines.

    Parameters
    ----------
    z : sequence of Nonlinearity
        The nonlinearities (``numerator``, ``var``, ``expr`` as in
        :class:`lmict.symbolic.sector.factorization.Nonlinearity`).
    ebar : casadi.SX
        The error state (2n x 1).

    Returns
    -------
    list of str
        One text per z_j.
    """
    n2 = ebar.numel()
    rates = [ebar[i] for i in range(n2 // 2, n2)]
    out = []
    for zj in z:
        if zj.numerator is not None and zj.var is not None:
            out.append(quotient_label(zj.numerator, ebar[zj.var], standalone_text(zj.numerator, rates)))
        else:
            out.append(standalone_text(zj.expr, rates))
    return out


def format_definitions(defs: Sequence[tuple[str, str]], indent: str = "    ") -> str:
    """``where`` and one ``name = definition`` line per pair ("" when there are none).

    Parameters
    ----------
    defs : sequence of (str, str)
        ``(name, definition)`` pairs, as :func:`format_expressions` gives them.
    indent : str
        The prefix of each definition line.

    Returns
    -------
    str
        ``"\\n  where\\n"`` followed by one ``indent + "name = definition"`` line per pair, or ``""`` for
        none.
    """
    if not defs:
        return ""
    return "\n  where\n" + "\n".join(f"{indent}{nm} = {s}" for nm, s in defs)


def format_matrix(name: str, a: np.ndarray | ca.SX | ca.DM, digits: int = 4,
                  velocities: Sequence[ca.SX] | None = None) -> str:
    """``name =`` and the rows of a numeric or symbolic matrix, columns aligned.

    Symbolic matrices print with the symbols' own names; repeated long subexpressions are defined once
    below the matrix as ``where w1 = ...``.  With ``velocities`` the entries print in textbook form
    (angle sums recombined, grouped by velocity monomial; :func:`lmict.symbolic.text.entries.readable`, each
    rewriting proved equal) when that succeeds.

    Parameters
    ----------
    name : str
        The matrix's name, printed as ``name =``.
    a : ndarray or casadi.SX or casadi.DM
        The matrix (a 1-D array prints as one row).
    digits : int
        Significant digits of a numeric entry.
    velocities : sequence of casadi.SX (1, 1), or None
        For a symbolic matrix: the velocities of the textbook form (:func:`display_expressions`); None prints the
        graph text of :func:`format_expressions`.

    Returns
    -------
    str
        ``name =`` and the rows indented four spaces, columns right-aligned (one ``[i,j] entry`` per line when
        the columns would be wider than 100 characters), then the definitions of :func:`format_definitions`.
    """
    defs: list[tuple[str, str]] = []
    if isinstance(a, ca.SX):
        cells = [a[i, j] for i in range(a.size1()) for j in range(a.size2())]
        if velocities is not None:
            texts, defs = display_expressions(cells, velocities)
        else:
            texts, defs = format_expressions(cells)
        rows = [texts[i * a.size2():(i + 1) * a.size2()] for i in range(a.size1())]
    else:
        arr = np.atleast_2d(np.asarray(a, dtype=float))
        rows = [[f"{v:.{digits}g}" for v in row] for row in arr]
    width = [max((len(r[j]) for r in rows), default=1) for j in range(len(rows[0]) if rows else 0)]
    if sum(width) > 100:          # long entries: one per line
        body = "\n".join(f"    [{i},{j}] {s}" for i, r in enumerate(rows) for j, s in enumerate(r))
    else:
        body = "\n".join("    " + "  ".join(s.rjust(w) for s, w in zip(r, width, strict=True)) for r in rows)
    return f"{name} =\n{body}" + format_definitions(defs)
