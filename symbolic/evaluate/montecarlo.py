"""Monte-Carlo check of the certificate, all trajectories at once (:mod:`.batch`; the region: :mod:`.region`).

The certificate of a design says: for every :math:`\\bar e(0)` with :math:`\\bar e(0)^TP\\bar e(0) \\le 1`,
the closed loop of the TRUE plant satisfies, for all :math:`t \\ge 0`,

.. math::

    V(t) \\le e^{-2\\alpha t}V(0),\\qquad |\\tau(t)| \\le \\tau_{max},\\qquad |C\\bar e(t)| \\le \\lambda,
    \\qquad
    \\bar e(t) \\in \\text{box}\\ (\\text{status} = 0).

:func:`monte_carlo` samples initial states in the ellipsoid (uniform inside, and on
:math:`\\bar e^TP\\bar e = 1 - 10^{-9}`), integrates all of them together by fixed-step RK4 (the
law and the plant as one mapped CasADi function, saturation NOT applied) and checks each claim
at every step.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..design.controller import Controller
from ..errors import MonteCarloError  # noqa: F401  (re-exported)
from .batch import BatchLaw, integrate_batch
from .plantcheck import spot_check_dynamics
from .simulation import _tau_max

log = logging.getLogger(__name__)

def tau_unit(ctrl: Controller) -> str:
    """The unit of tau when every actuator shares one (else empty).

    Parameters
    ----------
    ctrl : Controller
        The design whose actuated coordinates (``inversion.rows_a``) give the units (N or N m per coordinate).

    Returns
    -------
    str
        That shared unit, or ``""`` when the actuators' units differ.
    """
    p = ctrl.plant
    us = {p.units.force(p.names[r]) for r in ctrl.inversion.rows_a}
    return us.pop() if len(us) == 1 else ""


# ----------------------------------------------------------------------------- sampling
def sample_ellipsoid(P: np.ndarray, n: int, rng: np.random.Generator, *, boundary_fraction: float = 0.5,
                     level: float = 1.0 - 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Points with :math:`e^TPe \\le 1`: :math:`e = L^{-T}y`, :math:`P = LL^T`, y uniform in the unit ball
    (radius :math:`U^{1/d}`) or, for the boundary fraction, on the sphere of radius :math:`\\sqrt{level}`.

    Returns (points (n, d), on_boundary mask).

    Parameters
    ----------
    P : (d, d) ndarray
        Symmetric positive definite matrix of the ellipsoid (Cholesky-factored).
    n : int
        Number of points.
    rng : numpy.random.Generator
        Source of the draws (the seed decides the sample).
    boundary_fraction : float
        Fraction in [0, 1] of the points put on the boundary (the first ``round(boundary_fraction * n)`` rows).
    level : float
        :math:`e^TPe` of the boundary points (just below 1, so rounding keeps them inside).

    Returns
    -------
    points : (n, d) ndarray
        The sample, boundary points first.
    on_boundary : (n,) bool ndarray
        True for the boundary points.

    Raises
    ------
    MonteCarloError
        When ``boundary_fraction`` is outside [0, 1].
    """
    if not 0.0 <= boundary_fraction <= 1.0:
        raise MonteCarloError(f"boundary_fraction = {boundary_fraction} must be in [0, 1]")
    d = P.shape[0]
    L = np.linalg.cholesky(P)
    g = rng.standard_normal((n, d))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    nb = int(round(boundary_fraction * n))
    r = np.empty(n)
    r[:nb] = math.sqrt(level)
    r[nb:] = rng.uniform(0.0, 1.0, n - nb) ** (1.0 / d)
    y = g * r[:, None]
    e = np.linalg.solve(L.T, y.T).T
    on = np.zeros(n, bool)
    on[:nb] = True
    return e, on


