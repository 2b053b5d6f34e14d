"""Stage 2: partial model inversion through the available torques, equations (8)–(10).

With actuated rows ``a``, unactuated rows ``u``, commanded columns ``c`` (q1) and the rest ``r`` (q2),

.. math::

    M_{11} = M[a, c],\\; M_{12} = M[a, r],\\; M_{21} = M[u, c],\\; M_{22} = M[u, r],\\;
    N_1 = N[a],\\; N_2 = N[u],

so that (8) reads :math:`M_{11}\\ddot q_1 + M_{12}\\ddot q_2 + N_1 = \\tau`,
:math:`M_{21}\\ddot q_1 + M_{22}\\ddot q_2 + N_2 = 0`.  For stabilization (:math:`q_d \\equiv 0`)
the error is :math:`e = -q` and, choosing :math:`u = \\ddot e_1`,

.. math::

    \\tau = (M_{12}M_{22}^{-1}M_{21} - M_{11})\\,u + N_1 - M_{12}M_{22}^{-1}N_2 \\qquad (9)

    \\ddot e_1 = u, \\qquad \\ddot e_2 = M_{22}^{-1}(N_2 - M_{21}u) \\qquad (10)

in the error state :math:`\\bar e = [e_1; e_2; \\dot e_1; \\dot e_2]`.  Non-collocated splits
(``c`` != ``a``, as the paper's cart-pole) and collocated ones (``c`` == ``a``, where M22 is a
principal block of M) are both allowed.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import CouplingSingularError, EquilibriumError, SplitError
from ..intervals.enclosure import IntervalProgram
from ..model.plant import Plant
from ..problem.definition import Split
from ..text.matrices import format_matrix

log = logging.getLogger(__name__)


def sym_inverse(A: ca.SX) -> ca.SX:
    """Symbolic inverse of a small square SX matrix (1/a for 1 x 1, cofactors up to 3 x 3).

    Parameters
    ----------
    A : casadi.SX (k, k)
        The matrix (M22 of (8), say); its inverse must exist where it is used.

    Returns
    -------
    casadi.SX (k, k)
        :math:`A^{-1}`: 1/a, the adjugate over the determinant (k <= 3), or a symbolic linear solve (k > 3).
    """
    k = A.size1()
    if k == 1:
        return 1 / A
    if k <= 3:
        return ca.inv_minor(A)
    return ca.solve(A, ca.SX.eye(k))


@dataclass(frozen=True, eq=False)
class Inversion:
    """The partial inversion of a plant: blocks of (8), torque map (9), error system (10).

    All expressions carry the plant's numeric parameter values.

    Attributes
    ----------
    rows_a, rows_u : tuple of int
        Actuated and unactuated rows of (5).
    cols_c, cols_r : tuple of int
        Commanded coordinates q1 and the rest q2.
    x : casadi.SX
        Plant state :math:`x = [q; \\dot q]` (2n symbols, coordinate order).
    ebar : casadi.SX
        Error state :math:`\\bar e = [e_1; e_2; \\dot e_1; \\dot e_2]`, symbols ``e_<name>``, ``de_<name>``.
    perm : tuple of int
        :math:`\\bar e_k = -x_{perm[k]}`.
    M11, M12, M21, M22, N1, N2 : casadi.SX
        Blocks of (8) as functions of ``x``.
    gain, offset : casadi.SX
        :math:`\\tau = \\mathrm{gain}(x)\\,u + \\mathrm{offset}(x)`, equation (9).
    phi : casadi.SX
        :math:`M_{22}^{-1}N_2` as a function of :math:`\\bar e` (the nonlinear part of (10)).
    B4 : casadi.SX
        :math:`-M_{22}^{-1}M_{21}` as a function of :math:`\\bar e`.
    """

    plant: Plant
    split: Split
    rows_a: tuple[int, ...]
    rows_u: tuple[int, ...]
    cols_c: tuple[int, ...]
    cols_r: tuple[int, ...]
    x: ca.SX
    ebar: ca.SX
    u: ca.SX
    state_names: tuple[str, ...]
    perm: tuple[int, ...]
    M11: ca.SX
    M12: ca.SX
    M21: ca.SX
    M22: ca.SX
    N1: ca.SX
    N2: ca.SX
    gain: ca.SX
    offset: ca.SX
    phi: ca.SX
    B4: ca.SX
    #: tracking (:mod:`lmict.symbolic.tracking.design`): the reference symbols :math:`\rho = [q_d; \dot q_d;
    #: \ddot q_{1d}]` the error system also depends on (empty for stabilization, :math:`q_d \equiv 0`)
    ref: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    ref_names: tuple[str, ...] = ()

    @property
    def tracking(self) -> bool:
        """True when the error system depends on a reference (:attr:`ref` not empty)."""
        return self.ref.numel() > 0

    @property
    def variables(self) -> ca.SX:
        """What the sector model depends on: :math:`\bar e`, then the reference :math:`\rho` when tracking."""
        return ca.vertcat(self.ebar, self.ref) if self.tracking else self.ebar

    @property
    def variable_names(self) -> tuple[str, ...]:
        """Names of :attr:`variables`: the error state's, then the reference's when tracking."""
        return self.state_names + self.ref_names

    @property
    def n(self) -> int:
        """Number of generalized coordinates of the plant."""
        return self.plant.n

    @property
    def m(self) -> int:
        """Number of actuated rows used by the split."""
        return len(self.rows_a)

    @property
    def torque_names(self) -> tuple[str, ...]:
        """Names of the coordinates the torques tau act on (the actuated rows, in order)."""
        return tuple(self.plant.names[i] for i in self.rows_a)

    @property
    def collocated(self) -> bool:
        """True when the commanded coordinates are the actuated ones."""
        return set(self.cols_c) == set(self.rows_a)

    @property
    def Pi(self) -> np.ndarray:
        """Permutation matrix with :math:`\\bar e = -\\Pi x`."""
        P = np.zeros((2 * self.n, 2 * self.n))
        for k, j in enumerate(self.perm):
            P[k, j] = 1.0
        return P

    def e(self, name: str) -> ca.SX:
        """The error coordinate called ``name`` (one of :attr:`state_names`, e.g. ``"e_theta"``,
        ``"de_theta"``): how a user factorization refers to the coordinates by the plant's names.

        Parameters
        ----------
        name : str
            ``e_<coordinate>`` or ``de_<coordinate>``.

        Returns
        -------
        casadi.SX (1, 1)
            The symbol of :attr:`ebar` of that name.

        Raises
        ------
        SplitError
            ``name`` is not one of :attr:`state_names`.
        """
        if name not in self.state_names:
            raise SplitError(f"no error coordinate {name!r} in {self.plant.name!r}; the coordinates are "
                             f"{', '.join(self.state_names)}")
        return self.ebar[self.state_names.index(name)]

    def x_of_e(self, ebar: ca.SX | np.ndarray):
        """Plant state from the error state: :math:`x = -\\Pi^T\\bar e` (:math:`x = x_d - \\Pi^T\\bar e`
        in symbols when tracking, with :math:`x_d` the first 2n reference symbols).

        Parameters
        ----------
        ebar : casadi.SX (2n, 1) or array_like (..., 2n)
            The error state, symbolic or numeric (numeric: points along the last axis, stabilization only).

        Returns
        -------
        casadi.SX (2n, 1) or ndarray (..., 2n)
            The plant state x = [q; dq], in coordinate order.
        """
        if isinstance(ebar, ca.SX):
            x = -ca.mtimes(ca.DM(self.Pi.T), ebar)
            return self.ref[:2 * self.n] + x if self.tracking else x
        return -(np.asarray(ebar, float) @ self.Pi)

    def e_of_x(self, x: np.ndarray) -> np.ndarray:
        """Error state from plant state(s) (last axis).

        Parameters
        ----------
        x : array_like (..., 2n)
            Plant states [q; dq], coordinate order.

        Returns
        -------
        ndarray (..., 2n)
            :math:`\\bar e = -\\Pi x`, in error-state order (:attr:`state_names`).
        """
        return -(np.asarray(x, float) @ self.Pi.T)

    def to_e(self, expr: ca.SX) -> ca.SX:
        """Rewrite an expression in x as an expression in :math:`\\bar e`.

        Parameters
        ----------
        expr : casadi.SX
            An expression of the plant state :attr:`x` (and the parameters' values).

        Returns
        -------
        casadi.SX
            The same expression with :math:`x = -\\Pi^T\\bar e` (plus :math:`x_d` when tracking), same shape.
        """
        return ca.substitute(expr, self.x, self.x_of_e(self.ebar))

    @property
    def drift(self) -> ca.SX:
        """:math:`f(\\bar e)` of (10): :math:`[\\dot e_1; \\dot e_2; 0; M_{22}^{-1}N_2]`."""
        n, m = self.n, self.m
        return ca.vertcat(self.ebar[n:2 * n], ca.SX.zeros(m, 1), self.phi)

    @property
    def input_map(self) -> ca.SX:
        """:math:`g(\\bar e)` of (10): :math:`[0; 0; I; -M_{22}^{-1}M_{21}]`."""
        n, m = self.n, self.m
        return ca.vertcat(ca.SX.zeros(n, m), ca.SX.eye(m), self.B4)

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """CasADi functions: ``tau(x, u)`` (9), ``ebar_dot(ebar, u)`` (10), ``gain(x)``, ``offset(x)``, ``M22(x)``."""
        tau = ca.mtimes(self.gain, self.u) + self.offset
        edot = self.drift + ca.mtimes(self.input_map, self.u)
        if self.tracking:       # the torque also reads the reference (its feed-forward part is in the offset)
            return {"tau": ca.Function("tau", [self.x, self.u, self.ref], [tau], ["x", "u", "ref"], ["tau"]),
                    "ebar_dot": ca.Function("ebar_dot", [self.variables, self.u], [edot], ["ebar", "u"],
                                            ["ebar_dot"]),
                    "gain": ca.Function("gain", [self.x], [self.gain], ["x"], ["gain"]),
                    "offset": ca.Function("offset", [self.x, self.ref], [self.offset], ["x", "ref"], ["offset"]),
                    "M22": ca.Function("M22", [self.x], [self.M22], ["x"], ["M22"])}
        return {"tau": ca.Function("tau", [self.x, self.u], [tau], ["x", "u"], ["tau"]),
                "ebar_dot": ca.Function("ebar_dot", [self.ebar, self.u], [edot], ["ebar", "u"], ["ebar_dot"]),
                "gain": ca.Function("gain", [self.x], [self.gain], ["x"], ["gain"]),
                "offset": ca.Function("offset", [self.x], [self.offset], ["x"], ["offset"]),
                "M22": ca.Function("M22", [self.x], [self.M22], ["x"], ["M22"])}

    @property
    def dynamics(self) -> ca.Function:
        """``f(x, tau) -> xdot`` of the true plant, torques on the split's actuated rows."""
        return self.plant.dynamics_function(self.rows_a)

    def tau(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Evaluate (9): the torque that makes :math:`\\ddot e_1 = u`.

        Parameters
        ----------
        x : array_like (2n,)
            The plant state [q; dq].
        u : array_like (m,)
            The commanded accelerations of q1.

        Returns
        -------
        (m,) ndarray
            :math:`\\tau = \\mathrm{gain}(x)u + \\mathrm{offset}(x)` on the split's actuated rows.
        """
        return np.array(self.functions["tau"](np.asarray(x, float), np.asarray(u, float)), dtype=float).ravel()

    def ebar_dot(self, ebar: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Evaluate the error dynamics (10).

        Parameters
        ----------
        ebar : array_like (2n,)
            The error state (followed by the reference values when tracking).
        u : array_like (m,)
            The commanded accelerations.

        Returns
        -------
        (2n,) ndarray
            :math:`\\dot{\\bar e} = f(\\bar e) + g(\\bar e)u`.
        """
        return np.array(self.functions["ebar_dot"](np.asarray(ebar, float), np.asarray(u, float)),
                        dtype=float).ravel()

    def __str__(self) -> str:
        p = self.plant
        nm = p.names
        out = [f"Partial inversion of {p.name!r} ({'collocated' if self.collocated else 'non-collocated'}):",
               f"  actuated rows a = {[nm[i] for i in self.rows_a]}, unactuated rows = {[nm[i] for i in self.rows_u]}",
               f"  commanded q1 = {[nm[i] for i in self.cols_c]}, rest q2 = {[nm[i] for i in self.cols_r]}",
               f"  error state ebar = {list(self.state_names)}  (ebar = -Pi x)"]
        dq = [p.dq[i] for i in range(p.n)]
        for name in ("M11", "M12", "M21", "M22", "N1", "N2"):
            out.append(format_matrix(name, getattr(self, name), velocities=dq))
        out.append("(9)  tau = gain(x) u + offset(x) with")
        out.append(format_matrix("gain = M12 M22^-1 M21 - M11", self.gain, velocities=dq))
        out.append(format_matrix("offset = N1 - M12 M22^-1 N2", self.offset, velocities=dq))
        out.append("(10) d/dt ebar = f(ebar) + g(ebar) u with")
        de = [self.ebar[i] for i in range(self.n, 2 * self.n)]
        out.append(format_matrix("f", self.drift, velocities=de))
        out.append(format_matrix("g", self.input_map, velocities=de))
        return "\n".join(out)


def _check_equilibrium(plant: Plant, phi: ca.SX, ebar: ca.SX) -> None:
    """:math:`M_{22}^{-1}N_2` must vanish at the origin *exactly*: the factorization of (10) has no constant
    term.  Decided by constant folding, else by a 256-bit ball evaluation (which either proves 0 is
    excluded, or is exact)."""
    phi0 = ca.substitute(phi, ebar, ca.SX.zeros(ebar.numel()))
    if all(phi0[i].is_zero() for i in range(phi0.numel())):
        return
    balls = IntervalProgram.from_function(ca.Function("phi0", [ca.SX.sym("none", 0)], [phi0])).evaluate_arb([])
    bad = [(i, b) for i, b in enumerate(balls) if not (b.is_exact() and b.is_zero())]
    if bad:
        i, b = bad[0]
        verdict = "is not 0" if not b.contains(0) else "cannot be shown to be exactly 0"
        raise EquilibriumError(
            f"M22^-1 N2 of {plant.name!r} at the origin (row {i}) {verdict} ({b}): q = 0 is not an exact "
            "equilibrium of the unactuated rows. Shift the coordinates so the target posture is q = 0.")


def partial_inversion(plant: Plant, split: Split) -> Inversion:
    """Split (5) into (8) and form the torque map (9) and the error system (10).

    Parameters
    ----------
    plant : Plant
        The model (5).
    split : Split
        The actuated rows used and the commanded coordinates q1.

    Returns
    -------
    Inversion
        The blocks of (8), the torque map (9) and the error system (10), with the parameter values.

    Raises
    ------
    CouplingSingularError
        M22 is singular at the origin (the split cannot command q1 through the actuated rows).
    EquilibriumError
        :math:`M_{22}^{-1}N_2` does not vanish at the origin: the origin is not an equilibrium.
    """
    n = plant.n
    a, c = split.rows(plant)
    u_rows = tuple(i for i in range(n) if i not in a)
    r = tuple(j for j in range(n) if j not in c)
    x = ca.vertcat(plant.q, plant.dq)
    M = plant.numeric(plant.M_expr)
    N = plant.numeric(plant.N_expr)

    def blk(rows, cols):
        return M[list(rows), list(cols)]

    M11, M12, M21, M22 = blk(a, c), blk(a, r), blk(u_rows, c), blk(u_rows, r)
    N1, N2 = N[list(a)], N[list(u_rows)]
    perm = tuple(list(c) + list(r) + [n + j for j in c] + [n + j for j in r])
    names = tuple([f"e_{plant.names[j]}" for j in perm[:n]] + [f"de_{plant.names[j - n]}" for j in perm[n:]])
    ebar = ca.vertcat(*[ca.SX.sym(s) for s in names])
    u = ca.SX.sym("u", len(a))

    M22_0 = np.array(ca.Function("M22", [x], [M22])(np.zeros(2 * n)), dtype=float)
    if abs(np.linalg.det(M22_0)) <= 1e-12 * max(1.0, np.abs(M22_0).max()) ** M22_0.shape[0]:
        raise CouplingSingularError(
            f"M22 = M[{[plant.names[i] for i in u_rows]}, {[plant.names[j] for j in r]}] of {plant.name!r} is "
            f"singular at the origin (det = {np.linalg.det(M22_0):.3e}); the unactuated rows do not see the "
            "non-commanded coordinates. Choose other commanded coordinates (e.g. collocated: commanded = actuated)."
        )
    M22i = sym_inverse(M22)
    gain = ca.mtimes([M12, M22i, M21]) - M11
    offset = N1 - ca.mtimes([M12, M22i, N2])
    P = np.zeros((2 * n, 2 * n))
    for k, j in enumerate(perm):
        P[k, j] = 1.0
    x_of_e = -ca.mtimes(ca.DM(P.T), ebar)
    phi = ca.substitute(ca.mtimes(M22i, N2), x, x_of_e)
    B4 = ca.substitute(-ca.mtimes(M22i, M21), x, x_of_e)
    _check_equilibrium(plant, phi, ebar)
    inv = Inversion(plant=plant, split=split, rows_a=a, rows_u=u_rows, cols_c=c, cols_r=r, x=x, ebar=ebar, u=u,
                    state_names=names, perm=perm, M11=M11, M12=M12, M21=M21, M22=M22, N1=N1, N2=N2,
                    gain=gain, offset=offset, phi=phi, B4=B4)
    log.debug("partial inversion of %s: a=%s c=%s", plant.name, a, c)
    return inv
