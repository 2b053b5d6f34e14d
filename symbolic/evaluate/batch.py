"""Batched closed-loop integration: k trajectories of the true plant at once, by fixed-step RK4.

The law and the plant are mapped over the batch as one CasADi function (:func:`closed_loop_step`), or the plant
is mapped and a batched numpy law called at every stage; with a hold the loop is sampled (zero-order hold of
tau, :func:`_integrate_zoh`).  Trajectories that diverge (:data:`DIVERGED`) are frozen, never dropped.  The
Monte Carlo of the certificate (:mod:`.montecarlo`), the stabilized region (:mod:`.region`) and the LQR
baseline (:mod:`.baseline`) integrate through :func:`integrate_batch`; the compiled kernel
(:mod:`lmict.codegen.montecarlo`) reproduces its steps in C.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import casadi as ca
import numpy as np

from ..base.progress import bar
from ..design.controller import Controller
from .simulation import _tau_max

log = logging.getLogger(__name__)

BatchLaw = Callable[[np.ndarray], np.ndarray]
#: a trajectory with a state entry beyond this (or non-finite) has diverged: frozen at 0, alive False
DIVERGED = 1e6


# ----------------------------------------------------------------------------- batched integration
def closed_loop_step(ctrl: Controller, dt: float, *, law: ca.Function | None = None,
                     saturate: bool = False) -> ca.Function:
    """``step(x) -> (x_next, tau, V, status)``: one RK4 step of :math:`\\dot x = f(x, \\mathrm{law}(x))`.

    The law is evaluated at every RK4 stage (a continuous-time law); ``tau``, ``V`` and ``status``
    are those at the start of the step.  ``law`` is a CasADi function whose first output is tau
    (default: ``ctrl.function``); V and status always come from ``ctrl`` (the certificate).

    Parameters
    ----------
    ctrl : Controller
        The design: the true plant ``ctrl.dynamics`` and the certificate's V and status expressions.
    dt : float
        RK4 step [s].
    law : casadi.Function or None
        The law x -> tau (first output tau, (m, 1)); None means the design's PDC law ``ctrl.function``.
    saturate : bool
        Clip tau to :math:`\\pm\\tau_{max}` at every stage (no effect when the design has no input bound).

    Returns
    -------
    casadi.Function
        ``cl_step(x) -> (x_next, tau, V, status)`` on one state SX (2n, 1); map it for a batch.
    """
    lawf = law if law is not None else ctrl.function
    f = ctrl.dynamics
    ex = ctrl.expressions
    x = ex["x"]
    tmax = _tau_max(ctrl)

    def tau_of(y):
        t = lawf(y)
        t = t[0] if isinstance(t, (list, tuple)) else t
        if saturate and tmax is not None:
            t = ca.fmin(ca.fmax(t, -ca.DM(tmax)), ca.DM(tmax))
        return t

    t0 = tau_of(x)
    k1 = f(x, t0)
    k2 = f(x + dt / 2 * k1, tau_of(x + dt / 2 * k1))
    k3 = f(x + dt / 2 * k2, tau_of(x + dt / 2 * k2))
    k4 = f(x + dt * k3, tau_of(x + dt * k3))
    xn = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("cl_step", [x], [xn, t0, ex["V"], ex["status"]], ["x"],
                       ["x_next", "tau", "V", "status"])


def _zoh_step(ctrl: Controller, dt: float) -> ca.Function:
    """``step(x, tau) -> x_next``: one RK4 step of :math:`\\dot x = f(x, \\tau)` with tau held."""
    f = ctrl.dynamics
    x = ctrl.expressions["x"]
    tau = ca.SX.sym("tau", ctrl.nu)
    k1 = f(x, tau)
    k2 = f(x + dt / 2 * k1, tau)
    k3 = f(x + dt / 2 * k2, tau)
    k4 = f(x + dt * k3, tau)
    return ca.Function("zoh_step", [x, tau], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)], ["x", "tau"], ["x_next"])


def integrate_batch(ctrl: Controller, X0: np.ndarray, t_final: float, dt: float, *,
                    law: ca.Function | BatchLaw | None = None, saturate: bool = False,
                    observe: Callable[[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]
                    | None = None, what: str = "simulating", hold: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Integrate k closed loops at once by RK4 at ``dt``; returns (final states (k, 2n), alive mask).

    ``law`` is a CasADi function (mapped with the plant into one step function) or a batched
    numpy callable ``(k, 2n) -> (k, m)`` (RK4 in numpy around the mapped plant).  ``observe(i, X,
    tau, V, status, alive)`` is called before step i (and once at the end) with the current
    batch.  Trajectories that leave :math:`|x| < 10^6` or become non-finite are frozen (alive False).
    With ``hold`` > 0 the loop is sampled: the law is evaluated every ``hold`` steps (at
    :math:`t_k = k\\,\\mathrm{hold}\\,dt`) and its torque held in between (zero-order hold; RK4 on the
    plant with constant tau).

    Parameters
    ----------
    ctrl : Controller
        The design (true plant, V and status, the law by default).
    X0 : (k, 2n) array_like
        Initial plant states :math:`x = [q; \\dot q]`, one per row.
    t_final : float
        Horizon [s]; ``round(t_final / dt)`` steps are taken.
    dt : float
        Fixed RK4 step [s].
    law : casadi.Function or callable or None
        The law: a CasADi function x -> tau, a batched numpy callable (k, 2n) -> (k, m), or None for the design's
        own law (``ctrl.function``; ``ctrl.tau_function`` when sampled).
    saturate : bool
        Clip tau to :math:`\\pm\\tau_{max}` (the Monte Carlo of the certificate runs without).
    observe : callable or None
        ``observe(i, X, tau, V, status, alive)`` with the batch before step i (and after the last); None: nothing.
    what : str
        Label of the progress bar.
    hold : int
        0: continuous-time law, evaluated at every RK4 stage.  N > 0: zero-order hold, the law evaluated every N
        steps (sample period N dt) and its torque held (non-finite torques replaced by 0).

    Returns
    -------
    X : (k, 2n) ndarray
        The final states (0 for the rows that diverged).
    alive : (k,) bool ndarray
        False for the trajectories that left :math:`|x|_\\infty < 10^6` or became non-finite.
    """
    X = np.array(X0, float, copy=True)
    k, nx = X.shape
    n_steps = int(round(t_final / dt))
    alive = np.ones(k, bool)
    if hold:
        return _integrate_zoh(ctrl, X, n_steps, dt, hold, law, saturate, observe, what)
    advance = _batch_step(ctrl, k, dt, law, saturate)
    with bar(n_steps, what, unit="step") as prog:
        for i in range(n_steps + 1):
            Xn, T0, Vs, St = advance(X, i < n_steps)
            if observe is not None:
                observe(i, X, T0, Vs, St.astype(int), alive)
            if i == n_steps:
                break
            big = np.max(np.abs(np.nan_to_num(Xn, nan=np.inf)), axis=1) > DIVERGED
            bad = ~np.all(np.isfinite(Xn), axis=1) | big
            newly = bad & alive
            if np.any(newly):
                log.debug("step %d: %d trajectories diverged", i, int(newly.sum()))
            alive &= ~bad
            if np.any(newly):
                prog.set_postfix_str(f"{int(np.sum(~alive))} diverged", refresh=False)
            Xn[~alive] = 0.0
            X = Xn
            prog.update()
    return X, alive


