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
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from ..base.units import UnitTable
from ..errors import InertiaError, LmictError, PlantDefinitionError, SplitError
from ..expr.trig import normalize as trig_normalize
from ..text.matrices import format_matrix
from .coordinates import Index, resolve_coordinates
from .equilibrium import about as _about
from .lagrange import euler_lagrange
from .urdf import STANDARD_GRAVITY, read_urdf
from .validation import check_coordinates, check_values, collect_params, refuse_asymmetric

log = logging.getLogger(__name__)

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

        Parameters
        ----------
        q, dq : casadi.SX (n, 1)
            The generalized coordinates and velocities: 2n distinct symbols, n >= 2.
        T : casadi.SX (1, 1)
            Kinetic energy, :math:`\\tfrac12\\dot q^T M(q)\\dot q` (plus terms linear in or free of dq).
        V : casadi.SX (1, 1)
            Potential energy, a function of q and the parameters only.
        dissipation : casadi.SX (1, 1), optional
            The Rayleigh function D, e.g. :math:`\\tfrac12 b\\dot q_j^2` (its gradient in dq enters N);
            None: no dissipation.
        actuated : sequence of int or str
            The rows of (5) that carry an actuator (:math:`\\bar E`), as coordinate names or indices; at
            least one.
        params : mapping of str to float, optional
            Value of every parameter symbol the expressions use (an identifier, not named like a coordinate
            or ``d<coordinate>``); symbols stay symbols in M and N, so :meth:`with_params` reuses the
            derivation.  None: no parameters.
        names : sequence of str, optional
            The coordinate names (ASCII identifiers, n distinct; velocities are ``d<name>``); default the
            names of the symbols in ``q``.
        name : str
            The plant's name, an identifier (the default C prefix).
        units : mapping of str to str, optional
            Coordinate name -> unit (``"m"``, ``"rad"``), for the printouts; unnamed coordinates get ``""``.
        source : str
            Where the model comes from (a citation, a file), printed with the plant.
        normalize : bool
            Bring the expressions to the canonical trigonometric form of :mod:`lmict.symbolic.expr.trig`
            (exact); the forms as given are kept for the simulated true plant (``M_given``, ``N_given``).

        Returns
        -------
        Plant
            The plant with :math:`M = \\partial^2 T/\\partial\\dot q^2` and N of (1)/(5), coordinates renamed to
            ``names``, and the energy H (Jacobi integral) for energy checks.

        Raises
        ------
        KineticEnergyError
            T is not a quadratic form in ``dq``.
        PlantDefinitionError, SplitError, InertiaError
            On malformed input; see :meth:`from_equations`.
        """
        q, dq, names_t = check_coordinates(q, dq, names)
        for label, expr in (("T", T), ("V", V), ("dissipation", dissipation)):
            if expr is not None and not (isinstance(expr, ca.SX) and expr.is_scalar()):
                raise PlantDefinitionError(f"{label} must be a scalar casadi.SX expression, got {type(expr).__name__}")
        D = dissipation if dissipation is not None else ca.SX(0)
        psyms, pvals = collect_params(params, (T, V, D), q, dq, names_t)
        given = euler_lagrange(T, V, D, q, dq, name)[:2] if normalize else (None, None)
        if normalize:
            T, V, D = (trig_normalize(e) for e in (T, V, D))
        M, N, c = euler_lagrange(T, V, D, q, dq, name)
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

        Parameters
        ----------
        q, dq : casadi.SX (n, 1)
            The generalized coordinates and velocities: 2n distinct symbols, n >= 2.
        M : casadi.SX (n, n)
            The inertia matrix, symmetric, a function of q (and the parameters) only.
        N : casadi.SX (n, 1) or (1, n)
            Coriolis, gravity and dissipation terms of (1), reshaped to a column.
        actuated, params, names, name, units, source, normalize
            As in :meth:`from_lagrangian`.

        Returns
        -------
        Plant
            The plant; it has no energies (T, V, D, H are None).

        Raises
        ------
        PlantDefinitionError
            q, dq, the names, the parameters or N are malformed, or M and N are not CasADi expressions.
        InertiaError
            M is not n x n, not symmetric, depends on dq, or is not positive definite at a sampled point.
        """
        q, dq, names_t = check_coordinates(q, dq, names)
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
        psyms, pvals = collect_params(params, (M, N), q, dq, names_t)
        given = (M, N) if normalize else (None, None)
        if normalize:
            M, N = trig_normalize(M), trig_normalize(N)
        refuse_asymmetric(M, q, psyms, pvals, name)
        return cls._build(name, q, dq, M, N, actuated, names_t, psyms, pvals, (None, None, None, None), units, source,
                          given)

    @classmethod
    def from_urdf(cls, path: os.PathLike | str, *, actuated: Sequence[str],
                  gravity: Sequence[float] = STANDARD_GRAVITY, name: str | None = None,
                  friction: str = "refuse") -> Plant:
        """A plant from a URDF robot description: the Lagrangian that :func:`lmict.symbolic.model.urdf.read_urdf`
        builds of the tree (conventions: that module's docstring), derived by :meth:`from_lagrangian`.

        Parameters
        ----------
        path : str or os.PathLike
            The URDF file (at most :data:`lmict.symbolic.model.urdf.MAX_BYTES`; no DTD, no entities).
        actuated : sequence of str
            Names of the joints that carry an actuator (the rows of :math:`\\bar E`).
        gravity : three floats
            The gravity vector in the world (root link) frame, m/s^2; its norm becomes the parameter ``g``.
        name : str, optional
            The plant's name (an identifier); default the ``<robot name>``, made an identifier.
        friction : {"refuse", "ignore"}
            What to do with a nonzero ``<dynamics friction>`` (Coulomb friction, not modelled): refuse the
            file, or drop the friction (logged) and keep the viscous damping.

        Returns
        -------
        Plant
            Coordinates = the movable joints in file order, parameters ``m_<link>``, ``b_<joint>``, ``g``.

        Raises
        ------
        PlantDefinitionError
            The file is unreadable, too large, not well-formed, has a DTD or entities, or describes no model
            lmict reads (the message names the file and the element); or the arguments are malformed.
        ProblemSizeError
            More movable joints than :data:`lmict.symbolic.model.urdf.MAX_MOVABLE`.
        LmictError
            Any refusal of :meth:`from_lagrangian` (e.g. a singular M), of the same class, prefixed with
            the file.
        """
        model = read_urdf(path, actuated=actuated, gravity=gravity, name=name, friction=friction)
        try:
            return cls.from_lagrangian(model.q, model.dq, model.T, model.V, dissipation=model.D,
                                       actuated=list(model.actuated), params=model.params, names=list(model.names),
                                       name=model.name, units=model.units, source=model.source)
        except LmictError as err:
            raise type(err)(f"{model.where}: {err}") from err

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
        """Substitute the parameter values into an expression.

        Parameters
        ----------
        expr : casadi.SX
            Any expression of the plant's symbols (q, dq and the parameters).

        Returns
        -------
        casadi.SX
            ``expr`` with every parameter symbol replaced by its value in :attr:`params` (same shape).
        """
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
        """``f(x, tau) -> xdot`` of (5): :math:`[\\dot q;\\ M^{-1}(B\\tau - N)]`, torques on ``actuated`` rows.

        Parameters
        ----------
        actuated : sequence of int, optional
            The rows the inputs tau act on (indices into q); None: the plant's actuated rows.

        Returns
        -------
        casadi.Function
            ``f(x (2n, 1), tau (len(actuated), 1)) -> xdot (2n, 1)``, with the parameter values and the M, N
            the user wrote (cached per row tuple).
        """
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
        """Inertia matrix at ``q``: numpy (n, n), symmetric, coordinate order.

        Parameters
        ----------
        q : sequence of float
            The coordinates, (n,), in their units (rad, m).

        Returns
        -------
        (n, n) ndarray
            M(q) with the parameter values.
        """
        return np.array(self.M_function(np.asarray(q, float)), dtype=float)

    def N(self, q: Sequence[float], dq: Sequence[float]) -> np.ndarray:
        """Coriolis + gravity + dissipation vector at (q, dq): numpy (n,).

        Parameters
        ----------
        q, dq : sequence of float
            The coordinates and velocities, (n,) each.

        Returns
        -------
        (n,) ndarray
            N(q, dq) with the parameter values, in the units of the generalized forces (N, N m).
        """
        return np.array(self.N_function(np.asarray(q, float), np.asarray(dq, float)), dtype=float).ravel()

    def energy(self, q: Sequence[float], dq: Sequence[float]) -> float:
        """Total energy (the Jacobi integral; T + V for the usual quadratic T).

        Parameters
        ----------
        q, dq : sequence of float
            The coordinates and velocities, (n,) each.

        Returns
        -------
        float
            H(q, dq), in J; only the kinetic part :math:`\\tfrac12\\dot q^TM\\dot q` for a plant from equations.
        """
        return float(self.energy_function(np.asarray(q, float), np.asarray(dq, float)))

    def forward_dynamics(self, q: Sequence[float], dq: Sequence[float], tau: Sequence[float]) -> np.ndarray:
        """Solve (5) for the accelerations: :math:`\\ddot q = M^{-1}(B_a\\tau - N)`.

        Parameters
        ----------
        q, dq : sequence of float
            The coordinates and velocities, (n,) each.
        tau : sequence of float
            The generalized forces on the actuated rows, (m,), in plant order.

        Returns
        -------
        (n,) ndarray
            The accelerations :math:`\\ddot q`.
        """
        rhs = self.input_matrix @ np.asarray(tau, float).ravel() - self.N(q, dq)
        return np.linalg.solve(self.M(q), rhs)

    def with_params(self, **values: float) -> Plant:
        """A copy with some parameter values changed (the derivation is reused).

        Parameters
        ----------
        **values : float
            Parameter name -> new value (a real number; names from :attr:`params`).

        Returns
        -------
        Plant
            The same M, N expressions with the new values, its inertia re-checked.

        Raises
        ------
        PlantDefinitionError
            A name is not a parameter of the plant, or a value is not a finite real number.
        InertiaError
            M is not positive definite at a sampled point with the new values.
        """
        unknown = set(values) - set(self.params)
        if unknown:
            raise PlantDefinitionError(f"unknown parameters {sorted(unknown)}; {self.name!r} has {list(self.params)}")
        new = {**self.params, **values}
        check_values(new)
        plant = Plant(name=self.name, q=self.q, dq=self.dq, M_expr=self.M_expr, N_expr=self.N_expr,
                      actuated=self.actuated, names=self.names, params={k: float(v) for k, v in new.items()},
                      param_syms=self.param_syms, T=self.T, V=self.V, D=self.D, H=self.H, units=self.units,
                      source=self.source, M_given=self.M_given, N_given=self.N_given,
                      equilibrium=self.equilibrium, equilibrium_text=self.equilibrium_text)
        plant._check_inertia()
        return plant

    def about(self, equilibrium: Mapping[str, str | float]) -> Plant:
        """The plant in deviations from an equilibrium, ``{joint: "pi" | "-pi/2" | number}``
        (:func:`lmict.symbolic.model.equilibrium.about`).

        Parameters
        ----------
        equilibrium : mapping of str to str or float
            Joint name -> :math:`q^*_j` (joints not named stay at 0).

        Returns
        -------
        Plant
            :math:`\\tilde M(\\tilde q) = M(q^* + \\tilde q)`, :math:`\\tilde N` likewise, exact.

        Raises
        ------
        EquilibriumError
            The unactuated rows of :math:`N(q^*, 0)` are not exactly 0, or the plant is already shifted.
        PlantDefinitionError, SplitError
            An unreadable value or an unknown joint.
        """
        return _about(self, equilibrium)

    def with_damping(self, damping: Mapping[str, float] | float) -> Plant:
        """A copy with viscous damping :math:`b_j\\dot q_j` added to row j of N, i.e. the Rayleigh dissipation
        :math:`D \\mathrel{+}= \\tfrac12\\sum_j b_j\\dot q_j^2`; ``damping`` maps coordinate names to b_j >= 0 (or
        one b for every coordinate).  Each b_j is a parameter ``b_<name>`` (varied by :meth:`with_params`).

        Parameters
        ----------
        damping : mapping of str to float, or float
            Coordinate name -> b_j >= 0 (N s/m or N m s/rad), or one b for every coordinate.

        Returns
        -------
        Plant
            The plant with :math:`b_j\\dot q_j` added to row j of N (and of the user's N), D extended when
            the plant has energies.

        Raises
        ------
        PlantDefinitionError
            ``damping`` is neither a mapping nor a number, a value is negative or not finite, or a parameter
            ``b_<name>`` already exists.
        SplitError
            A name is not a coordinate.
        """
        if isinstance(damping, numbers.Real) and not isinstance(damping, bool):
            damping = dict.fromkeys(self.names, float(damping))
        if not isinstance(damping, Mapping):
            raise PlantDefinitionError(f"damping of {self.name!r}: give {{coordinate: b}} or one number, "
                                       f"got {damping!r}")
        idx = resolve_coordinates(list(damping), self.names, "damping")
        check_values({f"b_{k}": v for k, v in damping.items()})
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
                      equilibrium=self.equilibrium, equilibrium_text=self.equilibrium_text)
        plant._check_inertia()
        return plant

    def fingerprint(self) -> str:
        """A text that changes when the model changes: names, actuated rows, parameters, M and N.

        Returns
        -------
        str
            Lines of the name, names, actuated rows, sorted parameters, M and N (and the equilibrium, if any):
            what a design file compares to tell whether it was made for this plant.
        """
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
