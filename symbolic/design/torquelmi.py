"""The torque claim as LMIs that keep the correlation of u and the offset of (9) (issue 27).

The default claim (:func:`~lmict.symbolic.design.certificate.certified_mu`) bounds
:math:`|\\tau_k| \\le \\sum_j\\bar G_{kj}\\mu + \\bar o_k` with the worst gain and the worst offset over the
box, attained at different states: the computed torque must hold gravity wherever the box reaches, and
:math:`\\mu` pays for it everywhere.
This claim (``DesignSpec(torque_claim="lmi")``, which ``--objective volume`` uses) bounds the torque itself.

The offset is written exactly as :math:`o(\\bar e) = o(0) + O(\\bar e)\\bar e`, row k of O being
:math:`O_{kp}(\\bar e) = \\int_0^1 \\partial_p o_k(\\bar e_1, \\dots, \\bar e_{p-1}, t\\bar e_p, 0, \\dots)\\,dt`
(the telescoping sum of the mean-value theorem along the coordinates; every point of that path lies in
the box, which contains 0), so :math:`O_{kp}` lies in the rigorous enclosure
:math:`[\\underline D_{kp}, \\overline D_{kp}]` of :math:`\\partial o_k/\\partial\\bar e_p` over the box
(outward-rounded interval arithmetic, as :mod:`lmict.symbolic.sector.bounds` encloses the gain and offset).  With
:math:`u = \\sum_j h_jF_j\\bar e`,

.. math:: \\tau_k = \\sum_j h_j\\,(G_{k\\cdot}F_j + O_{k\\cdot})\\,\\bar e + o_k(0),

affine in :math:`(G_{k\\cdot}, O_{k\\cdot})` for each state, so over the ellipsoid
:math:`\\{\\bar e^TX^{-1}\\bar e \\le 1\\}` (inside the box) :math:`|\\tau_k| \\le \\max_{v,j}\\|(G^v_{k\\cdot}F_j +
O^v_{k\\cdot})X^{1/2}\\| + |o_k(0)|`, the maximum over the vertices v of the enclosures' box.  Each term is the
LMI

.. math:: \\begin{bmatrix} X & r^T \\\\ r & t_k^2 \\end{bmatrix} \\succeq 0,\\quad r = G^v_{k\\cdot}M_j +
   O^v_{k\\cdot}X,\\quad t_k = \\tau_{max,k}(1 - \\text{TAU\\_RESERVE}) - \\max|o_k(0)|,

linear in :math:`(X, M_j)`; the certificate re-checks every one in exact rationals with the gains used
(:math:`M_j = F_jX`).
"""

from __future__ import annotations

import itertools
import weakref
from dataclasses import dataclass
from fractions import Fraction

import casadi as ca
import numpy as np

from ..errors import InfeasibleDesignError, ProblemSizeError

