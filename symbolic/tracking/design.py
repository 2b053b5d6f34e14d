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
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property

import casadi as ca
import numpy as np

from ..design.controller import STATUS_NONFINITE_INPUT, STATUS_NONFINITE_LAW, Controller, box_status, quadratic_form
from ..design.result import Design
from ..design.stages import check_user_mu, polytope_of
from ..design.synthesis import synthesize
from ..errors import BoxError, DesignSpecError, EquilibriumError
from ..expr.atoms import Interner, linear_form
from ..machine.floating import RoundingClaim, tracking_rounding_claim
from ..model.plant import Plant
from ..problem.box import Box
from ..problem.definition import DesignProblem, Split, parse_range
from ..problem.spec import DesignSpec
from ..sector.inversion import Inversion, partial_inversion, sym_inverse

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
        """The factorization of the tracking error system: the user's function, called with the tracking
        inversion; a name the plant supplies (the cart-pole's ``"paper"``) writes the regulation error system
        (10) only (it knows no reference symbol), so tracking factorizes automatically (``"auto"``) then."""
        f = self.problem.factorization
        return "auto" if isinstance(f, str) else f

    @property
    def factorization_ref(self) -> str:
        """How that factorization is named in reports and files (``"auto"`` when a named one is set aside)."""
        return "auto" if isinstance(self.problem.factorization, str) else self.problem.factorization_ref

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
