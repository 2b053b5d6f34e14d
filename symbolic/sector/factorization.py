"""Stage 3a: exact factorization of the error system (10) as :math:`A(z(\\bar e))\\bar e + B(z(\\bar e))u`.

The nonlinear part of (10) is :math:`\\phi(\\bar e) = M_{22}^{-1}N_2` with :math:`\\phi(0) = 0` (proved
in :func:`~lmict.symbolic.sector.inversion.partial_inversion`).  Automatic mode writes it as a sum of
telescoping differences, one per coordinate,

.. math::

    \\phi(\\bar e) = \\sum_j D_j(\\bar e),\\qquad
    D_j = \\phi(\\bar e_1..\\bar e_j, 0..0) - \\phi(\\bar e_1..\\bar e_{j-1}, 0..0),

each of which vanishes at :math:`\\bar e_j = 0` and so factors as :math:`D_j = a_j(\\bar e)\\,\\bar e_j`
(Taniguchi et al. 2001).  When :math:`D_j` is a polynomial in :math:`\\bar e_j` (velocities in
Lagrangian mechanics) the division is exact symbolic; otherwise :math:`a_j = D_j/\\bar e_j` is a
removable singularity, evaluated in a safe form (a Taylor polynomial for :math:`|\\bar e_j| < \\delta`)
and bounded by the mean-value theorem.  A difference that does not depend on its coordinate in the
graph is identically zero and dropped; nothing else is dropped.

Every entry of A and of :math:`B_4 = -M_{22}^{-1}M_{21}` is then written exactly as
:math:`\\beta + \\sum_t c_t z_t` over *atoms* z_t (:mod:`lmict.symbolic.expr.atoms`: structural identity,
exact rational coefficients), so an entry is constant, or shares a nonlinearity with another entry,
only when the expression graph proves it.  The float rounding of the coefficients is bounded in
:mod:`lmict.symbolic.sector.bounds` and covered by the LMI shift.

A user factorization (the paper's (15), or your own) must be multilinear in z (checked structurally)
and exact (proved symbolically, :mod:`lmict.symbolic.expr.proofs`, with the model's float constants as
exact rationals; what those constants leave, of order 1e-16, is bounded rigorously per entry and also
covered by the LMI shift).  Each quotient's ``expr`` (what the law evaluates) is tied to its numerator /
e_var (what the proofs use) by a structural or symbolic proof, or a rigorous bound covered by the budget
(:mod:`lmict.symbolic.sector.zlink`).  Samples only ever *refute* a factorization (a counterexample), never
establish one.
"""

from __future__ import annotations

import logging
import math
import zlib
from fractions import Fraction

import casadi as ca
import numpy as np

from ..errors import FactorizationError, UnsupportedOperationError
from ..expr.atoms import Interner, LinearForm, linear_form, operations
from ..intervals.kernels import INTERVAL_BINARY, INTERVAL_UNARY
from ..intervals.ops import op_name
from ..problem.box import Box
from ..text.matrices import graph_text, quotient_label
from .exactness import prove_user_factorization
from .inversion import Inversion
from .merge import Entry, merge_atoms, rank_factorization, split_atoms
from .nonlinearity import SAFE_DELTA, SAFE_ORDER, TRACKING_SAFE_ORDER, Nonlinearity, quotient, telescope
from .sampling import check_points_for, evaluate_points
from .sectormodel import EntryForm, SectorModel, UserFactorization
from .zlink import describe, prove_links

log = logging.getLogger(__name__)

# the data types and the building blocks live below this module (sectormodel, nonlinearity, sampling); they are
# re-exported here, where the stages above have always found them
__all__ = ["SAFE_DELTA", "SAFE_ORDER", "SAMPLE_TOL", "TRACKING_SAFE_ORDER", "EntryForm", "Nonlinearity", "SectorModel",
           "UserFactorization", "check_multilinear", "check_operations", "check_points_for", "evaluate_points",
           "exactness_residual", "factorize", "quotient", "telescope"]

#: a sampled counterexample larger than this (relative) refutes a factorization
SAMPLE_TOL = 1e-10


# ------------------------------------------------------------------ automatic factorization
def _normalized(name: str, pivot, e: ca.SX) -> tuple[Nonlinearity, Fraction]:
    """The pivot entry w as a nonlinearity z = s w with z(0) = 1 when w(0) != 0 (s = fl(1/w(0)), a float
    constant of the graph, so the relation is exact); s = 1 otherwise."""
    q = pivot.quotient
    w = q.expr if q is not None else pivot.expr
    w0 = float(ca.Function("w0", [e], [w])(np.zeros(e.numel())))
    s = 1.0 / w0 if (math.isfinite(w0) and w0 != 0.0 and math.isfinite(1.0 / w0)) else 1.0
    if q is not None:
        num = q.numerator * s if s != 1.0 else q.numerator
        nl = quotient(name, num, e, q.var, label=quotient_label(num, e[q.var]), order=q.order,
                      series=q.series)
    else:
        expr = pivot.expr * s if s != 1.0 else pivot.expr
        nl = Nonlinearity(name, expr, graph_text(expr))
    return nl, Fraction(s)


