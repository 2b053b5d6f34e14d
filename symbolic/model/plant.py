"""Stage 1: the Lagrange–Euler model of an underactuated manipulator.

From a Lagrangian :math:`L = T(q, \\dot q) - V(q)` and a Rayleigh dissipation function
:math:`D(q, \\dot q)` the Euler–Lagrange equations

.. math::

    \\frac{d}{dt}\\frac{\\partial T}{\\partial \\dot q} - \\frac{\\partial T}{\\partial q}
    + \\frac{\\partial V}{\\partial q} + \\frac{\\partial D}{\\partial \\dot q} = \\bar E \\bar\\tau

take the form (1)/(5) of the paper, :math:`M(q)\\ddot q + N(q, \\dot q) = \\bar E \\bar \\tau`, with

.. math::

    M = \\frac{\\partial^2 T}{\\partial \\dot q^2}, \\qquad
    N = \\frac{\\partial (M \\dot q)}{\\partial q}\\dot q - \\frac{\\partial T}{\\partial q}
        + \\frac{\\partial V}{\\partial q} + \\frac{\\partial D}{\\partial \\dot q}.

A :class:`Plant` is the machine only: coordinates, their names and units, parameters, M, N and the
rows that carry an actuator (:math:`\\bar E`).  Which coordinates a design commands, over which box and
with which specification, is a design choice (:mod:`lmict.symbolic.problem.definition`).  Parameters stay CasADi
symbols in the expressions, so one derivation serves any values; coordinates are renamed to the
user's names (velocities ``d<name>``), so every printout speaks the user's language.
"""

from __future__ import annotations

import logging
import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from ..base.units import UnitTable
from ..errors import InertiaError, KineticEnergyError, PlantDefinitionError, SplitError
from ..expr.trig import normalize as trig_normalize
from ..text.matrices import format_matrix

log = logging.getLogger(__name__)

Index = int | str


def resolve_coordinates(idx: Sequence[Index] | None, names: Sequence[str], what: str) -> tuple[int, ...]:
    """Coordinate indices from names or indices; each named once, all known (:class:`SplitError` else)."""
    if idx is None or isinstance(idx, (str, bytes)) or not isinstance(idx, Sequence):
        raise SplitError(f"{what}: give a list of coordinate names from {list(names)}, got {idx!r}")
    out: list[int] = []
    for k in idx:
        if isinstance(k, str):
            if k not in names:
                raise SplitError(f"{what}: unknown coordinate name {k!r}; the coordinates are {list(names)}")
            out.append(list(names).index(k))
        elif isinstance(k, (int, np.integer)) and not isinstance(k, bool):
            if not 0 <= int(k) < len(names):
                raise SplitError(f"{what}: index {k} is out of range 0..{len(names) - 1}")
            out.append(int(k))
        else:
            raise SplitError(f"{what}: entries must be coordinate indices or names, got {k!r}")
    if len(set(out)) != len(out):
        raise SplitError(f"{what}: {list(idx)} names a coordinate twice")
    return tuple(out)


