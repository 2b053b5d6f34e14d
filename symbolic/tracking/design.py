"""Trajectory tracking, the paper's future work: certified tracking of feasible references.

A **reference** is a full-state trajectory :math:`(q_d, \\dot q_d, \\ddot q_d)(t)` the plant can follow: the
unactuated rows of (8) hold along it,

.. math::  M_{21}(q_d)\\ddot q_{1d} + M_{22}(q_d)\\ddot q_{2d} + N_2(q_d, \\dot q_d) = 0,
           \\quad\\text{i.e.}\\quad \\ddot q_{2d} = -G(x_d, \\ddot q_{1d}),

with :math:`G(x, a) = M_{22}^{-1}(M_{21}a + N_2)(x)`.

With the tracking error :math:`e = q_d - q` (:math:`\\bar e = \\Pi(x_d - x)`) and the commanded acceleration
:math:`\\ddot q_1 = \\ddot q_{1d} - u`, (9) and (10) become

.. math::

    \\tau = \\mathrm{gain}(x)\\,(u - \\ddot q_{1d}) + \\mathrm{offset}(x)

    \\ddot e_1 = u,\\qquad \\ddot e_2 = G(x, \\ddot q_{1d}) - G(x_d, \\ddot q_{1d}) - M_{22}^{-1}M_{21}(x)\\,u,
    \\qquad x = x_d - \\Pi^T\\bar e,

which is (10) with the reference :math:`\\rho = (x_d, \\ddot q_{1d})` as parameters, and the origin
:math:`\\bar e = 0` an equilibrium for every :math:`\\rho` (proved structurally, :func:`tracking_inversion`).
The sector model factors the error dynamics in :math:`\\bar e` only, its nonlinearities
:math:`z_j(\\bar e, \\rho)` are enclosed over the error box times the reference **class** (a range for
every reference symbol the model uses), and the PDC design and its exact certificate are those of
stabilization (:func:`~lmict.symbolic.design.synthesis.synthesize`).  What is proved, for every reference of the
class (:math:`\\rho(t)` in its ranges for all t, and feasible) and every :math:`\\bar e(0)` in the
ellipsoid :math:`\\bar e^TP\\bar e \\le 1`: the error stays in the ellipsoid (hence in the box),
:math:`V = \\bar e^TP\\bar e` decays at least as :math:`e^{-2\\alpha t}`, and :math:`|\\tau| \\le \\tau_{max}`
*including the feed-forward part* (the offset above contains :math:`-\\mathrm{gain}\\,\\ddot q_{1d}`, and
:math:`\\mu` is derived from its enclosure over the class).  The convex combination argument of (12) holds
pointwise in time, so the references may vary arbitrarily fast within the class.  A reference that is
feasible only to a residual (every sampled one, between its samples) perturbs these dynamics; what is then
proved along it is :class:`~lmict.symbolic.tracking.refcheck.ReferenceClaim` (:math:`\\sqrt V` decays to within
:math:`W/\\alpha`).

References are built by :mod:`lmict.symbolic.tracking.reference`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property

import casadi as ca
import numpy as np

from ..design.controller import STATUS_NONFINITE_INPUT, STATUS_NONFINITE_LAW, Controller, box_status, quadratic_form
from ..design.result import Design
from ..design.stages import check_user_mu, polytope_of
from ..design.synthesis import synthesize
from ..errors import BoxError, DesignSpecError, EquilibriumError, SimulationError
from ..expr.atoms import Interner, linear_form
from ..machine.floating import RoundingClaim, tracking_rounding_claim
from ..model.plant import Plant
from ..problem.box import Box
from ..problem.definition import DesignProblem, Split, parse_range
from ..problem.spec import DesignSpec
from ..sector.inversion import Inversion, partial_inversion, sym_inverse
from .reference import reference_dynamics

log = logging.getLogger(__name__)


def reference_names(plant, cols_c) -> tuple[str, ...]:
    """Names of the reference symbols: ``qd_<q>``, ``dqd_<q>`` (plant order), then ``ddqd_<q1>``.

    Parameters
    ----------
    plant : Plant
        The plant (its coordinate names).
    cols_c : sequence of int
        The commanded coordinates q1 (indices into the plant's coordinates, the split's order).

    Returns
    -------
    tuple of str
        2n + m names, in the order of :math:`\\rho = [q_d; \\dot q_d; \\ddot q_{1d}]`.
    """
    return (tuple(f"qd_{nm}" for nm in plant.names) + tuple(f"dqd_{nm}" for nm in plant.names)
            + tuple(f"ddqd_{plant.names[j]}" for j in cols_c))


def tracking_inversion(plant, split) -> Inversion:
    """The partial inversion for tracking (module docstring): (9) and (10) with the reference as parameters.

    From the regulation inversion (:func:`~lmict.symbolic.sector.inversion.partial_inversion`):
    :math:`\\phi(\\bar e, \\rho) = G(x, \\ddot q_{1d}) - G(x_d, \\ddot q_{1d})` with
    :math:`x = x_d - \\Pi^T\\bar e`, :math:`B_4 = -M_{22}^{-1}M_{21}(x)` and the offset of (9) with the
    feed-forward :math:`-\\mathrm{gain}(x)\\,\\ddot q_{1d}`; :math:`\\phi(0, \\rho) = 0` is proved for every
    :math:`\\rho` (constant folding of its linear form).

    Parameters
    ----------
    plant : Plant
        The model (5).
    split : Split
        Actuated rows and commanded coordinates, as for regulation.

    Returns
    -------
    Inversion
        With :attr:`~lmict.symbolic.sector.inversion.Inversion.ref` the 2n + m reference symbols
        (``casadi.SX (2n + m, 1)``, named by :func:`reference_names`) and ``tracking`` True.

    Raises
    ------
    EquilibriumError
        The error dynamics do not provably vanish at :math:`\\bar e = 0` for every reference (a bug).
    CouplingSingularError, SplitError
        As :func:`~lmict.symbolic.sector.inversion.partial_inversion`.
    """
    base = partial_inversion(plant, split)
    n = base.n
    names = reference_names(plant, base.cols_c)
    ref = ca.vertcat(*[ca.SX.sym(s) for s in names])
    xd, dd1 = ref[:2 * n], ref[2 * n:]
    x = base.x
    M22i = sym_inverse(base.M22)
    G = ca.mtimes(M22i, ca.mtimes(base.M21, dd1) + base.N2)
    x_of_e = xd - ca.mtimes(ca.DM(base.Pi.T), base.ebar)
    phi = ca.substitute(G, x, x_of_e) - ca.substitute(G, x, xd)
    B4 = ca.substitute(-ca.mtimes(M22i, base.M21), x, x_of_e)
    offset = base.offset - ca.mtimes(base.gain, dd1)
    at0 = ca.substitute(phi, base.ebar, ca.SX.zeros(2 * n))
    for i in range(at0.numel()):
        form = linear_form(at0[i], Interner())
        if not (at0[i].is_zero() or (form.is_constant and form.beta == 0)):
            raise EquilibriumError(f"the tracking error dynamics of {plant.name!r} (row {i}) could not be shown to "
                                   "vanish at zero error for every reference; please report this")
    return replace(base, phi=phi, B4=B4, offset=offset, ref=ref, ref_names=names)


@dataclass(frozen=True)
class TrackingProblem:
    """A stabilization problem plus the reference class: a range for reference symbols.

    ``ranges`` maps reference names (:func:`reference_names`: ``qd_theta``, ``dqd_x``, ``ddqd_theta``...)
    to (lower, upper); a symbol the model does not use needs none (an unbounded symbol the sector model
    or (9) uses is refused by the enclosures, naming it).  Each range must contain 0, so that the
    stabilization problem (:math:`q_d \\equiv 0`) is a member of the class.

    It is the tracking *kind* of a design problem: it reads as the problem it wraps where the stages of
    :mod:`lmict.symbolic.pipeline` read one (:attr:`plant`, :attr:`split`, :attr:`spec`, :attr:`factorization`,
    :attr:`factorization_ref`, :meth:`box_for`), and brings its own :attr:`inversion`, so that the design goes
    through the same factorization (the user's included), size pre-check, bounds and synthesis as regulation.

    Attributes
    ----------
    problem : DesignProblem
        The error box, the specification, the split and the factorization.
    ranges : Mapping of str to (float, float)
        The reference class, normalized to (lower, upper) pairs at construction.

    Raises
    ------
    BoxError
        A name in ``ranges`` is not a reference symbol of the plant and split, or a range is malformed (as
        :func:`~lmict.symbolic.problem.definition.parse_range`).
    """

    problem: DesignProblem
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        inv_names = reference_names(self.problem.plant, self.problem.split.rows(self.problem.plant)[1])
        unknown = sorted(set(self.ranges) - set(inv_names))
        if unknown:
            raise BoxError(f"reference ranges {unknown} are not reference symbols; use {list(inv_names)}")
        object.__setattr__(self, "ranges", {k: parse_range(k, v, "reference range") for k, v in self.ranges.items()})

    @cached_property
    def inversion(self) -> Inversion:
        """The tracking inversion of the problem's plant and split (:func:`tracking_inversion`)."""
        return tracking_inversion(self.problem.plant, self.problem.split)

    @property
    def plant(self) -> Plant:
        """The plant of the wrapped problem."""
        return self.problem.plant

    @property
    def split(self) -> Split:
        """The split of (8) of the wrapped problem."""
        return self.problem.split

    @property
    def spec(self) -> DesignSpec:
        """The design specification (alpha, tau_max, mode, relaxation...) of the wrapped problem."""
        return self.problem.spec

    @property
    def factorization(self) -> str | Callable:
        """The wrapped problem's factorization (``"auto"``, ``"paper"`` or the user's function)."""
        return self.problem.factorization

    @property
    def factorization_ref(self) -> str:
        """How that factorization is named in reports and files."""
        return self.problem.factorization_ref

    def box(self) -> Box:
        """The error box times the reference ranges (the sector model holds on it).

        Returns
        -------
        Box
            Over :attr:`Inversion.variable_names` (2n error coordinates, then the reference symbols), with
            ``n_state = 2n``; a reference symbol without a range is unbounded.
        """
        return self.box_for(self.inversion)

    def box_for(self, inv: Inversion) -> Box:
        """The box the factorization stage bounds over, as :meth:`DesignProblem.box_for` for regulation.

        Parameters
        ----------
        inv : Inversion
            The tracking inversion of this problem (its variable names order the box).

        Returns
        -------
        Box
            The error box times the reference class (:meth:`box`), in ``inv``'s variable order.
        """
        return Box.from_mapping(inv.variable_names, {**self.problem.box, **self.ranges}, n_state=2 * inv.n)


def design_tracking(tp: TrackingProblem) -> Design:
    """The certified tracking design: the LMIs (12)-(13) of the tracking polytope, checked exactly.

    The same stages as regulation (:func:`lmict.symbolic.pipeline.solve`), on the tracking inversion (the
    reference as parameters, :func:`tracking_inversion`) over the error box times the reference class: the
    problem's factorization (the user's included), the size pre-check, the bounds, the given mu checked against
    the derived one, the synthesis and its exact certificate, with the proved rounding of the tracking law
    (:func:`tracking_rounding`).

    Parameters
    ----------
    tp : TrackingProblem
        The design problem and its reference class.

    Returns
    -------
    Design
        Certified or not (its certificate's notes say why not); wrap it in :class:`TrackingController` for
        the law.

    Raises
    ------
    DesignSpecError
        A mu above the derived one in certified mode (:func:`~lmict.symbolic.design.stages.check_user_mu`).
    ProblemSizeError
        The relaxation asked for is too large for the tracking polytope's p (before the bounding).
    FactorizationError, UnboundedNonlinearityError
        As the factorization and bounding stages (a reference symbol the model uses has no range, ...).
    """
    poly = polytope_of(tp, tp.inversion)
    check_user_mu(poly, tp.spec)
    return synthesize(poly, tp.spec, rounding=tracking_rounding)


@dataclass(frozen=True, eq=False)
class TrackingController:
    """The tracking law :math:`\\tau(x, x_d, \\ddot q_{1d})`: memberships of :math:`z(\\bar e, \\rho)`, PDC on
    :math:`\\bar e = \\Pi(x_d - x)`, computed torque with feed-forward.

    ``status`` as :class:`~lmict.symbolic.design.controller.Controller`: bits 2k/2k+1 for :math:`\\bar e_k` below /
    above the box, bit 2·2n for :math:`V > 1`, and bit 2·2n + 1 when the reference leaves its class (a
    reference symbol the model uses outside its range); negative for non-finite input or law, tau = 0.
    """

    design: Design

    def __post_init__(self) -> None:
        if not self.inversion.tracking:
            raise EquilibriumError("TrackingController needs a tracking design (design_tracking)")

    @property
    def inversion(self) -> Inversion:
        """The tracking inversion the design was made on."""
        return self.design.polytope.sector.inversion

    @property
    def plant(self) -> Plant:
        """The plant the law drives."""
        return self.inversion.plant

    @property
    def nx(self) -> int:
        """The state dimension 2n (of x, of x_d and of the error)."""
        return 2 * self.plant.n

    @property
    def nref(self) -> int:
        """The number 2n + m of reference symbols :math:`\\rho = [x_d; \\ddot q_{1d}]`."""
        return self.inversion.ref.numel()

    @cached_property
    def _law(self) -> Controller:
        return Controller(self.design)

    @cached_property
    def expressions(self) -> dict[str, ca.SX]:
        """The law in symbols: x, ref, ebar, z, w (unclamped memberships), u, tau, V, status."""
        inv, sm = self.inversion, self.design.polytope.sector
        x, ref = inv.x, inv.ref
        e = ca.mtimes(ca.DM(inv.Pi), ref[:self.nx] - x)
        z = self._z_of_state(x, ref) if sm.p else ca.SX(0, 1)
        w = self._law.memberships_unclamped(z)
        u = self._law.pdc(e, w)
        tau = ca.mtimes(inv.gain, u) + inv.offset
        P = np.asarray(self.design.P, float)
        V = quadratic_form(0.5 * (P + P.T), e)
        status = box_status(e, sm.box, self.nx) + (2 ** self.ellipsoid_bit) * (V > 1.0)
        outside = ca.SX(0)
        for k, (lo, hi) in enumerate(self.ranges):
            if np.isfinite(lo):
                outside = ca.fmax(outside, (ref[k] < lo) + (ref[k] > hi))
        status = status + (2 ** self.class_bit) * outside
        return {"x": x, "ref": ref, "ebar": e, "z": z, "w": w, "u": u, "tau": tau, "V": V, "status": status}

    def _z_of_state(self, x: ca.SX, ref: ca.SX) -> ca.SX:
        """z at :math:`\\bar e = \\Pi(x_d - x)`, with the plant's own coordinates where the model has
        :math:`x_d - \\Pi^T\\bar e`.

        Substituted naively, the model's :math:`q_d - \\bar e_q` becomes :math:`q_d - (q_d - q)`, and the law
        evaluates the plant angle's sin and cos a second time.  In two exact steps instead: (1) the
        reference as :math:`x_d = x + \\Pi^T\\bar e` (so :math:`x_d - \\Pi^T\\bar e` is built as ``x``), (2)
        :math:`\\bar e = \\Pi(x_d - x)` (so :math:`x + \\Pi^T\\bar e` is built as :math:`x_d`).  Both are
        identities in the reals; CasADi applies the cancellations ``(a + b) - b = a`` and
        ``a + (b - a) = b`` as it builds.
        """
        inv, sm, nx = self.inversion, self.design.polytope.sector, self.nx
        es = ca.SX.sym("ebar_law", nx)
        back = [None] * nx                              # (Pi^T ebar)_j = ebar_k where perm[k] = j
        for k, j in enumerate(inv.perm):
            back[j] = es[k]
        xd_of_e = ca.vertcat(*[x[j] + back[j] for j in range(nx)])
        z1 = sm.functions["z"](ca.vertcat(es, xd_of_e, ref[nx:]))
        e_of_x = ca.vertcat(*[ref[j] - x[j] for j in inv.perm])
        return ca.substitute(z1, es, e_of_x)

    @property
    def ellipsoid_bit(self) -> int:
        """The status bit of :math:`V = \\bar e^TP\\bar e > 1` (2 x 2n, after the box bits)."""
        return 2 * self.nx

    @property
    def class_bit(self) -> int:
        """The status bit of a reference outside its class."""
        return 2 * self.nx + 1

    @property
    def ranges(self) -> tuple[tuple[float, float], ...]:
        """The class: (lower, upper) of every reference symbol (infinite for a symbol the model does not use)."""
        box = self.design.polytope.sector.box
        return tuple((float(box.lower[self.nx + k]), float(box.upper[self.nx + k])) for k in range(self.nref))

    @cached_property
    def function(self) -> ca.Function:
        """``law(x, ref) -> (tau, u, V, status, w)`` with ``ref = [x_d; ddq1_d]``."""
        ex = self.expressions
        return ca.Function(f"{self.plant.name}_track", [ex["x"], ex["ref"]],
                           [ex["tau"], ex["u"], ex["V"], ex["status"], ex["w"]],
                           ["x", "ref"], ["tau", "u", "V", "status", "w"])

    def evaluate(self, X: np.ndarray, R: np.ndarray) -> dict[str, np.ndarray]:
        """The law at states X (k, 2n) with references R (k, nref); one row each, or one state.

        Parameters
        ----------
        X : (k, 2n) or (2n,) ndarray
            Plant states :math:`x = [q; \\dot q]` (plant units).
        R : (k, nref) or (nref,) ndarray
            The reference symbols :math:`\\rho = [x_d; \\ddot q_{1d}]` at the same instants.

        Returns
        -------
        dict of str to ndarray
            ``tau`` (k, m) torques, ``u`` (k, m) commanded error accelerations, ``V`` (k,), ``status`` (k,)
            int64 (the class docstring; negative for a non-finite input or law, whose ``tau`` is 0) and ``w``
            (k, p) unclamped memberships; one row each without the k axis for one state.

        Raises
        ------
        DesignSpecError
            X and R do not have 2n and nref columns and the same number of rows.
        """
        X, R = np.asarray(X, float), np.asarray(R, float)
        single = X.ndim == 1
        X2, R2 = np.atleast_2d(X), np.atleast_2d(R)
        if X2.shape[1] != self.nx or R2.shape[1] != self.nref or X2.shape[0] != R2.shape[0]:
            raise DesignSpecError(f"tracking law: x must be (k, {self.nx}) and ref (k, {self.nref}) with the same k; "
                                  f"got {X2.shape} and {R2.shape}")
        k = X2.shape[0]
        finite = np.all(np.isfinite(X2), axis=1) & np.all(np.isfinite(R2), axis=1)
        Xs, Rs = np.where(finite[:, None], X2, 0.0), np.where(finite[:, None], R2, 0.0)
        with np.errstate(all="ignore"):
            outs = self.function.map(k)(Xs.T, Rs.T)
        res = {nm: np.array(o, dtype=float).T for nm, o in zip(("tau", "u", "V", "status", "w"), outs, strict=True)}
        res["V"] = res["V"].ravel()
        ok = np.all(np.isfinite(res["tau"]), axis=1) & np.isfinite(res["V"]) & np.all(np.isfinite(res["w"]), axis=1)
        st = res["status"].ravel().astype(np.int64)
        st[~ok] = STATUS_NONFINITE_LAW
        st[~finite] = STATUS_NONFINITE_INPUT
        res["status"] = st
        res["tau"][~(finite & ok)] = 0.0
        if single:
            return {kk: v[0] for kk, v in res.items()}
        return res

    def tau(self, x: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """The torques of :meth:`evaluate`.

        Parameters
        ----------
        x : (k, 2n) or (2n,) ndarray
            Plant states.
        ref : (k, nref) or (nref,) ndarray
            Reference symbols :math:`[x_d; \\ddot q_{1d}]`.

        Returns
        -------
        (k, m) or (m,) ndarray
            Torques on the actuated rows (0 where the status is negative).
        """
        return self.evaluate(x, ref)["tau"]


def tracking_rounding(design: Design) -> RoundingClaim:
    """The proved rounding of the tracking law of ``design`` (its :class:`TrackingController`), over the error
    box and the reference class (:func:`~lmict.symbolic.machine.floating.tracking_rounding_claim`): what
    :func:`~lmict.symbolic.design.assembly.with_rounding` puts in a tracking design's certificate.

    Parameters
    ----------
    design : Design
        A design on a tracking polytope (:func:`design_tracking`).

    Returns
    -------
    RoundingClaim
        The bounds on the rounding of tau and V and whether they fit the certificate's budget.
    """
    return tracking_rounding_claim(TrackingController(design))


# ------------------------------------------------------------------ the closed loop on the true plant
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
