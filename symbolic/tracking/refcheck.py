"""Rigorous reference checks: feasibility and class at every instant, not only at the samples.

A sampled :class:`~lmict.symbolic.tracking.trajectory.Reference` stands for its **quintic Hermite interpolant**: on
:math:`[t_k, t_k + h]`, with :math:`s = (t - t_k)/h \\in [0, 1]` and :math:`D = q_{k+1} - q_k`,

.. math::

    q_d(s) = q_k + s\\,(c_1 + s\\,(c_2 + s\\,(c_3 + s\\,(c_4 + s\\,c_5)))),\\qquad
    c_1 = h\\dot q_k,\\quad c_2 = \\tfrac{h^2}{2}\\ddot q_k,

    c_3 = 10D - h(6\\dot q_k + 4\\dot q_{k+1}) - \\tfrac{h^2}{2}(3\\ddot q_k - \\ddot q_{k+1}),\\quad
    c_4 = -15D + h(8\\dot q_k + 7\\dot q_{k+1}) + \\tfrac{h^2}{2}(3\\ddot q_k - 2\\ddot q_{k+1}),

    c_5 = 6D - 3h(\\dot q_k + \\dot q_{k+1}) - \\tfrac{h^2}{2}(\\ddot q_k - \\ddot q_{k+1}),

the C² trajectory through every sample's :math:`(q, \\dot q, \\ddot q)`, with :math:`\\dot q_d = q_d'(s)/h` and
:math:`\\ddot q_d = q_d''(s)/h^2` exactly (so it is one trajectory by construction).  An
:class:`~lmict.symbolic.tracking.trajectory.ExpressionReference` is :math:`q_d(t)` given as CasADi
expressions, differentiated exactly.

For either, on every piece :math:`[a, b]` of s, the function
:math:`G(s) = (r, \\delta, \\rho)` — the unactuated residual :math:`r = M_{u}(q_d)\\ddot q_d + N_u(q_d, \\dot q_d)`
of (8), the acceleration defect :math:`\\delta = M_{22}(q_d)^{-1} r` it leaves in the non-commanded rows, and
the reference symbols :math:`\\rho = (q_d, \\dot q_d, \\ddot q_{1d})` — is enclosed by the second-order Taylor form
with Lagrange remainder, in outward-rounded interval arithmetic,

.. math::  G(s) \\in G(m) + G'(m)\\,([a, b] - m) + \\tfrac12 G''([a, b])\\,([a, b] - m)^2,\\quad m = (a+b)/2,

(the plain interval extension when G uses a non-smooth operation; a domain failure makes a piece
undecided), and pieces whose enclosure is too wide to decide are split (4 ways, 3 times at most).  A
reference is refused when a piece is proved to violate a condition (its midpoint value already does:
"misses by") or cannot be proved to meet it ("cannot be proved").  Expression references must be made of
smooth operations (CasADi's derivatives of ``fabs``, ``floor``, ``if_else``, ``atan2`` ignore their kinks
and jumps).

What the enclosure gives the certificate (:func:`reference_claim`): along the reference, the tracking error
obeys the certified error dynamics plus :math:`w = \\Pi[0; \\delta]` (the reference's non-commanded
acceleration differs from :math:`-G(x_d, \\ddot q_{1d})` by :math:`\\delta`), so
:math:`\\dot V \\le -2\\alpha V + 2\\sqrt V\\,W` with :math:`W = \\sup_t \\|P^{1/2} w\\|`, whence
:math:`\\sqrt{V(t)} \\le \\sqrt{V(0)}e^{-\\alpha t} + (W/\\alpha)(1 - e^{-\\alpha t})`: the ellipsoid stays invariant
when :math:`W \\le \\alpha`.

Large positions: the enclosures do not lose width with a coordinate's magnitude (the interpolant's velocity
and acceleration depend on the samples only through :math:`D = q_{k+1} - q_k`, an exact difference of
doubles this close; a cruise or a rest at :math:`10^{12}` m with representable samples is proved as at
the origin).  But the samples themselves are doubles: a move written at :math:`10^{12}` m has positions
rounded to :math:`1.2\\cdot 10^{-4}` m, each :math:`D` is off by up to that much, and the interpolant of
those samples -- the reference the file stands for -- has its velocity off by up to
:math:`1.875\\,|\\delta D|/h` and its acceleration by up to :math:`(10/\\sqrt 3)\\,|\\delta D|/h^2` (700 m/s² at
h = 1 ms): it is genuinely not feasible, and the refusal says that this rounding alone is that large
(sampling finer makes it worse; shifting the coordinate's origin cures it).  A feasible reference at such
a magnitude passes this check and is refused by :func:`reference_claim`, whose law cannot resolve the error
there in double.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import InfeasibleReferenceError, IntervalDomainError, ReferenceClassError
from ..intervals.program import IntervalProgram
from ..sector.inversion import Inversion, sym_inverse
from .trajectory import MAX_SAMPLES, ExpressionReference, Reference

log = logging.getLogger(__name__)

#: a piece that cannot be decided is split into this many
PIECE_SPLIT = 4
#: at most this many rounds of splitting
MAX_SPLITS = 3
#: at most this many pieces are enclosed at once (a bound on memory: ~2 kB each); longer references in chunks
MAX_PIECES = 100_000
#: pieces of the first round enclosed together (so that splitting stays within MAX_PIECES)
CHUNK = MAX_PIECES // PIECE_SPLIT
#: the spacing of doubles at the reference's magnitude must be at most this fraction of each error box half-width
RESOLUTION = 1e-9
#: the largest factors by which a change of D = q1 - q0 moves the interpolant's dq h and ddq h^2:
#: max 30 s^2 (1-s)^2 = 15/8 and max |60 s (1-s)(1-2s)| = 10/sqrt(3), over s in [0, 1]
DQ_OF_D, DDQ_OF_D = 15 / 8, 10 / math.sqrt(3)
#: a refusal between samples names the samples' rounding when it alone can move an acceleration this much
ROUNDING_HINT = 1e-6


@dataclass(frozen=True)
class ReferenceEnclosure:
    """What :func:`enclose_reference` proved, for every instant of the reference (not only its samples).

    Attributes
    ----------
    residual : float
        An upper bound of :math:`|r_i(t)|` over all rows and all t.
    residual_rel : float
        The largest relative bound (residual / (1 + the size of the row's terms at the piece's midpoint)).
    residual_at : float
        The start (s) of the piece with the largest relative bound.
    accel : tuple of float
        Upper bounds of :math:`|\\delta_j(t)|` (the acceleration defect of every non-commanded coordinate).
    ranges : dict
        An enclosure of every reference symbol over all t.
    pieces : int
        How many pieces were enclosed (after splitting).
    kind : str
        What was enclosed: the samples' interpolant or the expressions.
    """

    residual: float
    residual_rel: float
    residual_at: float
    accel: tuple[float, ...]
    ranges: dict[str, tuple[float, float]]
    pieces: int
    kind: str

    def __str__(self) -> str:
        return (f"proved for every t ({self.kind}, {self.pieces} pieces): |unactuated residual| <= "
                f"{self.residual:.2e} (relative {self.residual_rel:.2e}), |acceleration defect| <= "
                f"{max(self.accel, default=0.0):.2e}")

    def to_dict(self) -> dict:
        """The enclosure as JSON data.

        Returns
        -------
        dict
            The attributes above by name (tuples as lists).
        """
        return {"residual": self.residual, "residual_rel": self.residual_rel, "residual_at": self.residual_at,
                "accel": list(self.accel), "ranges": {k: list(v) for k, v in self.ranges.items()},
                "pieces": self.pieces, "kind": self.kind}


def _instant(inv: Inversion, q: ca.SX, v: ca.SX, a: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``G = [r; delta; rho]`` and the scale of the rows' terms, at the reference point (q, v, a)."""
    plant = inv.plant
    rows, cols_r = list(inv.rows_u), list(inv.cols_r)
    xs = ca.densify(ca.vertcat(q, v))
    M = ca.substitute(plant.numeric(plant.M_expr), inv.x, xs)
    N = ca.substitute(plant.numeric(plant.N_expr), inv.x, xs)
    Ma = ca.mtimes(M[rows, :], a)
    r = Ma + N[rows]
    delta = ca.mtimes(sym_inverse(M[rows, cols_r]), r)
    rho = ca.vertcat(q, v, a[list(inv.cols_c)])
    scale = ca.sum1(ca.fabs(Ma)) + ca.sum1(ca.fabs(N[rows]))
    return ca.vertcat(r, delta, rho), scale