def _batch_step(ctrl: Controller, k: int, dt: float, law: ca.Function | BatchLaw | None,
                saturate: bool) -> Callable[[np.ndarray, bool], tuple[np.ndarray | None, ...]]:
    """``advance(X, step) -> (X_next, tau, V, status)`` of k loops at once, tau, V and status at X (X_next None
    for a numpy law when ``step`` is False: the last observation needs no step)."""
    if law is None or isinstance(law, ca.Function):
        mapped = closed_loop_step(ctrl, dt, law=law, saturate=saturate).map(k)

        def advance_casadi(X: np.ndarray, step: bool) -> tuple[np.ndarray | None, ...]:
            out = mapped(X.T)
            return (np.asarray(out[0], float).T, np.asarray(out[1], float).T, np.asarray(out[2], float).ravel(),
                    np.asarray(out[3], float).ravel())

        return advance_casadi
    f = ctrl.dynamics.map(k)
    aux = ca.Function("aux", [ctrl.expressions["x"]], [ctrl.expressions["V"],
                                                         ctrl.expressions["status"]]).map(k)
    tmax = _tau_max(ctrl)

    def tau_of(Y):
        t = np.asarray(law(Y), float).reshape(k, -1)
        return np.clip(t, -tmax, tmax) if (saturate and tmax is not None) else t

    def fx(Y, T):
        return np.asarray(f(Y.T, T.T), float).T

    def advance_numpy(X: np.ndarray, step: bool) -> tuple[np.ndarray | None, ...]:
        T0 = tau_of(X)
        Vs, St = (np.asarray(a, float).ravel() for a in aux(X.T))
        if not step:
            return None, T0, Vs, St
        k1 = fx(X, T0)
        y = X + dt / 2 * k1
        k2 = fx(y, tau_of(y))
        y = X + dt / 2 * k2
        k3 = fx(y, tau_of(y))
        y = X + dt * k3
        k4 = fx(y, tau_of(y))
        return X + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), T0, Vs, St

    return advance_numpy


def _integrate_zoh(ctrl, X, n_steps, dt, hold, law, saturate, observe, what):
    k = X.shape[0]
    alive = np.ones(k, bool)
    tmax = _tau_max(ctrl)
    step = _zoh_step(ctrl, dt).map(k)
    aux = ca.Function("aux", [ctrl.expressions["x"]], [ctrl.expressions["V"], ctrl.expressions["status"]]).map(k)
    if law is None or isinstance(law, ca.Function):
        lawf = (law if law is not None else ctrl.tau_function).map(k)

        def tau_of(Y):
            t = lawf(Y.T)
            t = t[0] if isinstance(t, (list, tuple)) else t
            return np.asarray(t, float).T
    else:
        def tau_of(Y):
            return np.asarray(law(Y), float).reshape(k, -1)
    held = None
    with bar(n_steps, what, unit="step") as prog:
        for i in range(n_steps + 1):
            if i % hold == 0:
                held = tau_of(X)
                if saturate and tmax is not None:
                    held = np.clip(held, -tmax, tmax)
                held = np.where(np.isfinite(held), held, 0.0)
            Vs, St = (np.asarray(a, float).ravel() for a in aux(X.T))
            if observe is not None:
                observe(i, X, held, Vs, St.astype(int), alive)
            if i == n_steps:
                break
            Xn = np.asarray(step(X.T, held.T), float).T
            bad = ~np.all(np.isfinite(Xn), axis=1) | (np.max(np.abs(np.nan_to_num(Xn, nan=np.inf)), axis=1)
                                                     > DIVERGED)
            alive &= ~bad
            Xn[~alive] = 0.0
            X = Xn
            prog.update()
    return X, alive

__all__ = ["DIVERGED", "BatchLaw", "closed_loop_step", "integrate_batch"]
