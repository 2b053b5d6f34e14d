"""Gains designed for the sampled loop: the period h is a design input (issue 25).

:mod:`lmict.symbolic.sampled.emulation` checks a continuous design afterwards (an emulation bound: fast, but h* is
tiny for high-gain loops).  Here the gains are synthesized for the zero-order hold at h by the input-delay
Lyapunov–Krasovskii conditions of :mod:`lmict.symbolic.sampled.lk`, then every claim is re-checked: the
continuous certificate of (X, F) (:func:`~lmict.symbolic.design.assembly.assemble`: (12)–(13), ellipsoid in the box,
|tau| <= tau_max, x0, the law's rounding) and every relaxed LK LMI in exact rationals.

Synthesis (the congruence of Fridman's method): :math:`\\bar X = P_2^{-1}`, :math:`P_3 = \\varepsilon P_2`
(a line search on :math:`\\varepsilon`), :math:`T = \\mathrm{diag}(\\bar X, \\bar X, h\\bar X, \\sigma I)`,
:math:`\\sigma = 1/\\lambda`, :math:`\\bar P = \\bar X^TP\\bar X`, :math:`W = h\\bar X^TU\\bar X`,
:math:`Y_j = F_j\\bar X`; the :math:`\\lambda h^2\\bar X^TD\\bar X` term by a Schur complement with
:math:`\\sigma`.  Then every condition is linear:

.. math::

    \\begin{bmatrix}
    2\\alpha\\bar P + \\mathrm{He}(A_i\\bar X + B_iY_j) &
      \\bar P - \\bar X + \\varepsilon(\\cdot)^T &
      -hB_i(Y_j - M_0\\bar X) & \\sigma B_i & 0\\\\
    * & W - \\varepsilon\\,\\mathrm{He}(\\bar X) & -\\varepsilon hB_i(Y_j - M_0\\bar X) &
      \\varepsilon\\sigma B_i & 0\\\\
    * & * & -rW & 0 & h\\sqrt{1 + \\rho}\\,\\bar X^TD^{1/2}\\\\
    * & * & * & -\\sigma I & 0\\\\
    * & * & * & * & -\\sigma I\\end{bmatrix} \\prec 0,

with, as :math:`P^{-1} = \\bar X\\bar P^{-1}\\bar X^T \\succeq \\bar X + \\bar X^T - \\bar P`, the ellipsoid in the
region :math:`[[s^2b_k^2, c_k^T\\bar X], [\\bar X^Tc_k, \\bar P]] \\succeq 0`, the input
:math:`[[\\mu^2, Y_{j,k}], [Y_{j,k}^T, \\bar P]] \\succeq 0`, the outputs likewise, x0 by
:math:`\\bar X + \\bar X^T - \\bar P \\succeq x_0x_0^T`, and the objective the largest t with
:math:`\\bar X + \\bar X^T - \\bar P \\succeq t\\,\\mathrm{diag}(s^2b_k^2)` (an ellipsoid that fills the region), all in
coordinates scaled by the region's half-widths and mu (the solver's conditioning).  The gains are a common
gain (no asynchronous premises) or scheduled on every premise (the memberships' variation over one period
enclosed as in :mod:`lmict.symbolic.sampled.lk`); the region scale s is tried from the largest.
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import LmictError, SampledDesignError
from .lk import (
    RHO,
    InputVariation,
    LKCheck,
    LKMatrices,
    check_exact,
    input_variation,
)

log = logging.getLogger(__name__)

#: the region scales s tried (the ellipsoid in s x box, the Jacobians enclosed there), largest first; the search
#: runs over the gain structures, then eps, then the scales
SCALES = (1.0, 0.5, 0.25, 0.125)
#: the descriptor's P3 = eps P2, eps in seconds (line search)
EPS_GRID = (3e-2, 1e-2, 3e-3)
#: the gain structures tried: one common gain, then gains scheduled on every premise
GAINS = ("common", "scheduled")
#: one conic solve gives up after this long (s; a stalled solve is a failed candidate).  A safety net for large
#: problems, far above what the library plants' solves take (1-10 s), so that load on the machine does not
#: change which candidate certifies; the budget MAX_SECONDS is checked between candidates
SOLVE_SECONDS = 60.0
#: the synthesis stops trying after this long (s)
MAX_SECONDS = 55.0
METHOD = ("input-delay Lyapunov-Krasovskii design (Fridman 2010) at the period: descriptor, Jensen, S-procedure on "
          "the effective input's variation (interval Jacobians over the region), Tuan's relaxation over vertex "
          "pairs or a common gain; every LMI re-checked in exact rationals with the vertex-perturbation shift")


@dataclass(frozen=True)
class LKCertificate:
    """What the sampled-data design proves at its period ``h`` (module docstring of
    :mod:`lmict.symbolic.sampled.lk`): the ellipsoid invariant between samples and
    :math:`V_{k+1} \\le e^{-2\\alpha h}V_k + c\\,h`."""

    h: float
    alpha: float
    certified: bool
    check: LKCheck
    variation: InputVariation
    lk: LKMatrices
    gains: str
    eps: float
    c: float
    seconds: float = 0.0
    #: the largest period proved: the design's h (every smaller period is proved by the same matrices: Phi
    #: is monotone in h, hU grows and -(r/h)U shrinks with h)
    h_star: float = 0.0
    in_region: bool = True

    @property
    def gamma(self) -> float:
        """An upper bound of :math:`e^{-\\alpha h}` (the per-sample contraction of :math:`\\sqrt V` without the
        rounding's c)."""
        return _up(math.exp(-self.alpha * self.h) * (1 + 1e-12))

    @property
    def alpha_h(self) -> float | None:
        """The decay rate [1/s] the certificate proves per unit time (alpha), None when not certified."""
        return self.alpha if self.certified else None

    @property
    def method(self) -> str:
        """The method in words (:data:`METHOD`)."""
        return METHOD

    def _contraction(self) -> str:
        return f"exp(-{2 * self.alpha:g} h) = {math.exp(-2 * self.alpha * self.h):.6f}" + (
            f" (+ {self.c * self.h:.3g} from the law's rounding)" if self.c > 0 else "")

    def to_dict(self) -> dict:
        """Returns
        -------
        dict
            The design file's ``sampled`` entry: period, ``gamma``, ``certified``, ``h_star``, ``alpha_h``,
            ``method`` (``"lk-design"``), the description, ``alpha``, ``gains``, ``eps``, ``c``, the multipliers ``lk``,
            the ``variation``, the exact ``check`` and what it ``assumes`` (what
            :func:`~lmict.symbolic.sampled.period.recheck_saved` re-proves).
        """
        return {"sample_period": self.h, "gamma": self.gamma, "certified": self.certified, "h_star": self.h_star,
                "alpha_h": self.alpha_h, "method": "lk-design", "description": METHOD, "alpha": self.alpha,
                "gains": self.gains, "eps": self.eps, "c": self.c, "lk": self.lk.to_dict(),
                "variation": self.variation.to_dict(),
                "check": {"count": self.check.count, "ok": self.check.ok_count, "max_eig": self.check.max_eig,
                          "shift": self.check.shift},
                "assumes": "torque applied at the sampling instant (the law's rounding is covered: c)"}

    def verdict_lines(self) -> list[str]:
        """The verdict's sampled-data lines (:func:`~lmict.symbolic.files.verdict.verdict`).

        Returns
        -------
        list of str
            Two indented lines: the method at h, then the claim (for every h <= h*) or why it is NOT certified.
        """
        head = (f"  sampled data (zero-order hold, gains designed for h = {self.h * 1e3:.4g} ms: input-delay LK "
                f"LMIs, {self.gains} gain{'s' if self.gains == 'scheduled' else ''}, {self.check.count} re-checked in "
                "exact arithmetic)")
        if self.certified:
            return [head, f"    CERTIFIED for every h <= h* = {self.h_star * 1e3:.4g} ms: the ellipsoid invariant "
                          f"between samples, V(t_k+1) <= {self._contraction()} V(t_k)"]
        return [head, f"    at h = {self.h * 1e3:.4g} ms: NOT certified ({self.check.ok_count} of {self.check.count} "
                      f"LMIs pass the exact check, ellipsoid in the region: {self.in_region})"]

    def report_rows(self) -> list[tuple[str, str]]:
        """The report's sampled-data rows (:func:`~lmict.symbolic.files.report.sampled_rows`).

        Returns
        -------
        list of (str, str)
            (label, value) rows: the method, h* and the claim at h.
        """
        v = self.variation
        return [("gains designed for the period", f"h = {self.h * 1e3:.4g} ms: input-delay LK LMIs, {self.gains} "
                                                  f"gain, region {v.scale:g} × box, {self.check.count} LMIs"),
                ("largest certified sample period h*", f"{self.h_star:.4e} s ({self.h_star * 1e3:.4g} ms)"),
                (f"at h = {self.h * 1e3:.4g} ms", ("CERTIFIED" if self.certified else "NOT certified")
                 + f": V(t_k+1) ≤ {self._contraction()} V(t_k), the ellipsoid invariant between samples")]

    def __str__(self) -> str:
        v = self.variation
        head = (f"Sampled-data design at h = {self.h * 1e3:.4g} ms (zero-order hold of tau, {self.gains} gain"
                f"{'s' if self.gains == 'scheduled' else ''}, input-delay LK functional, region {v.scale:g} x box):")
        if not self.certified:
            return (f"{head}\n  NOT certified: {self.check.ok_count} of {self.check.count} LMIs pass the exact check "
                    f"(worst float eigenvalue {self.check.max_eig:.3e} against the shift {self.check.shift:.3e})")
        return (f"{head}\n  CERTIFIED: {self.check.count} LMIs re-checked in exact arithmetic; between samples "
                f"e'Pe(t) <= V(t_k) (the ellipsoid is invariant), V(t_k+1) <= {self._contraction()} V(t_k); "
                "|tau| <= tau_max and the output bounds as in continuous time")


def _up(v: float) -> float:
    return float(np.nextafter(float(v), np.inf))


@dataclass(frozen=True)
class _Scaled:
    """The problem in the coordinates e = S e~, u = mu u~ (S the region's half-widths)."""

    S: np.ndarray
    mu: float
    A: list
    B: list
    M0: np.ndarray
    Dh: np.ndarray            # sqrt of the scaled D's diagonal (rows with D = 0 dropped)
    rows: list


def _scaled(poly: Any, var: InputVariation, mu: float) -> _Scaled:
    bw = np.array([max(abs(lo), abs(hi)) for lo, hi in zip(var.lower, var.upper, strict=True)])
    if not np.all(np.isfinite(bw)) or np.any(bw <= 0):
        raise SampledDesignError("the sampled-data design needs every coordinate bounded in the box (--box)")
    S, Si = np.diag(bw), np.diag(1 / bw)
    A = [Si @ a @ S for a in poly.A]
    B = [Si @ b * mu for b in poly.B]
    Dd = np.array(var.D) * bw * bw / mu ** 2
    rows = [k for k in range(len(Dd)) if Dd[k] > 0]
    return _Scaled(S, mu, A, B, np.asarray(var.M0) @ S / mu, np.sqrt(Dd[rows]), rows)


def _solve(sc: _Scaled, spec: Any, h: float, eps: float, common: bool, r_: float, x0: np.ndarray | None,
           outputs: list, margin_t: float | None = None, seconds: float = 20.0):
    """One conic solve (module docstring); returns (status, Xb, Y, Pb, W, sigma, t) in scaled coordinates."""
    import cvxpy as cp

    n2 = sc.S.shape[0]
    m = sc.B[0].shape[1]
    r = len(sc.A)
    q = len(sc.rows)
    Dr = np.zeros((q, n2))
    for k, c in enumerate(sc.rows):
        Dr[k, c] = sc.Dh[k] * math.sqrt(1 + RHO)
    Pb = cp.Variable((n2, n2), symmetric=True)
    W = cp.Variable((n2, n2), symmetric=True)
    Xb = cp.Variable((n2, n2))
    sig = cp.Variable(nonneg=True)
    Y = [cp.Variable((m, n2))] * r if common else [cp.Variable((m, n2)) for _ in range(r)]
    t = cp.Variable()
    eta = cp.Variable()
    cons = [Pb >> 1e-9 * np.eye(n2), W >> 0, sig >= 1e-9]           # U > 0 is then proved exactly
    N = 3 * n2 + m + q
    alpha = float(spec.alpha)
    Z = {}
    for i in range(r):
        for j in range(1 if common else r):
            AB = sc.A[i] @ Xb + sc.B[i] @ Y[j]
            BY = sc.B[i] @ Y[j] - sc.B[i] @ sc.M0 @ Xb
            Z[i, j] = cp.bmat([
                [2 * alpha * Pb + AB + AB.T, Pb - Xb + eps * AB.T, -h * BY, sig * sc.B[i], np.zeros((n2, q))],
                [Pb - Xb.T + eps * AB, W - eps * (Xb + Xb.T), -eps * h * BY, eps * sig * sc.B[i], np.zeros((n2, q))],
                [-h * BY.T, -eps * h * BY.T, -r_ * W, np.zeros((n2, m)), h * Xb.T @ Dr.T],
                [sig * sc.B[i].T, eps * sig * sc.B[i].T, np.zeros((m, n2)), -sig * np.eye(m), np.zeros((m, q))],
                [np.zeros((q, n2)), np.zeros((q, n2)), h * Dr @ Xb, np.zeros((q, m)), -sig * np.eye(q)]])
    target = eta if margin_t is not None else 1e-7
    for i in range(r):
        for j in range(1 if common else r):
            if common or r == 1:
                T = Z[i, 0]
            else:
                T = (2.0 / (r - 1)) * Z[i, i] + Z[i, j] + Z[j, i]
            cons.append(0.5 * (T + T.T) << -target * np.eye(N))
    Ebig = Xb + Xb.T - Pb
    for k in range(n2):
        c = np.zeros((1, n2))
        c[0, k] = 1.0
        cons.append(cp.bmat([[np.ones((1, 1)), c @ Xb], [Xb.T @ c.T, Pb]]) >> 0)
    for Yj in (Y[:1] if common else Y):
        for k in range(m):
            cons.append(cp.bmat([[np.ones((1, 1)), Yj[k:k + 1, :]], [Yj[k:k + 1, :].T, Pb]]) >> 0)
    for C, lam in outputs:
        for row in C:
            cr = (np.asarray(row, float) @ sc.S)[None, :]
            cons.append(cp.bmat([[np.array([[lam ** 2]]), cr @ Xb], [Xb.T @ cr.T, Pb]]) >> 0)
    if x0 is not None:
        xs = np.linalg.solve(sc.S, x0)[:, None]
        cons.append(Ebig >> xs @ xs.T)
    if margin_t is None:
        cons += [Ebig >> t * np.eye(n2), t <= 1.0]
        prob = cp.Problem(cp.Maximize(t), cons)
    else:
        cons += [Ebig >> margin_t * np.eye(n2), eta <= 1e-3, eta >= 0]
        prob = cp.Problem(cp.Maximize(eta), cons)
    try:
        with warnings.catch_warnings():      # "may be inaccurate": the exact check decides, not the solver
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver="CLARABEL", time_limit=max(1.0, seconds))
    except cp.error.SolverError as err:
        log.info("sampled-data solve failed: %s", err)
        return "solver_error", None
    if prob.status not in ("optimal", "optimal_inaccurate") or Xb.value is None:
        return prob.status, None
    return prob.status, (Xb.value, [y.value for y in (Y[:1] if common else Y)], Pb.value, W.value,
                         float(sig.value), None if t.value is None else float(t.value))