@dataclass(frozen=True, eq=False)
class _Pieces:
    """The enclosure programs of one reference kind: inputs ``[s, m, p]``; ``p`` the piece's parameters."""

    taylor: IntervalProgram                 # G over s in [a, b] (Taylor form or plain extension)
    point: IntervalProgram                  # [G(m); scale(m)]
    smooth: bool


def _programs(G: ca.SX, scale: ca.SX, s: ca.SX, p: ca.SX) -> _Pieces:
    m = ca.SX.sym("m")
    G_m = ca.substitute(G, s, m)
    point = ca.Function("point", [s, m, p], [ca.vertcat(G_m, ca.substitute(scale, s, m))])
    plain = ca.Function("plain", [s, m, p], [G])
    smooth = IntervalProgram.from_function(plain).is_smooth()
    if smooth:
        dG = ca.jacobian(G, s)
        ddG = ca.jacobian(dG, s)
        u = s - m
        taylor = ca.Function("taylor", [s, m, p], [G_m + ca.substitute(dG, s, m) * u + 0.5 * ddG * (u * u)])
    else:
        taylor = plain
    return _Pieces(IntervalProgram.from_function(taylor), IntervalProgram.from_function(point), smooth)


def _hermite_parts(n: int):
    """Symbols ``s, h, (q0, v0, a0, q1, v1, a1)`` and the interpolant ``q, dq, ddq`` (module docstring)."""
    s, h = ca.SX.sym("s"), ca.SX.sym("h")
    ends = tuple(ca.SX.sym(nm, n) for nm in ("q0", "v0", "a0", "q1", "v1", "a1"))
    q0, v0, a0, q1, v1, a1 = ends
    D, hh = q1 - q0, h * h / 2
    c1, c2 = h * v0, hh * a0
    c3 = 10 * D - h * (6 * v0 + 4 * v1) - hh * (3 * a0 - a1)
    c4 = -15 * D + h * (8 * v0 + 7 * v1) + hh * (3 * a0 - 2 * a1)
    c5 = 6 * D - 3 * h * (v0 + v1) - hh * (a0 - a1)
    q = q0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    dq = (c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))) / h
    ddq = (2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))) / (h * h)
    return s, h, ends, q, dq, ddq