# ----------------------------------------------------------------------------- report
@dataclass(frozen=True)
class Violation:
    """One trajectory that broke a claim of the certificate."""

    index: int
    e0: tuple[float, ...]
    kinds: tuple[str, ...]
    V0: float
    decay_ratio: float
    max_tau: float
    max_output: float
    status_steps: int
    final_norm: float

    def __str__(self) -> str:
        e0 = ", ".join(f"{v:+.4f}" for v in self.e0)
        return (f"#{self.index}: e0 = [{e0}] (V0 = {self.V0:.6f}): {', '.join(self.kinds)}; "
                f"V/(V0 e^-2at) max {self.decay_ratio:.4g}, max|tau| {self.max_tau:.4g}, "
                f"max|Ce|/lambda {self.max_output:.4g}, status!=0 steps {self.status_steps}, "
                f"|e(T)| {self.final_norm:.3g}")


@dataclass(frozen=True)
class MCReport:
    """Monte-Carlo check of a design's certificate (counts, worst margins, violations)."""

    n: int
    n_boundary: int
    t_final: float
    dt: float
    alpha: float
    tau_max: tuple[float, ...] | None
    output_bounds: tuple[float, ...]
    converge_tol: float
    certified: bool
    counts: dict
    worst: dict
    violations: tuple[Violation, ...]
    wall_time: float
    mode: str = ""
    tau_unit: str = ""
    #: the zero-order-hold period of a sampled-data check (None: continuous time)
    sample_period: float | None = None
    #: what integrated the runs: "python" (:func:`integrate_batch`) or the compiled kernel's description
    engine: str = "python"

    @property
    def n_violations(self) -> int:
        """The number of trajectories that broke at least one claim (or diverged)."""
        return len(self.violations)

    def to_dict(self) -> dict:
        """The report as JSON-ready data: every field, ``n_violations`` and each violation as a dict.

        Returns
        -------
        dict
            Keys ``n``, ``n_boundary``, ``t_final``, ``dt``, ``alpha``, ``tau_max`` (list or None), ``output_bounds``,
            ``converge_tol``, ``certified``, ``mode``, ``counts``, ``worst``, ``n_violations``, ``violations``,
            ``wall_time_s``, ``tau_unit``, ``sample_period`` (s or None) and ``engine``.
        """
        return {"n": self.n, "n_boundary": self.n_boundary, "t_final": self.t_final, "dt": self.dt,
                "alpha": self.alpha, "tau_max": list(self.tau_max) if self.tau_max else None,
                "output_bounds": list(self.output_bounds), "converge_tol": self.converge_tol,
                "certified": self.certified, "mode": self.mode, "counts": dict(self.counts),
                "worst": dict(self.worst), "n_violations": self.n_violations,
                "violations": [{"index": v.index, "e0": list(v.e0), "kinds": list(v.kinds), "V0": v.V0,
                                "decay_ratio": v.decay_ratio, "max_tau": v.max_tau,
                                "max_output": v.max_output,
                                "status_steps": v.status_steps, "final_norm": v.final_norm}
                               for v in self.violations],
                "wall_time_s": self.wall_time, "tau_unit": self.tau_unit, "sample_period": self.sample_period,
                "engine": self.engine}

    def rows(self) -> list[tuple[str, int, str]]:
        """(check, trajectories that passed it, the worst value seen), one per claim checked.

        Returns
        -------
        list of (str, int, str)
            The decay radius, monotone V and decay checks (in their sampled-data form when ``sample_period`` is
            set), then |tau| <= tau_max and |Ce| <= lambda when claimed, then the status; the count is out of
            :attr:`n`.
        """
        c, w = self.counts, self.worst
        u = f" {self.tau_unit}" if self.tau_unit else ""
        rows = [
            ("|e(T)| within the decay radius", c["converged"], f"max |e(T)|inf = {w['final_norm']:.3g} " + (
                f"(radius {self.converge_tol:.3g} implied by the decay rate)" if math.isfinite(self.converge_tol)
                else "(no decay rate claimed: no radius)")),
            ("V non-increasing", c["monotone"], f"max V(k+1)/V(k) = {w['monotone_ratio']:.8f}"),
            ("V <= V0 e^{-2 alpha t}", c["decay"], f"max ratio = {w['decay_ratio']:.8f}"),
        ]
        if self.sample_period is not None:
            rows[1] = ("V(t) <= V(t_k) between samples", c["monotone"],
                       f"max V(t)/V(t_k) = {w['monotone_ratio']:.8f}")
            rows[2] = ("V(t_k) <= gamma^2k V(0)", c["decay"], f"max ratio = {w['decay_ratio']:.8f}")
        if self.tau_max:
            rows.append(("|tau| <= tau_max", c["tau"], f"max |tau| = {w['max_tau']:.4f}{u} "
                                                        f"(limit {max(self.tau_max):g}{u})"))
        if self.output_bounds:
            rows.append(("|C e| <= lambda", c["output"], f"max |Ce|/lambda = {w['max_output']:.4f}"))
        rows.append(("status == 0 throughout", c["status"], f"{w['status_steps']} steps with status != 0"))
        return rows

    def __str__(self) -> str:
        what = "certified" if self.certified else "NOT certified"
        out = [f"Monte Carlo ({self.mode} mode, {what} design): {self.n} initial states in "
               f"e'Pe <= 1 ({self.n_boundary} on the boundary), {self.t_final:g} s at dt = {self.dt:g} s, "
               "RK4, " + (f"zero-order hold of tau at h = {self.sample_period * 1e3:.4g} ms, "
                          if self.sample_period is not None else "")
               + f"no saturation, {self.wall_time:.1f} s wall, engine: {self.engine}",
               f"  {'check':<32}{'passed':>10}   worst"]
        for name, k, s in self.rows():
            out.append(f"  {name:<32}{f'{k}/{self.n}':>10}   {s}")
        out.append(f"  violations: {self.n_violations}")
        for v in self.violations[:20]:
            out.append(f"    {v}")
        if self.n_violations > 20:
            out.append(f"    ... {self.n_violations - 20} more (see to_dict())")
        out.append("  (a sample can only find a counterexample; what holds for every start is what the "
                   "certificate proves)")
        return "\n".join(out)