#: at most this many vertices (G row, O row) per actuator
MAX_VERTICES = 256
_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass(frozen=True, eq=False)
class TorqueLMI:
    """Enclosures over the box of the gain G of (9), of :math:`\\partial o/\\partial\\bar e` and of o(0)."""

    gain_lower: np.ndarray
    gain_upper: np.ndarray
    jac_lower: np.ndarray
    jac_upper: np.ndarray
    zero_lower: np.ndarray
    zero_upper: np.ndarray
    tau_max: tuple[float, ...]

    def limits(self) -> list[Fraction]:
        """:math:`t_k`, exactly (the reserve for the law's rounding and max|o_k(0)| taken off tau_max).

        Returns
        -------
        list of Fraction
            :math:`t_k = \\tau_{max,k}(1 - \\rho_\\tau) - \\max|o_k(0)|` for each actuated row (N or N m),
            :math:`\\rho_\\tau` = :data:`~lmict.symbolic.machine.floating.TAU_RESERVE`.
        """
        from ..machine.floating import TAU_RESERVE

        out = []
        for k, t in enumerate(self.tau_max):
            o0 = max(abs(Fraction(float(self.zero_lower[k]))), abs(Fraction(float(self.zero_upper[k]))))
            out.append(Fraction(t) * (1 - Fraction(TAU_RESERVE)) - o0)
        return out

    def vertices(self, k: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """The vertices (G row, O row) of actuator k's enclosures (constant entries once).

        Parameters
        ----------
        k : int
            The actuated row.

        Returns
        -------
        list of (ndarray, ndarray)
            The vertices (G row (m,), :math:`\\partial o_k/\\partial\\bar e` row (n,)) of the box of enclosures, the
            entries with equal bounds fixed: :math:`2^{\\#\\text{free}}` of them.

        Raises
        ------
        ProblemSizeError
            More than :data:`MAX_VERTICES` vertices.
        """
        lo = np.concatenate([self.gain_lower[k], self.jac_lower[k]])
        hi = np.concatenate([self.gain_upper[k], self.jac_upper[k]])
        free = [i for i in range(lo.size) if lo[i] != hi[i]]
        if 2 ** len(free) > MAX_VERTICES:
            raise ProblemSizeError(f"the torque LMIs of actuator {k} would have 2^{len(free)} vertices (limit "
                                   f"{MAX_VERTICES}); use the default torque claim (torque_claim='mu')")
        m = self.gain_lower.shape[1]
        out = []
        for pick in itertools.product((0, 1), repeat=len(free)):
            v = lo.copy()
            for i, p in zip(free, pick, strict=True):
                v[i] = hi[i] if p else lo[i]
            out.append((v[:m], v[m:]))
        return out


def enclose(poly) -> TorqueLMI:
    """The enclosures of a polytope's model over its box (computed once per polytope).

    Parameters
    ----------
    poly : Polytope
        Its sector model and bounds (the gain G of (9) is taken from the bounds).

    Returns
    -------
    TorqueLMI
        The enclosures of G (m, m), :math:`\\partial o/\\partial\\bar e` (m, n) and o(0) (m,) over the box, without
        limits yet (:func:`with_limits`).

    Raises
    ------
    UnboundedNonlinearityError
        An entry has no finite bound over the box.
    InfeasibleDesignError
        No tau_max is left once o(0) and the rounding reserve are taken off (see :meth:`TorqueLMI.limits`).
    """
    if poly in _CACHE:
        return _CACHE[poly]
    from ..sector.bounds import _scalar

    sector = poly.sector
    inv, e, box = sector.inversion, sector.inversion.variables, sector.box
    O = inv.to_e(inv.offset)
    m, n2 = inv.m, e.numel()
    b = poly.bounds
    jlo, jhi = np.zeros((m, n2)), np.zeros((m, n2))
    zlo, zhi = np.zeros(m), np.zeros(m)
    for k in range(m):
        J = ca.jacobian(O[k], e)
        for p in range(n2):
            s = _scalar(f"d offset[{k}]/d {box.names[p]}", J[p], e, box)
            jlo[k, p], jhi[k, p] = s.lower, s.upper
        z = _scalar(f"offset[{k}](0)", ca.substitute(O[k], e, ca.SX.zeros(n2)), e, box)
        zlo[k], zhi[k] = z.lower, z.upper
    out = TorqueLMI(b.gain_lower, b.gain_upper, jlo, jhi, zlo, zhi, ())
    _CACHE[poly] = out
    return out


def for_spec(poly, spec) -> TorqueLMI:
    """The torque LMIs of a design: :func:`enclose` with the spec's tau_max (:func:`with_limits`).

    Parameters
    ----------
    poly : Polytope
        The polytope of the design.
    spec : DesignSpec
        Its tau_max (one for all or one per actuated row, N or N m).

    Returns
    -------
    TorqueLMI
        The enclosures with the spec's limits.

    Raises
    ------
    InfeasibleDesignError
        o(0) alone exceeds a limit (:func:`with_limits`).
    """
    return with_limits(enclose(poly), spec.tau_limits(poly.B[0].shape[1]))


def with_limits(tl: TorqueLMI, tau_max) -> TorqueLMI:
    """``tl`` for these actuator limits.

    Parameters
    ----------
    tl : TorqueLMI
        The enclosures (:func:`enclose`).
    tau_max : sequence of float
        One limit per actuated row (N or N m).

    Returns
    -------
    TorqueLMI
        The same enclosures with these limits.

    Raises
    ------
    InfeasibleDesignError
        o(0) alone exceeds a limit.
    """
    out = TorqueLMI(tl.gain_lower, tl.gain_upper, tl.jac_lower, tl.jac_upper, tl.zero_lower, tl.zero_upper,
                    tuple(float(t) for t in tau_max))
    bad = [k for k, t in enumerate(out.limits()) if t <= 0]
    if bad:
        raise InfeasibleDesignError(f"actuator {bad[0]}: the offset of (9) at e = 0 alone reaches tau_max; the "
                                    "torque LMIs cannot hold")
    return out


def scaled_rows(tl: TorqueLMI, d: np.ndarray, su: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """For the conic assembly in the scaled coordinates (:math:`X = D\\tilde XD`, :math:`M = S_u\\tilde MD`):
    per actuator and vertex, (coefficients of the gain rows :math:`G^v_{k\\cdot}S_u/t_k`, of X's rows
    :math:`O^v_{k\\cdot}D/t_k`, 1): :math:`rD^{-1}/t_k = (G^vS_u\\tilde M_j + O^vD\\tilde X)/t_k`, the LMI
    divided by :math:`t_k` in its last row and column (a congruence: the same set, conditioned).

    Parameters
    ----------
    tl : TorqueLMI
        The enclosures with their limits.
    d : (n,) ndarray
        The state scaling D (box half-widths).
    su : (m,) ndarray
        The input scaling :math:`S_u`.

    Returns
    -------
    list of (ndarray, ndarray, float)
        Per actuator and vertex: the coefficients (m,) of the gain rows, (n,) of X's rows, and 1 (the scaled
        :math:`t_k^2`).
    """
    out = []
    for k, t in enumerate(tl.limits()):
        tk = float(t)
        for Gv, Ov in tl.vertices(k):
            out.append((np.asarray(Gv, float) * su / tk, np.asarray(Ov, float) * d / tk, 1.0))
    return out


def nominal_u(poly, spec) -> tuple[float, ...]:
    """A scale for u in the solve (not a claim): :math:`\\tau_{max,k}/\\sum_j\\bar G_{kj}`, the mu of a
    zero offset.

    Parameters
    ----------
    poly : Polytope
        Its bounds of G over the box.
    spec : DesignSpec
        Its tau_max.

    Returns
    -------
    tuple of float
        The same scale for every input (m entries).
    """
    b = poly.bounds
    Gbar = np.maximum(np.abs(b.gain_lower), np.abs(b.gain_upper))
    tau = spec.tau_limits(Gbar.shape[0])
    s = min(t / max(float(np.sum(Gbar[k])), 1e-300) for k, t in enumerate(tau))
    return (s,) * Gbar.shape[1]


def exact_lmis(tl: TorqueLMI, Xs: np.ndarray, F) -> list[tuple[str, list[list[Fraction]], np.ndarray]]:
    """Every torque LMI :math:`[X, r^T; r, t_k^2]`, :math:`r = (G^v_{k\\cdot}F_j + O^v_{k\\cdot})X`, in exact
    rationals (the doubles of X, F and the enclosures are exact rationals) and in floats.

    Parameters
    ----------
    tl : TorqueLMI
        The enclosures with their limits.
    Xs : (n, n) ndarray
        The symmetrized X of the design.
    F : sequence of (m, n) ndarray
        The PDC gains.

    Returns
    -------
    list of (str, list of list of Fraction, ndarray)
        Per actuator, vertex and gain: the LMI's name, its exact (n + 1, n + 1) matrix and its float value.
    """
    n2 = Xs.shape[0]
    Xq = [[Fraction(float(v)) for v in row] for row in Xs]
    out = []
    for k, t in enumerate(tl.limits()):
        t2 = t * t
        for iv, (Gv, Ov) in enumerate(tl.vertices(k)):
            Gq = [Fraction(float(g)) for g in Gv]
            Oq = [Fraction(float(o)) for o in Ov]
            for j, Fj in enumerate(F):
                Fq = [[Fraction(float(v)) for v in row] for row in np.atleast_2d(Fj)]
                row = [sum((Gq[i] * Fq[i][p] for i in range(len(Gq))), Fraction(0)) + Oq[p] for p in range(n2)]
                r = [sum((row[p] * Xq[p][c] for p in range(n2)), Fraction(0)) for c in range(n2)]
                S = [Xq[i] + [r[i]] for i in range(n2)] + [r + [t2]]
                rf = (np.asarray(Gv, float) @ np.atleast_2d(Fj) + np.asarray(Ov, float)) @ Xs
                Sf = np.block([[Xs, rf[:, None]], [rf[None, :], np.array([[float(t2)]])]])
                out.append((f"[X, r'; r, t{k}^2], r = (G v{iv} F{j + 1} + O v{iv}) X", S, Sf))
    return out
