"""Rigorous reference checks: feasibility and class at every instant, not only at the samples.

A sampled :class:`~lmict.symbolic.reference.Reference` stands for its **quintic Hermite interpolant**: on
:math:`[t_k, t_k + h]`, with :math:`s = (t - t_k)/h \\in [0, 1]` and :math:`D = q_{k+1} - q_k`,

.. math::

    q_d(s) = q_k + s\\,(c_1 + s\\,(c_2 + s\\,(c_3 + s\\,(c_4 + s\\,c_5)))),\\qquad
    c_1 = h\\dot q_k,\\quad c_2 = \\tfrac{h^2}{2}\\ddot q_k,

    c_3 = 10D - h(6\\dot q_k + 4\\dot q_{k+1}) - \\tfrac{h^2}{2}(3\\ddot q_k - \\ddot q_{k+1}),\\quad
    c_4 = -15D + h(8\\dot q_k + 7\\dot q_{k+1}) + \\tfrac{h^2}{2}(3\\ddot q_k - 2\\ddot q_{k+1}),

    c_5 = 6D - 3h(\\dot q_k + \\dot q_{k+1}) - \\tfrac{h^2}{2}(\\ddot q_k - \\ddot q_{k+1}),

the C² trajectory through every sample's :math:`(q, \\dot q, \\ddot q)`, with :math:`\\dot q_d = q_d'(s)/h` and
:math:`\\ddot q_d = q_d''(s)/h^2` exactly (so it is one trajectory by construction).  An
:class:`ExpressionReference` is :math:`q_d(t)` given as CasADi expressions, differentiated exactly.

For either, on every piece :math:`[a, b]` of s, the function
:math:`G(s) = (r, \\delta, \\rho)` — the unactuated residual :math:`r = M_{u}(q_d)\\ddot q_d + N_u(q_d, \\dot q_d)`
of (8), the acceleration defect :math:`\\delta = M_{22}(q_d)^{-1} r` it leaves in the non-commanded rows, and
the reference symbols :math:`\\rho = (q_d, \\dot q_d, \\ddot q_{1d})` — is enclosed by the second-order Taylor form
with Lagrange remainder, in outward-rounded interval arithmetic,

.. math::  G(s) \\in G(m) + G'(m)\\,([a, b] - m) + \\tfrac12 G''([a, b])\\,([a, b] - m)^2,\\quad m = (a+b)/2,

(the plain interval extension when G uses a non-smooth operation), and pieces whose enclosure is too wide
to decide are split (4 ways, 3 times at most).  A reference is refused when a piece is proved to violate a
condition (its midpoint value already does: "misses by") or cannot be proved to meet it ("cannot be proved").

What the enclosure gives the certificate (:func:`reference_claim`): along the reference, the tracking error
obeys the certified error dynamics plus :math:`w = \\Pi[0; \\delta]` (the reference's non-commanded
acceleration differs from :math:`-G(x_d, \\ddot q_{1d})` by :math:`\\delta`), so
:math:`\\dot V \\le -2\\alpha V + 2\\sqrt V\\,W` with :math:`W = \\sup_t \\|P^{1/2} w\\|`, whence
:math:`\\sqrt{V(t)} \\le \\sqrt{V(0)}e^{-\\alpha t} + (W/\\alpha)(1 - e^{-\\alpha t})`: the ellipsoid stays invariant
when :math:`W \\le \\alpha`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ._interval_program import IntervalProgram
from .errors import InfeasibleReferenceError, IntervalDomainError
from .inversion import Inversion, sym_inverse

log = logging.getLogger(__name__)

#: a piece that cannot be decided is split into this many
PIECE_SPLIT = 4
#: at most this many rounds of splitting
MAX_SPLITS = 3
#: at most this many pieces are enclosed in one batch (a bound on memory)
MAX_PIECES = 400_000


class ReferenceClassError(InfeasibleReferenceError):
    """The reference leaves (or cannot be proved to stay in) its declared class."""


@dataclass(frozen=True, eq=False)
class ExpressionReference:
    """A reference given exactly: :math:`q_d(t)` as CasADi SX expressions of the scalar symbol ``t`` on
    :math:`[0, duration]` (its velocity and acceleration are their exact derivatives)."""

    t: ca.SX
    q: ca.SX
    duration: float

    def __post_init__(self) -> None:
        t, q = self.t, self.q
        if not (isinstance(t, ca.SX) and t.numel() == 1 and t.is_symbolic()):
            raise InfeasibleReferenceError("an expression reference needs t, one scalar CasADi SX symbol")
        if not isinstance(q, ca.SX) or q.numel() < 1:
            raise InfeasibleReferenceError("an expression reference needs q, a column of CasADi SX expressions of t")
        others = [s for s in ca.symvar(q) if not ca.is_equal(s, t)]
        if others:
            raise InfeasibleReferenceError(f"the reference expressions depend on {[str(s) for s in others]}, not "
                                           f"only on {t}: substitute the values of every other symbol")
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
                and 0 < self.duration <= 1e4):
            raise InfeasibleReferenceError(f"duration must be a number in (0, 10000] s, got {self.duration!r}")
        object.__setattr__(self, "q", ca.densify(ca.reshape(q, q.numel(), 1)))

    @property
    def n(self) -> int:
        return int(self.q.numel())

    def derivatives(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """:math:`q_d, \\dot q_d, \\ddot q_d` as expressions of t."""
        dq = ca.densify(ca.jacobian(self.q, self.t))
        return self.q, dq, ca.densify(ca.jacobian(dq, self.t))

    def samples(self, dt: float):
        """The :class:`~lmict.symbolic.reference.Reference` of its samples every ``dt`` (a divisor of duration)."""
        from .reference import Reference

        k = int(round(self.duration / dt))
        if not (math.isfinite(dt) and dt > 0) or k < 1 or abs(k * dt - self.duration) > 1e-9 * self.duration:
            raise InfeasibleReferenceError(f"dt = {dt!r} must divide the duration {self.duration:g} s")
        q, dq, ddq = self.derivatives()
        f = ca.Function("ref", [self.t], [q, dq, ddq]).map(k + 1)
        t = dt * np.arange(k + 1)
        Q, V, A = (np.array(o, dtype=float).T for o in f(t[None, :]))
        return Reference(t, Q, V, A)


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
    """``(s, h, q0, v0, a0, q1, v1, a1) -> (q, dq, ddq)``: the interpolant of one piece (for tests and plots)."""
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


def enclose_reference(inv: Inversion, ref, ranges: Mapping[str, tuple[float, float]] | None = None, *,
                      feasibility_tol: float = 1e-8, pieces: int | None = None) -> ReferenceEnclosure:
    """Prove that ``ref`` is feasible to ``feasibility_tol`` and inside ``ranges`` at every instant.

    Parameters
    ----------
    inv
        The tracking inversion (its rows and columns split the plant).
    ref
        A :class:`~lmict.symbolic.reference.Reference` (its quintic Hermite interpolant is enclosed) or an
        :class:`ExpressionReference`.
    ranges
        The declared class (reference symbol -> (lo, hi)); symbols left out are enclosed, not checked.
    feasibility_tol
        The largest relative residual accepted (as :func:`~lmict.symbolic.reference.check_reference`).
    pieces
        Initial pieces of an expression reference (default: one per 10 ms, at least 64).

    Raises
    ------
    InfeasibleReferenceError
        A piece misses feasibility (proved at its midpoint), or cannot be proved feasible after splitting;
        :class:`ReferenceClassError` the same for the class; both name the time interval and the amounts.
    """
    from .reference import Reference

    names = list(inv.ref_names)
    nr = len(inv.rows_u)
    checks = []
    for nm, (lo, hi) in (ranges or {}).items():
        if nm not in names:
            raise ReferenceClassError(f"{nm!r} is not a reference symbol; use {names}")
        checks.append((names.index(nm), float(lo), float(hi)))
    if isinstance(ref, ExpressionReference):
        if ref.n != inv.n:
            raise InfeasibleReferenceError(f"the reference has {ref.n} coordinates, {inv.plant.name!r} has {inv.n}")
        progs = _expression(inv, ref)
        k = pieces if pieces is not None else max(64, math.ceil(ref.duration / 0.01))
        if not (isinstance(k, int) and 1 <= k <= MAX_PIECES):
            raise InfeasibleReferenceError(f"pieces must be an integer in [1, {MAX_PIECES}], got {k!r}")
        edges = ref.duration * np.arange(k + 1) / k
        P = np.column_stack([edges[:-1], edges[1:]])
        start, length = edges[:-1], np.diff(edges)
        kind = "CasADi expressions of t, differentiated exactly"
    elif isinstance(ref, Reference):
        if ref.n != inv.n:
            raise InfeasibleReferenceError(f"the reference has {ref.n} coordinates, {inv.plant.name!r} has {inv.n}")
        progs = _hermite(inv)
        h = np.diff(ref.t)
        P = np.column_stack([h, ref.q[:-1], ref.dq[:-1], ref.ddq[:-1], ref.q[1:], ref.dq[1:], ref.ddq[1:]])
        start, length = ref.t[:-1], h
        kind = "the quintic Hermite interpolant of the samples"
    else:
        raise InfeasibleReferenceError(f"a reference is a Reference or an ExpressionReference, not "
                                       f"{type(ref).__name__}")

    def t_of(rows: np.ndarray, s: np.ndarray) -> np.ndarray:
        return start[rows] + length[rows] * s

    rows = np.arange(P.shape[0])
    a, b = np.zeros(rows.size), np.ones(rows.size)
    sup_r, sup_rel, rel_at = 0.0, 0.0, 0.0
    sup_d = np.zeros(len(inv.cols_r))
    rho_lo = np.full(len(names), np.inf)
    rho_hi = np.full(len(names), -np.inf)
    done = 0
    for depth in range(MAX_SPLITS + 1):
        m = 0.5 * (a + b)
        X = np.column_stack([a, m, P[rows]])
        Y = np.column_stack([b, m, P[rows]])
        try:
            lo, hi, _ = progs.taylor.evaluate(X, Y)
            plo, phi, _ = progs.point.evaluate(np.column_stack([m, m, P[rows]]), np.column_stack([m, m, P[rows]]))
        except IntervalDomainError as err:
            raise InfeasibleReferenceError(f"the reference cannot be checked: its dynamics leave their domain "
                                           f"between samples ({err})") from None
        absr = np.maximum(np.abs(lo[:, :nr]), np.abs(hi[:, :nr]))
        denom = 1.0 + np.maximum(plo[:, -1], 0.0)
        rel = np.max(absr / denom[:, None], axis=1) if nr else np.zeros(rows.size)
        rlo, rhi = lo[:, 2 * nr:], hi[:, 2 * nr:]
        ok = rel <= feasibility_tol
        inside = np.ones(rows.size, bool)
        for i, lo_i, hi_i in checks:
            inside &= (rlo[:, i] >= lo_i) & (rhi[:, i] <= hi_i)
        good = ok & inside
        if np.any(good):
            g = good
            sup_r = max(sup_r, float(absr[g].max(initial=0.0)))
            j = int(np.argmax(np.where(g, rel, -1.0)))
            if rel[j] > sup_rel:
                sup_rel, rel_at = float(rel[j]), float(t_of(rows[j:j + 1], a[j:j + 1])[0])
            sup_d = np.maximum(sup_d, np.max(np.maximum(np.abs(lo[g, nr:2 * nr]), np.abs(hi[g, nr:2 * nr])), axis=0))
            rho_lo = np.minimum(rho_lo, rlo[g].min(axis=0))
            rho_hi = np.maximum(rho_hi, rhi[g].max(axis=0))
            done += int(g.sum())
        bad = np.flatnonzero(~good)
        if bad.size == 0:
            break
        sampled = isinstance(ref, Reference)
        advice = ("sample it finer or make its samples one feasible trajectory (plan_move)" if sampled else
                  "its expressions must satisfy the unactuated rows of (8): M_u(q_d) ddq_d + N_u(q_d, dq_d) = 0")
        _refuse_if_proved(bad, plo, phi, nr, checks, names, feasibility_tol, rows, m, t_of, inv,
                          "between its samples" if sampled else "(exactly, from its expressions)", advice)
        if depth == MAX_SPLITS or bad.size * PIECE_SPLIT > MAX_PIECES:
            j = bad[0]
            ta, tb = (float(v) for v in t_of(rows[j:j + 1], np.array([a[j], b[j]])))
            if not ok[j]:
                raise InfeasibleReferenceError(
                    f"the reference cannot be proved feasible between t = {ta:.9g} and {tb:.9g} s: its unactuated "
                    f"residual is only bounded by {absr[j].max():.3e} (relative {rel[j]:.2e} > {feasibility_tol:g}) "
                    f"({kind}); {advice}")
            i = next(i for i, lo_i, hi_i in checks if not (rlo[j, i] >= lo_i and rhi[j, i] <= hi_i))
            raise ReferenceClassError(
                f"the reference cannot be proved to stay in its class between t = {ta:.9g} and {tb:.9g} s: "
                f"{names[i]} is only enclosed in [{rlo[j, i]:.9g}, {rhi[j, i]:.9g}], the class is "
                f"{dict((names[c[0]], (c[1], c[2])) for c in checks)[names[i]]} (the certificate covers only "
                "references inside the declared ranges: keep a margin from their ends)")
        w = (b[bad] - a[bad]) / PIECE_SPLIT
        starts = a[bad][:, None] + w[:, None] * np.arange(PIECE_SPLIT)[None, :]
        ends = np.concatenate([starts[:, 1:], b[bad][:, None]], axis=1)
        a, b = starts.ravel(), ends.ravel()
        rows = np.repeat(rows[bad], PIECE_SPLIT)
    return ReferenceEnclosure(sup_r, sup_rel, rel_at, tuple(float(v) for v in sup_d),
                              {nm: (float(rho_lo[i]), float(rho_hi[i])) for i, nm in enumerate(names)}, done, kind)


def _refuse_if_proved(bad, plo, phi, nr, checks, names, tol, rows, m, t_of, inv, where: str, advice: str) -> None:
    """Raise when a piece's midpoint value already violates a condition (a proof of the violation)."""
    low_r = np.where((plo[bad, :nr] > 0) | (phi[bad, :nr] < 0),
                     np.minimum(np.abs(plo[bad, :nr]), np.abs(phi[bad, :nr])), 0.0)
    if nr:
        rel = low_r.max(axis=1) / (1.0 + np.maximum(phi[bad, -1], 0.0))
        hit = np.flatnonzero(rel > tol)
        if hit.size:
            j, k = bad[hit[0]], hit[0]
            row = int(np.argmax(low_r[k]))
            t = float(t_of(rows[j:j + 1], m[j:j + 1])[0])
            raise InfeasibleReferenceError(
                f"the reference is not feasible {where}: the unactuated row "
                f"{inv.plant.names[inv.rows_u[row]]!r} of (8) misses by at least {low_r[k, row]:.3e} (relative "
                f"{rel[hit[0]]:.2e} > {tol:g}) at t = {t:.9g} s; {advice}")
    for i, lo_i, hi_i in checks:
        v_lo, v_hi = plo[bad, 2 * nr + i], phi[bad, 2 * nr + i]
        hit = np.flatnonzero((v_lo > hi_i) | (v_hi < lo_i))
        if hit.size:
            j = bad[hit[0]]
            t = float(t_of(rows[j:j + 1], m[j:j + 1])[0])
            raise ReferenceClassError(
                f"the reference leaves its class {where}: {names[i]} = {v_lo[hit[0]]:.9g} at "
                f"t = {t:.9g} s is outside [{lo_i:g}, {hi_i:g}] (the certificate covers only references inside "
                "the declared ranges)")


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
        return self.w / self.alpha

    def __str__(self) -> str:
        return (f"certified along this reference: every error starting in the ellipsoid stays in it and "
                f"sqrt V(t) <= sqrt V(0) e^(-{self.alpha:g} t) + {self.ratio:.2e} (the reference's residual "
                f"perturbs the certified dynamics by W <= {self.w:.2e}, W / alpha = {self.ratio:.2e} <= 1)")

    def to_dict(self) -> dict:
        return {"W": self.w, "alpha": self.alpha, "W_over_alpha": self.ratio}