def hermite_function(n: int) -> ca.Function:
    """``(s, h, q0, v0, a0, q1, v1, a1) -> (q, dq, ddq)``: the interpolant of one piece (for tests and plots).

    Parameters
    ----------
    n : int
        The number of coordinates.

    Returns
    -------
    casadi.Function
        Of s in [0, 1], the piece's length h (s) and the end samples (each ``(n,)``); the quintic Hermite
        interpolant (module docstring) and its first two time derivatives, each ``(n, 1)``.
    """
    s, h, ends, q, dq, ddq = _hermite_parts(n)
    return ca.Function("hermite", [s, h, *ends], [q, dq, ddq])


def _hermite(inv: Inversion) -> _Pieces:
    """The programs of the quintic Hermite interpolant; p = [h, q0, v0, a0, q1, v1, a1]."""
    s, h, ends, q, dq, ddq = _hermite_parts(inv.n)
    G, scale = _instant(inv, q, dq, ddq)
    return _programs(G, scale, s, ca.vertcat(h, *ends))


def _expression(inv: Inversion, ref: ExpressionReference) -> _Pieces:
    """The programs of an expression reference; p = [ta, tb], t = ta + (tb - ta) s."""
    s, ta, tb = ca.SX.sym("s"), ca.SX.sym("ta"), ca.SX.sym("tb")
    tt = ta + (tb - ta) * s
    q, dq, ddq = (ca.substitute(e, ref.t, tt) for e in ref.derivatives())
    G, scale = _instant(inv, q, dq, ddq)
    return _programs(G, scale, s, ca.vertcat(ta, tb))


