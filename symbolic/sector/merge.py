"""Proven merges of nonlinearities: :math:`z_t = \\alpha z_s + \\beta` and constant atoms.

The structural decomposition of :mod:`lmict.symbolic.expr.atoms` keeps two atoms apart when their graphs
differ, even when one is an affine image of the other, e.g.
:math:`(a + b\\cos e)/(c + d\\cos e) = b/d + (a - bc/d)/(c + d\\cos e)`.  Each merge saves a factor two
in the number of polytope vertices, so it is worth a proof:

1. samples *propose* a pair (a least-squares fit :math:`z_t \\approx \\alpha z_s + \\beta` at random box
   points with a tiny residual) — a proposal only;
2. sympy *proves* it: :math:`\\alpha = (\\partial z_t/\\partial x)/(\\partial z_s/\\partial x)` must reduce to a
   rational constant and :math:`\\beta = z_t - \\alpha z_s` too (:func:`lmict.symbolic.expr.proofs.canonical`,
   the model's float constants as exact rationals).  Only then are the forms rewritten, with exact
   coefficients (their float rounding is bounded like every coefficient's).

Likewise an atom all of whose partial derivatives vanish identically is a constant, folded in exactly
when its value is rational.  Expressions too large for sympy are left alone (a larger p is sound).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from fractions import Fraction

import casadi as ca
import numpy as np
import sympy as sp

from ..expr.atoms import LinearForm
from ..expr.proofs import NotSymbolicError, canonical, to_sympy
from ..expr.trig import from_sympy
from ..problem.box import Box

log = logging.getLogger(__name__)

#: atoms with more graph nodes than this are not handed to sympy
MAX_NODES = 400
#: relative residual of the least-squares fit under which a pair is proposed for a proof
PROPOSE_TOL = 1e-9


def _nodes(x: ca.SX, e: ca.SX) -> int:
    """The number of instructions of ``x`` as a function of ``e`` (its size for sympy)."""
    return ca.Function("n", [e], [x]).n_instructions()


#: rational points of the circle (sin, cos) and rational values for the other symbols: the canonical form
#: treats x, sin x, cos x as independent generators tied only by sin^2 + cos^2 = 1, so any such point
#: where the denominator does not vanish gives the exact value of an expression that is a constant
_PYTHAGOREAN = [(sp.Rational(3, 5), sp.Rational(4, 5)), (sp.Rational(5, 13), sp.Rational(12, 13)),
                (sp.Rational(8, 17), sp.Rational(15, 17)), (sp.Rational(7, 25), sp.Rational(24, 25)),
                (sp.Rational(20, 29), sp.Rational(21, 29)), (sp.Rational(12, 37), sp.Rational(35, 37))]


def _value_at_point(e: sp.Expr, xs: list[sp.Symbol], shift: int = 0) -> Fraction | None:
    """The exact value of ``e`` at a rational point of the variety, or None (singular there, or a
    trigonometric argument that is not a plain symbol)."""
    P, Q = canonical(e)
    subs = {}
    for f in P.atoms(sp.sin, sp.cos) | Q.atoms(sp.sin, sp.cos):
        if f.args[0] not in xs:
            return None
    for k, x in enumerate(xs):
        s, c = _PYTHAGOREAN[(k + shift) % len(_PYTHAGOREAN)]
        subs[sp.sin(x)] = s
        subs[sp.cos(x)] = c
    val = {x: sp.Rational(k + 2 + shift, 7 + 2 * k) for k, x in enumerate(xs)}
    q = sp.expand(Q.subs(subs).subs(val))
    if q == 0 or not q.is_Rational:
        return None
    v = sp.expand(P.subs(subs).subs(val)) / q
    return Fraction(int(v.p), int(v.q)) if v.is_Rational else None


def _constant(e: sp.Expr, xs: list[sp.Symbol]) -> Fraction | None:
    """The exact constant value of ``e`` when e is identically constant (proved), else None."""
    for shift in range(3):
        c = _value_at_point(e, xs, shift)
        if c is not None:
            return c if canonical(e - sp.Rational(c.numerator, c.denominator))[0] == 0 else None
    return None


def _affine(zt: sp.Expr, zs: sp.Expr, xs: list[sp.Symbol]) -> tuple[Fraction, Fraction] | None:
    """Exact (alpha, beta) with zt = alpha zs + beta identically (proved), or None."""
    for x in xs:
        ds = sp.diff(zs, x)
        if canonical(ds)[0] == 0:
            continue
        for shift in range(3):
            alpha = _value_at_point(sp.diff(zt, x) / ds, xs, shift)
            if alpha is None:
                continue
            a = sp.Rational(alpha.numerator, alpha.denominator)
            beta = _value_at_point(zt - a * zs, xs, shift)
            if beta is None:
                continue
            b = sp.Rational(beta.numerator, beta.denominator)
            return (alpha, beta) if canonical(zt - a * zs - b)[0] == 0 else None
        return None
    return None


@dataclass
class Entry:
    """One entry of A or B: where it is, its SX expression, its quotient (if any) and its linear form."""

    which: str
    row: int
    col: int
    expr: ca.SX
    quotient: object | None
    form: LinearForm


def _atom_values(entries: list[Entry], pts: np.ndarray, ebar: ca.SX) -> tuple[list[int], np.ndarray, dict]:
    """The atoms of all entries (ids in first-appearance order), their values at ``pts``, and id -> SX."""
    ids: list[int] = []
    atom_expr: dict[int, ca.SX] = {}
    for en in entries:
        for aid, (atom, _) in en.form.terms.items():
            if aid not in atom_expr:
                ids.append(aid)
                atom_expr[aid] = atom
    if not ids:
        return ids, np.zeros((pts.shape[0], 0)), atom_expr
    f = ca.Function("atoms", [ebar], [ca.vertcat(*[atom_expr[a] for a in ids])]).map(pts.shape[0])
    return ids, np.array(f(pts.T), dtype=float).T, atom_expr


def merge_atoms(entries: list[Entry], box: Box, ebar: ca.SX, quotient_of: dict, seed: int = 0) -> list[Entry]:
    """Rewrite the entries' forms with proven affine relations between atoms (see the module docstring).

    ``quotient_of`` maps an atom id to its quotient Nonlinearity (numerator / e_var) when it is one.

    Parameters
    ----------
    entries : list of Entry
        The entries of A and B with their exact linear forms over atoms.
    box : Box
        Where the 96 points that propose a relation are drawn (a relation is then proved, never sampled).
    ebar : casadi.SX
        The variables the atoms depend on.
    quotient_of : dict of int to Nonlinearity
        Atom id -> its quotient (compared through num / e_var).
    seed : int
        The seed of the proposing points.

    Returns
    -------
    list of Entry
        The entries, in order, each atom proved to be :math:`a + b\\,z_s` of an earlier atom rewritten in it.
    """
    E = [sp.Symbol(str(ebar[i]), real=True) for i in range(ebar.numel())]
    syms = {ebar[i].element_hash(): E[i] for i in range(ebar.numel())}
    ids, vals, atom_expr = _atom_values(entries, box.sample(np.random.default_rng(seed), 96), ebar)
    exact: dict[int, sp.Expr | None] = {}

    def sym(aid: int) -> sp.Expr | None:
        if aid not in exact:
            q = quotient_of.get(aid)
            try:
                x = q.numerator if q is not None else atom_expr[aid]
                if _nodes(x, ebar) > MAX_NODES:
                    exact[aid] = None
                else:
                    exact[aid] = to_sympy(x, syms) / E[q.var] if q is not None else to_sympy(x, syms)
            except NotSymbolicError:
                exact[aid] = None
        return exact[aid]

    subst: dict[int, tuple[int | None, Fraction, Fraction]] = {}     # t -> (s, alpha, beta): a_t = alpha a_s + beta
    finite = np.all(np.isfinite(vals), axis=0) if vals.size else np.zeros(0, bool)
    for ti, t in enumerate(ids):
        v = vals[:, ti]
        if not finite[ti]:
            continue                                  # no proposal from non-finite samples
        scale = 1.0 + float(np.abs(v).max())
        if np.ptp(v) <= PROPOSE_TOL * scale and sym(t) is not None:     # proposal: a constant atom
            c = _constant(sym(t), E)
            if c is not None:
                subst[t] = (None, Fraction(0), c)
                continue
        for si in range(ti):
            s = ids[si]
            if s in subst or not finite[si]:
                continue
            X = np.column_stack([vals[:, si], np.ones(len(v))])
            coef, *_ = np.linalg.lstsq(X, v, rcond=None)
            if np.abs(X @ coef - v).max() > PROPOSE_TOL * scale or sym(s) is None or sym(t) is None:
                continue
            ab = _affine(sym(t), sym(s), E)
            if ab is not None:
                subst[t] = (s, *ab)
                break
    if subst:
        log.info("merged %d of %d atoms by proven affine relations", len(subst), len(ids))
    out = []
    for en in entries:
        form = LinearForm(en.form.beta, {})
        for t, (_atom, c) in en.form.terms.items():
            s, alpha, beta = subst.get(t, (t, Fraction(1), Fraction(0)))
            part = LinearForm(c * beta, {} if s is None else {s: (atom_expr[s], c * alpha)})
            form = form.plus(part)
        out.append(Entry(en.which, en.row, en.col, en.expr, en.quotient, form))
    return out


def split_atoms(entries: list[Entry], ebar: ca.SX, quotient_of: dict) -> tuple[list[Entry], dict[int, sp.Expr]]:
    """Rewrite every atom that sympy can represent as the sum of its monomials over a common denominator,
    :math:`a = P/Q = \\sum_m c_m\\,(m/Q)` (:func:`~lmict.symbolic.expr.proofs.canonical`: an identity, exact
    rationals, Q scaled to a leading coefficient 1), so that atoms written differently share their terms:
    :math:`(2\\dot e\\sin e - b)/Q` and :math:`\\dot e\\sin e/Q` then have :math:`\\dot e\\sin e/Q` in common, and
    the rank factorization sees the damping :math:`-b/Q` as the only new part.  Quotient atoms (a numerator
    divided by an error coordinate, bounded by their own safe form) and atoms too large for sympy are kept.
    Returns the rewritten entries and, per new atom id, its sympy expression m/Q.

    Parameters
    ----------
    entries : list of Entry
        The entries with their linear forms over atoms.
    ebar : casadi.SX
        The variables the atoms depend on.
    quotient_of : dict of int to Nonlinearity
        Atom id -> its quotient; those atoms are kept whole.

    Returns
    -------
    tuple of (list of Entry, dict of int to sympy.Expr)
        The rewritten entries and the sympy expression of each new atom.
    """
    E = [sp.Symbol(str(ebar[i]), real=True) for i in range(ebar.numel())]
    syms = {ebar[i].element_hash(): E[i] for i in range(ebar.numel())}
    back = dict(zip(E, [ebar[i] for i in range(ebar.numel())], strict=True))
    next_id = 1 + max([a for en in entries for a in en.form.terms] + [-1])
    keys: dict[tuple[str, str], int] = {}
    sym_of: dict[int, sp.Expr] = {}
    split: dict[int, list[tuple[int, Fraction]] | None] = {}

    def parts(aid: int, atom: ca.SX) -> list[tuple[int, Fraction]] | None:
        if aid in split:
            return split[aid]
        split[aid] = None
        if aid in quotient_of or _nodes(atom, ebar) > MAX_NODES:
            return None
        try:
            P, Q = canonical(to_sympy(atom, syms))
            gens = sorted((P + Q).atoms(sp.sin, sp.cos), key=sp.default_sort_key) + E
            lc = sp.Poly(Q, *gens).LC()
            if not lc.is_Rational or lc == 0:
                return None
            Q = sp.expand(Q / lc)
            out = []
            for monom, c in sp.Poly(sp.expand(P / lc), *gens).terms():
                c = sp.Rational(c)
                m = sp.Mul(*[g ** k for g, k in zip(gens, monom, strict=True)])
                key = (sp.srepr(m), sp.srepr(Q))
                if key not in keys:
                    keys[key] = next_id + len(keys)
                    sym_of[keys[key]] = m / Q
                out.append((keys[key], Fraction(int(c.p), int(c.q))))
        except (NotSymbolicError, sp.PolynomialError, RecursionError, TypeError):
            return None
        split[aid] = out
        return out

    atom_sx: dict[int, ca.SX] = {}
    out_entries = []
    for en in entries:
        form = LinearForm(en.form.beta, {})
        for aid, (atom, c) in en.form.terms.items():
            ps = parts(aid, atom)
            if ps is None:
                form = form.plus(LinearForm(Fraction(0), {aid: (atom, c)}))
                continue
            for nid, d in ps:
                if nid not in atom_sx:
                    atom_sx[nid] = from_sympy(sym_of[nid], back)
                form = form.plus(LinearForm(Fraction(0), {nid: (atom_sx[nid], c * d)}))
        out_entries.append(Entry(en.which, en.row, en.col, en.expr, en.quotient, form))
    return out_entries, sym_of


def _eliminate(basis: list[tuple[dict[int, Fraction], int]], v: dict[int, Fraction]
               ) -> tuple[dict[int, Fraction], dict[int, Fraction]]:
    """Reduce v by the echelon basis [(row, pivot atom)]: (remainder, coefficients on the basis rows)."""
    v = dict(v)
    coefs: dict[int, Fraction] = {}
    for k, (row, piv) in enumerate(basis):
        c = v.get(piv, Fraction(0))
        if c:
            f = c / row[piv]
            coefs[k] = coefs.get(k, Fraction(0)) + f
            for a, val in row.items():
                v[a] = v.get(a, Fraction(0)) - f * val
    return {a: val for a, val in v.items() if val != 0}, coefs


def _exact_multiple(c: Fraction, x: ca.SX) -> ca.SX | None:
    """``c * x`` as an SX graph whose real value is exactly c x: a float coefficient when c is one, else
    ``(p * x) / q`` with p, q exact doubles; None when neither is exact."""
    if c == 1:
        return x
    if Fraction(float(c)) == c:
        return float(c) * x
    p, q = c.numerator, c.denominator
    if abs(p) <= 2**53 and q <= 2**53:
        return (float(p) * x) / float(q)
    return None


def _remainder_entry(en: Entry, rem: dict[int, Fraction], quotient_of: dict, atoms: dict[int, ca.SX]
                     ) -> tuple[Entry, Fraction] | None:
    """The new part ``rem`` of an entry (its atoms not in the span of the earlier pivots) as a pivot of its
    own, scaled to a leading coefficient 1: (pivot, c0) with rem = c0 pivot; None when it cannot be one
    exactly (a quotient atom among others, or a coefficient that is no exact double quotient)."""
    ids = list(rem)
    c0 = rem[ids[0]]
    if len(ids) == 1:
        q = quotient_of.get(ids[0])
        return Entry("R", en.row, en.col, atoms[ids[0]], q, LinearForm(Fraction(0), {ids[0]: (atoms[ids[0]],
                                                                                              Fraction(1))})), c0
    if any(a in quotient_of for a in ids):
        return None
    parts = [_exact_multiple(rem[a] / c0, atoms[a]) for a in ids]
    if any(p is None for p in parts):
        return None
    expr = parts[0]
    for p in parts[1:]:
        expr = expr + p
    return Entry("R", en.row, en.col, expr, None,
                 LinearForm(Fraction(0), {a: (atoms[a], rem[a] / c0) for a in ids})), c0


def rank_factorization(entries: list[Entry], width=None, quotient_of: dict | None = None
                       ) -> tuple[list[Entry], list[tuple[Fraction, dict[int, Fraction]]]]:
    """Pivot entries (one nonlinearity each) and, per entry, its exact form gamma + sum_k L_k z_k.

    Over the rationals, the non-constant parts of the entries span a space whose dimension is the
    smallest number of nonlinearities that reproduces every entry by constant combinations.  A pivot is
    an entry itself, so its nonlinearity is the exact expression of one entry of (10); except that an
    entry which reuses earlier pivots and adds a new part (the damping :math:`-b/\\det M_{22}` beside a
    Coriolis term, say) gets that *new part* as its pivot when ``width`` (a function of an :class:`Entry`
    giving the spread of its values over the box) finds it narrower than the whole entry: the entry is
    then the earlier premises term by term plus a narrow premise of its own, instead of a wide premise
    independent of the ones it shares terms with (vertices no state reaches).  Either choice is exact;
    ``width`` only chooses between exact factorizations.

    Parameters
    ----------
    entries : list of Entry
        The entries with their (merged) linear forms over atoms.
    width : callable, optional
        ``width(entry) -> float``, the spread of an entry's values over the box; None: pivots are whole
        entries.
    quotient_of : dict of int to Nonlinearity, optional
        Atom id -> its quotient, for building a new part's entry.

    Returns
    -------
    tuple of (list of Entry, list of (Fraction, dict of int to Fraction))
        The pivots (one nonlinearity each) and, per entry, :math:`\\gamma` and the exact coefficients
        :math:`L_k` of its form :math:`\\gamma + \\sum_k L_k w_k` over the pivots' expressions :math:`w_k`.
    """
    quotient_of = quotient_of or {}
    atoms = {a: at for en in entries for a, (at, _c) in en.form.terms.items()}
    basis: list[tuple[dict[int, Fraction], int]] = []       # echelon rows over atoms
    pivots: list[Entry] = []
    # express every pivot's own vector in terms of the echelon rows: T[k] = coefficients of echelon row k
    # on the pivot vectors (echelon row k = sum_l T[k][l] pivot_l)
    T: list[dict[int, Fraction]] = []
    forms: list[tuple[Fraction, dict[int, Fraction]]] = []
    for en in entries:
        v = {a: c for a, (_, c) in en.form.terms.items()}
        rem, coefs = _eliminate(basis, v)
        if rem:
            piv = next(iter(rem))
            k = len(pivots)
            part = _remainder_entry(en, rem, quotient_of, atoms) if (coefs and width is not None) else None
            if part is not None and width(part[0]) < width(en):
                # echelon row = rem = c0 * (the new pivot)
                basis.append((rem, piv))
                T.append({k: part[1]})
                pivots.append(part[0])
                log.info("entry %s[%d,%d]: its new part is a premise of its own (narrower than the entry)",
                         en.which, en.row, en.col)
            else:
                # echelon row = rem = v - sum coefs_j echelon_j = pivot_k - sum coefs_j sum_l T[j][l] pivot_l
                t_row: dict[int, Fraction] = {k: Fraction(1)}
                for j, c in coefs.items():
                    for l, val in T[j].items():
                        t_row[l] = t_row.get(l, Fraction(0)) - c * val
                basis.append((rem, piv))
                T.append({l: val for l, val in t_row.items() if val != 0})
                pivots.append(en)
        forms.append((en.form.beta, coefs))
    out = []
    for en, (beta, coefs) in zip(entries, forms, strict=True):
        # entry = beta + sum_j coefs_j echelon_j (+ its own remainder when it is a pivot: coefs then
        # exclude it, handled below); convert echelon coefficients to pivot coefficients
        v = {a: c for a, (_, c) in en.form.terms.items()}
        rem, coefs = _eliminate(basis, v)
        L: dict[int, Fraction] = {}
        for j, c in coefs.items():
            for l, val in T[j].items():
                L[l] = L.get(l, Fraction(0)) + c * val
        L = {l: val for l, val in L.items() if val != 0}
        # z_l is the pivot entry's full expression, constant included: subtract the pivots' constants
        gamma = beta - sum((val * pivots[l].form.beta for l, val in L.items()), Fraction(0))
        out.append((gamma, L))
    return pivots, out
