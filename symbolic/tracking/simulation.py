"""The closed loop of a tracking law on the true plant: RK4 runs along references with every claim checked at
every step (:class:`TrackingRun`, :func:`simulate_tracking`), the step they need (:func:`fastest_mode`,
:func:`reference_step_for`), starts in the certified ellipsoid (:func:`ellipsoid_starts`) and an independent
pointwise check of the certificate (:func:`claims_at`).

It sits above :mod:`lmict.symbolic.tracking.design` (the law,
:class:`~lmict.symbolic.tracking.design.TrackingController`, which it imports) and below
:mod:`lmict.symbolic.tracking.figures`; the design never imports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SimulationError
from .design import TrackingController
from .reference import reference_dynamics


@dataclass(frozen=True)
class TrackingRun:
    """Closed-loop runs of the true plant along references: times (K,), states x (B, K, 2n), errors ē, V,
    tau, status, and per run the claims that held."""

    t: np.ndarray
    x: np.ndarray
    ebar: np.ndarray
    V: np.ndarray
    tau: np.ndarray
    status: np.ndarray
    violations: np.ndarray          # (B,) True where a claim failed
    worst: dict

    @property
    def n_violations(self) -> int:
        """How many runs violated a claim."""
        return int(self.violations.sum())


def _closed_loop(ctrl: TrackingController) -> ca.Function:
    """``cl(x, ref) -> (xdot, tau, V, status)``: the true plant driven by the law."""
    inv = ctrl.inversion
    law = ctrl.function
    tau, _u, V, status, _w = law(inv.x, inv.ref)
    xdot = inv.dynamics(inv.x, tau)
    return ca.Function("cl", [inv.x, inv.ref], [xdot, tau, V, status])


#: the integration step h of :func:`simulate_tracking` must keep h x (the closed loop's fastest mode) below this
MAX_STEP_STIFFNESS = 0.5
#: at most this many time points of each run are kept (every claim is checked at every step)
KEPT_POINTS = 2000


def fastest_mode(ctrl: TrackingController, rho: np.ndarray | None = None) -> float:
    """The spectral radius (1/s) of the true closed loop's Jacobian at zero error for the reference ``rho``.

    Parameters
    ----------
    ctrl : TrackingController
        The law.
    rho : (nref,) ndarray, optional
        The reference sample :math:`[x_d; \\ddot q_{1d}]`; None: zero (the regulation point).

    Returns
    -------
    float
        :math:`\\max|\\lambda|` of :math:`\\partial f(x, \\tau(x, \\rho))/\\partial x` at :math:`x = x_d`.
    """
    inv = ctrl.inversion
    rho = np.zeros(ctrl.nref) if rho is None else np.asarray(rho, float)
    tau = ctrl.expressions["tau"]
    J = ca.Function("J", [inv.x, inv.ref], [ca.jacobian(inv.dynamics(inv.x, tau), inv.x)])
    x = rho[:ctrl.nx]
    return float(np.abs(np.linalg.eigvals(np.array(J(x, rho), dtype=float))).max())


def reference_step_for(ctrl: TrackingController, dt_max: float = 1e-3) -> float:
    """The largest reference step dt <= dt_max (a power-of-two fraction of it) that
    :func:`simulate_tracking` accepts: 2 dt x :func:`fastest_mode` <= :data:`MAX_STEP_STIFFNESS`.

    Parameters
    ----------
    ctrl : TrackingController
        The law (its closed loop's fastest mode at zero reference).
    dt_max : float
        The coarsest step (s) wanted.

    Returns
    -------
    float
        dt_max / 2^k (s), not below 1e-7 s.
    """
    dt = dt_max
    fast = fastest_mode(ctrl)
    while 2 * dt * fast > MAX_STEP_STIFFNESS and dt > 1e-7:
        dt /= 2
    return dt


def simulate_tracking(ctrl: TrackingController, refs: list, e0: np.ndarray, which: np.ndarray | None = None,
                      *, tol: float = 1e-6, w_over_alpha: float | np.ndarray = 0.0) -> TrackingRun:
    """RK4 on the true plant, the law evaluated at every stage with the reference at the stage's time.

    ``refs`` are :class:`~lmict.symbolic.tracking.trajectory.Reference` s of one step dt and one length; the
    integration step is h = 2 dt (stage times on the samples).  ``e0`` (B, 2n) initial errors, ``which`` (B,) the
    reference of each run (default 0).  A run violates the certificate when its status is ever nonzero
    (error outside the box or the ellipsoid, reference outside the class, non-finite), when
    :math:`V(t) > (\\sqrt{V(0)}e^{-\\alpha t} + c)^2(1 + tol) + tol^2` with ``c`` the run's reference's
    ``w_over_alpha`` (one, or one per reference: its :class:`~lmict.symbolic.tracking.refcheck.ReferenceClaim`
    ratio, 0 for an exactly feasible one), or when :math:`|\\tau| > \\tau_{max}` — checked at every step; at
    most :data:`KEPT_POINTS` time points of each run are kept.

    Parameters
    ----------
    ctrl : TrackingController
        The law.
    refs : list of Reference
        The references (one step, one odd number of samples).
    e0 : (B, 2n) ndarray
        Initial errors :math:`\\bar e(0)`; the plant starts at :math:`x = x_d(0) - \\Pi^T\\bar e(0)`.
    which : (B,) int ndarray, optional
        The reference each run follows (None: all the first).
    tol : float
        Relative (and, squared, absolute) slack of the decay check.
    w_over_alpha : float or (len(refs),) ndarray
        Each reference's :math:`W/\\alpha` in [0, 1].

    Returns
    -------
    TrackingRun
        The kept samples of every run, and the runs that violated a claim with the worst values.

    Raises
    ------
    SimulationError
        The step is too coarse for the closed loop (h x its fastest mode > :data:`MAX_STEP_STIFFNESS`):
        RK4 would blow up and report violations that are the integrator's, not the controller's; the
        references differ in step or length; or a ratio is outside [0, 1].
    """
    inv, d = ctrl.inversion, ctrl.design
    e0 = np.atleast_2d(np.asarray(e0, float))
    B = e0.shape[0]
    which = np.zeros(B, int) if which is None else np.asarray(which, int)
    c = _decay_slack(w_over_alpha, len(refs))[which]
    R, h, fast = _reference_samples(ctrl, refs)
    steps = (R.shape[1] - 1) // 2
    keep = max(1, -(-steps // KEPT_POINTS))
    kept = np.arange(0, steps + 1, keep)
    f = _closed_loop(ctrl).map(B)
    nk = kept.size
    X = np.zeros((B, nk, ctrl.nx))
    Vs, taus, sts = np.zeros((B, nk)), np.zeros((B, nk, inv.m)), np.zeros((B, nk), np.int64)
    tau_lim = np.asarray(d.spec.tau_limits(inv.m), float) if d.spec.tau_max is not None else np.full(inv.m, np.inf)
    decay_bad, status_bad, tau_bad = np.zeros(B, bool), np.zeros(B, bool), np.zeros(B, bool)
    worst_ratio, worst_tau = 0.0, np.zeros(inv.m)
    x = R[which, 0, :ctrl.nx] - e0 @ inv.Pi                             # x = x_d - Pi^T ebar
    V0 = None

    def ev(x, k):
        out = f(x.T, R[which, k].T)
        return [np.array(o, dtype=float).T for o in out]

    for s in range(steps + 1):
        k = 2 * s
        k1, tau1, V1, st1 = ev(x, k)
        V1, st1 = V1.ravel(), st1.ravel().astype(np.int64)
        V0 = V1.copy() if V0 is None else V0
        bound = (np.sqrt(V0) * math.exp(-d.spec.alpha * h * s) + c) ** 2 * (1 + tol) + tol ** 2
        with np.errstate(invalid="ignore"):
            decay_bad |= ~(V1 <= bound)
            tau_bad |= ~np.all(np.abs(tau1) <= tau_lim, axis=1)
            worst_ratio = max(worst_ratio, float(np.nanmax(V1 / bound, initial=0.0)))
            worst_tau = np.fmax(worst_tau, np.nanmax(np.abs(tau1), axis=0))
        status_bad |= st1 != 0
        if s % keep == 0:
            j = s // keep
            X[:, j], Vs[:, j], taus[:, j], sts[:, j] = x, V1, tau1, st1
        if s == steps:
            break
        k2 = ev(x + h / 2 * k1, k + 1)[0]
        k3 = ev(x + h / 2 * k2, k + 1)[0]
        k4 = ev(x + h * k3, k + 2)[0]
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t = h * kept
    E = np.einsum("ij,bkj->bki", inv.Pi, R[which][:, 2 * kept, :ctrl.nx] - X)
    worst = {"max_V_over_bound": worst_ratio, "max_abs_tau": worst_tau.tolist(),
             "status_nonzero_runs": int(status_bad.sum()), "decay_violations": int(decay_bad.sum()),
             "tau_violations": int(tau_bad.sum()), "step_s": h, "fastest_mode_per_s": fast}
    return TrackingRun(t, X, E, Vs, taus, sts, decay_bad | status_bad | tau_bad, worst)


def _decay_slack(w_over_alpha: float | np.ndarray, n_refs: int) -> np.ndarray:
    """The ratio :math:`W/\\alpha` of each of ``n_refs`` references, checked to lie in [0, 1]."""
    try:
        ratio = np.broadcast_to(np.asarray(w_over_alpha, dtype=float), (n_refs,))
    except (TypeError, ValueError):
        ratio = np.array([np.nan])
    if not (ratio.size == n_refs and np.all((ratio >= 0) & (ratio <= 1))):
        raise SimulationError(f"w_over_alpha must be in [0, 1] (a ReferenceClaim's ratio), one or one per "
                              f"reference, got {w_over_alpha!r}")
    return ratio


def _reference_samples(ctrl: TrackingController, refs: list) -> tuple[np.ndarray, float, float]:
    """The references' symbols (n_ref, K, nref), the RK4 step h = 2 dt and the closed loop's fastest mode,
    with the step checked fine enough for it (:data:`MAX_STEP_STIFFNESS`)."""
    if len({r.t.size for r in refs}) != 1 or len({round(r.dt, 15) for r in refs}) != 1:
        raise SimulationError("simulate_tracking: the references must share their step and length (use hold)")
    R = np.stack([r.rho(ctrl.inversion) for r in refs])
    h = 2 * refs[0].dt
    fast = fastest_mode(ctrl, R[0, 0])
    if h * fast > MAX_STEP_STIFFNESS:
        raise SimulationError(
            f"the references' step dt = {refs[0].dt:g} s is too coarse for this closed loop (fastest mode "
            f"{fast:.4g} 1/s; RK4 at h = 2 dt needs h x {fast:.4g} <= {MAX_STEP_STIFFNESS}): sample the reference at "
            f"dt <= {MAX_STEP_STIFFNESS / (2 * fast):.3g} s (reference_step_for gives one)")
    return R, h, fast


def ellipsoid_starts(P: np.ndarray, n: int, rng: np.random.Generator, boundary: float = 0.5) -> np.ndarray:
    """n points of :math:`\\bar e^TP\\bar e \\le 1`, a fraction ``boundary`` on its surface (scaled by 1 - 1e-9).

    Uniform in the ellipsoid's volume (radius :math:`r^{1/2n}` of a uniform r) apart from the boundary fraction.

    Parameters
    ----------
    P : (2n, 2n) ndarray
        The Lyapunov matrix (positive definite).
    n : int
        How many points.
    rng : numpy.random.Generator
        The random source.
    boundary : float
        The fraction of points on the surface (the first ``int(boundary * n)``).

    Returns
    -------
    (n, 2n) ndarray
        Error states :math:`\\bar e`.
    """
    n2 = P.shape[0]
    L = np.linalg.cholesky(P)
    v = rng.standard_normal((n, n2))
    radius = rng.random((n, 1)) ** (1 / n2)
    radius[: int(boundary * n)] = 1.0 - 1e-9
    v *= radius / np.linalg.norm(v, axis=1, keepdims=True)
    return np.linalg.solve(L.T, v.T).T


def claims_at(ctrl: TrackingController, E: np.ndarray, Rho: np.ndarray) -> dict[str, float]:
    """An independent check of the tracking certificate on the TRUE dynamics at error states E (k, 2n) and
    reference symbols Rho (k, nref): with :math:`\\dot x_d = [\\dot q_d; \\ddot q_d]`, the non-commanded
    reference acceleration from the unactuated rows, and :math:`\\dot x = f(x, \\tau)` of the plant,
    :math:`\\dot V = 2\\bar e^TP\\,\\Pi(\\dot x_d - \\dot x)`.  Returns max(dV/dt + 2αV) and max |τ|.

    Parameters
    ----------
    ctrl : TrackingController
        The law.
    E : (k, 2n) ndarray
        Error states.
    Rho : (k, nref) ndarray
        Reference symbols at the same points.

    Returns
    -------
    dict
        ``max_dV_plus_2alphaV`` (<= 0 where the decay claim holds), ``max_abs_tau`` and ``max_status``.
    """
    inv, d = ctrl.inversion, ctrl.design
    k = E.shape[0]
    Xd = Rho[:, :ctrl.nx]
    X = Xd - E @ inv.Pi
    out = ctrl.evaluate(X, Rho)
    xdot = np.array(inv.dynamics.map(k)(X.T, out["tau"].T), dtype=float).T
    xd_dot = np.array(reference_dynamics(inv).map(k)(Xd.T, Rho[:, ctrl.nx:].T)[0], dtype=float).T
    Edot = (xd_dot - xdot) @ inv.Pi.T
    V = np.einsum("ki,ij,kj->k", E, d.P, E)
    Vdot = 2 * np.einsum("ki,ij,kj->k", E, d.P, Edot)
    return {"max_dV_plus_2alphaV": float(np.max(Vdot + 2 * d.spec.alpha * V)),
            "max_abs_tau": float(np.abs(out["tau"]).max()), "max_status": int(out["status"].max())}
