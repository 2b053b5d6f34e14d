"""The control law: memberships, PDC (11) and computed torque (9), as one CasADi function of x.

.. math::

    \\bar e = -\\Pi x,\\quad z = z(\\bar e),\\quad h_i = \\prod_j w^j_{i_j}(z)\\ (\\text{clamped to } [0, 1]),\\quad
    u = \\sum_{i=1}^r h_i F_i\\bar e,\\quad \\tau = G(x)u + o(x).

``status`` is 0 inside the certified region; otherwise a bit mask: bit 2k (2k+1) when
:math:`\\bar e_k` is below (above) the box, bit 2·2n when :math:`\\bar e^TP\\bar e > 1`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from .design import Design
from .fmt import format_matrix


@dataclass(frozen=True, eq=False)
class Controller:
    """The certified computed-torque PDC controller that simulation and code generation consume."""

    design: Design

    @property
    def polytope(self):
        return self.design.polytope

    @property
    def sector(self):
        return self.design.polytope.sector

    @property
    def inversion(self):
        return self.design.polytope.sector.inversion

    @property
    def plant(self):
        return self.inversion.plant

    @property
    def nx(self) -> int:
        return 2 * self.plant.n

    @property
    def nu(self) -> int:
        return self.inversion.m

    @property
    def ellipsoid_bit(self) -> int:
        return 2 * self.nx

    @cached_property
    def expressions(self) -> dict[str, ca.SX]:
        """Symbolic law in the plant state x: ebar, z, h, u, tau, V, status."""
        inv = self.inversion
        x = inv.x
        e = -ca.mtimes(ca.DM(inv.Pi), x)
        zf = self.sector.functions["z"]
        z = zf(e) if self.sector.p else ca.SX(0, 1)
        f = self.design.formulation
        h = self.polytope.membership_expr(z, None if f is None else f.premises)
        u = ca.SX.zeros(self.nu, 1)
        for i, F in enumerate(self.design.F):
            u = u + h[i] * ca.mtimes(ca.DM(F), e)
        tau = ca.mtimes(inv.gain, u) + inv.offset
        V = ca.mtimes([e.T, ca.DM(self.design.P), e])
        box = self.sector.box
        status = ca.SX(0)
        for k in range(self.nx):
            if np.isfinite(box.lower[k]):
                status = status + (2 ** (2 * k)) * (e[k] < box.lower[k])
            if np.isfinite(box.upper[k]):
                status = status + (2 ** (2 * k + 1)) * (e[k] > box.upper[k])
        status = status + (2 ** self.ellipsoid_bit) * (V > 1.0)
        return {"x": x, "ebar": e, "z": z, "h": h, "u": u, "tau": tau, "V": V, "status": status}

    @cached_property
    def function(self) -> ca.Function:
        """``law(x) -> (tau, u, h, z, V, status)``."""
        ex = self.expressions
        return ca.Function(f"{self.plant.name}_law", [ex["x"]],
                           [ex["tau"], ex["u"], ex["h"], ex["z"], ex["V"], ex["status"]],
                           ["x"], ["tau", "u", "h", "z", "V", "status"])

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
        """Evaluate the law at states (k, 2n) (or one state); non-finite rows get tau = 0, status = -1."""
        X = np.asarray(X, float)
        single = X.ndim == 1
        X2 = np.atleast_2d(X)
        k = X2.shape[0]
        finite = np.all(np.isfinite(X2), axis=1)
        Xs = np.where(finite[:, None], X2, 0.0)
        outs = self.function.map(k)(Xs.T)
        names = ["tau", "u", "h", "z", "V", "status"]
        res = {nm: np.array(o, dtype=float).T for nm, o in zip(names, outs, strict=True)}
        res["status"] = res["status"].ravel().astype(int)
        res["V"] = res["V"].ravel()
        res["tau"][~finite] = 0.0
        res["status"][~finite] = -1
        if single:
            return {kk: v[0] for kk, v in res.items()}
        return res

    def tau(self, x: np.ndarray) -> np.ndarray:
        """Computed torque (9) with the PDC u (11) at state(s) x."""
        return self.evaluate(x)["tau"]

    def u(self, x: np.ndarray) -> np.ndarray:
        return self.evaluate(x)["u"]

    def inside(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(in box, in certified ellipsoid) for state(s) x."""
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