def monte_carlo(ctrl: Controller, n: int = 1000, t_final: float = 5.0, seed: int = 0,
                boundary_fraction: float = 0.5, dt: float = 1e-3,
                law: ca.Function | BatchLaw | None = None, *,
                decay_tol: float = 1e-6, v_floor: float = 1e-13,
                sample_period: float | None = None, gamma: float | None = None) -> MCReport:
    """Check the certificate on ``n`` initial error states in :math:`\\{\\bar e^TP\\bar e \\le 1\\}`.

    With ``sample_period`` h the loop is sampled (zero-order hold of tau, RK4 at ``dt`` = h / N between
    samples) and the checks are those of the sampled-data certificate (:mod:`lmict.symbolic.sampled.emulation`):
    :math:`V(t) \\le V(t_k)` between samples ("monotone"), :math:`V(t_k) \\le \\gamma^{2k}V_0` at the samples
    ("decay", with the certificate's ``gamma``; 1 when none is given: the ellipsoid's invariance only).

    Checks per trajectory, at every RK4 step :math:`t_k = k\\,dt` (ideal actuator, no saturation):

    * decay: :math:`V_k \\le V_0e^{-2\\alpha t_k}(1 + \\text{decay\\_tol}) + \\text{v\\_floor}`;
    * monotone: :math:`V_{k+1} \\le V_k(1 + \\text{decay\\_tol}) + \\text{v\\_floor}`
      (stays in the ellipsoid);
    * :math:`|\\tau_k| \\le \\tau_{max}` (recorded max), :math:`|C\\bar e_k| \\le \\lambda`, status 0;
    * decay radius: :math:`\\|\\bar e(T)\\|_\\infty \\le
      \\max(10^{-3}, 1.01\\sqrt{e^{-2\\alpha T}/\\lambda_{min}(P)})`, the radius the decay guarantee gives at
      T for any start in the ellipsoid (a consequence of the certificate, not "convergence"; with a short T
      or a small alpha it can exceed the box).

    Parameters
    ----------
    ctrl : Controller
        The design whose certificate is checked (P, alpha, the input and output bounds, the true plant).
    n : int
        Number of initial states (at least 1).
    t_final : float
        Horizon T [s].
    seed : int
        Seed of the sample (:func:`mc_starts`).
    boundary_fraction : float
        Fraction of the starts on the ellipsoid's boundary (:func:`sample_ellipsoid`).
    dt : float
        RK4 step [s]; with a sample period, the largest step allowed (h is split into an integer number of steps).
    law : casadi.Function or callable or None
        The law to run (e.g. the generated C wrapped as a batched callable); None means the design's own.
    decay_tol : float
        Relative slack of the decay and monotone checks (integration error).
    v_floor : float
        Absolute slack on V (below it V is rounding noise).
    sample_period : float or None
        Zero-order-hold period h [s]; None: continuous time.
    gamma : float or None
        The sampled-data certificate's per-sample factor :math:`\\gamma(h)` (decay :math:`\\gamma^{2k}`); None
        with a sample period checks invariance only.

    Returns
    -------
    MCReport
        Counts, worst values and every violation; ``certified`` is the design's certificate, not this sample's.

    Raises
    ------
    MonteCarloError
        When ``n`` < 1 (and, from :func:`mc_sampling` and :func:`sample_ellipsoid`, for a bad period or fraction).
    """
    if n < 1:
        raise MonteCarloError(f"n = {n} must be >= 1")
    t_start = time.perf_counter()
    hold, dt, g2, alpha = mc_sampling(ctrl, dt, sample_period, gamma)
    E0, on, X0 = mc_starts(ctrl, n, seed, boundary_fraction)
    st, observe = _mc_checks(ctrl, n, dt, hold, g2, alpha, v_floor)
    Xf, alive = integrate_batch(ctrl, X0, t_final, dt, law=law, saturate=False, observe=observe,
                                what=f"Monte Carlo {n} x {t_final:g} s", hold=hold)
    return mc_report(ctrl, E0, on, Xf, alive, st, t_final=t_final, dt=dt, alpha=alpha, decay_tol=decay_tol,
                     sample_period=sample_period, t_start=t_start)


