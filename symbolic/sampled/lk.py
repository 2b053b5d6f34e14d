"""The sampled-data certificate of a design made for the period h: an input-delay Lyapunov–Krasovskii proof.

The generated C reads :math:`\\bar e_k = \\bar e(t_k)` and holds :math:`\\tau_k` for :math:`t \\in [t_k, t_k + h)`.
With (9), :math:`\\tau = G(\\bar e)u + o(\\bar e)`, the loop between samples is the sector model with the
*effective* virtual input :math:`u(t) = \\phi(\\bar e(t); \\tau_k)`, :math:`\\phi(\\bar e; \\tau) = G(\\bar e)^{-1}
(\\tau - o(\\bar e))`.  The law computed at :math:`\\bar e_k` is :math:`u_k = \\sum_j h_j(\\bar e_k)F_j\\bar e_k`
(its float evaluation :math:`\\tau_k + d`, :math:`|d| \\le \\Delta`, :mod:`lmict.symbolic.machine.floating`).  With
:math:`\\delta = \\bar e - \\bar e_k` and the mean value theorem on the convex region :math:`B_s` (the box scaled
by s, which holds the certified ellipsoid),

.. math::

    u(t) = u_k + M_0\\delta + \\nu,\\qquad
    |\\nu_r| \\le \\sum_c a_{rc}|\\delta_c| + \\omega_r,

    a = R + \\mu\\,\\eta^T\\ (\\text{scheduled gains}),\\qquad
    \\omega = |G^{-1}|\\,\\Delta,

where :math:`M_0 \\pm R` encloses :math:`\\partial\\phi/\\partial\\bar e` over :math:`B_s \\times \\{|\\tau| \\le
\\bar\\tau\\}` (:math:`\\bar\\tau = \\bar G\\mu + \\bar o` over :math:`B_s`, since :math:`|u_k| \\le \\mu` on the
ellipsoid), and :math:`\\eta_c = 2\\sum_l \\max|\\partial z_l/\\partial\\bar e_c| / (z_l^1 - z_l^0)` bounds
:math:`\\sum_j|h_j(\\bar e_k) - h_j(\\bar e)| \\le \\eta^T|\\delta|` (a tensor product of memberships moves by at
most the sum of its factors' moves), so the gain-scheduling difference
:math:`\\sum_j(h_j(\\bar e_k) - h_j(\\bar e))F_j\\bar e_k` is at most :math:`\\mu\\,\\eta^T|\\delta|` per actuator
(every :math:`|F_j\\bar e_k| \\le \\mu`).  A common gain has no such term.  By Cauchy–Schwarz,
:math:`\\nu^T\\nu \\le (1 + \\rho)\\delta^TD\\delta + (1 + 1/\\rho)|\\omega|^2`,
:math:`D = \\mathrm{diag}_c(\\sum_r s_ra_{rc})`, :math:`s_r = \\sum_c a_{rc}`.

The loop is :math:`\\dot{\\bar e} = \\sum_{ij}h_ih_j\\,(A_i\\bar e + B_iF_j(\\bar e - \\delta) + B_iM_0\\delta +
B_i\\nu)` (memberships at t).  With the functional (Fridman 2010, Automatica 46)

.. math::

    V = \\bar e^TP\\bar e + (h - \\tau)\\int_{t_k}^t e^{2\\alpha(s - t)}\\dot{\\bar e}^TU\\dot{\\bar e}\\,ds,
    \\qquad \\tau = t - t_k,

Jensen's inequality (:math:`\\int_{t_k}^t\\dot{\\bar e}^TU\\dot{\\bar e} \\ge \\delta^TU\\delta/\\tau`,
:math:`e^{2\\alpha(s - t)} \\ge e^{-2\\alpha h} \\ge r`), the descriptor identity
:math:`0 = 2(\\bar e^TP_2^T + \\dot{\\bar e}^TP_3^T)(\\ldots - \\dot{\\bar e})` and the S-procedure with
:math:`\\lambda > 0`, :math:`\\dot V + 2\\alpha V \\le \\xi^T\\Phi\\xi + c` for
:math:`\\xi = (\\bar e, \\dot{\\bar e}, \\delta, \\nu)`, :math:`c = \\lambda(1 + 1/\\rho)|\\omega|^2` and

.. math::

    \\Phi_{ij} = \\begin{bmatrix}
    2\\alpha P + \\mathrm{He}(P_2^TA^c_{ij}) & P - P_2^T + A^{cT}_{ij}P_3 & -P_2^TB_i(F_j - M_0) & P_2^TB_i\\\\
    * & -P_3 - P_3^T + hU & -P_3^TB_i(F_j - M_0) & P_3^TB_i\\\\
    * & * & -\\tfrac{r}{h}U + \\lambda(1 + \\rho)D & 0\\\\
    * & * & * & -\\lambda I\\end{bmatrix},\\quad A^c_{ij} = A_i + B_iF_j,

(the :math:`(h - \\tau)` term is affine in :math:`\\tau` with a non-negative coefficient: worst at
:math:`\\tau = 0`).  Tuan's relaxation :math:`\\tfrac{2}{r - 1}\\Phi_{ii} + \\Phi_{ij} + \\Phi_{ji} \\prec 0`
(or :math:`\\Phi_i \\prec 0` for a common gain) gives :math:`\\dot V \\le -2\\alpha V + c`.  V is continuous at
the samples (the integral term vanishes at :math:`t_{k+1}^-` and restarts empty), so

.. math::

    \\bar e^TP\\bar e(t) \\le V(t) \\le e^{-2\\alpha(t - t_k)}\\,\\bar e_k^TP\\bar e_k
    + \\tfrac{c}{2\\alpha}(1 - e^{-2\\alpha(t - t_k)}),

**between samples**: the ellipsoid :math:`\\{\\bar e^TP\\bar e \\le 1\\}` is invariant (when :math:`c \\le 2\\alpha`;
the trajectory cannot reach its boundary from inside, so it never leaves :math:`B_s` where every bound holds);
**per sample**: :math:`V_{k+1} \\le e^{-2\\alpha h}V_k + c\\,h`.  Every :math:`\\Phi` is re-checked here in exact
rational arithmetic, with P the exact inverse of the design's X (the ellipsoid of the continuous certificate), a
rational :math:`r \\le e^{-2\\alpha h}` (128-bit ball arithmetic), the rationals of the floats of D (rounded up),
and a shift covering the polytope's vertex perturbations and the gains' implementation error (the perturbed
descriptor term moves :math:`\\Phi` by at most :math:`2\\|[P_2\\ P_3]\\|_F\\,\\|\\Delta M\\|_F`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from fractions import Fraction
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np

from ..design.exactcheck import is_pd_fractions
from ..errors import SampledDataError, SampledDesignError

log = logging.getLogger(__name__)

#: the Cauchy–Schwarz split of the rounding term: nu'nu <= (1 + RHO) delta'D delta + (1 + 1/RHO) |omega|^2
RHO = 1e-3


def _up(v: float) -> float:
    return float(np.nextafter(float(v), np.inf))


def _fr(a: Any) -> np.ndarray:
    """An object array of the exact rationals of a float array."""
    arr = np.atleast_2d(np.asarray(a, float))
    if not np.all(np.isfinite(arr)):
        raise SampledDesignError("a non-finite entry in a matrix of the sampled-data certificate")
    return np.array([[Fraction(float(v)) for v in row] for row in arr], dtype=object)


@dataclass(frozen=True)
class InputVariation:
    """The bound on the effective input's variation over one period, over the region ``s`` x box.

    ``M0`` (m x n) the midpoint of the Jacobian enclosure of :math:`\\phi`, ``a`` (m x n) the per-entry bounds of
    :math:`|\\nu|` per :math:`|\\delta|` (radius plus, for scheduled gains, :math:`\\mu\\eta`), ``D`` the diagonal of
    the quadratic bound, ``omega`` the rounding term per actuator, ``tau_bar`` the torque range used."""

    scale: float
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    M0: np.ndarray
    a: np.ndarray
    D: tuple[float, ...]
    omega: tuple[float, ...]
    tau_bar: tuple[float, ...]
    scheduled: bool

    def to_dict(self) -> dict:
        """Returns
        -------
        dict
            Every field as lists (``M0`` and ``a`` nested), with the Cauchy–Schwarz split ``rho`` (:data:`RHO`).
        """
        return {"scale": self.scale, "lower": list(self.lower), "upper": list(self.upper),
                "M0": np.asarray(self.M0).tolist(), "a": np.asarray(self.a).tolist(), "D": list(self.D),
                "omega": list(self.omega), "tau_bar": list(self.tau_bar), "scheduled": self.scheduled, "rho": RHO}


def _enc(expr: ca.SX, syms: ca.SX, lo: np.ndarray, hi: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    from .enclosures import _enclosure

    try:
        return _enclosure(expr, syms, lo, hi, what)
    except SampledDataError as err:
        raise SampledDesignError(str(err)) from None


def input_variation(poly: Any, mu: tuple[float, ...], scale: float, scheduled: bool,
                    rounding_tau: tuple[float, ...] | None) -> InputVariation:
    """The rigorous constants of :math:`\\nu` (module docstring) over the box scaled by ``scale`` in (0, 1].

    Parameters
    ----------
    poly : Polytope
        The design's sector polytope (its sector model's inversion, box and nonlinearities z with their ranges).
    mu : tuple of float
        The bound :math:`|u_k| \\le \\mu` per actuator on the ellipsoid (the spec's input bound), length m.
    scale : float
        The region :math:`B_s`: the box scaled by s in (0, 1] (a Python float).
    scheduled : bool
        Scheduled gains (adds the memberships' variation :math:`\\mu\\eta` to ``a``); False: a common gain.
    rounding_tau : tuple of float or None
        The proved rounding :math:`\\Delta` of the law's torque per actuator (the held torque is the float one);
        None: an exact law (:math:`\\omega = 0`).

    Returns
    -------
    InputVariation
        :math:`M_0`, ``a``, ``D`` (rounded up), :math:`\\omega` and :math:`\\bar\\tau` over :math:`B_s`.

    Raises
    ------
    SampledDesignError
        The scale is not in (0, 1], the box is unbounded where the Jacobians depend on it, or an enclosure
        is not finite.
    """
    from .enclosures import _z_jacobian

    if not (isinstance(scale, float) and 0 < scale <= 1):
        raise SampledDesignError(f"region scale {scale!r}: give a number in (0, 1]")
    sm = poly.sector
    inv = sm.inversion
    e = inv.ebar
    n2, m = e.numel(), inv.m
    lo = scale * np.asarray(sm.box.lower, float)
    hi = scale * np.asarray(sm.box.upper, float)
    G, o = inv.to_e(inv.gain), inv.to_e(inv.offset)
    gl, gh = _enc(G, e, lo, hi, "the gain of (9)")
    ol, oh = _enc(o, e, lo, hi, "the offset of (9)")
    Gbar = np.maximum(np.abs(gl), np.abs(gh))
    obar = np.maximum(np.abs(ol), np.abs(oh)).ravel()
    mu_v = np.asarray(mu, float).ravel()
    tau_bar = np.array([_up(_up(float(np.sum(Gbar[k] * mu_v)) * (1 + 1e-12)) + obar[k]) * (1 + 1e-12)
                        for k in range(m)])
    if rounding_tau is not None:                 # the held torque is the float one: tau_k + d, |d| <= Delta
        tau_bar = np.array([_up(t + float(d)) for t, d in zip(tau_bar, rounding_tau, strict=True)])
    ts = ca.SX.sym("tau_k", m)
    Ginv = ca.inv(G) if m > 1 else 1 / G
    phi = ca.mtimes(Ginv, ts - o)
    jl, jh = _enc(ca.jacobian(phi, e), ca.vertcat(e, ts), np.concatenate([lo, -tau_bar]),
                  np.concatenate([hi, tau_bar]), "d phi/d e (the effective input's Jacobian)")
    M0 = 0.5 * (jl + jh)
    rad = np.array([[_up(max(jh[r, c] - M0[r, c], M0[r, c] - jl[r, c])) for c in range(n2)] for r in range(m)])
    a = rad.copy()
    if scheduled and sm.p:
        Z = _z_jacobian(SimpleNamespace(sector=sm), e, lo, hi)
        rng = np.asarray(poly.z_upper, float) - np.asarray(poly.z_lower, float)
        eta = np.zeros(n2)
        for lz in range(Z.nrows()):
            for c in range(n2):
                zb = Z[lz, c]
                eta[c] = _up(eta[c] + _up(_up(abs(float(zb.mid())) + float(zb.rad())) / rng[lz] * (1 + 1e-12)))
        a = np.array([[_up(a[r, c] + _up(2 * mu_v[r] * eta[c] * (1 + 1e-12))) for c in range(n2)]
                      for r in range(m)])
    aq = [[Fraction(float(v)) for v in row] for row in a]
    s = [sum(row, Fraction(0)) for row in aq]
    Dq = [sum((s[r] * aq[r][c] for r in range(m)), Fraction(0)) for c in range(n2)]
    D = tuple(_up_frac(d) for d in Dq)
    ginv_l, ginv_h = _enc(Ginv, e, lo, hi, "the inverse gain of (9)")
    Gi = np.maximum(np.abs(ginv_l), np.abs(ginv_h))
    dlt = np.zeros(m) if rounding_tau is None else np.asarray(rounding_tau, float)
    omega = tuple(_up(float(np.sum(Gi[r] * dlt)) * (1 + 1e-9)) for r in range(m))
    if not all(math.isfinite(v) for v in (*D, *omega, *tau_bar)):
        raise SampledDesignError("the effective input's variation has no finite bound over the region")
    return InputVariation(float(scale), tuple(float(v) for v in lo), tuple(float(v) for v in hi), M0, a, D, omega,
                          tuple(float(v) for v in tau_bar), bool(scheduled and sm.p))


def _up_frac(q: Fraction) -> float:
    v = float(q)
    while Fraction(v) < q:
        v = math.nextafter(v, math.inf)
    return v


def r_lower(alpha: float, h: float) -> Fraction:
    """A rational :math:`r \\le e^{-2\\alpha h}` (128-bit ball arithmetic, the lower end, as a float).

    Parameters
    ----------
    alpha : float
        The decay rate [1/s].
    h : float
        The sample period [s].

    Returns
    -------
    fractions.Fraction
        The double just below the lower end of the ball of :math:`e^{-2\\alpha h}`, exactly.
    """
    import flint

    old = flint.ctx.prec
    flint.ctx.prec = 128
    try:
        v = (-2 * flint.arb(alpha) * flint.arb(h)).exp()
        lo = float(v.mid() - v.rad())
    finally:
        flint.ctx.prec = old
    return Fraction(float(np.nextafter(lo, -np.inf)))


@dataclass(frozen=True)
class LKMatrices:
    """The multipliers of the functional, in the original coordinates (floats; checked as rationals)."""

    U: np.ndarray
    P2: np.ndarray
    P3: np.ndarray
    lam: float
    #: the congruence of the check, :math:`T_e` in the scaled coordinates and sigma (None: the inverse of the scaled
    #: P2 and 1/lambda, the synthesis' own); any invertible T gives the same definiteness
    Te: np.ndarray | None = None
    sigma: float | None = None

    def to_dict(self) -> dict:
        """Returns
        -------
        dict
            ``U``, ``P2``, ``P3`` (nested lists), ``lambda``, and ``Te`` and ``sigma`` when the congruence is given.
        """
        return {"U": self.U.tolist(), "P2": self.P2.tolist(), "P3": self.P3.tolist(), "lambda": self.lam,
                **({} if self.Te is None else {"Te": np.asarray(self.Te).tolist(), "sigma": self.sigma})}


def pairs(r: int, common: bool) -> list[tuple[tuple[int, int], ...]]:
    """The terms of each relaxed LMI: Tuan's (2/(r-1)) Phi_ii + Phi_ij + Phi_ji, or Phi_i for a common gain
    (given as ((i, j, weight) ...) lists below, here as index pairs).

    Parameters
    ----------
    r : int
        The number of vertices of the polytope.
    common : bool
        One common gain (:math:`\\Phi_i` with j = 0) instead of gains scheduled on the vertices.

    Returns
    -------
    list of tuple of (int, int)
        One tuple per LMI: ``((i, 0),)`` for a common gain or r = 1, else ``((i, i), (i, j), (j, i))`` for every
        ordered (i, j) (weights applied when the terms are combined).
    """
    if common or r == 1:
        return [((i, 0),) for i in range(r)]
    return [((i, i), (i, j), (j, i)) for i in range(r) for j in range(r)]


def _phi(P, U, P2, P3, lam, A, B, F, M0, D, h, r, alpha, one_plus_rho):
    """Phi_ij (object arrays: exact rationals, or floats) for one vertex (A, B) and one gain F."""
    n2, m = B.shape
    Ac = A + B.dot(F)
    BF = B.dot(F - M0)
    Z = np.zeros((n2, m), dtype=object) + 0
    Dm = np.zeros((n2, n2), dtype=object) + 0
    for c in range(n2):
        Dm[c, c] = D[c]
    P2t, P3t = P2.T, P3.T
    b11 = 2 * alpha * P + P2t.dot(Ac) + Ac.T.dot(P2)
    b12 = P - P2t + Ac.T.dot(P3)
    b13 = -P2t.dot(BF)
    b14 = P2t.dot(B)
    b22 = -P3 - P3t + h * U
    b23 = -P3t.dot(BF)
    b24 = P3t.dot(B)
    b33 = -(r / h) * U + lam * one_plus_rho * Dm
    b44 = -lam * np.eye(m, dtype=object) if isinstance(lam, Fraction) else -lam * np.eye(m)
    return np.block([[b11, b12, b13, b14], [b12.T, b22, b23, b24], [b13.T, b23.T, b33, Z], [b14.T, b24.T, Z.T, b44]])


def _region_scaling(var: InputVariation, mu: float) -> tuple[np.ndarray, float]:
    """The diagonal S of the region's half-widths and mu: the check runs on :math:`T^T\\Phi T`,
    :math:`T = \\mathrm{diag}(S, S, S, \\mu I)` (a congruence by exact rationals: the same definiteness), where the
    LMIs are well conditioned and the perturbation shift is not inflated by the units."""
    bw = np.array([max(abs(lo), abs(hi)) for lo, hi in zip(var.lower, var.upper, strict=True)])
    if not (np.all(np.isfinite(bw)) and np.all(bw > 0) and math.isfinite(mu) and mu > 0):
        raise SampledDesignError("the sampled-data certificate needs every coordinate bounded and mu > 0")
    return bw, float(mu)


def _perturbation_shift(poly: Any, Te: np.ndarray, P2s: np.ndarray, P3s: np.ndarray, Fs: tuple[np.ndarray, ...],
                       M0s: np.ndarray, bw: np.ndarray, mu: float, h: float, sig: float, kappa: float) -> float:
    """:math:`\\kappa\\,2\\|[\\tilde P_2T_e\\ \\tilde P_3T_e]\\|_F\\,\\|\\Delta\\tilde M\\,T\\|_F` (floats with room,
    as :func:`~lmict.symbolic.design.certificate.perturbation_base`): how far the true loop's
    :math:`T^T\\tilde\\Phi T` may be from the polytope's, :math:`T = \\mathrm{diag}(T_e, T_e, hT_e, \\sigma I)`.  The
    perturbed descriptor term is
    :math:`2(\\tilde e^T\\tilde P_2^T + \\dot{\\tilde e}^T\\tilde P_3^T)\\Delta\\tilde M\\tilde\\xi` with
    :math:`\\Delta\\tilde M = [\\Delta\\tilde A + \\Delta\\tilde B\\tilde F + \\tilde BE,\\ 0,\\
    -(\\Delta\\tilde B\\tilde F + \\tilde BE - \\Delta\\tilde B\\tilde M_0),\\ \\Delta\\tilde B]` in the scaled
    coordinates
    (:math:`|\\Delta A|, |\\Delta B|` the polytope's elementwise perturbations scaled by S, E the gains' relative
    implementation error)."""
    from ..sector.errorbudget import IMPLEMENTATION_REL_ERROR

    Si = 1.0 / bw
    nT = float(np.linalg.norm(Te))
    dA = max(float(np.linalg.norm(Si[:, None] * poly.perturbation(i)[0] * bw[None, :])) for i in range(poly.r))
    dB = max(float(np.linalg.norm(Si[:, None] * poly.perturbation(i)[1] * mu)) for i in range(poly.r))
    nB = max(float(np.linalg.norm(Si[:, None] * Bi * mu)) for Bi in poly.B)
    nFT = max(float(np.linalg.norm(Fj @ Te)) for Fj in Fs)
    nR = math.sqrt(float(np.linalg.norm(P2s @ Te)) ** 2 + float(np.linalg.norm(P3s @ Te)) ** 2)
    gain = dB * nFT + (nB + dB) * IMPLEMENTATION_REL_ERROR * nFT
    dM = dA * nT + gain + h * (gain + dB * float(np.linalg.norm(M0s @ Te))) + dB * sig
    return kappa * 2.0 * nR * dM * (1 + 1e-6) + 1e-300


@dataclass(frozen=True)
class LKCheck:
    """The exact re-check of every relaxed LMI: count, how many hold, the worst float eigenvalue and the shift
    (both of the scaled :math:`T^T\\Phi T`)."""

    count: int
    ok_count: int
    max_eig: float
    shift: float

    @property
    def ok(self) -> bool:
        """True when there is at least one LMI and every one holds in exact arithmetic."""
        return self.count > 0 and self.ok_count == self.count


def _scaled_data(poly: Any, X: np.ndarray, F: tuple[np.ndarray, ...], lk: LKMatrices, var: InputVariation,
                 bw: Any, mu: Any, q: bool):
    """(P, U, P2, P3, lambda, A_i, B_i, F_j, M0, D) of T' Phi T: exact rationals (q) or floats."""
    if q:
        conv = _fr
        Sq = np.array([Fraction(float(b)) for b in bw], dtype=object)
        mq = Fraction(float(mu))
        Pm = _inverse(_fr(0.5 * (np.asarray(X, float) + np.asarray(X, float).T)))
    else:
        conv = lambda a: np.atleast_2d(np.asarray(a, float))  # noqa: E731
        Sq, mq = np.asarray(bw, float), float(mu)
        Pm = np.linalg.inv(0.5 * (np.asarray(X, float) + np.asarray(X, float).T))

    def cong(M):                       # S M S
        return Sq[:, None] * M * Sq[None, :]

    P, U, P2, P3 = cong(Pm), cong(conv(lk.U)), cong(conv(lk.P2)), cong(conv(lk.P3))
    lam = (Fraction(float(lk.lam)) if q else float(lk.lam)) * mq * mq
    A = [(1 / Sq)[:, None] * conv(a) * Sq[None, :] if not q else
         np.array([[conv(a)[i, j] * Sq[j] / Sq[i] for j in range(len(Sq))] for i in range(len(Sq))], dtype=object)
         for a in poly.A]
    B = [np.array([[conv(b)[i, j] * mq / Sq[i] for j in range(conv(b).shape[1])] for i in range(len(Sq))],
                  dtype=object if q else float) for b in poly.B]
    Fs = [conv(f) * Sq[None, :] / mq for f in F]
    M0 = conv(var.M0) * Sq[None, :] / mq
    D = [(Fraction(float(d)) if q else float(d)) * Sq[c] * Sq[c] / (mq * mq) for c, d in enumerate(var.D)]
    return P, U, P2, P3, lam, A, B, Fs, M0, D


def check_exact(poly: Any, X: np.ndarray, F: tuple[np.ndarray, ...], lk: LKMatrices, var: InputVariation,
                alpha: float, h: float, mu: float, *, exact: bool = True) -> LKCheck:
    """Decide every relaxed LMI of the module docstring on :math:`T^T\\Phi T` (:func:`_region_scaling`): float
    eigenvalues for the report, then :math:`U \\succ 0` and :math:`-T^T\\Phi T - \\mathrm{shift}\\,I \\succ 0` in
    exact rationals (P the exact inverse of X, every other matrix the rational of its float; U > 0 fails all).

    Parameters
    ----------
    poly : Polytope
        The sector polytope (vertices :math:`A_i, B_i` and their error budget).
    X : (2n, 2n) ndarray
        The design's X; :math:`P = X^{-1}` exactly.
    F : tuple of (m, 2n) ndarray
        The gains: one (common) or one per vertex.
    lk : LKMatrices
        The functional's multipliers U, P2, P3, lambda (and the congruence, if given).
    var : InputVariation
        The input variation over the period (:func:`input_variation`).
    alpha : float
        The decay rate [1/s].
    h : float
        The sample period [s].
    mu : float
        The input bound used to scale the input coordinates (positive).
    exact : bool
        False: the float eigenvalues only (``ok_count`` then counts the LMIs that hold in floats by the shift).

    Returns
    -------
    LKCheck
        The count, how many hold (0 when U is not positive definite or the congruence is not invertible), the
        largest float eigenvalue of the worst LMI and the shift.
    """
    common = len(F) == 1
    terms = pairs(poly.r, common)
    r_ = poly.r
    kappa = 1.0 if (common or r_ == 1) else 2.0 / (r_ - 1) + 2.0
    bw, mu = _region_scaling(var, mu)
    rq = r_lower(alpha, h)
    Pf, Uf, P2f, P3f, lf, Af, Bf, Ff, M0f, Df = _scaled_data(poly, X, F, lk, var, bw, mu, False)
    Te = np.linalg.inv(P2f) if lk.Te is None else np.asarray(lk.Te, float)   # T = diag(Te, Te, h Te, sigma I)
    sig = 1.0 / lf if lk.sigma is None else float(lk.sigma)
    if not (np.all(np.isfinite(Te)) and math.isfinite(sig) and sig > 0 and abs(np.linalg.det(Te)) > 0):
        return LKCheck(len(terms), 0, math.inf, math.inf)
    Tf = _block_diag([Te, Te, h * Te, sig * np.eye(len(F[0]))])
    shift = _perturbation_shift(poly, Te, P2f, P3f, tuple(Ff), M0f, bw, mu, h, sig, kappa)
    fl = {(i, j): Tf.T @ _phi(Pf, Uf, P2f, P3f, lf, Af[i], Bf[i], Ff[j], M0f, Df, h, float(rq), alpha, 1 + RHO
                              ).astype(float) @ Tf for i in range(r_) for j in range(len(F))}
    eigs = []
    for t in terms:
        S = _combine([fl[k] for k in t], r_)
        eigs.append(float(np.linalg.eigvalsh(0.5 * (S + S.T))[-1]))
    worst = max(eigs)
    n_float = sum(1 for v in eigs if v < -shift)
    if not exact or n_float < len(terms):        # a float eigenvalue above -shift: the exact check cannot pass
        return LKCheck(len(terms), 0 if exact else n_float, worst, shift)
    Pq, Uq, P2q, P3q, lq, Aq, Bq, Fq, M0q, Dq = _scaled_data(poly, X, F, lk, var, bw, mu, True)
    hq, aq, rho = Fraction(float(h)), Fraction(float(alpha)), 1 + Fraction(RHO)
    Tq = _fr(Tf)            # any invertible rational T: T' Phi T has Phi's definiteness
    ex = {(i, j): Tq.T.dot(_phi(Pq, Uq, P2q, P3q, lq, Aq[i], Bq[i], Fq[j], M0q, Dq, hq, rq, aq, rho)).dot(Tq)
          for i in range(r_) for j in range(len(F))}
    sh = Fraction(float(shift))
    # U > 0 (Jensen, the (h - tau) term and V >= e'Pe need it; the LMIs imply it only where D > 0)
    Us = [[(Uq[a, b] + Uq[b, a]) / 2 for b in range(Uq.shape[0])] for a in range(Uq.shape[0])]
    if not is_pd_fractions(Us):
        return LKCheck(len(terms), 0, worst, shift)
    ok = 0
    for t in terms:
        S = _combine([ex[k] for k in t], r_)
        N = S.shape[0]
        neg = [[-(S[a, b] + S[b, a]) / 2 - (sh if a == b else 0) for b in range(N)] for a in range(N)]
        ok += bool(is_pd_fractions(neg))
    return LKCheck(len(terms), ok, worst, shift)


def _block_diag(blocks: list[np.ndarray]) -> np.ndarray:
    n = sum(b.shape[0] for b in blocks)
    out = np.zeros((n, n))
    k = 0
    for b in blocks:
        out[k:k + b.shape[0], k:k + b.shape[0]] = b
        k += b.shape[0]
    return out


def _combine(mats: list, r: int):
    if len(mats) == 1:
        return mats[0]
    c = Fraction(2, r - 1) if mats[0].dtype == object else 2.0 / (r - 1)
    return c * mats[0] + mats[1] + mats[2]


def _inverse(Aq: np.ndarray) -> np.ndarray:
    """The exact inverse of a rational matrix (Gauss–Jordan in Fractions)."""
    n = Aq.shape[0]
    M = [[Fraction(Aq[i, j]) for j in range(n)] + [Fraction(int(i == j)) for j in range(n)] for i in range(n)]
    for c in range(n):
        piv = next((k for k in range(c, n) if M[k][c] != 0), None)
        if piv is None:
            raise SampledDesignError("X is singular: no Lyapunov matrix")
        M[c], M[piv] = M[piv], M[c]
        pv = M[c][c]
        M[c] = [v / pv for v in M[c]]
        for k in range(n):
            if k != c and M[k][c] != 0:
                f = M[k][c]
                M[k] = [a - f * b for a, b in zip(M[k], M[c], strict=True)]
    return np.array([row[n:] for row in M], dtype=object)

