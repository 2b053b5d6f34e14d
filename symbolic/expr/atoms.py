"""Exact structure of CasADi expressions: structural identity and linear forms over atoms.

Two decisions of the sector model must be proofs, not samples: *this entry is constant* and *these
two entries are affine images of one nonlinearity*.  Both are decided here on the expression graph.

* :class:`Interner` gives every SX node a canonical integer: equal integers mean the same operation on
  the same children (the same symbol objects, constants with the same bits), hence the same function.
  No hashing is involved, so equal ids are a proof, and the work is linear in the graph.
* :func:`linear_form` writes an expression as :math:`\\beta + \\sum_t c_t\\,a_t(\\bar e)` with exact
  rational coefficients (:class:`fractions.Fraction`, from the graph's own float constants) over
  *atoms* :math:`a_t`, the maximal sub-expressions that are not a sum or a constant multiple.  A
  constant c divided by an expression X becomes :math:`c\\cdot(1/X)` with the atom :math:`1/X`.

An entry with no atom is constant (exactly :math:`\\beta`); entries sharing an atom are exact affine
images of one another.  Nothing else is concluded: a mathematically constant entry that is not
constant in the graph (:math:`\\sin^2 + \\cos^2`) stays an atom, which is sound (it is bounded like any
nonlinearity).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca

_OP_ADD, _OP_SUB, _OP_MUL, _OP_DIV = int(ca.OP_ADD), int(ca.OP_SUB), int(ca.OP_MUL), int(ca.OP_DIV)
_OP_NEG, _OP_TWICE, _OP_INV = int(ca.OP_NEG), int(ca.OP_TWICE), int(ca.OP_INV)


class Interner:
    """Canonical ids of SX nodes by structure (operation, constant bits, symbol identity, children)."""

    def __init__(self) -> None:
        self._table: dict[tuple, int] = {}
        self._memo: dict[int, int] = {}

    def _key(self, x: ca.SX) -> tuple:
        """The structural key of one node: a symbol's identity, a constant's bits, or (op, children's ids).
        """
        if x.is_symbolic():
            return ("sym", x.element_hash())
        if x.is_constant():
            v = float(x)
            return ("const", v if v == v else ("nan", x.element_hash()))
        return ("op", x.op(), *(self.id(x.dep(i)) for i in range(x.n_dep())))

    def id(self, x: ca.SX) -> int:
        """The canonical id of scalar ``x`` (iterative: deep graphs do not hit the recursion limit).

        Parameters
        ----------
        x : casadi.SX (1, 1)
            A scalar node of an expression graph.

        Returns
        -------
        int
            Its canonical id in this interner: two nodes get the same id exactly when they are the same operation on
            children with the same ids (the same symbol objects, constants with the same bits; a NaN constant is only
            equal to itself), so equal ids prove the two expressions are the same function.
        """
        h = x.element_hash()
        if h in self._memo:
            return self._memo[h]
        stack = [(x, False)]
        while stack:
            node, ready = stack.pop()
            nh = node.element_hash()
            if nh in self._memo:
                continue
            kids = [] if (node.is_symbolic() or node.is_constant()) else [node.dep(i) for i in range(node.n_dep())]
            if not ready and any(k.element_hash() not in self._memo for k in kids):
                stack.append((node, True))
                stack.extend((k, False) for k in kids)
                continue
            self._memo[nh] = self._table.setdefault(self._key(node), len(self._table))
        return self._memo[h]

    def equal(self, a: ca.SX, b: ca.SX) -> bool:
        """True only when a and b are the same expression (a proof of equality as functions).

        Parameters
        ----------
        a, b : casadi.SX (1, 1)
            Two scalar expressions.

        Returns
        -------
        bool
            True when their canonical ids agree (a proof); False says nothing (``sin^2 + cos^2`` and ``1`` differ).
        """
        return self.id(a) == self.id(b)


@dataclass
class LinearForm:
    """:math:`\\beta + \\sum_t c_t a_t` with exact coefficients; ``terms`` maps atom id -> (atom, c)."""

    beta: Fraction = Fraction(0)
    terms: dict[int, tuple[ca.SX, Fraction]] = field(default_factory=dict)

    def scaled(self, c: Fraction) -> LinearForm:
        """The form times an exact rational: :math:`c\\beta + \\sum_t c\\,c_t a_t`.

        Parameters
        ----------
        c : Fraction
            The factor (0 keeps the atoms, with coefficient 0).

        Returns
        -------
        LinearForm
            A new form; this one is unchanged.
        """
        return LinearForm(self.beta * c, {k: (a, v * c) for k, (a, v) in self.terms.items()})

    def plus(self, other: LinearForm) -> LinearForm:
        """The sum of two forms, coefficients of a shared atom added exactly; atoms whose sum is 0 are dropped.

        Parameters
        ----------
        other : LinearForm
            The form to add (over atom ids of the same :class:`Interner`).

        Returns
        -------
        LinearForm
            A new form; both operands are unchanged.
        """
        terms = dict(self.terms)
        for k, (a, v) in other.terms.items():
            old = terms.get(k)
            terms[k] = (a, v) if old is None else (old[0], old[1] + v)
        return LinearForm(self.beta + other.beta, {k: t for k, t in terms.items() if t[1] != 0})

    @property
    def is_constant(self) -> bool:
        """True when no atom is left: the expression is exactly the constant :attr:`beta`.
        """
        return not self.terms


def _const(x: ca.SX) -> Fraction | None:
    if not x.is_constant():
        return None
    v = float(x)
    return Fraction(v) if v == v and abs(v) != float("inf") else None


def linear_form(expr: ca.SX, interner: Interner) -> LinearForm:
    """The exact linear form of a scalar SX expression over its atoms (see the module docstring).

    Parameters
    ----------
    expr : casadi.SX (1, 1)
        A scalar expression.
    interner : Interner
        Gives the atoms their ids; use one interner for all the entries whose atoms are to be compared.

    Returns
    -------
    LinearForm
        :math:`\\beta + \\sum_t c_t a_t` equal to ``expr`` as a function, with the graph's own float
        constants as exact fractions (an infinite or NaN constant is an atom, not a coefficient).
    """
    x = ca.SX(expr)
    c = _const(x)
    if c is not None:
        return LinearForm(c, {})
    if x.is_symbolic():
        return _atom(x, interner)
    op = x.op()
    if op in (_OP_ADD, _OP_SUB):
        left, right = linear_form(x.dep(0), interner), linear_form(x.dep(1), interner)
        return left.plus(right if op == _OP_ADD else right.scaled(Fraction(-1)))
    if op == _OP_NEG:
        return linear_form(x.dep(0), interner).scaled(Fraction(-1))
    if op == _OP_TWICE:
        return linear_form(x.dep(0), interner).scaled(Fraction(2))
    if op == _OP_MUL:
        for k in (0, 1):
            ck = _const(x.dep(k))
            if ck is not None:
                return linear_form(x.dep(1 - k), interner).scaled(ck)
    if op == _OP_DIV:
        den = _const(x.dep(1))
        if den is not None and den != 0:
            return linear_form(x.dep(0), interner).scaled(1 / den)
        num = _const(x.dep(0))
        if num is not None:
            return _atom(1 / x.dep(1), interner, key=("inv", interner.id(x.dep(1)))).scaled(num)
    if op == _OP_INV:
        return _atom(x, interner, key=("inv", interner.id(x.dep(0))))
    return _atom(x, interner)


def _atom(x: ca.SX, interner: Interner, key: tuple | None = None) -> LinearForm:
    k = key if key is not None else ("node", interner.id(x))
    aid = interner._table.setdefault(("atom", *k), len(interner._table))
    return LinearForm(Fraction(0), {aid: (x, Fraction(1))})


def operations(expr: ca.SX) -> set[int]:
    """The CasADi op codes used anywhere in an expression graph (iterative walk).

    Parameters
    ----------
    expr : casadi.SX
        An expression of any shape (every entry is walked; an empty one has no operation).

    Returns
    -------
    set of int
        The op codes (``casadi.OP_SIN``, ...) of its operation nodes; symbols and constants contribute none.
    """
    seen: set[int] = set()
    ops: set[int] = set()
    stack = [ca.SX(e) for e in ca.vertsplit(ca.vec(ca.SX(expr)))] if ca.SX(expr).numel() else []
    while stack:
        x = stack.pop()
        h = x.element_hash()
        if h in seen:
            continue
        seen.add(h)
        if x.is_symbolic() or x.is_constant():
            continue
        ops.add(x.op())
        stack.extend(x.dep(i) for i in range(x.n_dep()))
    return ops
