"""Stage 3a: exact factorization of the error system (10) as :math:`A(z(\\bar e))\\bar e + B(z(\\bar e))u`.

The nonlinear part of (10) is :math:`\\phi(\\bar e) = M_{22}^{-1}N_2` with :math:`\\phi(0) = 0`.
Automatic mode writes it as a sum of telescoping differences, one per coordinate,

.. math::

    \\phi(\\bar e) = \\sum_j D_j(\\bar e),\\qquad
    D_j = \\phi(\\bar e_1..\\bar e_j, 0..0) - \\phi(\\bar e_1..\\bar e_{j-1}, 0..0),

each of which vanishes at :math:`\\bar e_j = 0` and so factors as :math:`D_j = a_j(\\bar e)\\,\\bar e_j`
(Taniguchi et al. 2001).  When :math:`D_j` is a polynomial in :math:`\\bar e_j` (velocities in
Lagrangian mechanics) the division is exact symbolic; otherwise :math:`a_j = D_j/\\bar e_j` is a
removable singularity, evaluated in a safe form (a Taylor polynomial for
:math:`|\\bar e_j| < \\delta`) and bounded by the mean-value theorem.  Every non-constant entry of
A and of :math:`B_4 = -M_{22}^{-1}M_{21}` is a candidate nonlinearity; candidates equal up to an
affine map share one :math:`z_j`, so each entry is :math:`\\alpha z_j + \\beta`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from .box import Box
from .errors import FactorizationError
from .fmt import format_matrix
from .inversion import Inversion

log = logging.getLogger(__name__)

#: below this |x| the removable singularity numerator/x is evaluated by its Taylor polynomial
SAFE_DELTA = 1e-4
#: Taylor order of the safe form (terms x^0 .. x^SAFE_ORDER)
SAFE_ORDER = 4


@dataclass(frozen=True, eq=False)
class Nonlinearity:
    """One scalar nonlinearity :math:`z_j(\\bar e)` of the sector model (Table 2 of the paper).

    ``expr`` is the safe form used for evaluation (Python and C alike).  When ``numerator`` is set,
    :math:`z = \\mathrm{numerator}/\\bar e_{var}` has a removable singularity at :math:`\\bar e_{var} = 0`.
    """

    name: str
    expr: ca.SX
    label: str
    numerator: ca.SX | None = None
    var: int | None = None

    def __str__(self) -> str:
        return f"{self.name} = {self.label}"


def quotient(name: str, numerator: ca.SX, ebar: ca.SX, var: int, label: str | None = None) -> Nonlinearity:
    """A nonlinearity :math:`z = \\mathrm{numerator}/\\bar e_{var}` with its removable singularity made safe.

    .. math::

        z = \\begin{cases} \\sum_{k=0}^{K} c_k x^k, & |x| < \\delta \\\\ \\mathrm{num}/x & \\text{otherwise}\\end{cases}
        \\qquad c_k = \\frac{1}{(k+1)!}\\frac{\\partial^{k+1}\\mathrm{num}}{\\partial x^{k+1}}\\Big|_{x=0}

    with :math:`\\delta` = ``SAFE_DELTA`` and K = ``SAFE_ORDER``; both branches are evaluated and a
    select picks one (no data-dependent branch, no 0/0).  The truncation error is
    :math:`|c_{K+1}|\\delta^{K+1} \\approx 10^{-20} |c_{K+1}|`.
    """
    x = ebar[var]
    taylor = ca.SX(0)
    d = numerator
    for k in range(SAFE_ORDER + 1):
        d = ca.jacobian(d, x)
        ck = ca.substitute(d, x, ca.SX(0)) / math.factorial(k + 1)
        taylor = taylor + ck * x**k
    small = ca.fabs(x) < SAFE_DELTA
    x_safe = ca.if_else(small, ca.SX(1), x)
    expr = ca.if_else(small, taylor, numerator / x_safe)
    return Nonlinearity(name, expr, label or f"({numerator})/{x}", numerator=numerator, var=var)


@dataclass(frozen=True, eq=False)
class SectorModel:
    """:math:`\\dot{\\bar e} = A(z)\\bar e + B(z)u` with :math:`z = z(\\bar e)`, exact on ``box``.

    ``A_of_z`` (2n x 2n) and ``B_of_z`` (2n x m) are CasADi expressions in ``zsym`` that are affine
    in each :math:`z_j` (multilinear), so the tensor-product memberships of the polytope reproduce them.
    """

    inversion: Inversion
    box: Box
    z: tuple[Nonlinearity, ...]
    zsym: ca.SX
    A_of_z: ca.SX
    B_of_z: ca.SX
    mode: str
    max_residual: float
    #: sampled max deviation of each entry of A, B from the true coefficient it replaces (merging an entry
    #: into alpha z_j + beta, or a nearly constant entry into a constant); used as a shift in the LMI check
    entry_error_A: np.ndarray | None = None
    entry_error_B: np.ndarray | None = None

    @property
    def p(self) -> int:
        return len(self.z)

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """``z(ebar)``, ``AB_z(z) -> (A, B)`` and ``AB(ebar) -> (A(z(ebar)), B(z(ebar)))``."""
        e = self.inversion.ebar
        zexpr = self.z_expr
        A_e = ca.substitute(self.A_of_z, self.zsym, zexpr) if self.z else self.A_of_z
        B_e = ca.substitute(self.B_of_z, self.zsym, zexpr) if self.z else self.B_of_z
        return {"z": ca.Function("z", [e], [zexpr], ["ebar"], ["z"]),
                "AB_z": ca.Function("AB_z", [self.zsym], [self.A_of_z, self.B_of_z], ["z"], ["A", "B"]),
                "AB": ca.Function("AB", [e], [A_e, B_e], ["ebar"], ["A", "B"])}

    @property
    def z_expr(self) -> ca.SX:
        """The column of the z_j (safe forms) as expressions of ebar."""
        return ca.vertcat(*[zj.expr for zj in self.z]) if self.z else ca.SX(0, 1)

    def z_values(self, ebar: np.ndarray) -> np.ndarray:
        """z at points (k, 2n) -> (k, p)."""
        E = np.atleast_2d(np.asarray(ebar, float))
        f = self.functions["z"].map(E.shape[0])
        return np.array(f(E.T), dtype=float).T.reshape(E.shape[0], self.p)

    def A_B(self, z: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """A(z), B(z) at one z."""
        A, B = self.functions["AB_z"](np.asarray(z, float))
        return np.array(A, dtype=float), np.array(B, dtype=float)

    def __str__(self) -> str:
        out = [f"Sector model of {self.inversion.plant.name!r} ({self.mode} factorization, p = {self.p}):"]
        out += [f"  {zj}" for zj in self.z]
        out.append(format_matrix("A(z)", self.A_of_z))
        out.append(format_matrix("B(z)", self.B_of_z))
        out.append(f"  exactness residual over the box: {self.max_residual:.2e}")
        return "\n".join(out)


# ------------------------------------------------------------------ automatic factorization
def _divide_by(D: ca.SX, x: ca.SX) -> ca.SX | None:
    """Exact symbolic D/x when D is a polynomial in x of degree <= 6 vanishing at x = 0, else None."""
    derivs = [D]
    for _ in range(7):
        derivs.append(ca.jacobian(derivs[-1], x))
        if not ca.depends_on(derivs[-1], x):
            deg = len(derivs) - 1
            a = ca.SX(0)
            for k in range(1, deg + 1):
                ck = ca.substitute(derivs[k], x, ca.SX(0)) / math.factorial(k)
                a = a + ck * x ** (k - 1)
            return a
    return None


def _telescope(phi_k: ca.SX, ebar: ca.SX, name_base: str) -> list[tuple[ca.SX, Nonlinearity | None]]:
    """Row coefficients a_j with phi_k = sum_j a_j ebar_j; each either an exact SX or a quotient."""
    n2 = ebar.numel()
    F = [None] * n2
    for j in range(n2):
        rest = [ebar[i] for i in range(j + 1, n2)]
        F[j] = ca.substitute(phi_k, ca.vertcat(*rest), ca.SX.zeros(len(rest), 1)) if rest else phi_k
    out: list[tuple[ca.SX, Nonlinearity | None]] = []
    prev = ca.SX(0)
    for j in range(n2):
        x = ebar[j]
        D = F[j] - prev
        prev = F[j]
        if not ca.depends_on(D, x):
            out.append((ca.SX(0), None))
            continue
        a = _divide_by(D, x)
        if a is not None:
            out.append((a, None))
        else:
            q = quotient(f"{name_base}_{j}", D, ebar, j, label=f"[{ca.simplify(D)}]/{x}")
            out.append((q.expr, q))
    return out


def _sample_fn(expr: ca.SX, ebar: ca.SX, pts: np.ndarray) -> np.ndarray:
    f = ca.Function("s", [ebar], [expr]).map(pts.shape[0])
    return np.array(f(pts.T), dtype=float).ravel()


def _sample_points(box: Box, rng: np.random.Generator, k: int) -> np.ndarray:
    pts = box.sample(rng, k)
    pts[0] = 0.0
    return pts


def factorize(inv: Inversion, box: Box, user: UserFactorization | None = None, *,
              check_points: int = 10_000, tol: float = 1e-10) -> SectorModel:
    """Factorize (10) exactly into :math:`A(z(\\bar e))\\bar e + B(z(\\bar e))u` over ``box``.

    Parameters
    ----------
    inv : Inversion
        The partial inversion (10).
    box : Box
        Where the model must hold (used to merge nonlinearities and to check exactness).
    user : UserFactorization, optional
        A given sector model (the paper's (15) for the cart-pole, or your own); automatic when None.
    check_points : int
        Random points (plus points with coordinates exactly 0 and 1e-9 away from 0) at which
        :math:`\\|A(z)\\bar e + B(z)u - \\dot{\\bar e}\\|/(1 + \\|\\dot{\\bar e}\\|)` must stay below ``tol``.

    Raises
    ------
    FactorizationError
        The factorization does not reproduce the error dynamics.
    """
    if user is not None:
        if not isinstance(user, UserFactorization):
            raise FactorizationError(f"a user factorization must be a UserFactorization, got {type(user).__name__}")
        sm = SectorModel(inv, box, tuple(user.z), user.zsym, ca.SX(user.A_of_z), ca.SX(user.B_of_z), user.mode, 0.0)
    else:
        sm = _auto(inv, box)
    res = exactness_residual(sm, box, check_points)
    if not res <= tol:
        raise FactorizationError(
            f"the {sm.mode} factorization of {inv.plant.name!r} misses the error dynamics (10) by {res:.3e} "
            f"(relative) somewhere in the box {box}; check the user-given A(z), B(z) and z definitions"
        )
    return SectorModel(inv, box, sm.z, sm.zsym, sm.A_of_z, sm.B_of_z, sm.mode, res, sm.entry_error_A,
                       sm.entry_error_B)


def _auto(inv: Inversion, box: Box) -> SectorModel:
    n, m = inv.n, inv.m
    n2 = 2 * n
    e = inv.ebar
    rng = np.random.default_rng(2024)
    pts = _sample_points(box, rng, 256)
    # candidate entries: (row, col, which, expr, quotient-or-None)
    cands: list[tuple[str, int, int, ca.SX, Nonlinearity | None]] = []
    for k in range(n - m):
        row = n + m + k
        for j, (a, q) in enumerate(_telescope(inv.phi[k], e, f"a{row}")):
            cands.append(("A", row, j, a, q))
        for j in range(m):
            cands.append(("B", row, j, inv.B4[k, j], None))
    A = ca.SX.zeros(n2, n2)
    A[0:n, n:n2] = ca.SX.eye(n)
    B = ca.SX.zeros(n2, m)
    B[n:n + m, :] = ca.SX.eye(m)
    zs: list[Nonlinearity] = []
    zvals: list[np.ndarray] = []
    zsyms: list[ca.SX] = []
    errA = np.zeros((n2, n2))
    errB = np.zeros((n2, m))
    for which, row, col, expr, q in cands:
        dev = 0.0
        vals = _sample_fn(expr, e, pts)
        if not np.all(np.isfinite(vals)):
            raise FactorizationError(
                f"entry {which}[{row},{col}] = {expr} is not finite at a sampled point of the box {box}; "
                "shrink the box away from singularities of M22")
        scale = 1.0 + np.abs(vals).max()
        entry: ca.SX
        if not ca.depends_on(expr, e) or np.ptp(vals) <= 1e-13 * scale:
            entry = ca.SX(float(vals[0]))           # constant (vals[0] is the origin)
            dev = float(np.abs(vals - vals[0]).max())
        else:
            entry = None
            for zsym, zv in zip(zsyms, zvals, strict=True):
                Amat = np.column_stack([zv, np.ones_like(zv)])
                coef, *_ = np.linalg.lstsq(Amat, vals, rcond=None)
                if np.abs(Amat @ coef - vals).max() <= 1e-12 * scale:
                    slope, off = float(coef[0]), float(coef[1])
                    off = 0.0 if abs(off) <= 1e-12 * scale else off
                    entry = slope * zsym + off if off else slope * zsym
                    dev = float(np.abs(slope * zv + off - vals).max())
                    break
            if entry is None:
                c0 = float(vals[0])
                norm = c0 if abs(c0) > 1e-12 * scale else 1.0
                name = f"z{len(zs) + 1}"
                zsym = ca.SX.sym(name)
                inv_norm = 1.0 / norm          # a product, not a division, in the evaluated (and C) form
                zexpr = expr * inv_norm
                if q is not None:
                    nl = quotient(name, q.numerator * inv_norm, e, q.var,
                                  label=f"[{ca.simplify(q.numerator * inv_norm)}]/{e[q.var]}")
                else:
                    nl = Nonlinearity(name, zexpr, str(ca.simplify(zexpr)))
                zs.append(nl)
                zsyms.append(zsym)
                zvals.append(vals * inv_norm)
                entry = norm * zsym
        if which == "A":
            A[row, col] = entry
            errA[row, col] = dev
        else:
            B[row, col] = entry
            errB[row, col] = dev
    zsym = ca.vertcat(*zsyms) if zsyms else ca.SX(0, 1)
    log.info("auto factorization of %s: p = %d", inv.plant.name, len(zs))
    return SectorModel(inv, box, tuple(zs), zsym, A, B, "auto", 0.0, errA, errB)


@dataclass(frozen=True, eq=False)
class UserFactorization:
    """A user-given sector model: nonlinearities z(ebar) and A(z), B(z) in the symbols ``zsym``."""

    z: tuple[Nonlinearity, ...]
    zsym: ca.SX
    A_of_z: ca.SX
    B_of_z: ca.SX
    mode: str = "user"


def check_points_for(box: Box, rng: np.random.Generator, k: int) -> np.ndarray:
    """Random points of the box plus points with coordinates exactly 0 and 1e-9 from 0."""
    pts = box.sample(rng, k)
    k4 = max(1, k // 8)
    for j in range(pts.shape[1]):
        pts[rng.integers(0, k, k4), j] = 0.0
        idx = rng.integers(0, k, k4)
        pts[idx, j] = rng.choice([-1e-9, 1e-9, -1e-12, 1e-12, 5e-5, -5e-5, 1e-4, -1e-4], size=k4)
    return np.clip(pts, box.lo, box.hi)       # the near-zero probes stay inside thin boxes


def exactness_residual(sm: SectorModel, box: Box, k: int = 10_000, seed: int = 1) -> float:
    """Max relative error of the factorization at random box points (zeros and near-zeros included).

    .. math:: \\max_k \\|A(z)\\bar e + B(z)u - \\dot{\\bar e}\\|_\\infty / (1 + \\|\\dot{\\bar e}\\|_\\infty)
    """
    inv = sm.inversion
    rng = np.random.default_rng(seed)
    E = check_points_for(box, rng, k)
    U = rng.uniform(-10, 10, size=(k, inv.m))
    AB = sm.functions["AB"].map(k)
    A, B = AB(E.T)
    A = np.array(A, dtype=float).reshape(2 * inv.n, k, 2 * inv.n)
    B = np.array(B, dtype=float).reshape(2 * inv.n, k, inv.m)
    model = np.einsum("ikj,kj->ki", A, E) + np.einsum("ikj,kj->ki", B, U)
    true = np.array(inv.functions["ebar_dot"].map(k)(E.T, U.T), dtype=float).T
    err = np.abs(model - true).max(axis=1) / (1.0 + np.abs(true).max(axis=1))
    if not np.all(np.isfinite(err)):
        return math.inf
    return float(err.max())