def _checked_ranges(ranges, names: list[str]) -> list[tuple[int, float, float]]:
    """``[(index, lo, hi)]`` of a declared class, every entry checked (a known symbol, numbers, lo <= hi)."""
    if ranges is None:
        return []
    if not isinstance(ranges, Mapping):
        raise ReferenceClassError(f"ranges must map reference symbols to (lo, hi), got {type(ranges).__name__}")
    out = []
    for nm, r in ranges.items():
        if nm not in names:
            raise ReferenceClassError(f"{nm!r} is not a reference symbol; use {names}")
        try:
            lo, hi = (float(v) for v in r)
        except (TypeError, ValueError):
            raise ReferenceClassError(f"the range of {nm} must be two numbers (lo, hi), got {r!r}") from None
        if not lo <= hi:
            raise ReferenceClassError(f"the range of {nm} must have lo <= hi (no NaN), got ({lo}, {hi})")
        out.append((names.index(nm), lo, hi))
    return out


def enclose_reference(inv: Inversion, ref, ranges: Mapping[str, tuple[float, float]] | None = None, *,
                      feasibility_tol: float = 1e-8, pieces: int | None = None) -> ReferenceEnclosure:
    """Prove that ``ref`` is feasible to ``feasibility_tol`` and inside ``ranges`` at every instant.

    Parameters
    ----------
    inv : Inversion
        The tracking inversion (its rows and columns split the plant).
    ref : Reference or ExpressionReference
        A :class:`~lmict.symbolic.tracking.reference.Reference` (its quintic Hermite interpolant is enclosed) or an
        :class:`ExpressionReference`.
    ranges : Mapping of str to (float, float), optional
        The declared class (reference symbol -> (lo, hi)); symbols left out are enclosed, not checked.
    feasibility_tol : float
        The largest relative residual accepted (as :func:`~lmict.symbolic.tracking.reference.check_reference`;
        ``inf`` checks the class only).
    pieces : int, optional
        Initial pieces of an expression reference (default: one per 10 ms, at least 64).

    Returns
    -------
    ReferenceEnclosure
        Bounds, valid at every instant, of the residual, the acceleration defect and every reference symbol.

    Raises
    ------
    InfeasibleReferenceError
        A piece misses feasibility (proved at its midpoint), or cannot be proved feasible after splitting;
        :class:`ReferenceClassError` the same for the class; both name the time interval and the amounts.
    """
    names = list(inv.ref_names)
    checks = _checked_ranges(ranges, names)
    tol = feasibility_tol
    if isinstance(tol, bool) or not (isinstance(tol, (int, float)) and tol >= 0):
        raise InfeasibleReferenceError(f"feasibility_tol must be a number >= 0 (inf: class only), got {tol!r}")
    if not isinstance(ref, (Reference, ExpressionReference)):
        raise InfeasibleReferenceError(f"a reference is a Reference or an ExpressionReference, not "
                                       f"{type(ref).__name__}")
    if ref.n != inv.n:
        raise InfeasibleReferenceError(f"the reference has {ref.n} coordinates, {inv.plant.name!r} has {inv.n}")
    sampled = isinstance(ref, Reference)
    if sampled:
        progs = _hermite(inv)
        h = np.diff(ref.t)
        P = np.column_stack([h, ref.q[:-1], ref.dq[:-1], ref.ddq[:-1], ref.q[1:], ref.dq[1:], ref.ddq[1:]])
        P, first = np.unique(P, axis=0, return_index=True)     # equal pieces (a hold at rest) enclosed once
        start, length = ref.t[first], h[first]
        kind = "the quintic Hermite interpolant of the samples"
        hint = _rounding_hint(inv.plant.names, ref)
    else:
        k = pieces if pieces is not None else min(MAX_SAMPLES, max(64, math.ceil(ref.duration / 0.01)))
        if isinstance(k, bool) or not (isinstance(k, int) and 1 <= k <= MAX_SAMPLES):
            raise InfeasibleReferenceError(f"pieces must be an integer in [1, {MAX_SAMPLES}], got {k!r}")
        try:
            progs = _expression(inv, ref)
        except IntervalDomainError as err:
            raise InfeasibleReferenceError(f"the reference's dynamics use an operation lmict cannot enclose "
                                           f"({err})") from None
        edges = ref.duration * np.arange(k + 1) / k
        P = np.column_stack([edges[:-1], edges[1:]])
        start, length = edges[:-1], np.diff(edges)
        kind = "CasADi expressions of t, differentiated exactly"
        hint = ""
    advice = ("its expressions must satisfy the unactuated rows of (8): M_u(q_d) ddq_d + N_u(q_d, dq_d) = 0"
              if not sampled else hint or "sample it finer or make its samples one feasible trajectory (plan_move)")
    ctx = _Context(inv, names, checks, float(tol), start, length, kind,
                   "between its samples" if sampled else "(exactly, from its expressions)", advice,
                   f"; {hint}" if hint else "")
    acc = _Accumulator(len(inv.cols_r), len(names))
    for c0 in range(0, P.shape[0], CHUNK):
        _enclose_chunk(progs, P, np.arange(c0, min(c0 + CHUNK, P.shape[0])), ctx, acc)
    return ReferenceEnclosure(acc.sup_r, acc.sup_rel, acc.rel_at, tuple(float(v) for v in acc.sup_d),
                              {nm: (float(acc.rho_lo[i]), float(acc.rho_hi[i])) for i, nm in enumerate(names)},
                              acc.done, kind)


