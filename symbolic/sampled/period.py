"""The claims at a period built on the synthesis: the re-check of a saved design, the h* search, the choice.

:func:`recheck_saved` re-proves a design file's ``lk-design`` entry (never trusted), :func:`lk_h_star` searches
the largest period the design's own P and gains are proved at (``--max-sample-period``), and
:func:`design_for_period` chooses between the emulation (:mod:`lmict.symbolic.sampled.emulation`) and gains
designed for the period (:func:`~lmict.symbolic.sampled.synthesis.design_sampled`) for
``lmict design --sample-period``.  The top module of :mod:`lmict.symbolic.sampled`: it imports
:mod:`~lmict.symbolic.sampled.synthesis` and :mod:`~lmict.symbolic.sampled.lk`, and nothing in the layer imports it.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import LmictError
from .lk import RHO, InputVariation, LKMatrices
from .synthesis import SOLVE_SECONDS, LKCertificate, _scaled, certify_lk, design_sampled

log = logging.getLogger(__name__)

#: the h* search's multipliers in the congruent coordinates are bounded entrywise by this (the perturbation shift
#: of the exact check grows with them; the synthesis' own are I and eps I)
G_BOUND = 4.0


def recheck_saved(saved: Any, design: Any, where: str) -> Any:
    """A saved ``sampled`` entry of method ``lk-design``, re-proved (never trusted): the design with the fresh
    :class:`~lmict.symbolic.sampled.synthesis.LKCertificate`, or :class:`~lmict.symbolic.errors.DesignFileError` naming
    what disagrees.

    Parameters
    ----------
    saved : mapping
        The file's ``sampled`` object (what :meth:`~lmict.symbolic.sampled.synthesis.LKCertificate.to_dict` wrote).
    design : Design
        The design re-derived from the file (X, F and the continuous certificate re-proved).
    where : str
        The file's name, to prefix every message.

    Returns
    -------
    Design
        ``design`` with ``sampled`` the fresh :class:`~lmict.symbolic.sampled.synthesis.LKCertificate`.

    Raises
    ------
    DesignFileError
        When an entry is missing, not finite or out of range (period, multipliers, scale, h*), the gain structure
        is not the design's, the re-check cannot be formed, its verdict differs from the saved ``certified``, or a
        saved number (alpha, alpha_h, gamma, c) claims more than the re-check proves.
    """
    from collections.abc import Mapping

    from ..errors import DesignFileError

    def num(v: Any, what: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DesignFileError(f"{where}: sampled.{what} {v!r} is not a finite number")
        return float(v)

    try:
        h = num(saved.get("sample_period"), "sample_period")
        if not 0 < h <= 10:
            raise DesignFileError(f"{where}: sampled.sample_period {h!r} is not a period in (0, 10] s")
        lkd, var = saved.get("lk"), saved.get("variation")
        if not (isinstance(lkd, Mapping) and isinstance(var, Mapping)):
            raise DesignFileError(f"{where}: sampled.lk and sampled.variation must be objects")
        gains = saved.get("gains")
        n2 = design.X.shape[0]
        if gains not in ("common", "scheduled") or (gains == "common") != (len(design.F) == 1):
            raise DesignFileError(f"{where}: sampled.gains {gains!r} is not the design's gain structure")
        mats = []
        for k in ("U", "P2", "P3"):
            a = np.asarray(lkd.get(k), dtype=float)
            if a.shape != (n2, n2) or not np.all(np.isfinite(a)):
                raise DesignFileError(f"{where}: sampled.lk.{k} must be a finite {n2} x {n2} matrix")
            mats.append(a)
        lam = num(lkd.get("lambda"), "lk.lambda")
        Te, sig = None, None
        if "Te" in lkd:
            Te = np.asarray(lkd.get("Te"), dtype=float)
            sig = num(lkd.get("sigma"), "lk.sigma")
            if Te.shape != (n2, n2) or not np.all(np.isfinite(Te)) or not sig > 0:
                raise DesignFileError(f"{where}: sampled.lk.Te must be a finite {n2} x {n2} matrix, sigma > 0")
        scale = num(var.get("scale"), "variation.scale")
        if not (lam > 0 and 0 < scale <= 1):
            raise DesignFileError(f"{where}: sampled.lk.lambda must be > 0 and variation.scale in (0, 1]")
        eps = num(saved.get("eps", 0.0), "eps")
        hs = num(saved.get("h_star"), "h_star") if saved.get("certified") is True else h
        if not h <= hs <= 10:
            raise DesignFileError(f"{where}: sampled.h_star {hs!r} is not a period in [h, 10] s")
        cert = certify_lk(design, h, LKMatrices(*mats, lam, Te, sig), gains, eps, scale, proved_at=hs)
    except DesignFileError:
        raise
    except (LmictError, ValueError, TypeError) as err:
        raise DesignFileError(f"{where}: the sampled-data design's claim cannot be re-checked: "
                              f"{type(err).__name__}: {err}") from None
    if saved.get("certified") is not cert.certified:
        raise DesignFileError(f"{where}: the sampled-data claim (certified = {saved.get('certified')!r} at "
                              f"h = {h:g} s) is not what the re-check proves (certified = {cert.certified}: "
                              f"{cert.check.ok_count} of {cert.check.count} LMIs exact, ellipsoid in the region "
                              f"{cert.in_region}); the file was edited or the plant changed. Re-run the design.")
    # the saved numbers are claims too: none may say more than the re-check proves (the decay rates no faster,
    # the per-sample factor and the drift no smaller; 1e-6 relative room for another machine's libm in the
    # enclosures; the design loaded carries the fresh values either way)
    fresh = cert.to_dict()
    for key, stronger in (("alpha", 1), ("alpha_h", 1), ("gamma", -1), ("c", -1)):
        v, f = num(saved.get(key), key), float(fresh[key])
        if stronger * (v - f) > 1e-6 * abs(f):
            raise DesignFileError(f"{where}: sampled.{key} = {v!r} claims more than the re-check proves "
                                  f"({f:.9g}); the file was edited. Re-run the design.")
    return replace(design, sampled=cert)


def design_for_period(problem: Any, ctrl: Any, h: float, method: str = "auto", why: str = "", *,
                      max_period: bool = False) -> tuple[Any, str]:
    """``lmict design --sample-period H``: the controller whose ``sampled`` claim is the one asked for.

    ``emulation``: ``ctrl`` as given (its emulation check at H, :mod:`lmict.symbolic.sampled.emulation`);
    ``design``: gains designed for H (:func:`~lmict.symbolic.sampled.synthesis.design_sampled`); ``auto``: the
    emulation when it certifies H, else the design.  A design that cannot be formed keeps ``ctrl`` and says why
    (the exit code then says NOT certified).  ``max_period`` (``--max-sample-period``): a design made here gets
    its h* searched (:func:`lk_h_star`).

    Parameters
    ----------
    problem : DesignProblem
        The design problem, for a design made at H.
    ctrl : Controller
        The continuous design, with its emulation check at H in ``ctrl.design.sampled``.
    h : float
        The sample period H [s].
    method : {"auto", "emulation", "design"}
        How the sampled claim is made (above).
    why : str
        Why the emulation does not certify H (kept, and extended, in the reason returned).
    max_period : bool
        Search the largest period of a certified design made here.

    Returns
    -------
    ctrl : Controller
        ``ctrl`` itself, or the controller of the design made for H.
    reason : str
        Why the claim asked for is missing (empty when a design made for H is returned).
    """
    from ..design.controller import Controller

    s = ctrl.design.sampled
    if method == "emulation" or (method == "auto" and s is not None and s.certified):
        return ctrl, why
    try:
        d = design_sampled(problem, h)
    except LmictError as err:
        log.warning("no sampled-data design at h = %g s: %s", h, err)
        return ctrl, f"no sampled-data design at h = {h:g} s ({type(err).__name__}: {err})"
    if not d.sampled.certified and method == "auto":
        return ctrl, (why + "; " if why else "") + f"the sampled-data design at h = {h:g} s is not certified either"
    if max_period and d.sampled.certified:
        d = lk_h_star(d)
    return Controller(d), ""


def _analysis_solve(d: Any, var: InputVariation, h: float, common: bool, lk0: LKMatrices):
    """The multipliers (U, P2, P3, lambda) at period ``h`` for the design's fixed P = X^-1 and gains: the LMIs of
    :mod:`lmict.symbolic.sampled.lk` are then linear in them.  Solved, for conditioning, in the scaled coordinates
    and on the congruence of the design's own multipliers ``lk0`` (:math:`T = \\mathrm{diag}(T_e, T_e, hT_e,
    \\sigma_0I)`, :math:`T_e = \\tilde P_{2,0}^{-1}`, :math:`\\sigma_0 = 1/\\tilde\\lambda_0`; variables
    :math:`G_2 = \\tilde P_2T_e`, :math:`G_3 = \\tilde P_3T_e`, :math:`W = hT_e^T\\tilde UT_e`,
    :math:`\\tilde\\lambda`), largest margin; None if the solver finds none."""
    import cvxpy as cp

    from .lk import r_lower

    mu = float(d.mu[0])
    sc = _scaled(d.polytope, var, mu)
    S, Si = sc.S, np.linalg.inv(sc.S)
    n2, m, r = S.shape[0], sc.B[0].shape[1], len(sc.A)
    Pt = S @ np.linalg.inv(0.5 * (d.X + d.X.T)) @ S
    Ft = [np.asarray(Fj) @ S / mu for Fj in d.F]
    Dt = np.diag(np.array(var.D) * np.diag(S) ** 2 / mu ** 2 * (1 + RHO))
    Te = np.linalg.inv(S @ lk0.P2 @ S)
    sig0 = 1.0 / (lk0.lam * mu ** 2)
    PT = Te.T @ Pt @ Te
    DT = Te.T @ Dt @ Te
    G2, G3 = cp.Variable((n2, n2)), cp.Variable((n2, n2))
    W, lam, eta = cp.Variable((n2, n2), symmetric=True), cp.Variable(nonneg=True), cp.Variable()
    rr = float(r_lower(float(d.spec.alpha), h))
    alpha = float(d.spec.alpha)
    K = 1e4
    cons = [W >> 1e-8 * np.eye(n2), W << K * np.eye(n2), eta <= 1e-3, lam * sig0 <= K,
            cp.abs(G2) <= G_BOUND, cp.abs(G3) <= G_BOUND]     # the shift grows with |[G2 G3]|: keep it O(1)
    Z = {}
    for i in range(r):
        for j in range(len(Ft)):
            A, B = sc.A[i], sc.B[i]
            AcT = (A + B @ Ft[j]) @ Te
            BFT = B @ (Ft[j] - sc.M0) @ Te
            Z[i, j] = cp.bmat([
                [2 * alpha * PT + G2.T @ AcT + AcT.T @ G2, PT - G2.T @ Te + AcT.T @ G3, -h * G2.T @ BFT,
                 sig0 * G2.T @ B],
                [PT - Te.T @ G2 + G3.T @ AcT, W - Te.T @ G3 - G3.T @ Te, -h * G3.T @ BFT, sig0 * G3.T @ B],
                [-h * BFT.T @ G2, -h * BFT.T @ G3, -rr * W + h * h * lam * DT, np.zeros((n2, m))],
                [sig0 * B.T @ G2, sig0 * B.T @ G3, np.zeros((m, n2)), -(sig0 * sig0) * lam * np.eye(m)]])
    N = 3 * n2 + m
    for i in range(r):
        for j in range(1 if common else r):
            T = Z[i, 0] if common or r == 1 else (2.0 / (r - 1)) * Z[i, i] + Z[i, j] + Z[j, i]
            cons.append(0.5 * (T + T.T) << -eta * np.eye(N))
    prob = cp.Problem(cp.Maximize(eta), cons)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver="CLARABEL", time_limit=SOLVE_SECONDS)
    except cp.error.SolverError:
        return None
    log.info("analysis at h = %g: %s, margin %s", h, prob.status, eta.value)
    if prob.status not in ("optimal", "optimal_inaccurate") or W.value is None or not eta.value > 0:
        return None
    Ti = np.linalg.inv(Te)
    P2t, P3t = G2.value @ Ti, G3.value @ Ti
    Ut = Ti.T @ (W.value / h) @ Ti
    Ut = 0.5 * (Ut + Ut.T)
    return LKMatrices(Si @ Ut @ Si, Si @ P2t @ Si, Si @ P3t @ Si, float(lam.value) / mu ** 2, Te, sig0)


def lk_h_star(d: Any, factor: float = 16.0, steps: int = 5) -> Any:
    """``--max-sample-period`` for a design made for its period: the largest period in [h, factor h] (geometric
    bisection, ``steps`` solves) at which multipliers for the design's P and gains are found and proved
    (:func:`~lmict.symbolic.sampled.synthesis.certify_lk`); the design with that certificate (its h* proves every
    period up to it).

    Parameters
    ----------
    d : Design
        A design whose ``sampled`` is a certified :class:`~lmict.symbolic.sampled.synthesis.LKCertificate` (any other is
        returned as it is).
    factor : float
        The search's upper end, ``factor`` x h.
    steps : int
        The number of analysis solves (geometric bisection steps).

    Returns
    -------
    Design
        ``d`` with the certificate of the largest period proved (the design's own when no larger one is).
    """
    s = d.sampled
    if not (isinstance(s, LKCertificate) and s.certified):
        return d
    common = s.gains == "common"
    best = s
    lo, hi = s.h_star, factor * s.h
    for _ in range(steps):
        mid = math.sqrt(lo * hi)
        lk = _analysis_solve(d, s.variation, mid, common, s.lk)
        c = None if lk is None else certify_lk(d, s.h, lk, s.gains, s.eps, s.variation.scale, s.seconds, mid)
        if c is not None and c.certified:
            best, lo = c, mid
        else:
            hi = mid
    return replace(d, sampled=best)