def _mc_checks(ctrl: Controller, n: int, dt: float, hold: int, g2: float, alpha: float,
               v_floor: float) -> tuple[dict, Callable[..., None]]:
    """The accumulators of :func:`monte_carlo`'s checks and the ``observe`` of :func:`integrate_batch` that
    updates them at every step (decay and monotone ratios of V, max |tau|, max |Ce|/lambda, status count)."""
    d = ctrl.design
    Cs = [np.atleast_2d(np.asarray(o.C, float)) for o in d.spec.outputs]
    lams = [float(o.bound) for o in d.spec.outputs]
    st = {"V0": None, "Vprev": None, "decay": np.zeros(n), "mono": np.zeros(n), "tau": np.zeros(n),
          "out": np.zeros(n), "status": np.zeros(n, int)}

    def observe(i, X, T, V, S, alive):
        t = i * dt
        if i == 0:
            st["V0"] = V.copy()
            st["Vprev"] = V.copy()
        V0 = st["V0"]
        if hold:
            ks = i // hold                     # the last sample; the certificate bounds V by V(t_k)
            ratio = (V - v_floor) / (V0 * g2 ** ks) if i % hold == 0 else np.zeros_like(V)
            mono = (V - v_floor) / np.maximum(st["Vprev"], 1e-300)
        else:
            ratio = (V - v_floor) / (V0 * math.exp(-2 * alpha * t))
            mono = (V - v_floor) / np.maximum(st["Vprev"], 1e-300)
        a = alive if i > 0 else np.zeros_like(alive)
        st["decay"][a] = np.maximum(st["decay"][a], ratio[a])
        st["mono"][a] = np.maximum(st["mono"][a], mono[a])
        a = alive
        st["tau"][a] = np.maximum(st["tau"][a], np.max(np.abs(T[a]), axis=1))
        if Cs:
            Eb = ctrl.inversion.e_of_x(X)
            r = np.max(np.column_stack([np.max(np.abs(Eb @ C.T), axis=1) / lam
                                        for C, lam in zip(Cs, lams, strict=True)]), axis=1)
            st["out"][a] = np.maximum(st["out"][a], r[a])
        st["status"][a] += (S[a] != 0)
        if not hold or i % hold == 0:
            st["Vprev"] = V.copy()

    return st, observe