def _rounding_hint(names: tuple[str, ...], ref) -> str:
    """What rounding the samples to doubles alone can do to the interpolant between them ("" if little).

    Each sample of coordinate j is a double, so (whatever was meant) its D = q1 - q0 may be off by the
    spacing of doubles at the coordinate's largest magnitude; the interpolant's dq and ddq then move by up to
    DQ_OF_D and DDQ_OF_D times that over h and h^2 (the module docstring).  Named when the acceleration's
    share exceeds ROUNDING_HINT: a statement of fact about the data, never a verdict (the enclosure decides).
    """
    h = float(np.min(np.diff(ref.t)))
    mag = np.max(np.abs(ref.q), axis=0)
    step = np.spacing(mag)
    acc = DDQ_OF_D * step / (h * h)
    j = int(np.argmax(acc))
    if not acc[j] > ROUNDING_HINT:
        return ""
    return (f"{names[j]} reaches {mag[j]:.3g}, where doubles are {step[j]:.3g} apart: rounding its samples alone "
            f"can move the interpolant's velocity by up to {DQ_OF_D * step[j] / h:.3g} and acceleration by up to "
            f"{acc[j]:.3g} between samples {h:.3g} s apart (finer sampling: more); shift {names[j]}'s origin")


@dataclass(frozen=True, eq=False)
class _Context:
    inv: Inversion
    names: list
    checks: list
    tol: float
    start: np.ndarray
    length: np.ndarray
    kind: str
    where: str
    advice: str
    hint: str = ""          # "; <what the samples' rounding alone does>", appended to a class refusal

    def t_of(self, rows: np.ndarray, s: np.ndarray) -> np.ndarray:
        return self.start[rows] + self.length[rows] * s

    def span(self, row: int, a: float, b: float) -> tuple[float, float]:
        ta, tb = self.t_of(np.array([row, row]), np.array([a, b]))
        return float(ta), float(tb)


class _Accumulator:
    """What the accepted pieces proved, merged."""

    def __init__(self, n_defect: int, n_rho: int) -> None:
        self.sup_r, self.sup_rel, self.rel_at, self.done = 0.0, 0.0, 0.0, 0
        self.sup_d = np.zeros(n_defect)
        self.rho_lo, self.rho_hi = np.full(n_rho, np.inf), np.full(n_rho, -np.inf)