def reference_claim(inv: Inversion, P: np.ndarray, alpha: float, enc: ReferenceEnclosure) -> ReferenceClaim:
    """The certificate's claim along a reference whose enclosure is ``enc`` (:class:`ReferenceClaim`).

    :math:`W^2 \\le |\\delta|^T|S||\\delta|` with :math:`S = (\\Pi^TP\\Pi)` restricted to the non-commanded
    accelerations and :math:`|\\delta|` the enclosure's bounds; the float sum is raised by a relative
    :math:`10^{-12}` (more than its rounding error for any size here) and the square root by one ulp.

    Raises
    ------
    InfeasibleReferenceError
        W > alpha: the reference's residual is too large for this certificate (not certified along it).
    """
    n = inv.n
    P = np.asarray(P, float)
    if P.shape != (2 * n, 2 * n) or not np.all(np.isfinite(P)) or not (math.isfinite(alpha) and alpha > 0):
        raise InfeasibleReferenceError(f"reference_claim needs P ({2 * n}, {2 * n}) finite and alpha > 0")
    idx = [n + j for j in inv.cols_r]
    S = (inv.Pi.T @ P @ inv.Pi)[np.ix_(idx, idx)]
    d = np.asarray(enc.accel, float)
    if d.shape != (len(idx),) or not np.all(np.isfinite(d)):
        raise InfeasibleReferenceError("the reference's acceleration defect is not finite: not certified")
    w2 = float(d @ np.abs(S) @ d) * (1 + 1e-12)
    w = float(np.nextafter(math.sqrt(w2), math.inf)) if w2 > 0 else 0.0
    if not w <= alpha:
        raise InfeasibleReferenceError(
            f"the reference is not certified: its residual perturbs the error dynamics by W <= {w:.3e}, more than "
            f"the decay rate alpha = {alpha:g} can absorb (W / alpha = {w / alpha:.3g} > 1); make it feasible to "
            "a smaller residual (plan_move, or a finer sampling)")
    return ReferenceClaim(w, float(alpha))
