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

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..design.controller import Controller
from ..errors import LmictError, SampledDataError
from .enclosures import (
    _ball,
    _ellipsoid_box,
    _enclosure,
    _law_multilinear,
    _metric,
    _norm_ball,
    _rounding_drift,
    _up,
    _z_jacobian,
)

log = logging.getLogger(__name__)

#: the certified h* is the lower end of a bisection bracket this tight (relative)
H_STAR_REL_TOL = 1e-3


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