def check_operations(inv: Inversion) -> None:
    """Every operation of (9)-(10) must be one the interval arithmetic bounds rigorously.

    Parameters
    ----------
    inv : Inversion
        The partial inversion whose :math:`\\phi`, :math:`B_4`, gain and offset are inspected.

    Raises
    ------
    UnsupportedOperationError
        An operation outside the interval arithmetic's unary and binary tables (and integer powers) occurs.
    """
    supported = set(INTERVAL_UNARY) | set(INTERVAL_BINARY) | {int(ca.OP_CONSTPOW)}
    expr = ca.vertcat(ca.vec(inv.phi), ca.vec(inv.B4), ca.vec(inv.gain), ca.vec(inv.offset))
    bad = sorted(op_name(o).removeprefix("OP_").lower() for o in operations(expr) - supported)
    if bad:
        raise UnsupportedOperationError(
            f"the model of {inv.plant.name!r} uses {', '.join(bad)}, which lmict's interval arithmetic does not "
            "bound rigorously, so no certificate can be formed; rewrite the model with +, -, *, /, powers, sqrt, "
            "exp, log, trigonometric and hyperbolic functions")


def _spread(box: Box, e: ca.SX, n: int = 256):
    """The spread (max - min) of an entry's values at ``n`` fixed points of the box: which of two exact
    factorizations is narrower (a choice between exact models, no claim of the certificate)."""
    pts = box.sample(np.random.default_rng(1), n)
    if len(box.names) <= 8:   # and the corners, where such entries take their extremes
        lo, hi = np.where(np.isfinite(box.lo), box.lo, -1.0), np.where(np.isfinite(box.hi), box.hi, 1.0)
        corners = np.array([[hi[k] if (c >> k) & 1 else lo[k] for k in range(len(lo))]
                            for c in range(2 ** len(lo))])
        pts = np.vstack([pts, corners])
        n = pts.shape[0]

    def width(entry) -> float:
        f = ca.Function("w", [e], [entry.expr]).map(n)
        v = np.array(f(pts.T), dtype=float).ravel()
        v = v[np.isfinite(v)]
        return float(np.ptp(v)) if v.size else math.inf

    return width


def _auto(inv: Inversion, box: Box) -> SectorModel:
    """Telescoping entries, their exact linear forms over atoms, proven merges, then one nonlinearity per
    pivot of the rank factorization (:mod:`lmict.symbolic.sector.merge`)."""
    check_operations(inv)
    n, m = inv.n, inv.m
    n2 = 2 * n
    # tracking: the Taylor coefficients of the safe forms are functions of the reference, not constants,
    # so a shorter form (its remainder, ~delta^3, is bounded and covered like any other) keeps the law small
    order = TRACKING_SAFE_ORDER if inv.tracking else SAFE_ORDER
    e = inv.variables         # the error state, then (tracking) the reference: what z may depend on
    interner = Interner()
    entries: list[Entry] = []
    quotient_of: dict[int, Nonlinearity] = {}
    for k in range(n - m):
        row = n + m + k
        for j, (a, q) in enumerate(telescope(inv.phi[k], inv.ebar, f"row {row} of (10)", order,
                                             series=inv.tracking)):
            if q is not None:
                aid = interner._table.setdefault(("quotient", interner.id(q.numerator), j), len(interner._table))
                quotient_of[aid] = q
                entries.append(Entry("A", row, j, q.expr, q, LinearForm(Fraction(0), {aid: (q.expr, Fraction(1))})))
            else:
                entries.append(Entry("A", row, j, a, None, linear_form(a, interner)))
        for j in range(m):
            entries.append(Entry("B", row, j, inv.B4[k, j], None, linear_form(inv.B4[k, j], interner)))
    entries = merge_atoms(entries, box, e, quotient_of)
    entries, _ = split_atoms(entries, e, quotient_of)
    entries = merge_atoms(entries, box, e, quotient_of)   # the terms split apart may be affine in one another
    pivots, forms_list = rank_factorization(entries, _spread(box, e), quotient_of)
    zsyms = [ca.SX.sym(f"z{i + 1}") for i in range(len(pivots))]
    zs, scales = [], []
    for i, pv in enumerate(pivots):
        nl, s = _normalized(f"z{i + 1}", pv, e)
        zs.append(nl)
        scales.append(s)
    # z_i = s_i w_i exactly (s_i a float constant of the graph), so w_i = z_i / s_i: exact coefficients
    forms_list = [(g, {t: c / scales[t] for t, c in L.items()}) for g, L in forms_list]
    A = ca.SX.zeros(n2, n2)
    A[0:n, n:n2] = ca.SX.eye(n)
    B = ca.SX.zeros(n2, m)
    B[n:n + m, :] = ca.SX.eye(m)
    forms: dict[tuple[str, int, int], EntryForm] = {}
    for en, (gamma, L) in zip(entries, forms_list, strict=True):
        terms = tuple(sorted(L.items()))
        expr = ca.SX(float(gamma))
        for t, c in terms:
            expr = expr + (zsyms[t] if c == 1 else float(c) * zsyms[t])
        (A if en.which == "A" else B)[en.row, en.col] = expr
        forms[(en.which, en.row, en.col)] = EntryForm(gamma, terms)
    zsym = ca.vertcat(*zsyms) if zsyms else ca.SX(0, 1)
    log.info("auto factorization of %s: p = %d", inv.plant.name, len(zs))
    return SectorModel(inv, box, tuple(zs), zsym, A, B, "auto",
                       "by construction: telescoping differences, exact division or quotients, exact linear forms "
                       "over structurally shared atoms, affine relations proved symbolically, one nonlinearity per "
                       "pivot of the exact rank factorization (coefficient rounding bounded in the certificate)",
                       forms)