def mc_sampling(ctrl: Controller, dt: float, sample_period: float | None = None,
                gamma: float | None = None) -> tuple[int, float, float, float]:
    """(hold, dt, gamma^2, alpha) of :func:`monte_carlo`: hold = 0, dt and the design's alpha in continuous time;
    at a sample period h, h / hold <= dt steps per sample and the decay rate gamma^2 per sample claims.

    Parameters
    ----------
    ctrl : Controller
        The design (its spec's alpha in continuous time).
    dt : float
        The largest RK4 step wanted [s].
    sample_period : float or None
        Zero-order-hold period h [s]; None: continuous time.
    gamma : float or None
        The certificate's factor :math:`\\gamma(h)` per sample; None means 1 (no decay claimed).

    Returns
    -------
    hold : int
        Steps per sample (0 in continuous time).
    dt : float
        The step actually used, h / hold (dt unchanged in continuous time).
    gamma2 : float
        :math:`\\gamma^2`, the claimed per-sample ratio of V (1 in continuous time).
    alpha : float
        The decay rate [1/s] the radius check uses: the design's alpha, or :math:`-\\ln\\gamma^2/(2h)` (0 when
        :math:`\\gamma \\ge 1`).

    Raises
    ------
    MonteCarloError
        When ``sample_period`` is not a positive finite number.
    """
    if sample_period is None:
        return 0, dt, 1.0, float(ctrl.design.spec.alpha)
    if not (math.isfinite(sample_period) and sample_period > 0):
        raise MonteCarloError(f"sample period {sample_period!r} must be a positive number of seconds")
    hold = max(1, int(math.ceil(sample_period / dt - 1e-9)))
    g2 = 1.0 if gamma is None else float(gamma) ** 2
    return hold, sample_period / hold, g2, (-math.log(g2) / (2 * sample_period) if g2 < 1 else 0.0)


def mc_starts(ctrl: Controller, n: int, seed: int, boundary_fraction: float) -> tuple[np.ndarray, ...]:
    """The initial error states of :func:`monte_carlo` (E0 (n, 2n), on-boundary mask, plant states X0), the
    true plant spot-checked at the first 8 against 256-bit arithmetic.

    Parameters
    ----------
    ctrl : Controller
        The design (P of the ellipsoid, the inversion from error to plant states, the true plant).
    n : int
        Number of starts.
    seed : int
        Seed of ``numpy.random.default_rng``.
    boundary_fraction : float
        Fraction of the starts on the boundary :math:`\\bar e^TP\\bar e = 1 - 10^{-9}`.

    Returns
    -------
    E0 : (n, 2n) ndarray
        Error states :math:`\\bar e(0)`, boundary ones first.
    on : (n,) bool ndarray
        True for the boundary starts.
    X0 : (n, 2n) ndarray
        The plant states :math:`x(0) = -\\Pi^T\\bar e(0)`.
    """
    E0, on = sample_ellipsoid(np.asarray(ctrl.design.P, float), n, np.random.default_rng(seed),
                              boundary_fraction=boundary_fraction)
    X0 = ctrl.inversion.x_of_e(E0)
    spot = X0[: min(8, len(X0))]           # the true plant (the user's expressions) against 256-bit arithmetic
    spot_check_dynamics(ctrl.plant, ctrl.inversion.rows_a, spot, ctrl.evaluate(spot)["tau"])
    return E0, on, X0


