"""The link between what the law evaluates and what the proofs use, for each nonlinearity of a user factorization.

A :class:`~lmict.symbolic.sector.nonlinearity.Nonlinearity` carries ``expr`` (evaluated by the law, Python and C)
and, for a quotient with a removable singularity, ``numerator`` and ``var``: :math:`z = \\mathrm{numerator}/\\bar
e_{var}`.  The exactness proof (:mod:`lmict.symbolic.sector.exactness`) and the bounds
(:mod:`lmict.symbolic.sector.bounds`) use the numerator; the law uses ``expr``.  Here the two are tied by a
proof, or by a rigorous cover that enters the certificate's budget; samples only find a counterexample
quickly, they never accept:

1. **structural**: ``expr`` is, operation for operation, the safe form
   :func:`~lmict.symbolic.sector.nonlinearity.quotient` builds from the same numerator, variable, order and
   series flag (an exact comparison of the two expression graphs, constants bit for bit).  Its difference
   from the quotient is the Taylor remainder, bounded in :mod:`lmict.symbolic.sector.errorbudget`; nothing is
   added;
2. **symbolic**: ``expr`` is an elementary expression (no ``if_else``) with
   :math:`\\mathrm{expr}\\cdot\\bar e_{var} - \\mathrm{numerator} \\equiv 0` (:func:`~lmict.symbolic.expr.proofs.
   is_identically_zero`, exact rationals); nothing is added;
3. **covered**: every subexpression of ``expr`` that is structurally that safe form S is replaced by a fresh
   symbol s, and :math:`|\\mathrm{expr}(\\bar e, s) - s|` is enclosed by interval branch and bound over the box
   times an enclosure of the range of S (the exact z's range widened by the Taylor remainder): since
   :math:`(\\bar e, S(\\bar e))` lies in that product for every :math:`\\bar e` of the box, the bound covers
   :math:`|\\mathrm{expr} - S|`.  It is added to the z-perturbation :math:`\\varepsilon_t` of
   :func:`~lmict.symbolic.sector.errorbudget.z_perturbations`, so the LMI shift covers it.  A bound above
   :data:`MAX_LINK_DEVIATION` of :math:`\\max|z|` (or none) refuses the factorization
   (:class:`~lmict.symbolic.errors.ZLinkError`), naming the z, the size and what to do.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from ..errors import IntervalDomainError, ZLinkError
from ..expr.proofs import NotSymbolicError, fold_graph, is_identically_zero, to_sympy
from ..intervals.enclosure import enclose
from ..problem.box import Box
from .bounds import enclose_nonlinearity
from .errorbudget import taylor_remainder
from .exactness import MAX_DEVIATION
from .inversion import Inversion
from .nonlinearity import quotient
from .sampling import check_points_for, evaluate_points

log = logging.getLogger(__name__)

#: a deviation of expr from the quotient above this, relative to max |z| over the box, refuses the factorization
MAX_LINK_DEVIATION = MAX_DEVIATION
#: the budget of sub-boxes of the rigorous cover (item 3)
LINK_MAX_BOXES = 20_000
#: random points searched for a counterexample before the cover (a refutation only, never an acceptance)
LINK_SAMPLES = 4_000


@dataclass(frozen=True)
class ZLink:
    """How the link of one nonlinearity was established.

    Attributes
    ----------
    name : str
        The nonlinearity's name.
    how : str
        ``"definition"`` (no numerator: the proofs use ``expr`` itself), ``"structural"``, ``"symbolic"`` or
        ``"covered"`` (see the module docstring).
    deviation : float
        A rigorous bound of :math:`|\\mathrm{expr} - S|` over the box (0 unless ``how == "covered"``), S the
        safe form of the quotient; what it adds to :math:`\\varepsilon_t`.
    """

    name: str
    how: str
    deviation: float = 0.0


def _structure(roots: list[ca.SX], table: dict[tuple, int]) -> list[dict[int, int]]:
    """For each root, {element hash: structural id} over its graph; equal ids are equal expressions
    (same operations, same symbols, constants bit for bit), ids interned in ``table`` across calls."""

    def leaf(x: ca.SX) -> int | None:
        if x.is_symbolic():
            return table.setdefault(("sym", x.element_hash()), len(table))
        if x.is_constant():
            return table.setdefault(("const", float(x).hex()), len(table))
        return None

    out = []
    for root in roots:
        ids: dict[int, int] = {}
        fold_graph(root, leaf, lambda x, a: table.setdefault(("op", int(x.op()), *a), len(table)), ids)
        out.append(ids)
    return out


def _replace_structural(expr: ca.SX, target: ca.SX, s: ca.SX) -> tuple[ca.SX, int]:
    """``expr`` with every subexpression structurally equal to ``target`` replaced by ``s``; (result, count)."""
    table: dict[tuple, int] = {}
    t_ids, e_ids = _structure([target, expr], table)
    tid = t_ids[ca.SX(target).element_hash()]
    count = 0

    def leaf(x: ca.SX) -> ca.SX | None:
        nonlocal count
        if e_ids[x.element_hash()] == tid:
            count += 1
            return s
        return x if x.is_symbolic() or x.is_constant() else None

    def node(x: ca.SX, new: list) -> ca.SX:
        kids = [x.dep(i) for i in range(x.n_dep())]
        if all(n.element_hash() == k.element_hash() for n, k in zip(new, kids, strict=True)):
            return x
        return ca.SX.unary(x.op(), new[0]) if len(new) == 1 else ca.SX.binary(x.op(), new[0], new[1])

    return fold_graph(expr, leaf, node), count


def _counterexample(nl, safe: ca.SX, e: ca.SX, box: Box) -> tuple[float, np.ndarray, float]:
    """(largest |expr - S| at random box points, where, largest |S| there): a search, never a proof."""
    rng = np.random.default_rng(20220)
    pts = check_points_for(box, rng, LINK_SAMPLES)
    vals = evaluate_points(ca.Function("zlink", [e], [ca.vertcat(nl.expr, safe)]), pts)
    with np.errstate(invalid="ignore"):
        dev = np.abs(vals[:, 0] - vals[:, 1])
    dev = np.where(np.isfinite(dev), dev, np.inf)
    k = int(np.argmax(dev))
    size = float(np.max(np.abs(vals[:, 1][np.isfinite(vals[:, 1])]), initial=0.0))
    return float(dev[k]), pts[k], size


def _advice(nl) -> str:
    """What to do when a link fails: build the z with quotient(), or make expr equal num/e_var, or drop both."""
    return (f"build {nl.name} with lmict.quotient({nl.name!r}, numerator, inv.ebar, {nl.var}) (its safe form is "
            "proved to be the quotient), or give an expr equal to numerator / e_var (no if_else), or drop numerator "
            "and var so that the proofs and the bounds use expr itself")


def _check_fields(nl, inv: Inversion, what: str) -> None:
    """Refuse (ZLinkError) a numerator whose ``var`` is not the index of an error coordinate."""
    n2 = inv.ebar.numel()
    if nl.var is None or isinstance(nl.var, bool) or not isinstance(nl.var, (int, np.integer)) \
            or not 0 <= int(nl.var) < n2:
        raise ZLinkError(f"{what}: {nl.name} has a numerator but var = {nl.var!r}, not the index of an error "
                         f"coordinate (0 .. {n2 - 1}); give both numerator and var, or neither")


def prove_link(nl, inv: Inversion, box: Box, what: str) -> ZLink:
    """The link of one nonlinearity's ``expr`` with its ``numerator`` / e_var (see the module docstring).

    Parameters
    ----------
    nl : Nonlinearity
        One nonlinearity of a user factorization.
    inv : Inversion
        The partial inversion (its error state is what ``expr`` and ``numerator`` depend on).
    box : Box
        Where the link must hold.
    what : str
        Which factorization, for the messages.

    Returns
    -------
    ZLink
        How the link was established (``definition``, ``structural``, ``symbolic`` or ``covered``) and, when
        covered, the rigorous bound of :math:`|\\mathrm{expr} - S|` added to the budget.

    Raises
    ------
    ZLinkError
        ``var`` is missing or out of range, or ``expr`` differs from the quotient by more than
        ``MAX_LINK_DEVIATION`` of max |z| over the box, or by an amount that cannot be bounded.
    """
    if nl.numerator is None:
        if nl.var is not None:
            raise ZLinkError(f"{what}: {nl.name} has var = {nl.var!r} but no numerator; give both, or neither")
        return ZLink(nl.name, "definition")
    _check_fields(nl, inv, what)
    var = int(nl.var)
    e = inv.ebar
    safe = quotient(nl.name, nl.numerator, e, var, nl.label, order=nl.order, series=nl.series).expr
    s = ca.SX.sym(f"lmict_link_{nl.name}")
    rest, count = _replace_structural(ca.SX(nl.expr), safe, s)
    gap = rest - s
    if gap.is_zero():
        return ZLink(nl.name, "structural")
    if count == 0:                              # no safe form inside: an elementary expr may equal num/x exactly
        syms = {e[i].element_hash(): sp.Symbol(str(e[i]), real=True) for i in range(e.numel())}
        try:
            x = syms[e[var].element_hash()]
            if is_identically_zero(to_sympy(nl.expr, syms) * x - to_sympy(nl.numerator, syms)):
                return ZLink(nl.name, "symbolic")
        except NotSymbolicError:
            pass
    dev, where, size = _counterexample(nl, safe, e, box)
    if not dev <= MAX_LINK_DEVIATION * size:
        raise ZLinkError(f"{what}: {nl.name} = {nl.label}: its expr (what the law evaluates) differs from "
                         f"numerator / {e[var]} (what the proofs and the bounds use) by {dev:.3e} at ebar = "
                         f"{np.round(where, 6).tolist()} (max |{nl.name}| sampled {size:.3g}); {_advice(nl)}")
    # the cover: |expr(e, s) - s| over the box times the range of S (the exact z's, widened by the Taylor remainder)
    try:
        zr = enclose_nonlinearity(nl, e, box.lower, box.upper)
        tr = taylor_remainder(nl, e, box.lower, box.upper)
        zlo = math.nextafter(zr.lower - tr, -math.inf)
        zhi = math.nextafter(zr.upper + tr, math.inf)
        zmax = max(abs(zlo), abs(zhi))
        limit = MAX_LINK_DEVIATION * zmax
        enc = enclose(gap, ca.vertcat(e, s), [*box.lower, zlo], [*box.upper, zhi], rel_tol=0.5,
                      abs_tol=1e-3 * limit, max_boxes=LINK_MAX_BOXES)
        bound = max(abs(enc.lower), abs(enc.upper))
    except (IntervalDomainError, ValueError, ArithmeticError) as err:
        raise ZLinkError(f"{what}: {nl.name} = {nl.label}: the deviation of its expr (what the law evaluates) from "
                         f"numerator / {e[var]} (what the proofs use) cannot be bounded over the box ({err}); "
                         f"{_advice(nl)}") from None
    if not (math.isfinite(bound) and bound <= limit):
        raise ZLinkError(f"{what}: {nl.name} = {nl.label}: its expr (what the law evaluates) may differ from "
                         f"numerator / {e[var]} (what the proofs and the bounds use) by up to {bound:.3e} over the "
                         f"box (rigorous enclosure), more than {MAX_LINK_DEVIATION:g} of max |{nl.name}| = "
                         f"{zmax:.3g}; {_advice(nl)}")
    log.info("%s: %s's expr is within %.3e of its quotient (rigorous, covered by the budget)", what, nl.name, bound)
    return ZLink(nl.name, "covered", bound)


def prove_links(inv: Inversion, box: Box, z, what: str) -> tuple[ZLink, ...]:
    """:func:`prove_link` for every nonlinearity of a user factorization.

    Parameters
    ----------
    inv : Inversion
        The partial inversion.
    box : Box
        Where the links must hold.
    z : sequence of Nonlinearity
        The factorization's nonlinearities, in order.
    what : str
        Which factorization, for the messages.

    Returns
    -------
    tuple of ZLink
        One link per nonlinearity, in order.

    Raises
    ------
    ZLinkError
        From :func:`prove_link`, for the first nonlinearity whose link fails.
    """
    return tuple(prove_link(nl, inv, box, what) for nl in z)


def describe(links: tuple[ZLink, ...]) -> str:
    """One clause for the sector model's proof text.

    Parameters
    ----------
    links : tuple of ZLink
        The links of a factorization's nonlinearities.

    Returns
    -------
    str
        ``"expr linked to numerator/e_var: z1 structural, z2 covered (deviation ...)"``; empty when every
        nonlinearity is its own definition.
    """
    parts = [f"{lk.name} {lk.how}" + (f" (deviation {lk.deviation:.2e}, covered)" if lk.how == "covered" else "")
             for lk in links if lk.how != "definition"]
    return ("expr linked to numerator/e_var: " + ", ".join(parts)) if parts else ""