# ------------------------------------------------------------------ user factorizations
def check_multilinear(zsym: ca.SX, A: ca.SX, B: ca.SX, what: str) -> None:
    """Every entry affine in each z_j separately: the second derivative in z_j is structurally zero.

    Parameters
    ----------
    zsym : casadi.SX (p, 1)
        The z symbols.
    A, B : casadi.SX
        A(z) (2n, 2n) and B(z) (2n, m) of a user factorization.
    what : str
        Which factorization, for the message.

    Raises
    ------
    FactorizationError
        An entry is not affine in some z_j (the polytope of (11) reproduces multilinear A(z), B(z) only).
    """
    for j in range(zsym.numel()):
        for name, M in (("A", A), ("B", B)):
            H = ca.jacobian(ca.jacobian(ca.vec(M), zsym[j]), zsym[j])
            if not H.is_zero():
                k = next(i for i in range(H.numel()) if not H[i].is_zero())
                row, col = k % M.size1(), k // M.size1()
                raise FactorizationError(
                    f"{what}: {name}[{row},{col}] = {graph_text(M[row, col])} is not affine in "
                    f"{zsym[j]} (d^2/d{zsym[j]}^2 = {graph_text(H[k])}); the polytope of (11) "
                    "reproduces only multilinear A(z), B(z): make every entry affine in each z_j separately")


def _check_structure(inv: Inversion, A: ca.SX, B: ca.SX, what: str) -> None:
    """The rows of (10) that carry no nonlinearity: A = [0 I; 0 0; .], B = [0; I; .] exactly."""
    n, m = inv.n, inv.m
    for i in range(n + m):
        for j in range(2 * n):
            want = 1.0 if (i < n and j == n + i) else 0.0
            if not (A[i, j].is_constant() and float(A[i, j]) == want):
                raise FactorizationError(f"{what}: A[{i},{j}] must be {want:g} (the kinematic rows of (10))")
        for j in range(m):
            want = 1.0 if i == n + j else 0.0
            if not (B[i, j].is_constant() and float(B[i, j]) == want):
                raise FactorizationError(f"{what}: B[{i},{j}] must be {want:g} (u commands e1'' = u, (10))")


def _user(inv: Inversion, box: Box, user: UserFactorization) -> SectorModel:
    """A user factorization checked (shapes, structure, multilinear), its z linked and its exactness proved."""
    what = f"the {user.mode} factorization of {inv.plant.name!r}"
    if not isinstance(user, UserFactorization):
        raise FactorizationError(f"a user factorization must be a UserFactorization, got {type(user).__name__}")
    zsym = ca.SX(user.zsym)
    if zsym.numel() != len(user.z) or not (zsym.numel() == 0 or zsym.is_symbolic()):
        raise FactorizationError(f"{what}: zsym must be {len(user.z)} symbols, one per nonlinearity")
    A, B = ca.SX(user.A_of_z), ca.SX(user.B_of_z)
    n2, m = 2 * inv.n, inv.m
    if A.shape != (n2, n2) or B.shape != (n2, m):
        raise FactorizationError(f"{what}: A(z) must be {n2} x {n2} and B(z) {n2} x {m}, got {A.shape}, {B.shape}")
    if ca.depends_on(ca.vertcat(ca.vec(A), ca.vec(B)), inv.variables):
        raise FactorizationError(f"{what}: A(z), B(z) must depend on the error state only through z")
    for zj in user.z:
        if ca.depends_on(zj.exact, zsym):
            raise FactorizationError(f"{what}: the definition of {zj.name} refers to the z symbols")
    check_multilinear(zsym, A, B, what)
    _check_structure(inv, A, B, what)
    links = prove_links(inv, box, user.z, what)
    dev_A, dev_B, proof = prove_user_factorization(inv, box, user, A, B, what)
    link_text = describe(links)
    return SectorModel(inv, box, tuple(user.z), zsym, A, B, user.mode, proof + (f"; {link_text}" if link_text else ""),
                       {}, dev_A, dev_B, z_deviation=tuple(lk.deviation for lk in links))