def _recover(sc: _Scaled, sol, eps: float, h: float) -> tuple[np.ndarray, tuple[np.ndarray, ...], LKMatrices]:
    """P, F_j and the multipliers in the original coordinates from a scaled solution."""
    Xb, Y, Pb, W, sig, _ = sol
    Xi = np.linalg.inv(Xb)
    Si = np.linalg.inv(sc.S)
    Pt = Xi.T @ Pb @ Xi
    P = Si @ (0.5 * (Pt + Pt.T)) @ Si
    P2 = Si @ Xi @ Si
    Ut = Xi.T @ (W / h) @ Xi
    U = Si @ (0.5 * (Ut + Ut.T)) @ Si
    F = tuple(sc.mu * (Yj @ Xi) @ Si for Yj in Y)
    lam = (1.0 / sig) / sc.mu ** 2
    return P, F, LKMatrices(U, P2, eps * P2, lam)


def design_sampled(problem: Any, h: float, *, scales: tuple[float, ...] = SCALES, gains: tuple[str, ...] = GAINS,
                   eps_grid: tuple[float, ...] = EPS_GRID, max_seconds: float = MAX_SECONDS):
    """Gains designed for the loop sampled at ``h`` [s]: a :class:`~lmict.symbolic.design.result.Design` whose
    continuous certificate is re-checked as always and whose ``sampled`` is the :class:`LKCertificate`.

    Parameters
    ----------
    problem : DesignProblem
        The design problem (plant, split, box, spec); its spec needs ``tau_max``, alpha > 0 and certified mode.
    h : float
        The sample period [s], in (0, 10].
    scales : tuple of float
        The region scales s tried (the ellipsoid in s x box), largest first.
    gains : tuple of str
        The gain structures tried, in order: ``"common"`` and/or ``"scheduled"``.
    eps_grid : tuple of float
        The descriptor's :math:`P_3 = \\varepsilon P_2` values tried [s].
    max_seconds : float
        No new candidate is tried after this long [s].

    Returns
    -------
    Design
        The first candidate (scale, gain structure, eps, in that order) whose every claim is proved; when none
        is, the last one tried with its uncertified LK certificate (``sampled.certified`` False), or raises.

    Raises
    ------
    SampledDesignError
        h not a period in (0, 10] s, no tau_max (the effective input's variation needs a torque bound), no
        decay rate, or no candidate could even be formed.
    """
    from ..design.assembly import assemble
    from ..design.certificate import certified_mu
    from ..design.stages import polytope_of

    if not (isinstance(h, (int, float)) and math.isfinite(h) and 0 < h <= 10.0):
        raise SampledDesignError(f"sample period {h!r}: give a period in seconds in (0, 10]")
    spec = problem.spec
    if spec.tau_max is None:
        raise SampledDesignError("the sampled-data design needs --tau-max: the torque bounds the variation of the "
                                 "effective input between samples")
    if not float(spec.alpha) > 0:
        raise SampledDesignError("the sampled-data design needs a decay rate alpha > 0 (--alpha)")
    if spec.mode != "certified":
        raise SampledDesignError("the sampled-data design is certified mode only (drop --mode paper)")
    t0 = time.perf_counter()
    poly = polytope_of(problem)
    m = poly.B[0].shape[1]
    mu_t, mu_text = certified_mu(poly, spec.tau_limits(m))
    mu = float(min(mu_t) if spec.mu is None else min(min(mu_t), float(spec.mu)))
    mus = (mu,) * m
    from .lk import r_lower

    r_ = float(r_lower(float(spec.alpha), float(h)))
    x0 = None if spec.x0 is None else np.asarray(spec.x0, float)
    outputs = [(np.atleast_2d(np.asarray(o.C, float)), float(o.bound)) for o in spec.outputs]
    last = None
    tried = []
    scaled = {}
    for g in gains:
        common = g == "common"
        for eps in eps_grid:
            for s in scales:
                if time.perf_counter() - t0 > max_seconds:
                    break
                if (g, s) not in scaled:
                    scaled[g, s] = _scaled(poly, input_variation(poly, mus, float(s), not common, None), mu)
                sc = scaled[g, s]

                st, sol = _solve(sc, spec, h, eps, common, r_, x0, outputs, seconds=SOLVE_SECONDS)
                if sol is not None and sol[5] is not None and sol[5] > 0:
                    st2, sol2 = _solve(sc, spec, h, eps, common, r_, x0, outputs, margin_t=0.5 * sol[5],
                                       seconds=SOLVE_SECONDS)
                    sol = sol2 if sol2 is not None else sol
                tried.append(f"s = {s:g}, {g}, eps = {eps:g}: {st}")
                if sol is None:
                    continue
                P, F, lk = _recover(sc, sol, eps, h)
                X = np.linalg.inv(P)
                X = 0.5 * (X + X.T)
                spec_g = replace(spec, relaxation="common" if common else "tuan")
                try:
                    d = assemble(poly, spec_g, X, F, mus, mu_text)
                except (LmictError, np.linalg.LinAlgError) as err:
                    tried[-1] += f" (not assembled: {err})"
                    continue
                cert = certify_lk(d, float(h), lk, g, float(eps), float(s), time.perf_counter() - t0)
                chk, in_region = cert.check, cert.in_region
                tried[-1] += (f": continuous {'certified' if d.certificate.certified else 'NOT certified'}, LK "
                              f"{chk.ok_count}/{chk.count} exact, in region {in_region}")
                log.info("sampled-data candidate %s", tried[-1])
                last = replace(d, sampled=cert, notes=(*d.notes, "sampled-data design: " + tried[-1]))
                if cert.certified:
                    return last
    if last is None:
        raise SampledDesignError(f"no sampled-data design at h = {h:g} s could be formed: " + "; ".join(tried))
    return last


