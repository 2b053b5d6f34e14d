"""A certificate for the sampled-data loop: the law evaluated at t_k, its torque held for one period h.

The generated controller reads :math:`x(t_k)` and holds :math:`\\tau_k = \\tau(\\bar e_k)` (zero-order hold)
until :math:`t_{k+1} = t_k + h`.  The continuous certificate gives, for :math:`V = \\bar e^T\\hat P\\bar e`
(:math:`\\hat P = X^{-1}`, exact) and the closed loop :math:`\\Phi(\\bar e) = f(\\bar e) + g(\\bar e)\\kappa(\\bar e)`
of (10) with the PDC law, :math:`2\\bar e^T\\hat P\\Phi(\\bar e) \\le -2\\alpha V` on the box.  Under the hold

.. math::

    \\dot{\\bar e} = \\Phi(\\bar e) + K(\\bar e)\\,(\\tau_k - \\tau(\\bar e)),\\qquad K = g\\,G^{-1}
    = \\partial\\dot{\\bar e}/\\partial\\tau .

By the mean value theorem (integral form, over the convex box B around the certified ellipsoid),
:math:`\\tau_k - \\tau(\\bar e) = -\\bar T\\delta` and :math:`\\Phi(\\bar e) = \\bar A\\bar e` with
:math:`\\delta = \\bar e - \\bar e_k`, :math:`\\bar T \\in [T]`, :math:`\\bar A \\in [A]`: interval matrices that
enclose the Jacobians of the law and of the closed loop over B.  So
:math:`\\delta(s) = s\\,\\bar A_{avg}\\bar e_k + \\varepsilon(s)`, and with norms in the metric of
:math:`\\hat P` (:math:`W = \\sqrt V`, :math:`\\|M\\| = \\|\\hat P^{1/2}M\\hat P^{-1/2}\\|`),

.. math::

    \\nu \\ge \\|[K][T][A]\\|,\\quad \\beta \\ge \\|[K][T]\\|,\\quad a \\ge \\|[A]\\|,\\quad
    \\kappa \\ge \\|[A] - [K][T]\\|,

    |\\delta(s)| \\le a\\,\\tfrac{e^{\\kappa s} - 1}{\\kappa}W_k,\\qquad
    |\\varepsilon(s)| \\le a\\big(\\tfrac{e^{\\kappa s} - 1}{\\kappa} - s\\big)W_k,

    \\dot W \\le -\\alpha W + \\Big(\\nu s + \\beta a\\big(\\tfrac{e^{\\kappa s} - 1}{\\kappa} - s\\big)\\Big)W_k
    \\;\\Rightarrow\\; W(s) \\le \\gamma(s)W_k,\\quad
    \\gamma(s) = e^{-\\alpha s} + \\tfrac{\\nu s^2}{2} + \\beta a\\Big(\\tfrac{e^{\\kappa s} - 1 - \\kappa s}{\\kappa^2}
    - \\tfrac{s^2}{2}\\Big).

:math:`\\gamma` is convex with :math:`\\gamma(0) = 1`, :math:`\\gamma'(0) = -\\alpha`; if :math:`\\gamma(h) < 1` then
:math:`\\gamma \\le 1` on [0, h]: **between samples** V never exceeds its value at the last sample, so the
certified ellipsoid (inside B, where every enclosure holds) is invariant at all times, and **per sample**
:math:`V_{k+1} \\le \\gamma(h)^2 V_k`.  The torques are those of the law at states of the ellipsoid, so
:math:`|\\tau| \\le \\tau_{max}` and every output bound of the continuous certificate hold too.  The largest
such h, :math:`h^*`, is found by bisection on this certificate (never on simulations).

The leading term keeps the structure of the loop (the norm of the product :math:`KT\\bar A`, not the
product of norms, which is orders of magnitude larger for high-gain loops).  The enclosures are interval
Jacobians on a grid of sub-boxes of B (over the enclosures of z, the chain rule through :math:`z(\\bar e)`;
a quotient :math:`z = n/x_v` through the integral form :math:`z = \\int_0^1\\partial_v n(x', t x_v)\\,dt`), the
products are ball-arithmetic matrix products, the metric is a float Cholesky factor S of
:math:`\\hat P` with :math:`c_1S^TS \\preceq \\hat P \\preceq c_2S^TS` proved exactly, and each norm of a ball
matrix is the norm of its midpoint (proved by an exact positive-definiteness test) plus that of its
radius.  This is an emulation argument: conservative (h* is a lower bound of the true largest period) and
sound.  The law is not assumed exact: its proved rounding :math:`|\\delta| \\le \\Delta`
(:mod:`lmict.symbolic.machine.floating`) adds :math:`K\\delta` to the held dynamics, so
:math:`W(s) \\le \\gamma(s)W_k + d\\,s` with :math:`d = \\|[S K]\\|\\sqrt{c}\\,\\|\\Delta\\|_2` (``drift``), and a
period is certified when :math:`\\gamma(h) - 1 + d\\,h < 0` (then the ellipsoid is invariant and
:math:`\\sqrt{V_{k+1}} \\le \\gamma(h)\\sqrt{V_k} + d\\,h`).  Assumed: the torque is applied at :math:`t_k` (the
computation latency is small against h; the report states the ratio).
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import casadi as ca
import numpy as np

from ..design.controller import Controller
from ..design.exactcheck import is_pd_fractions
from ..errors import LmictError
from ..intervals.program import IntervalProgram

log = logging.getLogger(__name__)

#: sub-boxes per Jacobian enclosure (a uniform grid over the coordinates the entries use)
GRID_BOXES = 4096
#: the certified h* is the lower end of a bisection bracket this tight (relative)
H_STAR_REL_TOL = 1e-3
#: the enclosures hold on the ellipsoid enlarged to V <= 1 + ENLARGE, so that a trajectory on the boundary
#: of the certified ellipsoid is strictly inside the set where they hold
ENLARGE = 1e-6


class SampledDataError(LmictError, ValueError):
    """The sampled-data certificate cannot be formed (an unbounded Jacobian, a non-positive decay rate)."""


@dataclass(frozen=True)
class SampledBounds:
    """Rigorous constants of the sampled-data argument (see the module docstring)."""

    nu: float
    beta: float
    a: float
    kappa: float
    alpha: float
    seconds: float = 0.0
    #: the rounding of the law's gain coefficients, as a perturbation of the decay (~1e-14)
    eps: float = 0.0
    #: the proved rounding of the law's torque, as an additive drift of sqrt(V) per unit time (module docstring)
    drift: float = 0.0

    def gamma_upper(self, h: float) -> float:
        """An upper bound of :math:`\\gamma(h)` (ball arithmetic, 128 bits, upper end of the ball).

        Parameters
        ----------
        h : float
            The sample period [s], positive.

        Returns
        -------
        float
            A double at or above :math:`\\gamma(h)` (with the gains' rounding ``eps``); it may round to 1 for tiny h,
            which is why the decision is :meth:`certifies`.
        """
        import flint

        old = flint.ctx.prec
        flint.ctx.prec = 128
        try:
            H = flint.arb(h)
            k = flint.arb(self.kappa)
            kh = k * H
            rest = ((kh.exp() - 1 - kh) / (k * k) - H * H / 2) if self.kappa > 0 else flint.arb(0)
            ep = flint.arb(self.eps)
            g = (-(flint.arb(self.alpha) - ep) * H).exp() + ep * H + flint.arb(self.nu) * H * H / 2 \
                + flint.arb(self.beta) * flint.arb(self.a) * rest
            return _up(float(g.mid() + g.rad()))
        finally:
            flint.ctx.prec = old

    def _gamma_minus_one(self, h: float):
        r"""A ball (``flint.arb``) containing :math:`\gamma(h) - 1`, computed without forming :math:`\gamma(h)`
        (which rounds to 1 in double for h below ~1e-16/alpha): :math:`\mathrm{expm1}(-(\alpha - \varepsilon)h)
        + \varepsilon h + \nu h^2/2 + \beta a\,((\mathrm{expm1}(\kappa h) - \kappa h)/\kappa^2 - h^2/2)` at
        128 bits, exponents unbounded: about :math:`-\alpha h` for small h with a radius ~2^-128 of it, for
        every h > 0 a double holds (subnormal ones too)."""
        import flint

        H = flint.arb(h)
        k = flint.arb(self.kappa)
        kh = k * H
        rest = ((kh.expm1() - kh) / (k * k) - H * H / 2) if self.kappa > 0 else flint.arb(0)
        ep = flint.arb(self.eps)
        return (-(flint.arb(self.alpha) - ep) * H).expm1() + ep * H + flint.arb(self.nu) * H * H / 2 \
            + flint.arb(self.beta) * flint.arb(self.a) * rest

    @staticmethod
    def _at_128_bits(f: Callable[[], Any]) -> Any:
        import flint

        old = flint.ctx.prec
        flint.ctx.prec = 128
        try:
            return f()
        finally:
            flint.ctx.prec = old

    def gamma_minus_one_upper(self, h: float) -> float:
        r"""An upper bound of :math:`\gamma(h) - 1` in double (for display: the decision is :meth:`certifies`).

        Parameters
        ----------
        h : float
            The sample period [s], positive.

        Returns
        -------
        float
            A double at or above :math:`\gamma(h) - 1` (negative when the period contracts, drift aside).
        """
        def upper() -> float:
            g = self._gamma_minus_one(h)
            return _up(float(g.mid() + g.rad()))

        return self._at_128_bits(upper)

    def certifies(self, h: float) -> bool:
        r""":math:`\gamma(h) < 1`, proved on the ball of :math:`\gamma(h) - 1` (every point of it < 0); never
        decided on :math:`\gamma(h)` or on a bound rounded to a double.

        The drift of the law's rounding is included: the test is :math:`\gamma(h) - 1 + d\,h < 0`.

        Parameters
        ----------
        h : float
            The sample period [s], positive.

        Returns
        -------
        bool
            True when the whole ball is negative (False for h <= 0).
        """
        import flint

        return h > 0 and bool(self._at_128_bits(
            lambda: self._gamma_minus_one(h) + flint.arb(self.drift) * flint.arb(h) < 0))

    def decay_lower(self, h: float) -> float | None:
        r"""A lower bound of the per-sample decay rate :math:`-\ln\gamma(h)/h` (None unless certified).

        Parameters
        ----------
        h : float
            The sample period [s], positive.

        Returns
        -------
        float or None
            :math:`-\mathrm{log1p}(\gamma(h) - 1)/h` rounded down [1/s]; None when :meth:`certifies` fails at h.
        """
        if not self.certifies(h):
            return None

        def rate() -> float:
            import flint

            r = -self._gamma_minus_one(h).log1p() / flint.arb(h)
            return float(np.nextafter(float(r.mid() - r.rad()), -np.inf))

        return self._at_128_bits(rate)

    def h_star(self) -> float:
        """The largest certified period, to :data:`H_STAR_REL_TOL` (the lower end of the final bracket).

        Doubling from :math:`1/\\alpha` until a period fails, then bisection on :meth:`certifies`.

        Returns
        -------
        float
            h* [s]; 0 when alpha <= 0, and the last certified period when periods beyond 1e6 s still certify.
        """
        if self.alpha <= 0:
            return 0.0
        lo, hi = 0.0, 1.0 / self.alpha
        while self.certifies(hi):
            lo, hi = hi, 2 * hi
            if hi > 1e6:
                return lo
        while hi - lo > H_STAR_REL_TOL * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.certifies(mid) else (lo, mid)
        return lo

    def to_dict(self) -> dict:
        """Returns
        -------
        dict
            The constants ``nu``, ``beta``, ``a``, ``kappa``, ``alpha``, ``eps`` and ``drift`` (the design file's and
            the report's record; ``seconds`` is left out).
        """
        return {"nu": self.nu, "beta": self.beta, "a": self.a, "kappa": self.kappa, "alpha": self.alpha,
                "eps": self.eps, "drift": self.drift}


@dataclass(frozen=True)
class SampledCertificate:
    """What the sampled-data certificate proves at period ``h`` (None: only h* was asked for)."""

    h: float | None
    gamma: float | None
    certified: bool
    h_star: float
    bounds: SampledBounds

    @property
    def alpha_h(self) -> float | None:
        """The decay rate per unit time the per-sample contraction gives: :math:`-\\ln\\gamma / h`."""
        if self.h is None or self.gamma is None or not self.certified:
            return None
        return self.bounds.decay_lower(self.h)          # from gamma - 1: right where gamma rounds to 1

    def to_dict(self) -> dict:
        """Returns
        -------
        dict
            ``sample_period`` (s or None), ``gamma``, ``certified``, ``h_star``, ``alpha_h``, the ``bounds``, and in
            words the ``method`` and what it ``assumes``.
        """
        return {"sample_period": self.h, "gamma": self.gamma, "certified": self.certified, "h_star": self.h_star,
                "alpha_h": self.alpha_h, "bounds": self.bounds.to_dict(),
                "method": "emulation of the continuous certificate: mean-value interval Jacobians of the law and "
                          "the closed loop over the box around the ellipsoid, their product in the metric of P "
                          "(ball arithmetic, exact norm checks), Gronwall for the remainder",
                "assumes": "torque applied at the sampling instant (the law's rounding is covered: drift)"}

    def _contraction(self) -> str:
        """gamma(h)^2 as printed: 6 decimals, or exp(-2 (decay) h) when it would print as 1.000000."""
        if self.gamma is None or self.h is None:
            return "?"
        if self.gamma ** 2 < 1 - 1e-6:
            return f"{self.gamma ** 2:.6f}"
        rate = self.alpha_h            # gamma <= exp(-rate h): gamma^2 <= exp(-2 rate h)
        return "?" if rate is None else f"exp(-{2 * rate:.6g} h)"

    def __str__(self) -> str:
        b = self.bounds
        out = ["Sampled-data certificate (zero-order hold of tau, emulation of the continuous certificate):",
               f"  enclosures in the metric of P: |KTA| <= {b.nu:.4g}, |KT| <= {b.beta:.4g}, |A| <= {b.a:.4g}, "
               f"|A - KT| <= {b.kappa:.4g}  ({b.seconds:.2f} s)",
               f"  largest certified sample period h* = {self.h_star * 1e3:.4g} ms"]
        if self.h is not None:
            if self.certified:
                out.append(f"  at h = {self.h * 1e3:.4g} ms: CERTIFIED. V(t) <= V(t_k) between samples (the "
                           f"ellipsoid is invariant), V(t_k+1) <= {self._contraction()} V(t_k)"
                           + (f" + rounding (sqrt V: + {b.drift * self.h:.3g})" if b.drift > 0 else "") + " (decay "
                           f"{self.alpha_h:.4g} 1/s against alpha = {b.alpha:g}), |tau| <= tau_max and the output "
                           "bounds as in continuous time")
            else:
                out.append(f"  at h = {self.h * 1e3:.4g} ms: NOT certified (gamma(h) <= {self.gamma:.6g} is not "
                           f"< 1); use h <= h* = {self.h_star * 1e3:.4g} ms")
        return "\n".join(out)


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


def sampled_bounds(ctrl: Controller) -> SampledBounds:
    """The rigorous constants of the sampled-data certificate of a certified continuous design.

    Computes the enclosures (:func:`jacobian_enclosures`), the metric S of P with its constant c, then
    :math:`\\nu = c\\|[K][T][A]\\|`, :math:`\\beta = c\\|[K][T]\\|`, :math:`a = \\|[A]\\|` (grown by the gains'
    rounding) and :math:`\\kappa = \\|[A] - [K][T]\\|` in that metric, the rounding ``eps`` of the multilinear gain
    coefficients and the drift d of the law's proved rounding.

    Parameters
    ----------
    ctrl : Controller
        A certified continuous design with alpha > 0 and a proved rounding of its law.

    Returns
    -------
    SampledBounds
        The constants, with the seconds they took.
    """
    t0 = time.perf_counter()
    enc = jacobian_enclosures(ctrl)
    T, A, K, G, g, r_gain = enc["T"], enc["A"], enc["K"], enc["G"], enc["g"], enc["r_gain"]
    S, Si, c = _metric(np.asarray(ctrl.design.X, float))
    KT = K * T
    nu = c * _norm_ball(S * KT * A * Si)
    beta = c * _norm_ball(S * KT * Si)
    a_ = _norm_ball(S * A * Si)
    kap = _norm_ball(S * (A - KT) * Si)
    # the float rounding of the multilinear gain coefficients: tau = tau_hat + G R(z) e with |R| <= r_gain
    si_norm = _norm_ball(Si)
    rho = _up(_norm_ball(G) * r_gain * si_norm * math.sqrt(c) * (1 + 1e-12))
    eps = _up(math.sqrt(c) * _norm_ball(S * K) * rho)
    eps_a = _up(math.sqrt(c) * _norm_ball(S * g) * r_gain * si_norm * math.sqrt(c) + 2 * eps)
    sb = SampledBounds(_up(nu), _up(beta), _up(a_ + eps_a), kap, float(ctrl.design.spec.alpha),
                       time.perf_counter() - t0, eps, _rounding_drift(ctrl, S, K, c))
    log.info("sampled-data bounds of %r: %s (%.2f s)", ctrl.plant.name, sb.to_dict(), sb.seconds)
    return sb


def jacobian_enclosures(ctrl: Controller) -> dict:
    """Ball matrices over the box B around the certified ellipsoid: T of the law, A of the closed loop,
    K = d(ebar dot)/d tau, G the gain of (9), g of (10); ``box`` = B and ``r_gain`` the rounding bound.

    Parameters
    ----------
    ctrl : Controller
        A certified continuous design with alpha > 0.

    Returns
    -------
    dict
        ``T`` (m, 2n), ``A`` (2n, 2n), ``K`` (2n, m), ``G`` (m, m), ``g`` (2n, m) as ``flint.arb_mat``; ``box`` the
        pair (lo, hi) of (2n,) ndarrays of B; ``r_gain`` (float) the norm bound of the gain coefficients'
        rounding.

    Raises
    ------
    SampledDataError
        When the design is not certified or its alpha is not positive (and, from the enclosures, when an entry
        depends on an unbounded coordinate or has no finite enclosure over B).
    """
    d = ctrl.design
    if not d.certificate.certified:
        raise SampledDataError("the continuous design is not certified: there is nothing to emulate")
    if not float(d.spec.alpha) > 0:
        raise SampledDataError("the sampled-data certificate needs a certified decay rate alpha > 0 (the held "
                               "torque is a perturbation that only a strict decay can absorb); design with --alpha")
    inv, sm, poly = ctrl.inversion, ctrl.sector, ctrl.polytope
    e = inv.ebar
    m, p = inv.m, sm.p
    X = np.asarray(d.X, float)
    lo, hi = _ellipsoid_box(X, np.asarray(sm.box.lower, float), np.asarray(sm.box.upper, float))
    zs = ca.SX.sym("zeta", p)
    zlo, zhi = np.asarray(poly.z_lower, float), np.asarray(poly.z_upper, float)
    f = d.formulation
    prem = tuple(range(p)) if f is None else tuple(f.premises)
    kappa_law, r_gain = _law_multilinear(d.F, prem, zs, e, zlo, zhi)
    G, off = inv.to_e(inv.gain), inv.to_e(inv.offset)
    tau = ca.mtimes(G, kappa_law) + off
    phi = inv.drift + ca.mtimes(inv.input_map, kappa_law)
    ez = ca.vertcat(e, zs)
    ezlo, ezhi = np.concatenate([lo, zlo]), np.concatenate([hi, zhi])
    Z = _z_jacobian(ctrl, e, lo, hi)

    def jacobian(y: ca.SX, what: str):
        Je = _ball(*_enclosure(ca.jacobian(y, e), ez, ezlo, ezhi, f"d{what}/de"))
        if not p:
            return Je
        return Je + _ball(*_enclosure(ca.jacobian(y, zs), ez, ezlo, ezhi, f"d{what}/dz")) * Z

    T = jacobian(tau, "tau")
    A = jacobian(phi, "Phi")
    Kmat = ca.mtimes(inv.input_map, ca.inv(G) if m > 1 else 1 / G)
    K = _ball(*_enclosure(Kmat, e, lo, hi, "d(ebar dot)/d tau"))
    return {"T": T, "A": A, "K": K, "G": _ball(*_enclosure(G, e, lo, hi, "the gain of (9)")),
            "g": _ball(*_enclosure(inv.input_map, e, lo, hi, "g of (10)")), "box": (lo, hi), "r_gain": r_gain}


def sampled_or_reason(ctrl: Controller, h: float | None = None) -> tuple[SampledCertificate | None, str]:
    """The sampled-data certificate at ``h`` (h* only when None), or None and why none can be formed: an
    uncertified design, no decay rate, an unbounded Jacobian (logged).

    Parameters
    ----------
    ctrl : Controller
        The design.
    h : float or None
        The sample period [s]; None: only h*.

    Returns
    -------
    certificate : SampledCertificate or None
        The certificate, None when it cannot be formed.
    reason : str
        Why not (empty when a certificate is returned).
    """
    d = ctrl.design
    if not d.certificate.certified:
        return None, "the continuous design is not certified, so no sampled-data certificate is formed"
    if not d.spec.alpha > 0:
        return None, "alpha = 0: the sampled-data certificate needs a decay rate to spend on the sampling"
    try:
        return certify_sampled(ctrl, h), ""
    except LmictError as err:
        log.warning("no sampled-data certificate for %r: %s", ctrl.plant.name, err)
        return None, f"the sampled-data certificate could not be formed ({type(err).__name__}: {err})"


def certify_sampled(ctrl: Controller, h: float | None = None, bounds: SampledBounds | None = None
                    ) -> SampledCertificate:
    """The sampled-data certificate at period ``h`` (seconds; None: h* only).

    Parameters
    ----------
    ctrl : Controller
        A certified continuous design with alpha > 0.
    h : float or None
        The sample period [s], in (0, 10]; None: only h* is computed.
    bounds : SampledBounds or None
        Constants already computed for this design (:func:`sampled_bounds`); None computes them.

    Returns
    -------
    SampledCertificate
        ``certified`` when :math:`\\gamma(h) - 1 + d\\,h < 0` is proved (with h None: when h* > 0), h* and the
        bounds.

    Raises
    ------
    SampledDataError
        When ``h`` is not a number of seconds in (0, 10] (and from :func:`sampled_bounds` when the constants
        cannot be formed).
    """
    if h is not None and not (isinstance(h, (int, float)) and math.isfinite(h) and 0 < h <= 10.0):
        raise SampledDataError(f"sample period {h!r}: give a period in seconds in (0, 10]")
    sb = bounds if bounds is not None else sampled_bounds(ctrl)
    hs = sb.h_star()
    if h is None:
        return SampledCertificate(None, None, hs > 0, hs, sb)
    g = sb.gamma_upper(h)
    return SampledCertificate(float(h), g, sb.certifies(float(h)), hs, sb)