def _enclose_chunk(progs: _Pieces, P: np.ndarray, rows: np.ndarray, ctx: _Context, acc: _Accumulator) -> None:
    """Enclose the pieces ``rows`` (s in [0, 1] each), splitting the undecided ones; merge into ``acc``."""
    nr = len(ctx.inv.rows_u)
    a, b = np.zeros(rows.size), np.ones(rows.size)
    for depth in range(MAX_SPLITS + 1):
        m = 0.5 * (a + b)                                   # a, b dyadic: m is exact, inside [a, b]
        pt = np.column_stack([m, m, P[rows]])
        lo, hi, invalid = progs.taylor.evaluate(np.column_stack([a, m, P[rows]]), np.column_stack([b, m, P[rows]]),
                                                strict=False)
        plo, phi, _ = progs.point.evaluate(pt, pt, strict=False)
        absr = np.maximum(np.abs(lo[:, :nr]), np.abs(hi[:, :nr]))
        denom = 1.0 + np.maximum(plo[:, -1], 0.0)
        rel = np.max(absr / denom[:, None], axis=1) if nr else np.zeros(rows.size)
        rlo, rhi = lo[:, 2 * nr:], hi[:, 2 * nr:]
        finite = ~invalid & np.all(np.isfinite(lo), axis=1) & np.all(np.isfinite(hi), axis=1)
        ok = finite & ((rel <= ctx.tol) | (ctx.tol == math.inf))
        inside = finite.copy()
        for i, lo_i, hi_i in ctx.checks:
            inside &= (rlo[:, i] >= lo_i) & (rhi[:, i] <= hi_i)
        good = ok & inside
        _merge(acc, good, absr, rel, lo, hi, rlo, rhi, rows, a, nr, ctx)
        bad = np.flatnonzero(~good)
        if bad.size == 0:
            return
        _refuse_if_proved(bad, plo, phi, nr, ctx, rows, m)
        if depth == MAX_SPLITS or bad.size * PIECE_SPLIT > MAX_PIECES:
            j = bad[0]
            ta, tb = ctx.span(rows[j], a[j], b[j])
            if not finite[j]:
                raise InfeasibleReferenceError(
                    f"the reference cannot be proved feasible between t = {ta:.9g} and {tb:.9g} s: its dynamics are "
                    f"not finite or leave their domain there (a singularity of M22, an infinite value) ({ctx.kind})")
            if not ok[j]:
                raise InfeasibleReferenceError(
                    f"the reference cannot be proved feasible between t = {ta:.9g} and {tb:.9g} s: its unactuated "
                    f"residual is only bounded by {absr[j].max():.3e} (relative {rel[j]:.2e} > {ctx.tol:g}) "
                    f"({ctx.kind}); {ctx.advice}")
            i, lo_i, hi_i = next(c for c in ctx.checks if not (rlo[j, c[0]] >= c[1] and rhi[j, c[0]] <= c[2]))
            raise ReferenceClassError(
                f"the reference cannot be proved to stay in its class between t = {ta:.9g} and {tb:.9g} s: "
                f"{ctx.names[i]} is only enclosed in [{rlo[j, i]:.9g}, {rhi[j, i]:.9g}], the class is "
                f"[{lo_i:g}, {hi_i:g}] (the certificate covers only references inside the declared ranges: keep a "
                f"margin from their ends){ctx.hint}")
        w = (b[bad] - a[bad]) / PIECE_SPLIT
        starts = a[bad][:, None] + w[:, None] * np.arange(PIECE_SPLIT)[None, :]
        ends = np.concatenate([starts[:, 1:], b[bad][:, None]], axis=1)
        a, b = starts.ravel(), ends.ravel()
        rows = np.repeat(rows[bad], PIECE_SPLIT)