def certify_lk(d: Any, h: float, lk: LKMatrices, gains: str, eps: float, scale: float, seconds: float = 0.0,
               proved_at: float | None = None) -> LKCertificate:
    """The sampled-data claim of design ``d`` at ``h`` with these multipliers, every part proved afresh: the
    effective input's variation over ``scale`` x box (with the law's proved rounding), the ellipsoid of X inside
    that region (exact), every relaxed LMI in exact rationals, c <= 2 alpha, and the continuous certificate.

    The LMIs are checked at ``proved_at`` >= h (default h), which is then h*: they are monotone in the period
    (hU grows and -(r/h)U shrinks with it), so the same matrices prove every period up to h*.

    Parameters
    ----------
    d : Design
        The design (X, F, mu, the polytope, its continuous certificate with the law's rounding).
    h : float
        The sample period [s].
    lk : LKMatrices
        The functional's multipliers.
    gains : {"common", "scheduled"}
        The gain structure (whether the memberships' variation enters).
    eps : float
        The descriptor's :math:`P_3 = \\varepsilon P_2` [s] the multipliers were found with (recorded).
    scale : float
        The region scale s in (0, 1].
    seconds : float
        Time spent so far [s] (recorded).
    proved_at : float or None
        The period >= h the LMIs are checked at, h* when certified; None means h.

    Returns
    -------
    LKCertificate
        ``certified`` when every LMI holds exactly, the ellipsoid lies in the region, c <= 2 alpha, the law's
        rounding is bounded and the continuous certificate holds; ``h_star`` is ``proved_at`` then, else 0.

    Raises
    ------
    SampledDesignError
        When ``proved_at`` < h, or the design has no input bound mu (and, from :func:`input_variation`, when the
        region's enclosures cannot be formed).
    """
    at = float(h) if proved_at is None else float(proved_at)
    if not at >= h:
        raise SampledDesignError(f"h* = {at!r} below the period h = {h!r}")
    rounding = d.certificate.rounding
    dtau = None if rounding is None or rounding.tau is None else tuple(float(t) for t in rounding.tau)
    if d.mu is None:
        raise SampledDesignError("the design has no input bound mu: the sampled-data claim needs |u| <= mu")
    var = input_variation(d.polytope, tuple(d.mu), float(scale), gains == "scheduled", dtau)
    in_region = _in_region(np.asarray(d.X, float), var)
    alpha = float(d.spec.alpha)
    chk = check_exact(d.polytope, np.asarray(d.X, float), tuple(d.F), lk, var, alpha, at, float(d.mu[0]))
    cval = _drift(lk.lam, var)
    ok = chk.ok and in_region and d.certificate.certified and cval <= 2 * alpha and dtau is not None
    return LKCertificate(float(h), alpha, bool(ok), chk, var, lk, gains, float(eps), cval, seconds,
                         at if ok else 0.0, bool(in_region))


def _in_region(X: np.ndarray, var: InputVariation) -> bool:
    """The ellipsoid e'X^-1 e <= 1 + ENLARGE inside the region (exact: (1 + ENLARGE) X_kk <= b_k^2 in rationals), so
    that a trajectory on the ellipsoid's boundary is strictly inside the region where every bound holds."""
    from fractions import Fraction

    from .enclosures import ENLARGE

    return all((1 + Fraction(ENLARGE)) * Fraction(float(X[k, k])) <= Fraction(min(abs(lo), abs(hi))) ** 2
               for k, (lo, hi) in enumerate(zip(var.lower, var.upper, strict=True)))


def _drift(lam: float, var: InputVariation) -> float:
    """c = lambda (1 + 1/rho) |omega|^2, rounded up."""
    from fractions import Fraction

    w2 = sum((Fraction(float(w)) ** 2 for w in var.omega), Fraction(0))
    v = Fraction(float(lam)) * (1 + 1 / Fraction(RHO)) * w2
    out = float(v)
    while Fraction(out) < v:
        out = math.nextafter(out, math.inf)
    return out

