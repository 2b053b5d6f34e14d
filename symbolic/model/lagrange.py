"""The Euler–Lagrange equations (1)/(5) of a Lagrangian: M, N and the Coriolis vector.

From :math:`L = T(q, \\dot q) - V(q)` and the Rayleigh dissipation :math:`D(q, \\dot q)`,
:math:`M = \\partial^2 T/\\partial\\dot q^2` and
:math:`N = \\partial (M\\dot q)/\\partial q\\,\\dot q - \\partial T/\\partial q + \\partial V/\\partial q
+ \\partial D/\\partial\\dot q` (:mod:`lmict.symbolic.model.plant`'s docstring), derived with CasADi so that
terms which cancel identically cancel structurally.
"""

from __future__ import annotations

import casadi as ca

from ..errors import KineticEnergyError, PlantDefinitionError

__all__ = ["coriolis", "euler_lagrange"]


def coriolis(M: ca.SX, q: ca.SX, dq: ca.SX) -> ca.SX:
    """Coriolis and centrifugal vector by Christoffel symbols of the first kind.

    .. math::

        c_k = \\sum_{i,j} \\Gamma_{kij}\\dot q_i\\dot q_j,\\qquad
        \\Gamma_{kij} = \\tfrac12\\Big(\\frac{\\partial M_{kj}}{\\partial q_i}
        + \\frac{\\partial M_{ki}}{\\partial q_j} - \\frac{\\partial M_{ij}}{\\partial q_k}\\Big),

    equal to :math:`\\dot M\\dot q - \\partial T/\\partial q` for :math:`T = \\tfrac12\\dot q^T M\\dot q`, but
    built so that terms which cancel identically cancel structurally (CasADi folds ``a - a`` to 0),
    which keeps the later sector factorization free of spurious nonlinearities.

    Parameters
    ----------
    M : casadi.SX (n, n)
        The inertia matrix, a function of q.
    q, dq : casadi.SX (n, 1)
        The coordinates and velocities (symbols).

    Returns
    -------
    casadi.SX (n, 1)
        :math:`c(q, \\dot q)`, quadratic in :math:`\\dot q`.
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


def euler_lagrange(T: ca.SX, V: ca.SX, D: ca.SX, q: ca.SX, dq: ca.SX, name: str) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(M, N, c) of (1)/(5) from T, V and the dissipation D (the module docstring), with c = T(q, 0).

    With :math:`T = \\tfrac12\\dot q^TM\\dot q + b(q)^T\\dot q + c(q)`,
    :math:`N = \\text{coriolis}(M) + \\nabla V + \\nabla_{\\dot q} D + (J_b - J_b^T)\\dot q - \\nabla c`:
    the gyroscopic and q-only terms are kept as derived, never dropped on the strength of samples.

    Parameters
    ----------
    T, V, D : casadi.SX (1, 1)
        Kinetic energy, potential energy and Rayleigh dissipation (``ca.SX(0)`` for none).
    q, dq : casadi.SX (n, 1)
        The coordinates and velocities (symbols).
    name : str
        The plant's name, for the messages.

    Returns
    -------
    tuple of casadi.SX
        M (n, n), N (n, 1) and c = T(q, 0) (1, 1), whose Jacobi integral is
        :math:`\\tfrac12\\dot q^TM\\dot q - c + V`.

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