def _merge(acc: _Accumulator, g, absr, rel, lo, hi, rlo, rhi, rows, a, nr: int, ctx: _Context) -> None:
    """Merge the accepted pieces ``g`` (a mask) into ``acc``."""
    if not np.any(g):
        return
    acc.sup_r = max(acc.sup_r, float(absr[g].max(initial=0.0)))
    j = int(np.argmax(np.where(g, rel, -1.0)))
    if rel[j] > acc.sup_rel:
        acc.sup_rel, acc.rel_at = float(rel[j]), float(ctx.t_of(rows[j:j + 1], a[j:j + 1])[0])
    if nr:
        defect = np.maximum(np.abs(lo[g, nr:2 * nr]), np.abs(hi[g, nr:2 * nr]))
        acc.sup_d = np.maximum(acc.sup_d, defect.max(axis=0))
    acc.rho_lo = np.minimum(acc.rho_lo, rlo[g].min(axis=0))
    acc.rho_hi = np.maximum(acc.rho_hi, rhi[g].max(axis=0))
    acc.done += int(g.sum())


def _refuse_if_proved(bad, plo, phi, nr: int, ctx: _Context, rows, m) -> None:
    """Raise when a piece's midpoint value already violates a condition (a proof of the violation)."""
    low_r = np.where((plo[bad, :nr] > 0) | (phi[bad, :nr] < 0),
                     np.minimum(np.abs(plo[bad, :nr]), np.abs(phi[bad, :nr])), 0.0)
    if nr:
        rel = low_r.max(axis=1) / (1.0 + np.maximum(phi[bad, -1], 0.0))
        hit = np.flatnonzero(rel > ctx.tol)
        if hit.size:
            j, k = bad[hit[0]], hit[0]
            row = int(np.argmax(low_r[k]))
            t = float(ctx.t_of(rows[j:j + 1], m[j:j + 1])[0])
            raise InfeasibleReferenceError(
                f"the reference is not feasible {ctx.where}: the unactuated row "
                f"{ctx.inv.plant.names[ctx.inv.rows_u[row]]!r} of (8) misses by at least {low_r[k, row]:.3e} "
                f"(relative {rel[k]:.2e} > {ctx.tol:g}) at t = {t:.9g} s; {ctx.advice}")
    for i, lo_i, hi_i in ctx.checks:
        v_lo, v_hi = plo[bad, 2 * nr + i], phi[bad, 2 * nr + i]
        hit = np.flatnonzero((v_lo > hi_i) | (v_hi < lo_i))
        if hit.size:
            j = bad[hit[0]]
            t = float(ctx.t_of(rows[j:j + 1], m[j:j + 1])[0])
            raise ReferenceClassError(
                f"the reference leaves its class {ctx.where}: {ctx.names[i]} = {v_lo[hit[0]]:.9g} at "
                f"t = {t:.9g} s is outside [{lo_i:g}, {hi_i:g}] (the certificate covers only references inside "
                f"the declared ranges){ctx.hint}")


@dataclass(frozen=True)
class ReferenceClaim:
    """What the tracking certificate proves along one checked reference (module docstring).

    ``w`` is an upper bound of :math:`W = \\sup_t \\|P^{1/2}\\Pi[0; \\delta(t)]\\|`; with :math:`W \\le \\alpha`,
    for every initial error in the ellipsoid :math:`\\sqrt{V(t)} \\le \\sqrt{V(0)}e^{-\\alpha t} +
    (W/\\alpha)(1 - e^{-\\alpha t}) \\le 1`: the error stays in the ellipsoid (so the torque bound holds) and
    decays at rate α down to :math:`V \\le (W/\\alpha)^2`.
    """

    w: float
    alpha: float

    @property
    def ratio(self) -> float:
        """:math:`W/\\alpha`: the radius in :math:`\\sqrt V` the error decays to (at most 1)."""
        return self.w / self.alpha

    def __str__(self) -> str:
        return (f"certified along this reference: every error starting in the ellipsoid stays in it and "
                f"sqrt V(t) <= sqrt V(0) e^(-{self.alpha:g} t) + {self.ratio:.2e} (the reference's residual "
                f"perturbs the certified dynamics by W <= {self.w:.2e}, W / alpha = {self.ratio:.2e} <= 1)")

    def to_dict(self) -> dict:
        """The claim as JSON data.

        Returns
        -------
        dict
            ``W``, ``alpha`` and ``W_over_alpha``.
        """
        return {"W": self.w, "alpha": self.alpha, "W_over_alpha": self.ratio}


