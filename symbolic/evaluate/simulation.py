"""Closed-loop simulation of the TRUE plant under the computed-torque PDC law (stage 5).

The plant integrated is always the Lagrange model (5) of :class:`~symbolic.model.plant.Plant`,

.. math::

    M(q)\\ddot q + N(q, \\dot q) = B_a\\,\\tau_{applied},\\qquad
    \\dot x = \\begin{bmatrix}\\dot q\\\\ M(q)^{-1}(B_a\\tau_{applied} - N(q,\\dot q))\\end{bmatrix},

never the polytope.  The law :math:`x \\mapsto \\tau` is pluggable (Python reference, generated C,
LQR, ...).  Actuator models between the commanded :math:`\\tau` and the applied one:

``ideal``
    :math:`\\tau_{applied} = \\mathrm{sat}(\\tau) + w(t)` (``w`` a torque disturbance).
``voltage``
    the paper's interface :math:`v = \\mathrm{sat}(-\\tau/9.6)` (limits :math:`\\pm\\tau_{max}/9.6`),
    disturbance added to the voltage after the limiter: :math:`\\tau_{applied} = -9.6\\,(v + w(t))`.
``motor``
    a DC-motor ODE driven by :math:`v + w`, its model given as data (``motor``: the paper's is
    :class:`~lmict.symbolic.library.paper.MotorModel`, see :func:`~lmict.symbolic.library.paper.motor_static_gain`).

Continuous time uses ``scipy.integrate.solve_ivp`` (DOP853, ``rtol = 1e-9``, ``atol = 1e-11`` by
default) split at the disturbance edges; sampled data holds :math:`\\tau_k = \\mathrm{law}(x(t_k))`
for one period and integrates in between with RK4 substeps (a CasADi function).
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from ..design.controller import Controller
from ..errors import SimulationError  # noqa: F401  (re-exported)
from ..model.plant import Plant
from .plantcheck import spot_check_dynamics

log = logging.getLogger(__name__)

Law = Callable[[np.ndarray], np.ndarray]
ACTUATORS = ("ideal", "voltage", "motor")
#: longest simulated horizon accepted [s]
MAX_T_FINAL = 1e5
#: the paper's interface gain, v = -tau / 9.6
VOLTAGE_GAIN = 9.6


# ----------------------------------------------------------------------------- disturbance
@dataclass(frozen=True)
class Pulse:
    """Rectangular disturbance :math:`w(t) = a\\,(\\mathcal U(t - t_{on}) - \\mathcal U(t - t_{off}))`.

    The paper's one is ``Pulse(5/6, 8.0, 8.3)`` volts added to :math:`v` (:data:`lmict.symbolic.library.paper.PAPER`).
    """

    amplitude: float
    t_on: float
    t_off: float

    @property
    def breakpoints(self) -> tuple[float, float]:
        """The discontinuities (t_on, t_off) [s], where the continuous integration is split."""
        return (self.t_on, self.t_off)

    def __call__(self, t: float) -> float:
        return self.amplitude if self.t_on <= t < self.t_off else 0.0


# ----------------------------------------------------------------------------- CasADi pieces
def dynamics_function(plant: Plant) -> ca.Function:
    """``f(x, tau) -> xdot`` of the true plant: :math:`[\\dot q;\\ M^{-1}(B_a\\tau - N)]` (``ca.solve``).

    Parameters
    ----------
    plant : Plant
        The plant, with the user's own M and N (not the normalized model the law is built from).

    Returns
    -------
    casadi.Function
        ``f(x, tau) -> xdot``, x (2n, 1), tau (m, 1) on the plant's actuated rows.
    """
    return plant.dynamics_function()


def _tau_max(ctrl: Controller) -> np.ndarray | None:
    tm = ctrl.design.spec.tau_max
    return None if tm is None else np.asarray(tm, float)


@functools.lru_cache(maxsize=32)
def _actuator_function(ctrl: Controller, actuator: str, saturate: bool, motor: Any,
                       voltage_gain: float) -> ca.Function:
    """``act(xa, tau_cmd, w) -> (xa_dot, tau_applied, v)`` with xa = [x; motor states]."""
    plant = ctrl.plant
    nx, m = 2 * plant.n, ctrl.nu
    nm = motor.n_states * m if actuator == "motor" else 0
    xa = ca.SX.sym("xa", nx + nm)
    tc = ca.SX.sym("tau_cmd", m)
    w = ca.SX.sym("w", m)
    x = xa[:nx]
    tmax = _tau_max(ctrl)
    sat = saturate and tmax is not None
    if actuator == "ideal":
        ta = (ca.fmin(ca.fmax(tc, -ca.DM(tmax)), ca.DM(tmax)) if sat else tc) + w
        v = ca.SX.nan(m, 1)
        mdot = ca.SX(0, 1)
    else:
        v = -tc / voltage_gain
        if sat:
            vm = ca.DM(tmax / voltage_gain)
            v = ca.fmin(ca.fmax(v, -vm), vm)
        if actuator == "voltage":
            ta = -voltage_gain * (v + w)
            mdot = ca.SX(0, 1)
        else:
            mt = motor
            xm = xa[nx:]
            vin = v + w
            if mt.coupling == "free":
                x1, x2 = xm[0::2], xm[1::2]
                d1 = -mt.d_m / mt.J * x1 + mt.K_t / mt.J * x2
                d2 = -mt.K_b / mt.L_m * x1 - mt.R / mt.L_m * x2 - mt.input_gain / mt.L_m * vin
                mdot = ca.vec(ca.horzcat(d1, d2).T)
            else:
                x2 = xm
                x1 = mt.speed_ratio * x[[plant.n + i for i in ctrl.inversion.rows_a]]
                mdot = -mt.K_b / mt.L_m * x1 - mt.R / mt.L_m * x2 - mt.input_gain / mt.L_m * vin
            ta = mt.torque_gain * mt.K_t * x2
    xdot = ctrl.dynamics(x, ta)
    return ca.Function("closed_act", [xa, tc, w], [ca.vertcat(xdot, mdot), ta, v], ["xa", "tau_cmd", "w"],
                       ["xa_dot", "tau_applied", "v"])


def _default_law(ctrl: Controller) -> Law:
    """The Python reference law ``ctrl.evaluate(x)["tau"]`` as a fast single-state callable."""
    fun = ctrl.tau_function

    def law(x: np.ndarray) -> np.ndarray:
        return np.asarray(fun(x), float).ravel()

    return law


def _rk4_step_function(act: ca.Function, substeps: int) -> ca.Function:
    """``step(xa, tau_cmd, W, h) -> xa(t + h)``: ``substeps`` RK4 steps with tau held; W holds w at
    the 2*substeps + 1 stage times (t, t + h/(2s), ..., t + h)."""
    n = act.size1_in(0)
    m = act.size1_in(1)
    xa = ca.SX.sym("xa", n)
    tc = ca.SX.sym("tau", m)
    W = ca.SX.sym("W", m, 2 * substeps + 1)
    h = ca.SX.sym("h")
    dt = h / substeps
    y = xa
    for s in range(substeps):
        w0, w1, w2 = W[:, 2 * s], W[:, 2 * s + 1], W[:, 2 * s + 2]
        k1 = act(y, tc, w0)[0]
        k2 = act(y + dt / 2 * k1, tc, w1)[0]
        k3 = act(y + dt / 2 * k2, tc, w1)[0]
        k4 = act(y + dt * k3, tc, w2)[0]
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("zoh_step", [xa, tc, W, h], [y])


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated closed-loop trajectory on the output grid ``t`` (k samples).

    Attributes
    ----------
    t : (k,) times [s]; x : (k, 2n) plant states [q; dq] in coordinate order.
    tau : (k, m) commanded torque law(x); tau_applied : (k, m) torque reaching the plant.
    v : (k, m) interface voltages or None (ideal actuator); u : (k, m) PDC input of the reference law.
    V : (k,) Lyapunov level :math:`\\bar e^TP\\bar e`; status : (k,) the law's status word (0 inside).
    motor : (k, n_m) motor states or None.
    """

    t: np.ndarray
    x: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    v: np.ndarray | None
    u: np.ndarray
    V: np.ndarray
    status: np.ndarray
    names: tuple[str, ...]
    torque_rows: tuple[int, ...] = ()
    actuator: str = "ideal"
    mode: str = "continuous"
    motor: np.ndarray | None = None
    breakpoints: tuple[float, ...] = ()
    info: dict = field(default_factory=dict)
    force_units: tuple[str, ...] = ()

    @property
    def q(self) -> np.ndarray:
        """The positions q, (k, n): the first half of each state row."""
        return self.x[:, : self.x.shape[1] // 2]

    @property
    def dq(self) -> np.ndarray:
        """The velocities dq/dt, (k, n): the second half of each state row."""
        return self.x[:, self.x.shape[1] // 2:]

    def to_dict(self) -> dict:
        """The run as JSON-ready lists, with ``state_order`` naming the columns of ``x``.

        Returns
        -------
        dict
            ``t``, ``x``, ``tau``, ``tau_applied``, ``u``, ``V``, ``status``, ``names``, ``actuator``, ``mode``,
            ``state_order``; ``v`` and ``motor`` when present; the scalar and list entries of ``info``.
        """
        d = {"t": self.t.tolist(), "x": self.x.tolist(), "tau": self.tau.tolist(),
             "tau_applied": self.tau_applied.tolist(), "u": self.u.tolist(), "V": self.V.tolist(),
             "status": self.status.tolist(), "names": list(self.names), "actuator": self.actuator,
             "mode": self.mode, "state_order": [*self.names, *(f"d{n}" for n in self.names)]}
        if self.v is not None:
            d["v"] = self.v.tolist()
        if self.motor is not None:
            d["motor"] = self.motor.tolist()
        d.update({k: v for k, v in self.info.items() if isinstance(v, (int, float, str, bool, list))})
        return d

    def outside(self) -> str:
        """Where the run left the certified set (the box or the ellipsoid), in words; empty if never.

        Returns
        -------
        str
            How many samples had a non-zero status, the first such time, and from when it stayed inside; ``""``
            when the status was 0 at every sample.
        """
        out = np.flatnonzero(self.status != 0)
        if out.size == 0:
            return ""
        ret = f", inside for good from t = {self.t[out[-1] + 1]:g} s" if out[-1] + 1 < len(self.t) else ""
        return (f"outside the certified set (box or ellipsoid e'Pe <= 1) at {out.size} of {len(self.t)} samples, "
                f"first at t = {self.t[out[0]]:g} s{ret}")

    def __str__(self) -> str:
        xf = self.x[-1]
        us = set(self.force_units)
        u = f" {us.pop()}" if len(us) == 1 and "" not in us else ""
        vmax = "" if self.v is None else f", max|v| = {np.nanmax(np.abs(self.v)):.4g} V"
        where = self.outside() or "inside the certified set (box and ellipsoid) at every sample"
        return (f"Trajectory ({self.mode}, {self.actuator} actuator) t in [{self.t[0]:g}, {self.t[-1]:g}] s, "
                f"{len(self.t)} samples: max|tau| = {np.max(np.abs(self.tau)):.4g}{u}, "
                f"max|tau_applied| = {np.max(np.abs(self.tau_applied)):.4g}{u}{vmax}, "
                f"V(0) = {self.V[0]:.4g}, V(end) = {self.V[-1]:.3g}, |x(end)| = {np.linalg.norm(xf):.3g}; "
                f"{where}")


# ----------------------------------------------------------------------------- simulation
def _checked_start(ctrl: Controller, x0: Sequence[float], t_final: float, actuator: str, motor: Any) -> np.ndarray:
    """The arguments of :func:`simulate` checked: x0 as a (2n,) array of finite numbers (SimulationError if not)."""
    if actuator not in ACTUATORS:
        raise SimulationError(f"unknown actuator {actuator!r}; use one of {ACTUATORS}")
    plant = ctrl.plant
    nx = 2 * plant.n
    x0 = np.asarray(x0, float).ravel()
    if x0.shape != (nx,) or not np.all(np.isfinite(x0)):
        raise SimulationError(f"x0 must be {nx} finite numbers [q; dq] in order {list(plant.names)}; "
                              f"got {x0}")
    if not (t_final > 0 and math.isfinite(t_final)):
        raise SimulationError(f"t_final = {t_final} must be positive")
    if actuator == "motor" and motor is None:
        raise SimulationError("the motor actuator simulates a given DC-motor model: pass motor=... (the paper's is "
                              "lmict.symbolic.library.paper.MotorModel(), which --actuator motor uses)")
    return x0


def simulate(ctrl: Controller, x0: Sequence[float], t_final: float, *, law: Law | None = None,
             actuator: str = "ideal", saturate: bool = True,
             disturbance: Callable[[float], float] | None = None,
             sample_rate: float | None = None, substeps: int = 4, dt_out: float = 1e-3, rtol: float = 1e-9,
             atol: float = 1e-11, max_step: float = 0.01, motor: Any = None,
             voltage_gain: float = VOLTAGE_GAIN, method: str = "DOP853") -> Trajectory:
    """Simulate the true plant in closed loop from ``x0`` (plant state [q; dq]) for ``t_final`` s.

    Parameters
    ----------
    ctrl : Controller
        The design: its true plant and, for the record, its V, status and PDC input u at every sample.
    x0 : sequence of float
        The initial plant state :math:`[q; \\dot q]` (2n numbers in the plant's coordinate order).
    t_final : float
        Horizon [s], positive and finite.
    law : callable x -> tau, optional
        The control law on one plant state (default: the reference ``ctrl.evaluate(x)["tau"]``).
    actuator : {"ideal", "voltage", "motor"}
        See the module docstring; saturation at :math:`\\tau_{max}` (or :math:`\\tau_{max}/9.6` V)
        when ``saturate``.
    saturate : bool
        Clip the commanded torque (or the voltage) to the design's limits, as the real actuator does; no
        effect without ``tau_max``.
    disturbance : callable t -> w, optional
        Added to the torque (ideal) or to the voltage (voltage, motor).  Its ``breakpoints``
        attribute, if any, splits the continuous integration at the discontinuities.
    sample_rate : float, optional
        Sampled data (zero-order hold of tau at this rate [Hz], RK4 with ``substeps`` per period);
        continuous time when None (solve_ivp, ``method``, ``rtol``, ``atol``, ``max_step``).
    substeps : int
        RK4 substeps per sample period (sampled data only).
    dt_out : float
        Output grid of the continuous simulation [s].
    rtol, atol, max_step : float
        Relative and absolute tolerances and the largest step [s] of ``solve_ivp`` (continuous time).
    motor : MotorModel, optional
        The DC motor of the ``motor`` actuator, as data: its parameters J, K_t, K_b, d_m, R, L_m, input_gain,
        torque_gain, coupling, speed_ratio and n_states (the paper's:
        :class:`~lmict.symbolic.library.paper.MotorModel`); required for that actuator, unused by the others.
    voltage_gain : float
        :math:`k` of the voltage interface :math:`v = -\\tau/k` (the paper's 9.6).
    method : str
        The ``solve_ivp`` method.

    Returns
    -------
    Trajectory
        The run on the output grid (``dt_out``, or the samples): states, commanded and applied torques, voltages.

    Raises
    ------
    SimulationError
        Unknown actuator, the motor actuator without a motor, inconsistent x0, or an integrator failure.
    """
    x0 = _checked_start(ctrl, x0, t_final, actuator, motor)
    plant = ctrl.plant
    nx, m = 2 * plant.n, ctrl.nu
    act = _actuator_function(ctrl, actuator, saturate, motor, voltage_gain)
    nm = act.size1_in(0) - nx
    xa0 = np.concatenate([x0, np.zeros(nm)])
    law_f = law if law is not None else _default_law(ctrl)
    spot_check_dynamics(plant, ctrl.inversion.rows_a, x0[None, :],       # the plant as the user wrote it
                        np.asarray(law_f(x0), float).reshape(1, m))
    wfun = disturbance if disturbance is not None else (lambda t: 0.0)

    def w_of(t: float) -> np.ndarray:
        return np.broadcast_to(np.asarray(wfun(t), float), (m,)).copy()

    def tau_of(x: np.ndarray) -> np.ndarray:
        return np.asarray(law_f(x), float).reshape(m)

    if sample_rate is None:
        fused = _fused_rhs(act, ctrl.tau_function, nx) if law is None else None
        T, XA = _continuous(act, tau_of, w_of, xa0, t_final, nx, dt_out, rtol, atol, max_step, method,
                            tuple(getattr(disturbance, "breakpoints", ())), fused)
        TAU = np.array([tau_of(xa[:nx]) for xa in XA])
        mode = "continuous"
    else:
        T, XA, TAU = _sampled(act, tau_of, w_of, xa0, nx, t_final, sample_rate, substeps)
        mode = f"sampled {sample_rate:g} Hz"
    W = np.array([w_of(t) for t in T])
    _, TA, VV = act.map(len(T))(XA.T, TAU.T, W.T)
    TA, VV = np.asarray(TA, float).T, np.asarray(VV, float).T
    X = XA[:, :nx]
    ref = ctrl.evaluate(X)
    return Trajectory(t=T, x=X, tau=TAU, tau_applied=TA, v=None if actuator == "ideal" else VV, u=ref["u"],
                      V=ref["V"], status=ref["status"], names=tuple(plant.names),
                      torque_rows=tuple(ctrl.inversion.rows_a), actuator=actuator,
                      mode=mode,
                      motor=XA[:, nx:] if nm else None,
                      breakpoints=tuple(b for b in getattr(disturbance, "breakpoints", ()) if 0.0 < b < t_final),
                      info={"rtol": rtol, "atol": atol, "saturate": saturate},
                      force_units=tuple(plant.units.force(plant.names[r]) for r in ctrl.inversion.rows_a))


@functools.lru_cache(maxsize=32)
def _fused_rhs(act: ca.Function, tau_function: ca.Function, nx: int) -> ca.Function:
    """``rhs(xa, w) -> xa_dot`` = ``act(xa, tau(x), w)``: the reference law and the plant in one call.

    An MX composition of the two functions, so that each is evaluated on the same doubles as when they are
    called one after the other (no expansion, no simplification): the same numbers, one Python call per
    right-hand side instead of two and their conversions.
    """
    xa = ca.MX.sym("xa", act.size1_in(0))
    w = ca.MX.sym("w", act.size1_in(2))
    return ca.Function("closed_rhs", [xa, w], [act(xa, tau_function(xa[:nx]), w)[0]])


def _continuous(act, tau_of, w_of, xa0, t_final, nx, dt_out, rtol, atol, max_step, method, breaks, fused=None):
    edges = [0.0] + sorted(b for b in breaks if 0.0 < b < t_final) + [float(t_final)]
    n_out = int(round(t_final / dt_out))
    grid = np.linspace(0.0, t_final, n_out + 1)

    def rhs(t, y):
        if fused is not None:
            return np.asarray(fused(y, w_of(t)), float).ravel()
        tc = tau_of(y[:nx])
        return np.asarray(act(y, tc, w_of(t))[0], float).ravel()

    Ts, Ys = [], []
    y = xa0
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        # the pulse is left-closed: evaluate w just inside each piece
        sel = grid[(grid >= a) & (grid < b)] if b < t_final else grid[grid >= a]

        def rhs_piece(t, yy, _a=a, _b=b):
            return rhs(min(max(t, _a + 1e-12), _b - 1e-12), yy)

        sol = solve_ivp(rhs_piece, (a, b), y, method=method, rtol=rtol, atol=atol, max_step=max_step,
                        dense_output=True)
        if not sol.success:
            raise SimulationError(f"solve_ivp failed on [{a}, {b}] s: {sol.message}")
        if len(sel):
            Ts.append(sel)
            Ys.append(sol.sol(sel).T)
        y = sol.y[:, -1]
        log.debug("piece [%g, %g] s: %d steps, %d rhs evaluations", a, b, sol.t.size, sol.nfev)
    return np.concatenate(Ts), np.vstack(Ys)


def _sampled(act, tau_of, w_of, xa0, nx, t_final, rate, substeps):
    if not (rate > 0 and math.isfinite(rate)):
        raise SimulationError(f"sample_rate = {rate} must be positive")
    n = int(round(t_final * rate))
    h = 1.0 / rate
    step = _rk4_step_function(act, substeps)
    m = act.size1_in(1)
    stages = np.arange(2 * substeps + 1) * (h / (2 * substeps))
    T = np.arange(n + 1) / rate
    XA = np.empty((n + 1, xa0.size))
    TAU = np.empty((n + 1, m))
    XA[0] = xa0
    for k in range(n):
        tk = T[k]
        TAU[k] = tau_of(XA[k, :nx])
        W = np.column_stack([w_of(min(tk + s, tk + h * (1 - 1e-12))) for s in stages])
        XA[k + 1] = np.asarray(step(XA[k], TAU[k], W, h), float).ravel()
        if not np.all(np.isfinite(XA[k + 1])):
            raise SimulationError(f"sampled-data simulation diverged at t = {T[k + 1]:.4g} s")
    TAU[n] = tau_of(XA[n, :nx])
    return T, XA, TAU


# ----------------------------------------------------------------------------- scenario, residual
@dataclass(frozen=True)
class Scenario:
    """A closed-loop run: initial error state, horizon, actuator model, disturbance, saturation.

    ``e0`` is an error state :math:`\\bar e(0)` in the inversion's order (commanded coordinates
    first, :math:`\\bar e = -\\Pi x`); the plant starts at :math:`x(0) = -\\Pi^T\\bar e(0)`.
    """

    e0: tuple[float, ...]
    t_final: float = 10.0
    actuator: str = "ideal"
    disturbance: Pulse | None = None
    saturate: bool = True
    label: str = ""

    def __post_init__(self) -> None:
        if self.actuator not in ACTUATORS:
            raise SimulationError(f"unknown actuator {self.actuator!r}; use one of {ACTUATORS}")
        if not all(math.isfinite(float(v)) for v in self.e0):
            raise SimulationError(f"e0 = {self.e0} must be finite")
        if not (math.isfinite(self.t_final) and 0 < self.t_final <= MAX_T_FINAL):
            raise SimulationError(f"t_final = {self.t_final} must be in (0, {MAX_T_FINAL:g}] s")


def default_scenario(ctrl: Controller, t_final: float = 10.0) -> Scenario:
    """The design's x0 when it has one, else 90 % of the way to the certified ellipsoid's boundary along its
    longest axis (the eigenvector of P of the smallest eigenvalue, its largest entry positive): a start that
    the ellipse figures show far from their centre (along a coordinate axis, a thin oblique ellipsoid gives a
    start that looks central); ideal actuator, no disturbance.

    Parameters
    ----------
    ctrl : Controller
        The design (its spec's x0, else P).
    t_final : float
        Horizon [s].

    Returns
    -------
    Scenario
        The start :math:`\\bar e(0)` (in the inversion's order) with a label saying where it comes from.
    """
    if ctrl.design.spec.x0 is not None:
        e0 = tuple(float(v) for v in ctrl.design.spec.x0)
        label = "from the design's x0"
    else:
        P = np.asarray(ctrl.design.P, float)
        lam, vecs = np.linalg.eigh(0.5 * (P + P.T))
        v = vecs[:, 0]
        v = v if v[np.argmax(np.abs(v))] > 0 else -v
        e = 0.9 * v / math.sqrt(float(v @ P @ v))
        e0 = tuple(float(x) for x in e)
        label = "from 90 % of the certified ellipsoid along its longest axis"
    return Scenario(e0=e0, t_final=t_final, label=label)


def run_scenario(ctrl: Controller, scenario: Scenario, **kw) -> Trajectory:
    """Simulate ``scenario``; keyword arguments go to :func:`simulate` (they override the scenario's).

    Parameters
    ----------
    ctrl : Controller
        The design simulated.
    scenario : Scenario
        Start, horizon, actuator, disturbance and saturation.
    **kw
        Options of :func:`simulate` (``law``, ``sample_rate``, ``t_final``, ``actuator``, ...), overriding the
        scenario's.

    Returns
    -------
    Trajectory
        The run from :math:`x(0) = -\\Pi^T\\bar e(0)`.

    Raises
    ------
    SimulationError
        When the scenario's e0 does not have one entry per error-state coordinate (and whatever
        :func:`simulate` raises).
    """
    e0 = np.asarray(scenario.e0, float)
    if e0.shape != (ctrl.nx,):
        raise SimulationError(f"the scenario's e0 has {e0.size} entries; the error state "
                              f"{list(ctrl.inversion.state_names)} has {ctrl.nx}")
    opts = {"actuator": scenario.actuator, "disturbance": scenario.disturbance, "saturate": scenario.saturate}
    opts.update(kw)
    return simulate(ctrl, ctrl.inversion.x_of_e(e0), opts.pop("t_final", scenario.t_final), **opts)


def dynamics_residual(plant: Plant, traj: Trajectory, *,
                      guard: float = 5e-3) -> tuple[np.ndarray, np.ndarray]:
    """Relative residual of :math:`M(q)\\ddot q + N(q,\\dot q) - B_a\\tau_{applied}` along ``traj``.

    :math:`\\ddot q` is the 5-point central difference of :math:`\\dot q` on the (uniform) output grid,
    :math:`(-\\dot q_{k+2} + 8\\dot q_{k+1} - 8\\dot q_{k-1} + \\dot q_{k-2})/(12h)`, an
    :math:`O(h^4)` formula; stencils within ``guard`` of a breakpoint are dropped.

    Parameters
    ----------
    plant : Plant
        The plant whose M and N are evaluated (in double).
    traj : Trajectory
        A run on a uniform output grid (its ``torque_rows`` place the applied torques; the plant's actuated
        rows when empty).
    guard : float
        Half-width [s] around each disturbance edge where the difference stencil would straddle a jump.

    Returns
    -------
    t, r : times and
        :math:`\\|M\\ddot q + N - B_a\\tau\\|_\\infty /
        (\\|M\\ddot q\\|_\\infty + \\|N\\|_\\infty + \\|B_a\\tau\\|_\\infty)`.

    Raises
    ------
    SimulationError
        When the output grid is not uniform or has fewer than 5 samples.
    """
    t, dq, q = traj.t, traj.dq, traj.q
    h = np.diff(t)
    if t.size < 5 or np.ptp(h) > 1e-9 * h.mean():
        raise SimulationError("dynamics_residual needs a uniform output grid of at least 5 samples")
    h = h.mean()
    ddq = (-dq[4:] + 8 * dq[3:-1] - 8 * dq[1:-3] + dq[:-4]) / (12 * h)
    idx = np.arange(2, t.size - 2)
    keep = np.ones(idx.size, bool)
    for b in traj.breakpoints:
        keep &= np.abs(t[idx] - b) > guard
    idx, ddq = idx[keep], ddq[keep]
    Mf, Nf = plant.M_function, plant.N_function
    k = idx.size
    n = plant.n
    Mq = np.asarray(Mf.map(k)(q[idx].T), float).reshape(n, k, n).transpose(1, 0, 2)
    Nq = np.asarray(Nf.map(k)(q[idx].T, dq[idx].T), float).T
    rows = list(traj.torque_rows or plant.actuated)
    Bt = traj.tau_applied[idx] @ np.eye(n)[:, rows].T
    lhs = np.einsum("kij,kj->ki", Mq, ddq)
    res = np.max(np.abs(lhs + Nq - Bt), axis=1)
    scale = np.max(np.abs(lhs), axis=1) + np.max(np.abs(Nq), axis=1) + np.max(np.abs(Bt), axis=1)
    return t[idx], res / np.maximum(scale, 1e-300)


__all__ = ["ACTUATORS", "VOLTAGE_GAIN", "Pulse", "Scenario",
           "SimulationError", "Trajectory", "default_scenario", "dynamics_function", "dynamics_residual",
           "run_scenario", "simulate"]