def mc_report(ctrl: Controller, E0: np.ndarray, on: np.ndarray, Xf: np.ndarray, alive: np.ndarray, st: dict, *,
              t_final: float, dt: float, alpha: float, decay_tol: float, sample_period: float | None,
              t_start: float, engine: str = "python") -> MCReport:
    """The :class:`MCReport` of runs from E0 that ended at Xf (alive: never diverged) with the per-run
    accumulators ``st`` (V0, decay, mono, tau, out, status: the maxima and counts of :func:`monte_carlo`).

    Parameters
    ----------
    ctrl : Controller
        The design checked.
    E0 : (n, 2n) ndarray
        The initial error states.
    on : (n,) bool ndarray
        Which starts are on the boundary.
    Xf : (n, 2n) ndarray
        The final plant states.
    alive : (n,) bool ndarray
        False for the runs that diverged.
    st : dict
        The accumulators: ``V0`` (n,), maxima ``decay``, ``mono``, ``tau``, ``out`` (n,) and the count ``status``.
    t_final : float
        Horizon T [s] (the decay radius is taken at T).
    dt : float
        The step used [s].
    alpha : float
        The decay rate claimed [1/s] (0: no radius is claimed).
    decay_tol : float
        Relative slack of the decay and monotone checks.
    sample_period : float or None
        The zero-order-hold period [s], None in continuous time.
    t_start : float
        ``time.perf_counter()`` at the start of the run (for the wall time).
    engine : str
        What integrated the runs (``"python"`` or the compiled kernel's description).

    Returns
    -------
    MCReport
        The report; a run violates the radius check when :math:`\\|\\bar e(T)\\|_\\infty > \\max(10^{-3},
        1.01\\sqrt{e^{-2\\alpha T}/\\lambda_{min}(P)})` (never when alpha = 0).
    """
    d = ctrl.design
    n = len(E0)
    P = np.asarray(d.P, float)
    tmax = _tau_max(ctrl)
    lams = [float(o.bound) for o in d.spec.outputs]
    lam_min = float(np.linalg.eigvalsh(P)[0])
    # no decay rate claimed (alpha = 0): no radius is claimed either
    tol = max(1e-3, 1.01 * math.sqrt(math.exp(-2 * alpha * t_final) / lam_min)) if alpha > 0 else math.inf
    fin = np.where(alive, np.max(np.abs(ctrl.inversion.e_of_x(Xf)), axis=1), np.inf)
    ok = {"converged": alive & (fin <= tol),
          "monotone": alive & (st["mono"] <= 1 + decay_tol),
          "decay": alive & (st["decay"] <= 1 + decay_tol),
          "tau": alive & (np.all(st["tau"][:, None] <= tmax[None, :] * (1 + 1e-12), axis=1)
                          if tmax is not None else True),
          "output": alive & (st["out"] <= 1 + 1e-12),
          "status": alive & (st["status"] == 0)}
    labels = {"converged": "outside the decay radius at T", "monotone": "V increased", "decay": "decay bound broken",
              "tau": "|tau| > tau_max", "output": "|Ce| > lambda", "status": "status != 0"}
    viol = []
    for j in range(n):
        kinds = [labels[key] for key, v in ok.items() if not v[j]]
        if not alive[j]:
            kinds.insert(0, "diverged")
        if kinds:
            viol.append(Violation(index=j, e0=tuple(float(v) for v in E0[j]), kinds=tuple(kinds),
                                  V0=float(st["V0"][j]), decay_ratio=float(st["decay"][j]),
                                  max_tau=float(st["tau"][j]), max_output=float(st["out"][j]),
                                  status_steps=int(st["status"][j]), final_norm=float(fin[j])))
    aliv = alive if np.any(alive) else np.ones(n, bool)
    worst = {"final_norm": float(np.max(fin)), "monotone_ratio": float(np.max(st["mono"][aliv])),
             "decay_ratio": float(np.max(st["decay"][aliv])), "max_tau": float(np.max(st["tau"])),
             "max_output": float(np.max(st["out"])), "status_steps": int(np.sum(st["status"])),
             "diverged": int(np.sum(~alive))}
    wall = time.perf_counter() - t_start
    rep = MCReport(n=n, n_boundary=int(on.sum()), t_final=t_final, dt=dt, alpha=alpha,
                   tau_max=tuple(tmax.tolist()) if tmax is not None else None, output_bounds=tuple(lams),
                   converge_tol=tol, certified=bool(d.certificate.certified),
                   counts={k: int(np.sum(v)) for k, v in ok.items()}, worst=worst, violations=tuple(viol),
                   wall_time=wall, mode=d.spec.mode, tau_unit=tau_unit(ctrl), sample_period=sample_period,
                   engine=engine)
    log.info("Monte Carlo: %d trajectories in %.1f s, %d violations", n, wall, len(viol))
    return rep


__all__ = ["MCReport", "MonteCarloError", "Violation", "mc_report", "mc_sampling", "mc_starts", "monte_carlo",
           "sample_ellipsoid"]