def reference_claim(ctrl, enc: ReferenceEnclosure) -> ReferenceClaim:
    """The tracking certificate's claim (``ctrl``: a certified
    :class:`~lmict.symbolic.tracking.design.TrackingController`) along a reference whose enclosure is ``enc``.

    The enclosure must lie in the controller's class (every declared range, for all t).
    :math:`W^2 \\le |\\delta|^T|S||\\delta|` with :math:`S = (\\Pi^TP\\Pi)` restricted to the non-commanded
    accelerations and :math:`|\\delta|` the enclosure's bounds; the float sum is raised by a relative
    :math:`10^{-12}` (more than its rounding error for any size here) and the square root by one ulp; the law's
    proved floating-point rounding adds its :math:`\\omega` (:mod:`lmict.symbolic.machine.floating`).

    Parameters
    ----------
    ctrl : TrackingController
        The certified law (its P, alpha, class and rounding claim).
    enc : ReferenceEnclosure
        What :func:`enclose_reference` proved along the reference.

    Returns
    -------
    ReferenceClaim
        W (an upper bound) and alpha, with :math:`W \\le \\alpha`.

    Raises
    ------
    InfeasibleReferenceError
        The design is not certified, the enclosure leaves the class, or W > alpha: the reference's residual is
        too large for this certificate (not certified along it).
    """
    inv, d = ctrl.inversion, ctrl.design
    if not d.certificate.certified:
        raise InfeasibleReferenceError("the tracking design is not certified: nothing is claimed along any reference")
    if not isinstance(enc, ReferenceEnclosure):
        raise InfeasibleReferenceError(f"reference_claim needs a ReferenceEnclosure, got {type(enc).__name__}")
    for nm, (lo, hi) in zip(inv.ref_names, ctrl.ranges, strict=True):
        got = enc.ranges.get(nm)
        if got is None or not (math.isfinite(got[0]) and math.isfinite(got[1]) and lo <= got[0] and got[1] <= hi):
            raise ReferenceClassError(f"the reference is not certified: {nm} is enclosed in {got}, the class of the "
                                      f"design is [{lo:g}, {hi:g}] (check it against the design's ranges)")
    n, alpha = inv.n, float(d.spec.alpha)
    box = d.polytope.sector.box
    names = list(inv.ref_names)
    for k, p in enumerate(inv.perm):                # the law computes ebar_k = x_d[p] - x[p] in doubles
        lo, hi = enc.ranges[names[p]]
        half = min(abs(float(box.lower[k])), abs(float(box.upper[k])))
        step = float(np.spacing(max(abs(lo), abs(hi))))
        if not step <= RESOLUTION * half:
            raise InfeasibleReferenceError(
                f"the reference is not certified in double precision: {names[p]} reaches {max(abs(lo), abs(hi)):.3g}, "
                f"where a double resolves the error {inv.state_names[k]} only to {step:.3g} (more than "
                f"{RESOLUTION:g} of its box half-width {half:g}); shift that coordinate's origin")
    P = np.asarray(d.P, float)
    idx = [n + j for j in inv.cols_r]
    S = (inv.Pi.T @ P @ inv.Pi)[np.ix_(idx, idx)]
    dv = np.asarray(enc.accel, float)
    if dv.shape != (len(idx),) or not np.all(np.isfinite(dv)) or not np.all(np.isfinite(S)):
        raise InfeasibleReferenceError("the reference's acceleration defect is not finite: not certified")
    w2 = float(dv @ np.abs(S) @ dv) * (1 + 1e-12)
    w = float(np.nextafter(math.sqrt(w2), math.inf)) if w2 > 0 else 0.0
    rounding = d.certificate.rounding               # the law's proved rounding perturbs the same W
    if rounding is not None:
        w = float(np.nextafter(w + rounding.omega, math.inf))
    if not w <= alpha:
        raise InfeasibleReferenceError(
            f"the reference is not certified: its residual perturbs the error dynamics by W <= {w:.3e}, more than "
            f"the decay rate alpha = {alpha:g} can absorb (W / alpha = {w / alpha:.3g} > 1); make it feasible to "
            "a smaller residual (plan_move, or a finer sampling)")
    return ReferenceClaim(w, alpha)