@dataclass(frozen=True, eq=False)
class Plant:
    """An n-DOF manipulator :math:`M(q)\\ddot q + N(q,\\dot q) = \\bar E\\bar\\tau`, equation (5).

    Attributes
    ----------
    name : str
        A short name (an identifier; also the default C prefix).
    q, dq : casadi.SX
        Generalized coordinates and velocities, n x 1 symbol columns named ``names`` and ``d<name>``.
    M_expr, N_expr : casadi.SX
        Inertia matrix (n x n, symmetric) and N (n x 1), symbolic in q, dq and the parameters.
    actuated : tuple of int
        Rows of (5) that carry an actuator: the diagonal of :math:`\\bar E`.
    names : tuple of str
        Coordinate names, in coordinate order.
    params : dict
        Parameter name -> value; ``param_syms`` holds the matching SX symbols (sorted by name).
    T, V, D : casadi.SX or None
        Energies, when the plant came from a Lagrangian (used for energy checks).
    H : casadi.SX or None
        The energy (Jacobi integral) :math:`\\tfrac12\\dot q^TM\\dot q - c(q) + V` of such a plant.
    units : UnitTable
        Units of the coordinates, velocities and generalized forces (may be empty strings).
    factorizations : mapping of str to callable
        The factorizations the plant supplies by name, ``f(inversion) -> UserFactorization`` (empty: only
        ``"auto"`` and the user's own; the library's cart-pole supplies ``"paper"``).
    """

    name: str
    q: ca.SX
    dq: ca.SX
    M_expr: ca.SX
    N_expr: ca.SX
    actuated: tuple[int, ...]
    names: tuple[str, ...]
    params: Mapping[str, float]
    param_syms: ca.SX
    T: ca.SX | None = None
    V: ca.SX | None = None
    D: ca.SX | None = None
    H: ca.SX | None = None
    units: UnitTable = field(default_factory=UnitTable)
    source: str = ""
    #: M and N as the user wrote them (derived from the user's T, V, D, or given), before the trigonometric
    #: normalization: what the simulated true plant evaluates (None: M_expr, N_expr are the user's form)
    M_given: ca.SX | None = None
    N_given: ca.SX | None = None
    #: q* when the coordinates are deviations q - q* from an equilibrium (:meth:`about`); () for q* = 0
    equilibrium: tuple[float, ...] = ()
    #: q* as the user wrote it ("pi", "-pi/2", "0.25"), per coordinate
    equilibrium_text: tuple[str, ...] = ()
    #: the factorizations this plant supplies by name (``DesignProblem(factorization="paper")``): name ->
    #: ``f(inversion) -> UserFactorization``; the library's cart-pole supplies the paper's (Table 2, (15))
    factorizations: Mapping[str, Callable[..., Any]] = field(default_factory=dict)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_lagrangian(cls, q: ca.SX, dq: ca.SX, T: ca.SX, V: ca.SX, *, actuated: Sequence[Index],
                        dissipation: ca.SX | None = None, params: Mapping[str, float] | None = None,
                        names: Sequence[str] | None = None, name: str = "plant",
                        units: Mapping[str, str] | None = None, source: str = "", normalize: bool = True) -> Plant:
        """Derive M and N from T, V and the dissipation D (equations (1), (5)).

        With ``normalize`` (default) T, V, D, M and N are brought to the canonical trigonometric form of
        :mod:`lmict.symbolic.expr.trig` (exact), so that equal models written differently — centre-of-mass
        velocities or the textbook closed form — give the same M, N and sector model.

        Raises
        ------
        KineticEnergyError
            T is not a quadratic form in ``dq``.
        PlantDefinitionError, SplitError, InertiaError
            On malformed input; see :meth:`from_equations`.
        """
        q, dq, names_t = _check_coordinates(q, dq, names)
        for label, expr in (("T", T), ("V", V), ("dissipation", dissipation)):
            if expr is not None and not (isinstance(expr, ca.SX) and expr.is_scalar()):
                raise PlantDefinitionError(f"{label} must be a scalar casadi.SX expression, got {type(expr).__name__}")
        D = dissipation if dissipation is not None else ca.SX(0)
        psyms, pvals = _collect_params(params, (T, V, D), q, dq, names_t)
        given = _euler_lagrange(T, V, D, q, dq, name)[:2] if normalize else (None, None)
        if normalize:
            T, V, D = (trig_normalize(e) for e in (T, V, D))
        M, N, c = _euler_lagrange(T, V, D, q, dq, name)
        if normalize:
            M, N = trig_normalize(M), trig_normalize(N)
        H = 0.5 * ca.mtimes([dq.T, M, dq]) - c + V          # the Jacobi integral (energy) of L = T - V
        return cls._build(name, q, dq, M, N, actuated, names_t, psyms, pvals, (T, V, dissipation, H), units,
                          source, given)

    @classmethod
    def from_equations(cls, q: ca.SX, dq: ca.SX, M: ca.SX, N: ca.SX, *, actuated: Sequence[Index],
                       params: Mapping[str, float] | None = None, names: Sequence[str] | None = None,
                       name: str = "plant", units: Mapping[str, str] | None = None, source: str = "",
                       normalize: bool = True) -> Plant:
        """Build a plant from given :math:`M(q)` and :math:`N(q, \\dot q)` of (1).

        Raises
        ------
        InertiaError
            M is not n x n, not symmetric, depends on dq, or is not positive definite at a sampled point.
        """
        q, dq, names_t = _check_coordinates(q, dq, names)
        try:
            M = ca.SX(M)
            N = ca.SX(N)
        except (NotImplementedError, TypeError, RuntimeError) as err:
            raise PlantDefinitionError(f"M and N of {name!r} must be casadi.SX expressions ({err})") from None
        n = q.numel()
        if M.shape != (n, n):
            raise InertiaError(f"M of {name!r} has shape {M.shape}; it must be square {n} x {n}")
        if N.numel() != n:
            raise PlantDefinitionError(f"N of {name!r} has {N.numel()} entries; it must have n = {n}")
        N = ca.reshape(N, n, 1)
        if ca.depends_on(M, dq):
            raise InertiaError(f"M of {name!r} depends on the velocities dq; M must be a function of q only")
        psyms, pvals = _collect_params(params, (M, N), q, dq, names_t)
        given = (M, N) if normalize else (None, None)
        if normalize:
            M, N = trig_normalize(M), trig_normalize(N)
        _refuse_asymmetric(M, q, psyms, pvals, name)
        return cls._build(name, q, dq, M, N, actuated, names_t, psyms, pvals, (None, None, None, None), units, source,
                          given)

    @classmethod
    def from_urdf(cls, path, *, actuated: Sequence[str], **kw) -> Plant:
        """A plant from a URDF robot description: :func:`lmict.symbolic.model.urdf.plant_from_urdf`."""
        from .urdf import plant_from_urdf

        return plant_from_urdf(path, actuated=actuated, **kw)

    @classmethod
    def _build(cls, name, q, dq, M, N, actuated, names_t, psyms, pvals, energies, units, source,
               given=(None, None)) -> Plant:
        if not isinstance(name, str) or not name.isidentifier():
            raise PlantDefinitionError(f"plant name {name!r} must be an identifier (letters, digits, _)")
        if not isinstance(source, str):
            raise PlantDefinitionError(f"source of {name!r} must be a string, got {type(source).__name__}")
        a = resolve_coordinates(actuated, names_t, "actuated")
        if not a:
            raise SplitError(f"actuated of {name!r} is empty; at least one row must carry an actuator")
        # rename the coordinates to the user's names (velocities d<name>): every printout uses them
        n = q.numel()
        q_new = ca.vertcat(*[ca.SX.sym(nm) for nm in names_t])
        dq_new = ca.vertcat(*[ca.SX.sym(f"d{nm}") for nm in names_t])
        old, new = ca.vertcat(q, dq), ca.vertcat(q_new, dq_new)

        def ren(e):
            return None if e is None else ca.substitute(ca.SX(e), old, new)

        T, V, D, H = energies
        plant = cls(name=name, q=q_new, dq=dq_new, M_expr=ren(M), N_expr=ren(N), actuated=a, names=names_t,
                    params=dict(zip([str(s) for s in ca.vertsplit(psyms)], pvals, strict=True))
                    if psyms.numel() else {},
                    param_syms=psyms, T=ren(T), V=ren(V), D=ren(D), H=ren(H),
                    units=UnitTable.for_plant(names_t, units), source=source, M_given=ren(given[0]),
                    N_given=None if given[1] is None else ren(ca.reshape(ca.SX(given[1]), n, 1)))
        if n != len(names_t):
            raise PlantDefinitionError(f"{n} coordinates but {len(names_t)} names")
        plant._check_inertia()
        return plant

    # ------------------------------------------------------------------ numeric views
    @property
    def n(self) -> int:
        """Number of generalized coordinates."""
        return self.q.numel()

    @property
    def m(self) -> int:
        """Number of actuated rows."""
        return len(self.actuated)

    @property
    def x(self) -> ca.SX:
        """Plant state :math:`x = [q; \\dot q]`."""
        return ca.vertcat(self.q, self.dq)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the plant state x = [q; dq]."""
        return (*self.names, *(f"d{nm}" for nm in self.names))

    @property
    def E(self) -> np.ndarray:
        """The n x n selection matrix :math:`\\bar E` of (5)."""
        e = np.zeros((self.n, self.n))
        for i in self.actuated:
            e[i, i] = 1.0
        return e

    @property
    def input_matrix(self) -> np.ndarray:
        """The n x m matrix whose columns are the actuated unit vectors: :math:`\\bar E\\bar\\tau = B_a\\tau`."""
        return np.eye(self.n)[:, list(self.actuated)]

    def numeric(self, expr: ca.SX) -> ca.SX:
        """Substitute the parameter values into an expression."""
        if self.param_syms.numel() == 0:
            return expr
        return ca.substitute(expr, self.param_syms, ca.DM(list(self.params.values())))

    @property
    def M_user(self) -> ca.SX:
        """M as the user wrote it (before the normalization, which is a proof device): what the true plant
        of a simulation evaluates."""
        return self.M_expr if self.M_given is None else self.M_given

    @property
    def N_user(self) -> ca.SX:
        """N as the user wrote it (see :attr:`M_user`)."""
        return self.N_expr if self.N_given is None else self.N_given

    @cached_property
    def M_function(self) -> ca.Function:
        """``M(q)`` with the parameter values."""
        return ca.Function("M", [self.q], [self.numeric(self.M_user)], ["q"], ["M"])

    @cached_property
    def N_function(self) -> ca.Function:
        """``N(q, dq)`` with the parameter values."""
        return ca.Function("N", [self.q, self.dq], [self.numeric(self.N_user)], ["q", "dq"], ["N"])

    @cached_property
    def energy_function(self) -> ca.Function:
        """The energy H (1/2 dq' M dq when the plant came from equations: then no potential is known)."""
        H = self.H if self.H is not None else 0.5 * ca.mtimes([self.dq.T, self.M_expr, self.dq])
        return ca.Function("energy", [self.q, self.dq], [self.numeric(H)])

    @cached_property
    def dissipation_function(self) -> ca.Function:
        """The Rayleigh function D(q, dq) (0 when none was given)."""
        D = self.D if self.D is not None else ca.SX(0)
        return ca.Function("dissipation", [self.q, self.dq], [self.numeric(D)])

    def dynamics_function(self, actuated: Sequence[int] | None = None) -> ca.Function:
        """``f(x, tau) -> xdot`` of (5): :math:`[\\dot q;\\ M^{-1}(B\\tau - N)]`, torques on ``actuated`` rows."""
        rows = tuple(self.actuated if actuated is None else actuated)
        return self._dynamics_functions(rows)

    def _dynamics_functions(self, rows: tuple[int, ...]) -> ca.Function:
        cache = self._dynamics_cache
        if rows not in cache:
            tau = ca.SX.sym("tau", len(rows))
            B = np.eye(self.n)[:, list(rows)]
            ddq = ca.solve(self.numeric(self.M_user), ca.mtimes(ca.DM(B), tau) - self.numeric(self.N_user))
            cache[rows] = ca.Function(f"{self.name}_fd", [self.x, tau], [ca.vertcat(self.dq, ddq)], ["x", "tau"],
                                      ["xdot"])
        return cache[rows]

    @cached_property
    def _dynamics_cache(self) -> dict:
        return {}

    def M(self, q: Sequence[float]) -> np.ndarray:
        """Inertia matrix at ``q``: numpy (n, n), symmetric, coordinate order."""
        return np.array(self.M_function(np.asarray(q, float)), dtype=float)

    def N(self, q: Sequence[float], dq: Sequence[float]) -> np.ndarray:
        """Coriolis + gravity + dissipation vector at (q, dq): numpy (n,)."""
        return np.array(self.N_function(np.asarray(q, float), np.asarray(dq, float)), dtype=float).ravel()

    def energy(self, q: Sequence[float], dq: Sequence[float]) -> float:
        """Total energy (the Jacobi integral; T + V for the usual quadratic T)."""
        return float(self.energy_function(np.asarray(q, float), np.asarray(dq, float)))

    def forward_dynamics(self, q: Sequence[float], dq: Sequence[float], tau: Sequence[float]) -> np.ndarray:
        """Solve (5) for the accelerations: :math:`\\ddot q = M^{-1}(B_a\\tau - N)`."""
        rhs = self.input_matrix @ np.asarray(tau, float).ravel() - self.N(q, dq)
        return np.linalg.solve(self.M(q), rhs)

    def with_params(self, **values: float) -> Plant:
        """A copy with some parameter values changed (the derivation is reused)."""
        unknown = set(values) - set(self.params)
        if unknown:
            raise PlantDefinitionError(f"unknown parameters {sorted(unknown)}; {self.name!r} has {list(self.params)}")
        new = {**self.params, **values}
        _check_values(new)
        plant = Plant(name=self.name, q=self.q, dq=self.dq, M_expr=self.M_expr, N_expr=self.N_expr,
                      actuated=self.actuated, names=self.names, params={k: float(v) for k, v in new.items()},
                      param_syms=self.param_syms, T=self.T, V=self.V, D=self.D, H=self.H, units=self.units,
                      source=self.source, M_given=self.M_given, N_given=self.N_given,
                      equilibrium=self.equilibrium, equilibrium_text=self.equilibrium_text,
                      factorizations=self.factorizations)
        plant._check_inertia()
        return plant

    def about(self, equilibrium: Mapping[str, str | float]) -> Plant:
        """The plant in deviations from an equilibrium, ``{joint: "pi" | "-pi/2" | number}``
        (:func:`lmict.symbolic.model.equilibrium.about`)."""
        from .equilibrium import about

        return about(self, equilibrium)

    def with_damping(self, damping: Mapping[str, float] | float) -> Plant:
        """A copy with viscous damping :math:`b_j\\dot q_j` added to row j of N, i.e. the Rayleigh dissipation
        :math:`D \\mathrel{+}= \\tfrac12\\sum_j b_j\\dot q_j^2`; ``damping`` maps coordinate names to b_j >= 0 (or
        one b for every coordinate).  Each b_j is a parameter ``b_<name>`` (varied by :meth:`with_params`)."""
        if isinstance(damping, numbers.Real) and not isinstance(damping, bool):
            damping = dict.fromkeys(self.names, float(damping))
        if not isinstance(damping, Mapping):
            raise PlantDefinitionError(f"damping of {self.name!r}: give {{coordinate: b}} or one number, "
                                       f"got {damping!r}")
        idx = resolve_coordinates(list(damping), self.names, "damping")
        _check_values({f"b_{k}": v for k, v in damping.items()})
        if any(not float(v) >= 0 for v in damping.values()):
            raise PlantDefinitionError(f"damping of {self.name!r} must be >= 0, got {dict(damping)}")
        taken = [f"b_{self.names[i]}" for i in idx if f"b_{self.names[i]}" in self.params]
        if taken:
            raise PlantDefinitionError(f"{self.name!r} already has parameters {taken}; damping would collide")
        syms = {f"b_{self.names[i]}": ca.SX.sym(f"b_{self.names[i]}") for i in idx}
        extra = ca.SX.zeros(self.n, 1)
        for i in idx:
            extra[i] = syms[f"b_{self.names[i]}"] * self.dq[i]
        diss = sum((0.5 * syms[f"b_{self.names[i]}"] * self.dq[i] ** 2 for i in idx), ca.SX(0))
        pairs = sorted([*zip([str(s) for s in ca.vertsplit(self.param_syms)], ca.vertsplit(self.param_syms),
                             strict=True), *syms.items()]) if self.param_syms.numel() else sorted(syms.items())
        values = {**self.params, **{k: float(damping[k.removeprefix("b_")]) for k in syms}}
        plant = Plant(name=self.name, q=self.q, dq=self.dq, M_expr=self.M_expr, N_expr=self.N_expr + extra,
                      actuated=self.actuated, names=self.names, params={k: values[k] for k, _ in pairs},
                      param_syms=ca.vertcat(*[s for _, s in pairs]), T=self.T, V=self.V,
                      D=None if self.T is None else (diss if self.D is None else self.D + diss), H=self.H,
                      units=self.units, source=self.source, M_given=self.M_given,
                      N_given=None if self.N_given is None else self.N_given + extra,
                      equilibrium=self.equilibrium, equilibrium_text=self.equilibrium_text,
                      factorizations=self.factorizations)
        plant._check_inertia()
        return plant

    def fingerprint(self) -> str:
        """A text that changes when the model changes: names, actuated rows, parameters, M and N."""
        return "\n".join([self.name, repr(self.names), repr(self.actuated), repr(sorted(self.params.items())),
                          str(self.M_expr), str(self.N_expr)]
                         + ([f"about {dict(zip(self.names, self.equilibrium_text, strict=True))}"]
                            if self.equilibrium else []))

    def _check_inertia(self) -> None:
        """M finite and positive definite at the origin and 64 points of [-pi, pi]^n (a sanity check of the
        model's signs and masses; the certificate relies on rigorous enclosures of det M22 instead)."""
        rng = np.random.default_rng(12345)
        pts = np.vstack([np.zeros((1, self.n)), rng.uniform(-math.pi, math.pi, (64, self.n))])
        k = pts.shape[0]
        Ms = np.array(self.M_function.map(k)(pts.T), dtype=float).reshape(self.n, k, self.n).transpose(1, 0, 2)
        bad = ~np.all(np.isfinite(Ms), axis=(1, 2))
        if bad.any():
            raise InertiaError(f"M of {self.name!r} is not finite at q = {pts[np.argmax(bad)].tolist()}")
        w = np.linalg.eigvalsh(0.5 * (Ms + Ms.transpose(0, 2, 1)))[:, 0]
        if (w <= 0).any():
            i = int(np.argmin(w))
            raise InertiaError(
                f"M of {self.name!r} is not positive definite at q = {np.round(pts[i], 6).tolist()} "
                f"(smallest eigenvalue {w[i]:.3e}); check the signs and masses in T")

    # ------------------------------------------------------------------ printing
    def __str__(self) -> str:
        u = self.units
        lines = [f"Plant {self.name!r}: n = {self.n}, m = {self.m}",
                 "  coordinates q = " + ", ".join(u.label(nm) for nm in self.names),
                 "  actuated rows = " + ", ".join(f"{self.names[i]} (force in {u.force(self.names[i]) or '-'})"
                                                  for i in self.actuated),
                 f"  parameters = {dict(self.params)}"]
        if self.source:
            lines.append(f"  source: {self.source}")
        if self.equilibrium:
            at = ", ".join(f"{nm} = {t}" for nm, t in zip(self.names, self.equilibrium_text, strict=True))
            lines.append(f"  about the equilibrium {at}: each q here is the deviation q - q* (e = x* - x)")
        dq = [self.dq[i] for i in range(self.n)]
        lines.append(format_matrix("M(q)", self.M_expr, velocities=dq))
        lines.append(format_matrix("N(q, dq)", self.N_expr, velocities=dq))
        return "\n".join(lines)


def coriolis(M: ca.SX, q: ca.SX, dq: ca.SX) -> ca.SX:
    """Coriolis and centrifugal vector by Christoffel symbols of the first kind.

    .. math::

        c_k = \\sum_{i,j} \\Gamma_{kij}\\dot q_i\\dot q_j,\\qquad
        \\Gamma_{kij} = \\tfrac12\\Big(\\frac{\\partial M_{kj}}{\\partial q_i}
        + \\frac{\\partial M_{ki}}{\\partial q_j} - \\frac{\\partial M_{ij}}{\\partial q_k}\\Big),

    equal to :math:`\\dot M\\dot q - \\partial T/\\partial q` for :math:`T = \\tfrac12\\dot q^T M\\dot q`, but
    built so that terms which cancel identically cancel structurally (CasADi folds ``a - a`` to 0),
    which keeps the later sector factorization free of spurious nonlinearities.
    """
    n = q.numel()
    # one Jacobian; J[(k + n j), i] = dM_kj / dq_i (column-major vec), read as plain SX scalars
    J = ca.jacobian(ca.vec(M), q)
    el = [[J[r, i] for i in range(n)] for r in range(n * n)]
    dqs = ca.vertsplit(dq)

    def d(k: int, j: int, i: int) -> ca.SX:
        return el[k + n * j][i]

    c = []
    for k in range(n):
        ck = None
        for i in range(n):
            for j in range(i, n):
                if i == j:   # Gamma_kii = dM_ki/dq_i - 1/2 dM_ii/dq_k
                    g = _combine([(1.0, d(k, i, i)), (-0.5, d(i, i, k))])
                else:        # Gamma_kij + Gamma_kji = dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k
                    g = _combine([(1.0, d(k, j, i)), (1.0, d(k, i, j)), (-1.0, d(i, j, k))])
                if g is not None:
                    t = g * dqs[i] * dqs[j]
                    ck = t if ck is None else ck + t
        c.append(ca.SX(0) if ck is None else ck)
    return ca.vertcat(*c)


def _combine(terms: list[tuple[float, ca.SX]]) -> ca.SX | None:
    """sum of coef * entry over structurally non-zero entries; structurally identical entries merged first."""
    kept: list[list] = []
    for coef, e in terms:
        if e.is_zero():
            continue
        for slot in kept:
            if ca.is_equal(slot[1], e, 8):
                slot[0] += coef
                break
        else:
            kept.append([coef, e])
    out = None
    for coef, e in kept:
        if coef == 0.0:
            continue
        t = e if coef == 1.0 else coef * e
        out = t if out is None else out + t
    return out


# ---------------------------------------------------------------------- validation helpers
def _is_symbol_column(v: object) -> bool:
    return isinstance(v, ca.SX) and v.is_column() and v.numel() > 0 and all(
        v[i].is_symbolic() for i in range(v.numel()))


def _check_coordinates(q: ca.SX, dq: ca.SX, names: Sequence[str] | None) -> tuple[ca.SX, ca.SX, tuple[str, ...]]:
    if not _is_symbol_column(q):
        raise PlantDefinitionError("q must be a column casadi.SX of symbols, e.g. ca.SX.sym('q', 2)")
    if not _is_symbol_column(dq):
        raise PlantDefinitionError("dq must be a column casadi.SX of symbols, e.g. ca.SX.sym('dq', 2)")
    if q.numel() != dq.numel():
        raise PlantDefinitionError(f"q has {q.numel()} entries but dq has {dq.numel()}; they must match")
    n = q.numel()
    if n < 2:
        raise PlantDefinitionError("an underactuated manipulator needs n >= 2 coordinates")
    hashes = [s.element_hash() for s in ca.vertsplit(ca.vertcat(q, dq))]
    if len(set(hashes)) != 2 * n:
        raise PlantDefinitionError("q and dq must be 2n distinct symbols (a symbol appears twice)")
    if names is None:
        names = [str(q[i]) for i in range(n)]
    if isinstance(names, (str, bytes)) or not isinstance(names, Sequence):
        raise PlantDefinitionError(f"names must be a list of {n} strings, got {names!r}")
    if not all(isinstance(s, str) for s in names):
        raise PlantDefinitionError(f"names must be strings, got {list(names)!r}")
    names_t = tuple(names)
    if len(names_t) != n or len(set(names_t)) != n:
        raise PlantDefinitionError(f"names must be {n} distinct strings, got {list(names_t)}")
    for nm in names_t:
        if not nm.isidentifier() or not nm.isascii():
            raise PlantDefinitionError(f"coordinate name {nm!r} must be an ASCII identifier")
    clash = {f"d{nm}" for nm in names_t} & set(names_t)
    if clash:
        raise PlantDefinitionError(f"coordinate names {sorted(clash)} collide with the velocity names d<name>; "
                                   "rename them")
    return q, dq, names_t


def _check_values(values: Mapping[str, float]) -> None:
    """Every value a real number: an int, a float or a numpy real scalar; a string ("0.2"), a boolean (True, a
    numpy bool), a complex or an int beyond the double range is refused by name, never converted."""
    for k, v in values.items():
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            raise PlantDefinitionError(f"parameter {k!r} has value {v!r} ({type(v).__name__}); it must be a real "
                                       "number (int or float), e.g. params={'" + k + "': 0.2}")
        try:
            fv = float(v)
        except (TypeError, ValueError, OverflowError):
            size = f"an integer of {int(v).bit_length()} bits" if isinstance(v, numbers.Integral) else repr(v)[:40]
            raise PlantDefinitionError(f"parameter {k!r} has value {size}, beyond the double range (1.8e308); give "
                                       "a real value a double holds") from None
        if not math.isfinite(fv):
            raise PlantDefinitionError(f"parameter {k!r} = {v!r} is not finite; give a real value")


def _euler_lagrange(T: ca.SX, V: ca.SX, D: ca.SX, q: ca.SX, dq: ca.SX, name: str) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(M, N, c) of (1)/(5) from T, V and the dissipation D (the module docstring), with c = T(q, 0).

    Raises
    ------
    KineticEnergyError, PlantDefinitionError
        T is not quadratic in dq; V depends on dq; D does not depend on dq.
    """
    M = ca.hessian(T, dq)[0]
    if ca.depends_on(M, dq):
        raise KineticEnergyError(
            f"T of {name!r} is not quadratic in the velocities: d2T/ddq2 depends on dq. "
            "Write T = 1/2 dq' M(q) dq.")
    # M does not depend on dq, so T = 1/2 dq' M dq + b(q)' dq + c(q) exactly, and the Euler-Lagrange
    # terms of b and c are (J_b - J_b') dq - grad c (gyroscopic and q-only terms).  They are kept as
    # derived, never dropped on the strength of samples; for the usual T they fold to 0 structurally.
    zero = ca.SX.zeros(dq.numel())
    b = ca.substitute(ca.gradient(T, dq), dq, zero)
    c = ca.substitute(T, dq, zero)
    if ca.depends_on(V, dq):
        raise PlantDefinitionError(f"V of {name!r} depends on the velocities; V must be a function of q only")
    if ca.depends_on(D, q) and not ca.depends_on(D, dq):
        raise PlantDefinitionError(f"the dissipation D of {name!r} does not depend on dq; D is a Rayleigh "
                                   "function of the velocities (1/2 dq' B dq)")
    N = coriolis(M, q, dq) + ca.gradient(V, q) + ca.gradient(D, dq)
    if not b.is_zero():
        Jb = ca.jacobian(b, q)
        N = N + ca.mtimes(Jb - Jb.T, dq)
    if not c.is_zero():
        N = N - ca.gradient(c, q)
    return M, N, c


def _collect_params(params: Mapping[str, float] | None, exprs, q: ca.SX, dq: ca.SX,
                    names: Sequence[str]) -> tuple[ca.SX, list[float]]:
    if params is not None and not isinstance(params, Mapping):
        raise PlantDefinitionError(f"params must be a mapping name -> value, got {type(params).__name__}")
    params = dict(params or {})
    if not all(isinstance(k, str) and k.isidentifier() for k in params):
        raise PlantDefinitionError(f"parameter names must be identifiers, got {sorted(map(repr, params))}")
    reserved = set(names) | {f"d{nm}" for nm in names}
    if reserved & set(params):
        raise PlantDefinitionError(f"parameters {sorted(reserved & set(params))} are named like a coordinate or "
                                   "velocity; rename them")
    _check_values(params)
    coord = {s.element_hash() for s in ca.vertsplit(q)} | {s.element_hash() for s in ca.vertsplit(dq)}
    found: dict[str, ca.SX] = {}
    present = [ca.SX(e) for e in exprs if e is not None]
    for s in ca.symvar(ca.vertcat(*[ca.vec(e) for e in present])) if present else []:
        if s.element_hash() in coord:
            continue
        nm = str(s)
        if nm not in params:
            raise PlantDefinitionError(
                f"symbol {nm!r} appears in the model but is neither a coordinate nor a declared parameter; "
                f"add it to params={{'{nm}': value}} (or use the coordinate symbols q, dq themselves)")
        if nm in found and found[nm].element_hash() != s.element_hash():
            raise PlantDefinitionError(
                f"two different CasADi symbols are both named {nm!r}; create each parameter symbol once")
        found.setdefault(nm, s)
    unused = set(params) - set(found)
    if unused:
        log.info("declared parameters not used by the model: %s", sorted(unused))
    keys = sorted(found)
    syms = ca.vertcat(*[found[k] for k in keys]) if keys else ca.SX(0, 1)
    return syms, [float(params[k]) for k in keys]


def _sample(expr: ca.SX, q: ca.SX, psyms: ca.SX, pvals: list[float], k: int = 16) -> np.ndarray:
    f = ca.Function("chk", [q, psyms], [ca.vec(expr)]).map(k)
    Q = np.random.default_rng(7).uniform(-math.pi, math.pi, (k, q.numel()))
    P = np.tile(np.asarray(pvals, float).reshape(-1, 1), (1, k)) if len(pvals) else np.zeros((0, k))
    return np.abs(np.array(f(Q.T, P), dtype=float))


def _refuse_asymmetric(M: ca.SX, q: ca.SX, psyms: ca.SX, pvals: list[float], name: str) -> None:
    """Refuse M when samples find M - M' != 0 (a counterexample; M = M' is a sanity check of the model,
    nothing downstream relies on it)."""
    diff = M - M.T
    if diff.is_zero():
        return
    d = _sample(diff, q, psyms, pvals)
    s = _sample(M, q, psyms, pvals)
    if np.nanmax(d, initial=0.0) > 1e-9 * max(1e-300, float(np.nanmax(s, initial=0.0))) or np.isnan(d).any():
        raise InertiaError(f"M - M' of {name!r} is {float(np.nanmax(d)):.3e} at a sampled q; M must be symmetric "
                           "(write the rows of the Lagrangian, not a permuted form)")
