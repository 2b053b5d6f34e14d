"""LQR baseline on the linearization of the true plant, compared with the PDC in the same run.

Linearization at the origin (CasADi jacobians of :math:`f(x,\\tau) = [\\dot q; M^{-1}(B_a\\tau - N)]`):
:math:`\\dot x \\approx Ax + B\\tau`.  Weights: :math:`Q = \\Pi^TI\\Pi = I` (identity on
:math:`\\bar e = -\\Pi x`, the paper-style weighting) and :math:`R = \\rho I`, with :math:`\\rho` chosen
by bisection so that the LQR's initial torque on the paper scenario equals the PDC's peak:
:math:`\\|K x(0)\\|_\\infty = \\max_t|\\tau_{PDC}(t)|` (both peak at t = 0 there; the simulated
peak is reported).  :math:`K` from ``scipy.linalg.solve_continuous_are``, :math:`\\tau = -Kx`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.linalg import solve_continuous_are

from ..design.controller import Controller
from ..errors import BaselineError  # noqa: F401  (re-exported)
from .batch import integrate_batch
from .montecarlo import tau_unit
from .simulation import Scenario, Trajectory, default_scenario, run_scenario

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class LQR:
    """:math:`\\tau = -Kx` with :math:`K = R^{-1}B^TS`, S the stabilizing solution of the CARE."""

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    K: np.ndarray
    closed_loop_poles: np.ndarray

    def law(self, x: np.ndarray) -> np.ndarray:
        """x (2n,) or (k, 2n) -> tau (m,) or (k, m); usable as ``simulate(law=...)``.

        Parameters
        ----------
        x : (2n,) or (k, 2n) array_like
            Plant state(s) :math:`x = [q; \\dot q]` in coordinate order, one per row.

        Returns
        -------
        (m,) or (k, m) ndarray
            The torques :math:`\\tau = -Kx`, no saturation.
        """
        return -(np.asarray(x, float) @ self.K.T)

    def function(self) -> ca.Function:
        """The same law as a CasADi function (for the batched integrator).

        Returns
        -------
        casadi.Function
            ``lqr(x) -> tau``: ``x`` an SX (2n, 1), ``tau`` (m, 1) equal to :math:`-Kx`.
        """
        x = ca.SX.sym("x", self.K.shape[1])
        return ca.Function("lqr", [x], [-ca.mtimes(ca.DM(self.K), x)], ["x"], ["tau"])

    def __str__(self) -> str:
        poles = ", ".join(f"{p.real:.3f}{p.imag:+.3f}j" for p in self.closed_loop_poles)
        return f"LQR K = {np.array2string(self.K, precision=4)}, R = {self.R.ravel()}, poles {poles}"


def linearize(ctrl: Controller) -> tuple[np.ndarray, np.ndarray]:
    """:math:`A = \\partial f/\\partial x`, :math:`B = \\partial f/\\partial\\tau` at x = 0, tau = 0.

    Parameters
    ----------
    ctrl : Controller
        The design; its ``dynamics`` :math:`f(x, \\tau)` is the TRUE plant (the user's model), not the polytope.

    Returns
    -------
    A : (2n, 2n) ndarray
        :math:`\\partial f/\\partial x` at the origin.
    B : (2n, m) ndarray
        :math:`\\partial f/\\partial\\tau` at the origin.
    """
    f = ctrl.dynamics
    x = ca.SX.sym("x", ctrl.nx)
    t = ca.SX.sym("t", ctrl.nu)
    y = f(x, t)
    J = ca.Function("linearization", [x, t], [ca.jacobian(y, x), ca.jacobian(y, t)])
    A, B = J(np.zeros(ctrl.nx), np.zeros(ctrl.nu))
    return np.asarray(A, float), np.asarray(B, float)


def lqr(ctrl: Controller, *, Q: np.ndarray | None = None, R: float | np.ndarray | None = None,
        match_peak: float | None = None, scenario: Scenario | None = None) -> LQR:
    """LQR on the true plant's linearization.

    ``R`` given: used as is (scalar means :math:`\\rho I`).  Otherwise :math:`\\rho` is bisected (log
    scale, 1e-6..1e6) so that :math:`\\|Kx_0\\|_\\infty` = ``match_peak`` (default: peak |tau| of the PDC
    on ``scenario`` (default :func:`~lmict.symbolic.evaluate.simulation.default_scenario`), x0 its initial state).

    Parameters
    ----------
    ctrl : Controller
        The design whose plant is linearized (:func:`linearize`) and whose inversion gives :math:`\\Pi`.
    Q : (2n, 2n) array_like or None
        State weight on the error state :math:`\\bar e = -\\Pi x`, mapped to :math:`\\Pi^TQ\\Pi` on x; None means I.
    R : float or (m, m) array_like or None
        Input weight; a scalar means :math:`\\rho I`.  None: bisect :math:`\\rho` to match ``match_peak``.
    match_peak : float or None
        The target :math:`\\|Kx_0\\|_\\infty` (torque units) when ``R`` is None; None: the PDC's peak |tau| on the
        first second of ``scenario``.
    scenario : Scenario or None
        The run whose start :math:`x_0` (and PDC peak) sets :math:`\\rho`; None means :func:`default_scenario`.

    Returns
    -------
    LQR
        The gain K, the weights actually used (Q on x, R as a matrix), A, B and the closed-loop poles.

    Raises
    ------
    BaselineError
        When the CARE has no stabilizing solution for a tried R, or the closed loop A - BK has a pole with a
        non-negative real part.
    """
    A, B = linearize(ctrl)
    Pi = ctrl.inversion.Pi
    Qx = Pi.T @ (np.eye(ctrl.nx) if Q is None else np.asarray(Q, float)) @ Pi

    def solve(Rm):
        try:
            S = solve_continuous_are(A, B, Qx, Rm)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise BaselineError(f"CARE failed for R = {Rm.ravel()}: {exc}") from exc
        K = np.linalg.solve(Rm, B.T @ S)
        return K

    if R is not None:
        Rm = np.atleast_2d(np.asarray(R, float))
        if Rm.size == 1:
            Rm = float(Rm) * np.eye(ctrl.nu)
    else:
        scen = scenario or default_scenario(ctrl)
        x0 = ctrl.inversion.x_of_e(np.asarray(scen.e0, float))
        if match_peak is None:
            match_peak = float(np.max(np.abs(run_scenario(ctrl, scen, t_final=1.0).tau)))
        lo, hi = -6.0, 6.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            peak = np.max(np.abs(solve(10 ** mid * np.eye(ctrl.nu)) @ x0))
            if peak > match_peak:
                lo = mid
            else:
                hi = mid
        Rm = 10 ** (0.5 * (lo + hi)) * np.eye(ctrl.nu)
    K = solve(Rm)
    poles = np.linalg.eigvals(A - B @ K)
    if not np.all(poles.real < 0):
        raise BaselineError(f"LQR closed loop is not stable: poles {poles}")
    return LQR(A=A, B=B, Q=Qx, R=Rm, K=K, closed_loop_poles=poles)


def _settle(t: np.ndarray, y: np.ndarray, band: float, t0: float, t1: float) -> float:
    """First time in [t0, t1] after which |y| stays <= band up to t1 (nan if never)."""
    sel = (t >= t0) & (t <= t1)
    ts, ys = t[sel], np.abs(y[sel])
    if ts.size == 0:
        return math.nan
    out = np.flatnonzero(ys > band)
    if out.size == 0:
        return float(ts[0])
    if out[-1] == ts.size - 1:
        return math.nan
    return float(ts[out[-1] + 1])


def scenario_metrics(traj: Trajectory, ctrl: Controller, *, band_fraction: float = 0.02) -> dict:
    """Settling time (2 % band of the first commanded coordinate's initial value), peak |tau|, and the
    recovery time after the disturbance (measured from its end; nan without a disturbance).

    Parameters
    ----------
    traj : Trajectory
        A run of the scenario (its ``breakpoints`` are the disturbance's edges, empty without one).
    ctrl : Controller
        The design; its first commanded coordinate is the one measured.
    band_fraction : float
        Width of the settling band relative to that coordinate's initial value (its absolute width when the
        initial value is 0).

    Returns
    -------
    dict
        ``settling_time_s`` (s, nan if it never settles before the disturbance), ``peak_tau`` and
        ``peak_tau_applied`` (max |tau| commanded and applied, torque units), ``recovery_time_s`` (s after the
        disturbance's end, nan if none), ``band``, ``coordinate`` (its name), ``disturbance_end`` (s or None) and
        ``final_norm`` (:math:`\\|x(t_{final})\\|_2`).
    """
    k = ctrl.inversion.cols_c[0]
    y = traj.x[:, k]
    band = band_fraction * abs(y[0]) if y[0] != 0 else band_fraction
    bps = sorted(traj.breakpoints)
    t_on, t_off = (bps[0], bps[-1]) if bps else (traj.t[-1], traj.t[-1])
    ts = _settle(traj.t, y, band, 0.0, t_on)
    tr = _settle(traj.t, y, band, t_off, traj.t[-1]) if bps else math.nan
    return {"settling_time_s": ts, "peak_tau": float(np.max(np.abs(traj.tau))),
            "peak_tau_applied": float(np.max(np.abs(traj.tau_applied))),
            "recovery_time_s": tr - t_off if math.isfinite(tr) else math.nan,
            "band": band, "coordinate": ctrl.plant.names[k], "disturbance_end": t_off if bps else None,
            "final_norm": float(np.linalg.norm(traj.x[-1]))}


def region_fraction(ctrl: Controller, law: ca.Function | None, *, n: int = 300, t_final: float = 10.0,
                    scale: float = 0.5, seed: int = 1, tol: float = 1e-3, dt: float = 1e-3,
                    what: str = "box sample") -> float:
    """Fraction of ``n`` error states uniform in ``scale`` x the box that reach
    :math:`|x(T)|_\\infty \\le` ``tol`` (saturation on, same sample for every law).

    Parameters
    ----------
    ctrl : Controller
        The design whose box is sampled and whose true plant is integrated.
    law : casadi.Function or None
        The law x -> tau to apply (e.g. :meth:`LQR.function`); None means the design's own PDC law.
    n : int
        Number of starts.
    t_final : float
        Horizon T [s].
    scale : float
        Fraction of the box the starts are drawn in (0.5: the half-size box around the origin).
    seed : int
        Seed of the uniform draw (the same seed gives every law the same starts).
    tol : float
        Convergence threshold on :math:`|x(T)|_\\infty`.
    dt : float
        Fixed RK4 step [s].
    what : str
        Label of the progress bar.

    Returns
    -------
    float
        The fraction in [0, 1] of starts that stayed finite and converged.

    Raises
    ------
    BaselineError
        When the box has an infinite bound (nothing to sample uniformly).
    """
    box = ctrl.sector.box
    lo, hi = np.asarray(box.lower), np.asarray(box.upper)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise BaselineError("region_fraction needs a bounded box")
    E0 = np.random.default_rng(seed).uniform(scale * lo, scale * hi, (n, ctrl.nx))
    Xf, alive = integrate_batch(ctrl, ctrl.inversion.x_of_e(E0), t_final, dt, law=law, saturate=True,
                                what=what)
    fin = np.max(np.abs(Xf), axis=1)
    return float(np.mean(alive & (fin <= tol)))


def compare(ctrl: Controller, scenario: Scenario | None = None, *, baseline: LQR | None = None,
            n_region: int = 300, region_t: float = 10.0, region_scale: float = 0.5, pdc: Trajectory | None = None,
            **scenario_kw) -> dict:
    """PDC vs LQR on a scenario (default :func:`~lmict.symbolic.evaluate.simulation.default_scenario`) and on a box
    sample.  ``pdc``: the PDC's run of the same scenario with the same options, if already simulated.

    Parameters
    ----------
    ctrl : Controller
        The design (the PDC).
    scenario : Scenario or None
        The run both laws are compared on; None means :func:`default_scenario`.
    baseline : LQR or None
        The LQR to compare with; None: :func:`lqr` with its peak matched to the PDC's on this scenario.
    n_region : int
        Starts of the box sample (:func:`region_fraction`); 0 skips it.
    region_t : float
        Horizon of the box sample [s].
    region_scale : float
        Fraction of the box the box sample is drawn in.
    pdc : Trajectory or None
        The PDC's run of ``scenario``, if already simulated with the same ``scenario_kw``; None simulates it.
    **scenario_kw
        Options passed to :func:`run_scenario` for both laws (e.g. ``actuator``, ``t_final``).

    Returns
    -------
    dict
        ``rows`` (``"PDC"`` and ``"LQR"`` -> :func:`scenario_metrics`, plus ``region_fraction``), ``lqr`` (R, K and
        the poles as [re, im] lists), ``scenario`` (its label), ``n_region``, ``region_t``, ``region_scale`` and
        ``tau_unit``: JSON-ready, what :func:`format_comparison` and the report print.
    """
    scen = scenario or default_scenario(ctrl)
    base = baseline or lqr(ctrl, scenario=scen,
                           match_peak=float(np.max(np.abs(pdc.tau[pdc.t <= 1.0]))) if pdc is not None else None)
    rows = {}
    for name, law, fun in (("PDC", None, None), ("LQR", base.law, base.function())):
        tr = pdc if (name == "PDC" and pdc is not None) else run_scenario(ctrl, scen, law=law, **scenario_kw)
        m = scenario_metrics(tr, ctrl)
        if n_region:
            m["region_fraction"] = region_fraction(ctrl, fun, n=n_region, t_final=region_t,
                                                  scale=region_scale, what=f"{name} box sample {n_region}")
        rows[name] = m
    return {"rows": rows, "lqr": {"R": base.R.tolist(), "K": base.K.tolist(),
                                  "poles": [[p.real, p.imag] for p in base.closed_loop_poles]},
            "scenario": scen.label, "n_region": n_region, "region_t": region_t, "region_scale": region_scale,
            "tau_unit": tau_unit(ctrl)}


def format_comparison(cmp: dict) -> str:
    """A readable table of :func:`compare`'s result.

    Parameters
    ----------
    cmp : dict
        The result of :func:`compare`.

    Returns
    -------
    str
        One row per law (settling, peak |tau|, recovery, box fraction; ``-`` for a missing or nan value),
        followed by :func:`comparison_notes`.
    """
    unit = f" [{cmp['tau_unit']}]" if cmp.get("tau_unit") else ""
    cols = [("settling_time_s", "settling [s]", "{:.3f}"), ("peak_tau", f"peak |tau|{unit}", "{:.3f}"),
            ("recovery_time_s", "recovery [s]", "{:.3f}"), ("region_fraction", "box converges", "{:.1%}")]
    head = f"{'law':<6}" + "".join(f"{c[1]:>15}" for c in cols)
    out = [head, "-" * len(head)]
    for name, m in cmp["rows"].items():
        cells = []
        for key, _, fmt in cols:
            v = m.get(key)
            blank = v is None or (isinstance(v, float) and math.isnan(v))
            cells.append(f"{'-' if blank else fmt.format(v):>15}")
        out.append(f"{name:<6}" + "".join(cells))
    out.append(comparison_notes(cmp))
    return "\n".join(out)


def comparison_notes(cmp: dict) -> str:
    """What each column of :func:`format_comparison` measures.

    Parameters
    ----------
    cmp : dict
        The result of :func:`compare`.

    Returns
    -------
    str
        One paragraph: the scenario, the LQR's weights, how settling and recovery are measured and what the
        box-sample fraction counts.
    """
    pdc = cmp["rows"]["PDC"]
    rec = (f"recovery measured from the end of the disturbance (t = {pdc['disturbance_end']:g} s)"
           if pdc.get("disturbance_end") is not None else "no disturbance, so no recovery time")
    unit = f" [{cmp['tau_unit']}]" if cmp.get("tau_unit") else ""
    return (f"Scenario: {cmp.get('scenario', '')}. LQR: Q = I on ebar, R = {np.ravel(cmp['lqr']['R'])[0]:.4g} "
            f"(|K x0| matched to the PDC peak); peak |tau|{unit} on the scenario; "
            f"settling: 2 % band of {pdc['coordinate']}; {rec}; 'box converges': the fraction of {cmp['n_region']} "
            f"error states drawn uniformly in {cmp['region_scale']:g} x the box (every coordinate), saturation on, "
            f"with |x({cmp['region_t']:g} s)|inf <= 1e-3 (a different measure from the stabilized-region grid)")


__all__ = ["LQR", "BaselineError", "compare", "comparison_notes", "format_comparison", "linearize", "lqr",
           "region_fraction", "scenario_metrics"]
