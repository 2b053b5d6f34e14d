"""The enclosures and the metric of P that the sampled-data certificates are built from.

Interval enclosures of matrix expressions over a box (a uniform grid of sub-boxes), their ball matrices, the
Jacobian of the nonlinearities z (the integral form for a quotient), the PDC law in its multilinear form, the box
around the certified ellipsoid, and the metric of :math:`\\hat P = X^{-1}` (a float Cholesky factor with its
constant proved exactly, norms of ball matrices, the drift of the law's proved rounding).
:mod:`lmict.symbolic.sampled.emulation` (the emulation certificate) and :mod:`lmict.symbolic.sampled.lk` (the
Lyapunov-Krasovskii design) both use them.  The lowest module of :mod:`lmict.symbolic.sampled`: it imports from
the layers below (errors, intervals, design) and from no other module of the sampled layer.
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import casadi as ca
import numpy as np

from ..design.controller import Controller
from ..design.exactcheck import is_pd_fractions
from ..errors import SampledDataError
from ..intervals.program import IntervalProgram

#: sub-boxes per Jacobian enclosure (a uniform grid over the coordinates the entries use)
GRID_BOXES = 4096
#: the enclosures hold on the ellipsoid enlarged to V <= 1 + ENLARGE, so that a trajectory on the boundary
#: of the certified ellipsoid is strictly inside the set where they hold
ENLARGE = 1e-6


# ----------------------------------------------------------------------------- enclosures
def _up(v: float) -> float:
    return float(np.nextafter(v, np.inf))


def _grid(used: list[int], lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    splits = max(1, int(GRID_BOXES ** (1.0 / max(len(used), 1))))
    edges = {i: np.linspace(lo[i], hi[i], splits + 1) for i in used}
    cells = list(itertools.product(range(splits), repeat=len(used)))
    L = np.tile(np.where(np.isfinite(lo), lo, 0.0), (len(cells), 1))
    U = np.tile(np.where(np.isfinite(hi), hi, 0.0), (len(cells), 1))
    for r, cell in enumerate(cells):
        for i, c in zip(used, cell, strict=True):
            L[r, i], U[r, i] = edges[i][c], edges[i][c + 1]
    return L, U


def _enclosure(expr: ca.SX, syms: ca.SX, lo: np.ndarray, hi: np.ndarray, what: str
               ) -> tuple[np.ndarray, np.ndarray]:
    """Entrywise [lower, upper] of a matrix expression over the box [lo, hi] of ``syms``: the natural
    interval extension (outward rounded) on a uniform grid of sub-boxes of the coordinates it uses."""
    expr = ca.densify(ca.SX(expr))
    if expr.numel() == 0:
        return np.zeros(expr.shape), np.zeros(expr.shape)
    prog = IntervalProgram.from_function(ca.Function("j", [syms], [ca.vec(expr)], {"cse": True}))
    used = sorted(prog.used_inputs())
    if any(not (math.isfinite(lo[i]) and math.isfinite(hi[i])) for i in used):
        raise SampledDataError(f"{what} depends on a coordinate the box leaves unbounded; bound it with --box")
    L, U = _grid(used, lo, hi)
    o_lo, o_hi, bad = prog.evaluate(L, U, strict=False)
    if np.any(bad) or not (np.all(np.isfinite(o_lo)) and np.all(np.isfinite(o_hi))):
        raise SampledDataError(f"{what} has no finite enclosure over the box around the ellipsoid")
    return (o_lo.min(axis=0).reshape(expr.shape, order="F"), o_hi.max(axis=0).reshape(expr.shape, order="F"))


def _ball(lo: np.ndarray, hi: np.ndarray):
    """The arb matrix of balls containing the intervals [lo, hi]."""
    import flint

    rows = []
    for i in range(lo.shape[0]):
        row = []
        for j in range(lo.shape[1]):
            a, b = float(lo[i, j]), float(hi[i, j])
            mid = a + 0.5 * (b - a)
            rad = _up(max(b - mid, mid - a))
            row.append(flint.arb(mid, rad))
        rows.append(row)
    return flint.arb_mat(rows)


def _z_jacobian(ctrl: Controller, e: ca.SX, lo: np.ndarray, hi: np.ndarray):
    """[dz_j/de_i] as balls (p x n2): direct for smooth z; for a quotient z = n/x_v by the integral form,
    dz/dx_i = int_0^1 d_i d_v n(x', t x_v) dt (i != v) and int_0^1 t d_v^2 n dt (i = v), enclosed over the box
    widened to contain the segment from x_v = 0."""
    import flint

    rows = []
    for nl in ctrl.sector.z:
        if nl.numerator is None or nl.var is None:
            jl, jh = _enclosure(ca.jacobian(nl.expr, e), e, lo, hi, f"dz/de of {nl.name}")
            rows.append((jl.ravel(), jh.ravel(), None))
            continue
        v = nl.var
        J = ca.jacobian(ca.jacobian(nl.numerator, e[v]), e)
        hl, hh = lo.copy(), hi.copy()
        hl[v], hh[v] = min(lo[v], 0.0), max(hi[v], 0.0)
        jl, jh = _enclosure(J, e, hl, hh, f"the derivative of {nl.name}")
        rows.append((jl.ravel(), jh.ravel(), v))
    out = []
    for jl, jh, v in rows:
        row = []
        for i in range(e.numel()):
            a, b = float(jl[i]), float(jh[i])
            if v is not None and i == v:          # int_0^1 t g dt with g in [a, b]: in [a/2, b/2] (exact halving)
                a, b = 0.5 * a, 0.5 * b
            mid = a + 0.5 * (b - a)
            row.append(flint.arb(mid, _up(max(b - mid, mid - a))))
        out.append(row)
    return flint.arb_mat(out) if out else None


def _law_multilinear(F: tuple[np.ndarray, ...], prem: tuple[int, ...], zs: ca.SX, e: ca.SX, zlo: np.ndarray,
                     zhi: np.ndarray) -> tuple[ca.SX, float]:
    """The PDC law :math:`\\sum_k h_k(z)F_k\\bar e` in its multilinear (Moebius) form, and the rounding bound.

    With the controller's own weights :math:`w_j = (z^{hi}_j - z_j)\\,\\mathrm{fl}(1/(z^{hi}_j - z^{lo}_j))` and
    :math:`u_j = w_j - 1/2 \\in [-1/2, 1/2]`, :math:`h_k = \\prod_j(1/2 \\pm u_j)`, so
    :math:`\\sum_k h_kF_k = \\sum_S c_S\\prod_{j\\in S}u_j` with :math:`c_S = 2^{|S| - P}\\sum_k F_k\\prod_{j\\in S}
    \\pm 1`: the same function, written so that interval evaluation sees the small gain *differences*
    :math:`c_S` (S non-empty) instead of cancelling large gains.  The :math:`c_S` are computed exactly and
    rounded to floats; ``r`` bounds the spectral norm of what the rounding leaves,
    :math:`\\sum_S|c_S - \\hat c_S|2^{-|S|}`."""
    P = len(prem)
    m, n2 = F[0].shape
    Ff = [[[Fraction(float(v)) for v in row] for row in np.asarray(Fk, float)] for Fk in F]
    u = [(zhi[j] - zs[j]) * (1.0 / (zhi[j] - zlo[j])) - 0.5 for j in prem]
    law = ca.SX.zeros(m, 1)
    resid = np.zeros((m, n2))
    for mask in range(2 ** P):
        members = [t for t in range(P) if mask >> (P - 1 - t) & 1]
        c = [[Fraction(0)] * n2 for _ in range(m)]
        for k in range(2 ** P):
            sign = 1
            for t in members:
                sign *= 1 if (k >> (P - 1 - t)) & 1 == 0 else -1
            for i in range(m):
                for j in range(n2):
                    c[i][j] += sign * Ff[k][i][j]
        scale = Fraction(2) ** (len(members) - P)
        chat = np.array([[float(v * scale) for v in row] for row in c])
        for i in range(m):
            for j in range(n2):
                resid[i, j] += float(abs(c[i][j] * scale - Fraction(float(chat[i, j])))) * 0.5 ** len(members)
        mono = ca.SX(1)
        for t in members:
            mono = mono * u[t]
        law = law + mono * ca.mtimes(ca.DM(chat), e)
    r = _up(math.sqrt(float(np.sum(resid * resid))) * (1 + 1e-9) + 1e-300)
    return law, r


def _ellipsoid_box(X: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box {|e_i| <= sqrt((1 + ENLARGE) X_ii)} around the ellipsoid e' X^-1 e <= 1 + ENLARGE, intersected
    with the sector box (every bound of the sector model holds there); outward rounded."""
    r = np.nextafter(np.sqrt((1 + ENLARGE) * np.maximum(np.diag(0.5 * (X + X.T)), 0.0)) * (1 + 1e-12), np.inf)
    return np.maximum(lo, -r), np.minimum(hi, r)


# ----------------------------------------------------------------------------- the metric of P
def _frac(M: np.ndarray) -> list[list[Fraction]]:
    return [[Fraction(float(v)) for v in row] for row in np.asarray(M, float)]


def _metric(X: np.ndarray):
    """(S, S^-1 as balls, c) with S a float Cholesky factor of P = X^-1 and (1/c) S'S <= P <= c S'S proved."""
    import flint

    Xs = 0.5 * (X + X.T)
    S = np.linalg.cholesky(np.linalg.inv(Xs)).T                       # P ~ S'S
    Xf = [[(Fraction(float(X[i, j])) + Fraction(float(X[j, i]))) / 2 for j in range(len(X))] for i in range(len(X))]
    Sf = _frac(S)
    n = len(Sf)
    StS = [[sum((Sf[k][i] * Sf[k][j] for k in range(n)), Fraction(0)) for j in range(n)] for i in range(n)]
    # c S'S - P >= 0  <=>  c X^(1/2)... use congruence by X: X (c S'S) X - X >= 0 (X > 0), all exact
    XSX = [[sum((Xf[i][a] * StS[a][b] * Xf[b][j] for a in range(n) for b in range(n)), Fraction(0))
            for j in range(n)] for i in range(n)]
    for c in (1 + 1e-9, 1 + 1e-6, 1 + 1e-3, 2.0, 10.0):
        cf = Fraction(c)
        upper = [[cf * XSX[i][j] - Xf[i][j] for j in range(n)] for i in range(n)]      # c S'S >= P
        lower = [[Xf[i][j] - XSX[i][j] / cf for j in range(n)] for i in range(n)]      # P >= S'S / c
        if is_pd_fractions(upper) and is_pd_fractions(lower):
            S_ball = flint.arb_mat([[flint.arb(float(v)) for v in row] for row in S])
            return S_ball, S_ball.inv(), c
    raise SampledDataError("the metric of P could not be bounded (ill-conditioned X)")


def _norm_ball(N) -> float:
    """Upper bound of the spectral norm of every matrix in the ball matrix N: the midpoint's norm (a float
    value t proved by t^2 I - M'M > 0 in exact arithmetic) plus the radius matrix's (Frobenius)."""
    rows, cols = N.nrows(), N.ncols()
    mid = np.array([[float(N[i, j].mid()) for j in range(cols)] for i in range(rows)])
    rad = np.array([[float(N[i, j].rad()) for j in range(cols)] for i in range(rows)])
    t = float(np.linalg.norm(mid, 2)) if mid.size else 0.0
    Mf = _frac(mid)
    MtM = [[sum((Mf[k][i] * Mf[k][j] for k in range(rows)), Fraction(0)) for j in range(cols)] for i in range(cols)]
    for _ in range(60):
        t = t * (1 + 1e-9) + 1e-300
        tf = Fraction(t) ** 2
        if is_pd_fractions([[(tf if i == j else 0) - MtM[i][j] for j in range(cols)] for i in range(cols)]):
            break
        t *= 1.01
    else:
        raise SampledDataError("could not bound a matrix norm")
    fro = math.sqrt(_up(float(np.sum(rad * rad)) * (1 + 1e-12)))
    return _up(_up(t) + _up(fro))


def _rounding_drift(ctrl: Controller, S, K, c: float) -> float:
    """d >= sqrt(c) |S K| |Delta|_2: the proved rounding of tau (the certificate's claim) in the metric of P."""
    claim = ctrl.design.certificate.rounding
    if claim is None or claim.tau is None:
        raise SampledDataError("the rounding of the law is not bounded, so no sampled-data claim can cover it")
    d2 = sum((Fraction(float(t)) ** 2 for t in claim.tau), Fraction(0))
    n = math.sqrt(float(d2))
    while Fraction(n) ** 2 < d2:
        n = math.nextafter(n, math.inf)
    return _up(_up(math.sqrt(c)) * _norm_ball(S * K) * n * (1 + 1e-12))

