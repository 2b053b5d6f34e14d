"""The control law: memberships, PDC (11) and computed torque (9), as one CasADi function of x.

.. math::

    \\bar e = -\\Pi x,\\quad z = z(\\bar e),\\quad h_i = \\prod_j w^j_{i_j}(z)\\ (\\text{clamped to } [0, 1]),\\quad
    u = \\sum_{i=1}^r h_i F_i\\bar e,\\quad \\tau = G(x)u + o(x).

``status`` is 0 inside the certified region; otherwise a bit mask: bit 2k (2k+1) when
:math:`\\bar e_k` is below (above) the box, bit 2·2n when :math:`\\bar e^TP\\bar e > 1`.  It is computed
in integers (``int64``, exact for every plant lmict generates C for: 2·2n <= 62).  A negative status means
that nothing was computed that may be used, and then tau = 0:

* :data:`STATUS_NONFINITE_INPUT` (-1): an entry of x is NaN or infinite;
* :data:`STATUS_NONFINITE_LAW` (-2): x is finite, but tau, V or an (unclamped) membership w_j is not — a
  finite but huge state (say 1e308) overflows inside the law.  Every other value of the law reaches one
  of these through operations that keep NaN and infinity (only the clamps of the memberships and the
  selects of the removable singularities drop values), so tau is finite whenever the status is >= 0.

The generated C implements the same contract (``lmict.codegen`` checks the second claim on its
instruction list).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import ProblemSizeError
from ..text.matrices import format_matrix
from .result import Design

#: status of a state with a NaN or infinite entry (tau = 0)
STATUS_NONFINITE_INPUT = -1
#: status of a finite state for which tau, V or a membership is not finite inside the law (tau = 0)
STATUS_NONFINITE_LAW = -2
#: the status is an int64: the ellipsoid bit 2 * (2n) must stay below 63
MAX_STATUS_BIT = 62


def quadratic_form(P: np.ndarray, e: ca.SX) -> ca.SX:
    """:math:`\\bar e^TP\\bar e` of a symmetric P as :math:`\\sum_i e_i (P_{ii} e_i + \\sum_{j>i} 2P_{ij} e_j)`:
    n(n+1)/2 + n products instead of 2n², the form the generated C evaluates too.

    Parameters
    ----------
    P : (n, n) ndarray
        Symmetric (only its upper triangle is read).
    e : casadi.SX (n, 1)
        The error state :math:`\\bar e`.

    Returns
    -------
    casadi.SX (1, 1)
        :math:`\\bar e^TP\\bar e`.
    """
    n = P.shape[0]
    V = ca.SX(0)
    for i in range(n):
        row = float(P[i, i]) * e[i]
        for j in range(i + 1, n):
            row = row + (2.0 * float(P[i, j])) * e[j]
        V = V + e[i] * row if i else e[i] * row
    return V


def box_status(e: ca.SX, box, n: int) -> ca.SX:
    """The status bits of the box in symbols: bit 2k (2k+1) when :math:`\\bar e_k` is below (above) it, k < n.

    Parameters
    ----------
    e : casadi.SX (n, 1)
        The error state :math:`\\bar e` (at least ``n`` entries).
    box : Box
        The box; an infinite bound sets no bit.
    n : int
        The number of error coordinates that have status bits (the law passes all 2n).

    Returns
    -------
    casadi.SX (1, 1)
        :math:`\\sum_k 2^{2k}[\\bar e_k < lo_k] + 2^{2k+1}[\\bar e_k > hi_k]`.
    """
    status = ca.SX(0)
    for k in range(n):
        if np.isfinite(box.lower[k]):
            status = status + (2 ** (2 * k)) * (e[k] < box.lower[k])
        if np.isfinite(box.upper[k]):
            status = status + (2 ** (2 * k + 1)) * (e[k] > box.upper[k])
    return status


@dataclass(frozen=True, eq=False)
class Controller:
    """The certified computed-torque PDC controller that simulation and code generation consume."""

    design: Design

    @property
    def polytope(self):
        """The polytope the design was made on."""
        return self.design.polytope

    @property
    def sector(self):
        """The sector model (the nonlinearities z, A(z), B(z) and the box)."""
        return self.design.polytope.sector

    @property
    def inversion(self):
        """The partial inversion (8)-(10): the error state, :math:`\\Pi` and the computed torque (9)."""
        return self.design.polytope.sector.inversion

    @property
    def plant(self):
        """The plant."""
        return self.inversion.plant

    @property
    def nx(self) -> int:
        """The length 2n of the plant state :math:`x = [q; \\dot q]` (and of :math:`\\bar e`)."""
        return 2 * self.plant.n

    @property
    def nu(self) -> int:
        """The number m of inputs u (the actuated rows)."""
        return self.inversion.m

    @property
    def ellipsoid_bit(self) -> int:
        """The status bit set when :math:`\\bar e^TP\\bar e > 1`: bit 2 * 2n, above the 2 * 2n box bits."""
        return 2 * self.nx

    @cached_property
    def expressions(self) -> dict[str, ca.SX]:
        """Symbolic law in the plant state x: ebar, z, h, u, tau, V, status."""
        inv = self.inversion
        x = inv.x
        e = -ca.mtimes(ca.DM(inv.Pi), x)
        zf = self.sector.functions["z"]
        z = zf(e) if self.sector.p else ca.SX(0, 1)
        h = self.polytope.membership_expr(z, self.premises)
        w = self.memberships_unclamped(z)
        u = self.pdc(e, w)
        tau = ca.mtimes(inv.gain, u) + inv.offset
        P = np.asarray(self.design.P, float)
        V = quadratic_form(0.5 * (P + P.T), e)
        status = box_status(e, self.sector.box, self.nx) + (2 ** self.ellipsoid_bit) * (V > 1.0)
        return {"x": x, "ebar": e, "z": z, "w": w, "h": h, "u": u, "tau": tau, "V": V, "status": status}

    @property
    def premises(self) -> tuple[int, ...]:
        """The nonlinearities the memberships are formed over (the design's formulation; default all)."""
        f = self.design.formulation
        return tuple(range(self.sector.p)) if f is None else tuple(f.premises)

    def pdc(self, e: ca.SX, w: ca.SX) -> ca.SX:
        """(11) :math:`u = \\sum_i h_i F_i\\bar e` in its multilinear form: with the clamped memberships
        :math:`v_j` and :math:`h_i = \\prod_j (v_j \\text{ or } 1 - v_j)`,

        .. math::  u = \\sum_{S \\subseteq \\{1..p\\}} \\Big(\\prod_{j\\in S} v_j\\Big) G_S\\bar e,\\qquad
                   G_S = \\sum_i c_{iS} F_i,\\ c_{iS} \\in \\{0, \\pm 1\\},

        evaluated by Horner in each v_j: the same 2^p products :math:`G_S\\bar e` as the vertex form, without
        the 2^p (p - 1) products that form the h_i.  Equal to the vertex form up to rounding (the G_S are
        the exact integer combinations of the F_i, rounded once).

        Parameters
        ----------
        e : casadi.SX (2n, 1)
            The error state :math:`\\bar e`.
        w : casadi.SX (p, 1)
            The unclamped memberships :math:`w_0^j` of the premises (:meth:`memberships_unclamped`).

        Returns
        -------
        casadi.SX (m, 1)
            u of (11).
        """
        p = len(self.premises)
        F = [np.asarray(Fi, float) for Fi in self.design.F]
        if p == 0:
            return ca.mtimes(ca.DM(F[0]), e)
        v = [ca.fmin(ca.fmax(w[j], 0.0), 1.0) for j in range(p)]
        G = {}
        for S in itertools.product((0, 1), repeat=p):  # S[j] = 1: v_j in the monomial
            acc = [[Fraction(0)] * F[0].shape[1] for _ in range(F[0].shape[0])]
            for i, bits in enumerate(itertools.product((0, 1), repeat=p)):
                if any(b == 0 and not s_ for b, s_ in zip(bits, S, strict=True)):
                    continue
                sign = (-1) ** sum(1 for b, s_ in zip(bits, S, strict=True) if s_ and b)
                for r in range(F[i].shape[0]):
                    for c in range(F[i].shape[1]):
                        acc[r][c] += sign * Fraction(float(F[i][r, c]))
            G[S] = np.array([[float(x) for x in row] for row in acc])

        def horner(j: int, S: tuple[int, ...]) -> ca.SX:
            if j == p:
                return ca.mtimes(ca.DM(G[S]), e)
            return horner(j + 1, (*S, 0)) + v[j] * horner(j + 1, (*S, 1))

        return horner(0, ())

    def memberships_unclamped(self, z: ca.SX) -> ca.SX:
        """:math:`w_0^j = (z_j^1 - z_j)/(z_j^1 - z_j^0)` of the premises before the clamp to [0, 1], in the
        product form of :meth:`~lmict.symbolic.sector.polytope.Polytope.membership_expr` (the same nodes after CSE).

        Parameters
        ----------
        z : casadi.SX (p, 1)
            The nonlinearities :math:`z_j(\\bar e)`.

        Returns
        -------
        casadi.SX (len(premises), 1)
            :math:`w_0^j` of each premise (empty for a common gain).
        """
        prem = self.premises
        if not prem:
            return ca.SX(0, 1)
        lo, hi = self.polytope.z_lower, self.polytope.z_upper
        return ca.vertcat(*[(hi[j] - z[j]) * (1.0 / (hi[j] - lo[j])) for j in prem])

    @cached_property
    def function(self) -> ca.Function:
        """``law(x) -> (tau, u, h, z, V, status, w)`` (tau first: the closed loops use that output)."""
        ex = self.expressions
        return ca.Function(f"{self.plant.name}_law", [ex["x"]],
                           [ex["tau"], ex["u"], ex["h"], ex["z"], ex["V"], ex["status"], ex["w"]],
                           ["x"], ["tau", "u", "h", "z", "V", "status", "w"])

    @cached_property
    def tau_function(self) -> ca.Function:
        """``tau(x)`` alone (the fast path of the simulations)."""
        ex = self.expressions
        return ca.Function("tau_of_x", [ex["x"]], [ex["tau"]], ["x"], ["tau"])

    @property
    def dynamics(self) -> ca.Function:
        """``f(x, tau) -> xdot`` of the true plant with the torques on the split's rows."""
        return self.inversion.dynamics

    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Evaluate the law at states (k, 2n) (or one state).

        Returns tau, u, h, z, w, V and the integer status (module docstring).  Rows with a non-finite
        entry get status -1, rows where tau, V or a w_j is not finite status -2; both get tau = 0.

        Parameters
        ----------
        X : (k, 2n) or (2n,) ndarray
            Plant states :math:`[q; \\dot q]` in coordinate order.

        Returns
        -------
        dict of str to ndarray
            ``tau`` (k, m), ``u`` (k, m), ``h`` (k, r), ``z`` (k, p), ``w`` (k, len(premises)), ``V`` (k,) and
            ``status`` (k,) int64; one row each (no leading axis) for one state.
        """
        X = np.asarray(X, float)
        single = X.ndim == 1
        X2 = np.atleast_2d(X)
        k = X2.shape[0]
        finite = np.all(np.isfinite(X2), axis=1)
        Xs = np.where(finite[:, None], X2, 0.0)
        with np.errstate(all="ignore"):
            outs = self.function.map(k)(Xs.T)
        names = ["tau", "u", "h", "z", "V", "status", "w"]
        res = {nm: np.array(o, dtype=float).T for nm, o in zip(names, outs, strict=True)}
        res["V"] = res["V"].ravel()
        law_ok = (np.all(np.isfinite(res["tau"]), axis=1) & np.isfinite(res["V"])
                  & np.all(np.isfinite(res["w"]), axis=1))
        res["status"] = self.status_of(Xs, res["V"])
        res["status"][~law_ok] = STATUS_NONFINITE_LAW
        res["status"][~finite] = STATUS_NONFINITE_INPUT
        res["tau"][~(finite & law_ok)] = 0.0
        if single:
            return {kk: v[0] for kk, v in res.items()}
        return res

    def status_of(self, X: np.ndarray, V: np.ndarray) -> np.ndarray:
        """The status bits (int64) of finite states X (k, 2n) with :math:`V = \\bar e^TP\\bar e`: bit 2k (2k+1)
        when :math:`\\bar e_k` is below (above) the box, bit 2·2n when V > 1.

        Parameters
        ----------
        X : (k, 2n) ndarray
            Finite plant states.
        V : (k,) ndarray
            :math:`\\bar e^TP\\bar e` at those states.

        Returns
        -------
        (k,) ndarray of int64
            The status word of each state (0 inside the certified region).

        Raises
        ------
        ProblemSizeError
            2n > 31: the ellipsoid bit would not fit in an int64.
        """
        if self.ellipsoid_bit > MAX_STATUS_BIT:
            raise ProblemSizeError(f"{self.nx} states need status bit {self.ellipsoid_bit}; the status is an int64 "
                             f"(at most bit {MAX_STATUS_BIT}, 2n <= 31)")
        E = self.inversion.e_of_x(X)
        box = self.sector.box
        st = np.zeros(len(E), np.int64)
        for k in range(self.nx):
            st |= (E[:, k] < box.lower[k]).astype(np.int64) << (2 * k)
            st |= (E[:, k] > box.upper[k]).astype(np.int64) << (2 * k + 1)
        st |= (np.asarray(V) > 1.0).astype(np.int64) << self.ellipsoid_bit
        return st

    def tau(self, x: np.ndarray) -> np.ndarray:
        """Computed torque (9) with the PDC u (11) at state(s) x.

        Parameters
        ----------
        x : (k, 2n) or (2n,) ndarray
            Plant state(s).

        Returns
        -------
        ndarray
            tau (k, m), or (m,) for one state (N or N m per actuated row; 0 where the status is negative).
        """
        return self.evaluate(x)["tau"]

    def u(self, x: np.ndarray) -> np.ndarray:
        """The PDC input u of (11) at state(s) x.

        Parameters
        ----------
        x : (k, 2n) or (2n,) ndarray
            Plant state(s).

        Returns
        -------
        ndarray
            u (k, m), or (m,) for one state.
        """
        return self.evaluate(x)["u"]

    def inside(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(in box, in certified ellipsoid) for state(s) x.

        Parameters
        ----------
        x : (k, 2n) or (2n,) ndarray
            Plant state(s).

        Returns
        -------
        in_box : (k,) ndarray of bool
            :math:`\\bar e` inside the box.
        in_ellipsoid : (k,) ndarray of bool
            :math:`\\bar e^TP\\bar e \\le 1`.
        """
        e = self.inversion.e_of_x(np.atleast_2d(np.asarray(x, float)))
        in_box = self.sector.box.contains(e)
        V = np.einsum("ki,ij,kj->k", e, self.design.P, e)
        return in_box, V <= 1.0

    def __str__(self) -> str:
        d = self.design
        out = [f"Controller for {self.plant.name!r}: x = {list(self.plant.names)} + velocities, "
               f"r = {self.polytope.r} PDC gains, certified = {d.certificate.certified}"]
        for i, F in enumerate(d.F, start=1):
            out.append(format_matrix(f"F_{i}", F, 8))
        return "\n".join(out)
