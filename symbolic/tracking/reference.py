"""References for tracking: feasibility and class checks, and a planner that makes feasible ones.

A :class:`Reference` is sampled on a uniform grid :math:`t_k = k\\,\\Delta t`: :math:`q_d, \\dot q_d, \\ddot q_d`
at every sample.  It is **feasible** when the unactuated rows of (8) hold at every sample,

.. math::  r_k = M_{21}(q_{d,k})\\ddot q_{1d,k} + M_{22}(q_{d,k})\\ddot q_{2d,k} + N_2(q_{d,k}, \\dot q_{d,k}) = 0,

and **consistent** when the samples are those of one trajectory: the Hermite rule
:math:`q_{k+1} - q_k = \\tfrac{\\Delta t}{2}(\\dot q_k + \\dot q_{k+1}) + \\tfrac{\\Delta t^2}{12}(\\ddot q_k -
\\ddot q_{k+1})` (and the trapezoid rule for :math:`\\dot q`) hold to a tolerance.  Both are checked at the
samples — a reference is data, checked on the grid it comes on; :func:`check_reference` says where and
by how much it fails.  The certificate itself is not about one reference but about the class
(:mod:`lmict.symbolic.tracking.design`); :func:`check_reference` also checks that the samples lie in it.

:func:`plan_move` makes a feasible reference from a start and a goal by direct multiple shooting with
CasADi's ``Opti`` and IPOPT: the commanded acceleration :math:`\\ddot q_{1d}` is piecewise constant, the
rest follows from the unactuated rows, :math:`\\ddot q_{2d} = -M_{22}^{-1}(M_{21}\\ddot q_{1d} + N_2)`,
integrated by RK4 — so the reference is feasible by construction, and consistent to the integration's
accuracy (measured and reported).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import InfeasibleReferenceError, ReferenceClassError
from ..sector.inversion import Inversion, sym_inverse
from .refcheck import ReferenceEnclosure, enclose_reference
from .trajectory import Reference

log = logging.getLogger(__name__)

#: a feasibility residual above this (relative to 1 + the size of the row's terms) refuses a reference
FEASIBILITY_TOL = 1e-8
#: between the samples, the interpolant's residual bound above this (relative) refuses a reference: the
#: interpolant's acceleration amplifies the samples' own rounding by ~60/h^2 (1e-17 -> 4e-8 at h = 0.125 ms),
#: so the samples' tolerance would refuse every finely sampled reference; what the residual that is left costs
#: the certificate is W (:func:`~lmict.symbolic.tracking.refcheck.reference_claim`)
BETWEEN_TOL = 1e-4
#: a consistency defect above this (relative to 1 + |q|) refuses a reference
CONSISTENCY_TOL = 1e-7
#: the planner's integration step (the samples are finer when the closed loop needs it)
PLAN_STEP = 1e-3


def _unactuated_residual(inv: Inversion) -> ca.Function:
    plant = inv.plant
    M = plant.numeric(plant.M_expr)
    N = plant.numeric(plant.N_expr)
    ddq = ca.SX.sym("ddq", inv.n)
    rows = list(inv.rows_u)
    res = ca.mtimes(M[rows, :], ddq) + N[rows]
    scale = ca.sum1(ca.fabs(ca.mtimes(M[rows, :], ddq))) + ca.sum1(ca.fabs(N[rows]))
    return ca.Function("unactuated", [inv.x, ddq], [res, scale], ["x", "ddq"], ["residual", "scale"])


@dataclass(frozen=True)
class ReferenceCheck:
    """What :func:`check_reference` found: the worst feasibility residual and consistency defect, where, and
    the range of every reference symbol over the samples."""

    feasibility: float
    feasibility_at: float
    consistency: float
    consistency_at: float
    ranges: dict[str, tuple[float, float]]
    enclosure: ReferenceEnclosure | None = None

    def __str__(self) -> str:
        out = (f"reference: at the samples, unactuated rows hold to {self.feasibility:.2e} (worst at t = "
               f"{self.feasibility_at:g} s), samples consistent to {self.consistency:.2e} (worst at t = "
               f"{self.consistency_at:g} s)")
        return out if self.enclosure is None else f"{out}\n  between them, {self.enclosure}"

    def to_dict(self) -> dict:
        """The check as JSON data.

        Returns
        -------
        dict
            The attributes by name, ``enclosure`` as :meth:`ReferenceEnclosure.to_dict` (None when only the
            samples were checked).
        """
        return {"feasibility": self.feasibility, "feasibility_at": self.feasibility_at,
                "consistency": self.consistency, "consistency_at": self.consistency_at,
                "ranges": {k: list(v) for k, v in self.ranges.items()},
                "enclosure": None if self.enclosure is None else self.enclosure.to_dict()}


def check_reference(inv: Inversion, ref: Reference, ranges: Mapping[str, tuple[float, float]] | None = None,
                    *, feasibility_tol: float = FEASIBILITY_TOL, consistency_tol: float = CONSISTENCY_TOL,
                    rigorous: bool = True, between_tol: float = BETWEEN_TOL) -> ReferenceCheck:
    """Check that ``ref`` is feasible, consistent and (with ``ranges``) in the class; raise otherwise.

    First at the samples (fast, and the clearest messages), then, with ``rigorous``, at every instant of
    the samples' quintic Hermite interpolant (:func:`~lmict.symbolic.tracking.refcheck.enclose_reference`: a proof,
    by interval arithmetic, that the residual stays below ``between_tol`` and the reference inside
    ``ranges`` between the samples too; the residual's bound is what
    :func:`~lmict.symbolic.tracking.refcheck.reference_claim` turns into the certificate's perturbation W).

    Parameters
    ----------
    inv : Inversion
        The tracking inversion (its unactuated rows, commanded columns and reference names).
    ref : Reference
        The samples.
    ranges : Mapping of str to (float, float), optional
        The class (reference symbol -> (lo, hi)); None: not checked.
    feasibility_tol : float
        The largest relative residual :math:`|r_k| / (1 + |M_u\\ddot q| + |N_u|)` accepted at the samples.
    consistency_tol : float
        The largest relative defect of the Hermite and trapezoid rules between consecutive samples.
    rigorous : bool
        Also prove feasibility and class between the samples (:func:`enclose_reference`).
    between_tol : float
        The relative residual accepted between the samples.

    Returns
    -------
    ReferenceCheck
        The worst residual and defect with their times, the range of every reference symbol over the samples,
        and (``rigorous``) the enclosure between them.

    Raises
    ------
    InfeasibleReferenceError
        Naming the time, the row or symbol, and by how much.
    """
    if ref.n != inv.n:
        raise InfeasibleReferenceError(f"the reference has {ref.n} coordinates, {inv.plant.name!r} has {inv.n}")
    if not (isinstance(feasibility_tol, (int, float)) and feasibility_tol >= 0):
        raise InfeasibleReferenceError(f"feasibility_tol must be a number >= 0, got {feasibility_tol!r}")
    K = ref.t.size
    X = np.hstack([ref.q, ref.dq])
    res, scale = _unactuated_residual(inv).map(K)(X.T, ref.ddq.T)
    rel = np.abs(np.array(res, dtype=float)) / (1.0 + np.array(scale, dtype=float))
    k, row = np.unravel_index(int(np.argmax(rel)), rel.shape)[::-1]
    feas = float(rel.max())
    if not feas <= feasibility_tol:
        raise InfeasibleReferenceError(
            f"the reference is not feasible: the unactuated row {inv.plant.names[inv.rows_u[row]]!r} of (8) misses by "
            f"{np.array(res, dtype=float)[row, k]:.3e} (relative {feas:.2e} > {feasibility_tol:g}) at t = "
            f"{ref.t[k]:g} s; its ddq of the non-commanded coordinates must be -M22^-1 (M21 ddq1 + N2) (plan_move "
            "makes such references)")
    h = ref.dt
    pos = ref.q[1:] - ref.q[:-1] - h / 2 * (ref.dq[1:] + ref.dq[:-1]) - h * h / 12 * (ref.ddq[:-1] - ref.ddq[1:])
    vel = ref.dq[1:] - ref.dq[:-1] - h / 2 * (ref.ddq[1:] + ref.ddq[:-1])
    worst = np.maximum((np.abs(pos) / (1.0 + np.abs(ref.q[1:]))).max(axis=1),
                       (np.abs(vel) / (1.0 + np.abs(ref.dq[1:]))).max(axis=1))
    kc = int(np.argmax(worst))
    cons = float(worst[kc])
    if not cons <= consistency_tol:
        raise InfeasibleReferenceError(
            f"the reference samples are not one trajectory: q, dq, ddq disagree by {cons:.2e} between t = "
            f"{ref.t[kc]:g} and {ref.t[kc + 1]:g} s (dq must be the derivative of q, ddq of dq)")
    rho = ref.rho(inv)
    got = {nm: (float(rho[:, i].min()), float(rho[:, i].max())) for i, nm in enumerate(inv.ref_names)}
    for nm, (lo, hi) in (ranges or {}).items():
        if nm not in got:
            raise ReferenceClassError(f"{nm!r} is not a reference symbol; use {list(inv.ref_names)}")
        i = inv.ref_names.index(nm)
        bad = np.flatnonzero((rho[:, i] < lo) | (rho[:, i] > hi))
        if bad.size:
            raise ReferenceClassError(
                f"the reference leaves its class: {nm} = {rho[bad[0], i]:.6g} at t = {ref.t[bad[0]]:g} s is outside "
                f"[{lo:g}, {hi:g}] (the certificate covers only references inside the declared ranges)")
    enc = None
    if rigorous:
        enc = enclose_reference(inv, ref, ranges, feasibility_tol=between_tol)
    return ReferenceCheck(feas, float(ref.t[k]), cons, float(ref.t[kc]), got, enc)


def reference_dynamics(inv: Inversion) -> ca.Function:
    """``f(x, a) -> xdot`` of a feasible reference: :math:`\\ddot q_1 = a`,
    :math:`\\ddot q_2 = -M_{22}^{-1}(M_{21}a + N_2)(x)`, and the torque it takes, ``tau_d = -gain a + offset``.

    Parameters
    ----------
    inv : Inversion
        A partial inversion (regulation or tracking: a tracking offset already holds the feed-forward).

    Returns
    -------
    casadi.Function
        ``f(x (2n,), a (m,)) -> (xdot (2n,), ddq (n,), tau (m,))``.
    """
    n = inv.n
    a = ca.SX.sym("a", inv.m)
    ddq = ca.SX.zeros(n, 1)
    dd2 = -ca.mtimes(sym_inverse(inv.M22), ca.mtimes(inv.M21, a) + inv.N2)
    for k, j in enumerate(inv.cols_c):
        ddq[j] = a[k]
    for k, j in enumerate(inv.cols_r):
        ddq[j] = dd2[k]
    x = inv.x
    if inv.tracking:            # its offset is already offset(x) - gain(x) ddq1d
        tau = ca.substitute(inv.offset, inv.ref[2 * n:], a)
    else:
        tau = -ca.mtimes(inv.gain, a) + inv.offset
    return ca.Function("ref_dyn", [x, a], [ca.vertcat(x[n:], ddq), ddq, tau], ["x", "a"], ["xdot", "ddq", "tau"])


def _rk4(f: ca.Function, x, a0, a1, steps: int, h: float):
    """``steps`` RK4 steps of length h across one interval where a goes linearly from a0 to a1."""
    for s in range(steps):
        def a_at(frac: float, _s=s):
            return a0 + (a1 - a0) * ((_s + frac) / steps)

        k1 = f(x, a_at(0.0))[0]
        k2 = f(x + h / 2 * k1, a_at(0.5))[0]
        k3 = f(x + h / 2 * k2, a_at(0.5))[0]
        k4 = f(x + h * k3, a_at(1.0))[0]
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def plan_move(inv: Inversion, start: Sequence[float], goal: Sequence[float], duration: float, *,
              ranges: Mapping[str, tuple[float, float]] | None = None, tau_max: Sequence[float] | None = None,
              intervals: int = 40, dt: float = 1e-3, margin: float = 0.9, rigorous: bool = True) -> Reference:
    """A feasible reference from ``start`` to ``goal`` (plant states x = [q; dq]) in ``duration`` seconds.

    Direct multiple shooting (``Opti``, IPOPT): the commanded acceleration piecewise linear over
    ``intervals`` pieces, 0 at both ends (so moves join continuously), RK4 within each; the states
    and the reference symbols at the nodes kept inside ``margin`` x their ``ranges``,
    :math:`|\\tau_d| \\le` ``margin`` x ``tau_max`` at the nodes; minimal
    :math:`\\int \\ddot q_{1d}^2`.  The result is re-integrated on the grid ``dt`` and checked
    (:func:`check_reference`) against the full ranges; when it leaves them between the nodes, the move is
    planned again with a smaller margin (0.8 x, at most three times); ``rigorous=False`` checks the samples
    only (for a caller that checks the whole reference it builds from the moves, between the samples too).

    Parameters
    ----------
    inv : Inversion
        The tracking inversion (reference names, dynamics of the unactuated rows).
    start, goal : (2n,) array_like
        Plant states :math:`[q; \\dot q]` at both ends (the goal should be an equilibrium to be held).
    duration : float
        Seconds, in (0, 1000], a multiple of ``intervals`` x ``dt``.
    ranges : Mapping of str to (float, float), optional
        The class the nodes are kept in (times ``margin``) and the samples checked against.
    tau_max : sequence of float, optional
        The torque limit of the feed-forward at the nodes (times ``margin``).
    intervals : int
        Pieces of the commanded acceleration, in [2, 2000].
    dt : float
        The sample step (s) of the result.
    margin : float
        The fraction of the ranges and of tau_max the nodes may use.
    rigorous : bool
        Check the result between its samples too.

    Returns
    -------
    Reference
        Feasible at every sample by construction, consistent to the integration's accuracy.

    Raises
    ------
    InfeasibleReferenceError
        Bad arguments, or IPOPT found no such move (say which limits to relax).
    """
    n2 = 2 * inv.n
    start, goal = np.asarray(start, float).ravel(), np.asarray(goal, float).ravel()
    if start.shape != (n2,) or goal.shape != (n2,) or not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
        raise InfeasibleReferenceError(f"start and goal must be finite plant states of {n2} entries")
    if not (math.isfinite(duration) and 0 < duration <= 1e3) or not (
            isinstance(intervals, int) and 2 <= intervals <= 2000):
        raise InfeasibleReferenceError("duration must be in (0, 1000] s and intervals an integer in [2, 2000]")
    steps = int(round(duration / intervals / dt))
    if steps < 1 or abs(steps * dt * intervals - duration) > 1e-9 * duration:
        raise InfeasibleReferenceError(f"duration / intervals = {duration / intervals:g} s must be a multiple of "
                                       f"dt = {dt:g} s")
    f = reference_dynamics(inv)
    for _ in range(3):
        ref = _plan_once(inv, f, start, goal, duration, ranges, tau_max, intervals, dt, steps, margin)
        try:
            check_reference(inv, ref, ranges, rigorous=rigorous)
            return ref
        except ReferenceClassError as err:
            log.info("plan_move: %s; planning again with margin %.3g", err, 0.8 * margin)
            margin *= 0.8
    ref = _plan_once(inv, f, start, goal, duration, ranges, tau_max, intervals, dt, steps, margin)
    check_reference(inv, ref, ranges, rigorous=rigorous)
    return ref


def _plan_once(inv: Inversion, f: ca.Function, start: np.ndarray, goal: np.ndarray, duration: float,
               ranges, tau_max, intervals: int, dt: float, steps: int, margin: float) -> Reference:
    """One multiple-shooting solve of :func:`plan_move` at ``margin``, re-integrated on the grid ``dt``."""
    n2, m = 2 * inv.n, inv.m
    opti = ca.Opti()
    X = opti.variable(n2, intervals + 1)
    A = opti.variable(m, intervals + 1)
    h = dt * steps
    # one interval = RK4 steps of at most PLAN_STEP (a whole number of samples dt each); the samples are
    # integrated afterwards at dt from every node (_integrate), so they meet the next node to the RK4
    # error of the planner's step over one interval
    sub = max(1, int(round(PLAN_STEP / dt)))
    while steps % sub:
        sub -= 1
    xs, a0s, a1s = ca.SX.sym("x", n2), ca.SX.sym("a0", m), ca.SX.sym("a1", m)
    interval = ca.Function("interval", [xs, a0s, a1s], [_rk4(f, xs, a0s, a1s, steps // sub, dt * sub)])
    for k in range(intervals):
        opti.subject_to(X[:, k + 1] == interval(X[:, k], A[:, k], A[:, k + 1]))
    opti.subject_to(X[:, 0] == start)
    opti.subject_to(X[:, intervals] == goal)
    opti.subject_to(A[:, 0] == 0)
    opti.subject_to(A[:, intervals] == 0)
    names = {nm: i for i, nm in enumerate(inv.ref_names)} if inv.tracking else {}
    for nm, (lo, hi) in (ranges or {}).items():
        if nm not in names:
            raise InfeasibleReferenceError(f"{nm!r} is not a reference symbol; use {list(names)}")
        i = names[nm]
        expr = X[i, :] if i < n2 else A[i - n2, :]
        opti.subject_to(opti.bounded(margin * lo, expr, margin * hi))
    if tau_max is not None:
        tl = np.broadcast_to(np.asarray(tau_max, float), (m,))
        for k in range(intervals + 1):
            tau_k = f(X[:, k], A[:, k])[2]
            opti.subject_to(opti.bounded(-margin * tl, tau_k, margin * tl))
    dA = A[:, 1:] - A[:, :-1]
    opti.minimize(ca.sumsqr(A) * h + 1e-2 * ca.sumsqr(dA))
    for k in range(intervals + 1):
        opti.set_initial(X[:, k], start + (goal - start) * k / intervals)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 1000, "tol": 1e-10,
                                                 "hessian_approximation": "limited-memory"})
    try:
        sol = opti.solve()
    except RuntimeError as err:
        raise InfeasibleReferenceError(
            f"no feasible move from {start.tolist()} to {goal.tolist()} in {duration:g} s within the ranges and "
            f"torque limit (IPOPT: {str(err).splitlines()[-1][:120]}); allow more time, wider ranges or more torque"
        ) from None
    a = np.array(sol.value(A), dtype=float).reshape(m, intervals + 1)
    nodes = np.array(sol.value(X), dtype=float).reshape(n2, intervals + 1)
    nodes[:, 0], nodes[:, -1] = start, goal          # the equality constraints, exactly
    return _integrate(f, nodes, a, dt, steps)


def _integrate(f: ca.Function, nodes: np.ndarray, a: np.ndarray, dt: float, steps: int) -> Reference:
    """Samples every ``dt`` of the reference driven by the piecewise-linear ``a`` (m, intervals + 1 nodes),
    one RK4 step per sample (as in the planner's intervals), each interval started from the planner's node
    (n2, intervals + 1): the non-commanded part of a reference is often open-loop unstable (a free pole),
    and one forward integration over the whole move would amplify rounding by e^(lambda T).

    Each interval's integration ends a small defect d (the planner's tolerance) away from the next node; it is
    removed smoothly over the interval, :math:`\\Delta q = d_q H_5(s) + T d_{\\dot q} H_4(s)` with the quintic
    Hermite basis (zero, with both derivatives, at s = 0; :math:`d` with zero acceleration at s = 1) and
    :math:`\\Delta\\dot q` its derivative, so the samples are one C² trajectory across the nodes (a jump at a
    node would become an acceleration spike of ~60 d / dt² between the samples); the accelerations are then
    those of the unactuated rows at the corrected samples (feasible at every sample)."""
    intervals = a.shape[1] - 1
    K = intervals * steps + 1
    grid = np.linspace(0.0, 1.0, steps + 1)
    a_s = np.hstack([a[:, [i]] + (a[:, [i + 1]] - a[:, [i]]) * grid[None, :-1] for i in range(intervals)]
                    + [a[:, [-1]]])                                     # a at every sample (m, K)
    n2 = nodes.shape[0]
    n = n2 // 2
    x = ca.SX.sym("x", n2)
    a0, a1 = ca.SX.sym("a0", a.shape[0]), ca.SX.sym("a1", a.shape[0])
    step = ca.Function("rk4", [x, a0, a1], [_rk4(f, x, a0, a1, 1, dt)])
    T = steps * dt
    s = grid[1:-1, None]
    H5 = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    H4 = -4 * s ** 3 + 7 * s ** 4 - 3 * s ** 5
    dH5 = (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / T
    dH4 = -12 * s ** 2 + 28 * s ** 3 - 15 * s ** 4
    X = np.zeros((K, n2))
    for i in range(intervals):
        k0 = i * steps
        X[k0] = nodes[:, i]
        for k in range(k0 + 1, k0 + steps + 1):
            X[k] = np.array(step(X[k - 1], a_s[:, k - 1], a_s[:, k]), dtype=float).ravel()
        d = nodes[:, i + 1] - X[k0 + steps]
        X[k0 + 1:k0 + steps, :n] += d[:n] * H5 + T * d[n:] * H4
        X[k0 + 1:k0 + steps, n:] += d[:n] * dH5 + d[n:] * dH4
        X[k0 + steps] = nodes[:, i + 1]
    ddq = np.array(f.map(K)(X.T, a_s)[1], dtype=float).T
    return Reference(dt * np.arange(K), X[:, :n], X[:, n:], ddq)


def plan_moves(inv: Inversion, moves: Sequence[tuple[Mapping[str, float], float]],
               ranges: Mapping[str, tuple[float, float]] | None, tau_max: Sequence[float] | None, dt: float,
               scale: float = 1.0, slow: float = 1.0) -> Reference:
    """Moves planned one after the other from rest at x = 0 (:func:`plan_move` each), joined (:meth:`Reference.then`).

    Each move's duration is ``slow`` x its seconds rounded to a multiple of 40 dt (at least 40 dt: the planner's
    40 intervals of whole samples); its goal is the previous goal with the coordinates it names set to
    ``scale`` x their values (plant units), at rest.  Each segment is checked at its samples only: the caller
    proves the whole reference between the samples (:func:`check_reference`), once.

    Parameters
    ----------
    inv : Inversion
        The tracking inversion (its reference symbols name the ranges).
    moves : sequence of (Mapping of str to float, float)
        ({coordinate: goal}, seconds), e.g. ``[({"x": 0.3}, 2.0), ({"x": 0.0}, 2.0)]``.
    ranges : Mapping of str to (float, float) or None
        The reference class the planned samples must stay in (None: no range).
    tau_max : sequence of float or None
        The torque limit of the planned feed-forward, one per actuated row (None: none).
    dt : float
        The sample step (s) of the reference.
    scale : float
        The factor applied to every goal value (1: the moves as given; a random one in [-1, 1] draws another
        reference of the class).
    slow : float
        The factor applied to every duration (>= 1 slows the moves down).

    Returns
    -------
    Reference
        The samples of the whole chain of moves, ending at rest at the last goal.

    Raises
    ------
    InfeasibleReferenceError
        As :func:`plan_move`: a goal that is no equilibrium, or no feasible move within the ranges and torques.
    """
    names = inv.plant.names
    x = np.zeros(2 * inv.n)
    ref = None
    for goal, secs in moves:
        target = x.copy()
        for k, v in goal.items():
            target[names.index(k)] = scale * v
        T = max(dt * 40, round(secs * slow / (40 * dt)) * 40 * dt)
        seg = plan_move(inv, x, target, T, ranges=ranges, tau_max=tau_max, dt=dt, rigorous=False)
        ref = seg if ref is None else ref.then(seg)
        x = target
    if ref is None:
        raise InfeasibleReferenceError("no move to plan: give at least one ({coordinate: goal}, seconds)")
    return ref


def pad_references(refs: Sequence[Reference], seconds: float) -> list[Reference]:
    """Every reference held at rest (:meth:`Reference.hold`) so that all have the same number of samples.

    The common count is the longest one's, made odd (the simulation's RK4 steps over two samples), plus
    ``seconds`` rounded to an even number of samples.

    Parameters
    ----------
    refs : sequence of Reference
        References of one step dt, each ending at rest.
    seconds : float
        At least this long (s) at rest after the longest one.

    Returns
    -------
    list of Reference
        The references, in order, each of the common length.
    """
    k = max(r.t.size for r in refs)
    k = k + (1 - k % 2) + int(round(seconds / refs[0].dt)) // 2 * 2
    return [r.hold((k - r.t.size) * r.dt) if k > r.t.size else r for r in refs]