# ------------------------------------------------------------------ entry point
def factorize(inv: Inversion, box: Box, user: UserFactorization | None = None, *,
              check_points: int = 10_000) -> SectorModel:
    """Factorize (10) exactly into :math:`A(z(\\bar e))\\bar e + B(z(\\bar e))u` over ``box``.

    Parameters
    ----------
    inv : Inversion
        The partial inversion (10).
    box : Box
        Where the model must hold.
    user : UserFactorization, optional
        A given sector model (the paper's (15) for the cart-pole, or your own); automatic when None.
    check_points : int
        Random points (plus points with coordinates exactly 0 and 1e-9 from 0) searched for a
        counterexample; one larger than ``SAMPLE_TOL`` (relative) refutes the factorization.

    Returns
    -------
    SectorModel
        The exact sector model over ``box``, with its proof text and the residual of the search.

    Raises
    ------
    FactorizationError
        The factorization is not multilinear, not exact, or refuted by a counterexample.
    """
    if user is not None and not isinstance(user, UserFactorization):
        raise FactorizationError(f"a user factorization must be a UserFactorization, got {type(user).__name__}")
    check_operations(inv)
    sm = _auto(inv, box) if user is None else _user(inv, box, user)
    # the search's points depend on the problem (plant, split, box), not on the run: a design file made twice
    # is the same file (the search is no proof either way; exactness is by construction or proved above)
    seed = zlib.crc32(f"{inv.plant.name}|{inv.state_names}|{box}".encode())
    res, where = exactness_residual(sm, box, check_points, seed=seed)
    if not res <= SAMPLE_TOL:
        raise FactorizationError(
            f"the {sm.mode} factorization of {inv.plant.name!r} misses the error dynamics (10) by {res:.3e} "
            f"(relative) at ebar = {np.round(where, 6).tolist()} in the box {box}"
            + ("; check the user-given A(z), B(z) and z definitions" if user is not None else
               "; this is a bug of lmict's automatic factorization, please report it"))
    return SectorModel(inv, box, sm.z, sm.zsym, sm.A_of_z, sm.B_of_z, sm.mode, sm.proof, sm.forms,
                       sm.deviation_A, sm.deviation_B, res, sm.z_deviation)


def exactness_residual(sm: SectorModel, box: Box, k: int = 10_000, seed: int | None = None
                       ) -> tuple[float, np.ndarray]:
    """A search for counterexamples: the largest relative error of the factorization at random box points
    (zeros and near-zeros included) and where.  ``seed=None`` draws fresh points each call.

    .. math:: \\max_k \\|A(z)\\bar e + B(z)u - \\dot{\\bar e}\\|_\\infty / (1 + \\|\\dot{\\bar e}\\|_\\infty)

    Parameters
    ----------
    sm : SectorModel
        The sector model searched.
    box : Box
        Where the points are drawn (:func:`lmict.symbolic.sector.sampling.check_points_for`).
    k : int
        The number of points; u is drawn uniformly from [-10, 10]^m at each.
    seed : int, optional
        The seed of the points (None: fresh ones).

    Returns
    -------
    tuple of (float, ndarray)
        The largest relative error (inf where the model or (10) is not finite) and the point (2n,) where.
    """
    inv = sm.inversion
    rng = np.random.default_rng(seed)
    E = check_points_for(box, rng, k)
    U = rng.uniform(-10, 10, size=(k, inv.m))
    n2, m = 2 * inv.n, inv.m
    A, B = sm.functions["AB"](inv.variables)
    AB = evaluate_points(ca.Function("AB_dense", [inv.variables], [ca.densify(A), ca.densify(B)]), E)
    A = AB[:, :n2 * n2].reshape(k, n2, n2, order="F")           # column-major nonzeros, point by point
    B = AB[:, n2 * n2:].reshape(k, n2, m, order="F")
    model = np.einsum("kij,kj->ki", A, E[:, :n2]) + np.einsum("kij,kj->ki", B, U)
    true = evaluate_points(inv.functions["ebar_dot"], E, U)
    err = np.abs(model - true).max(axis=1) / (1.0 + np.abs(true).max(axis=1))
    err = np.where(np.isfinite(err), err, np.inf)
    i = int(np.argmax(err))
    return float(err[i]), E[i]
