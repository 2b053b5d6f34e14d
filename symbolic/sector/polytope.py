"""Stage 3c: the :math:`2^p`-vertex polytope and its memberships, equation (11).

With the enclosures :math:`[z_j^0, z_j^1]` of :mod:`lmict.symbolic.sector.bounds`, the memberships are

.. math::

    w_0^j = \\frac{z_j^1 - z_j}{z_j^1 - z_j^0},\\quad w_1^j = 1 - w_0^j,\\quad
    h_i = \\prod_{j=1}^p w^j_{i_j},\\quad (i_1, \\dots, i_p) \\in \\{0, 1\\}^p,

with :math:`i_1` the most significant bit (the paper's order :math:`h_1 = w_0^1w_0^2`,
:math:`h_2 = w_0^1w_1^2`, ...), and the vertices are :math:`A_i = A(z)|_{h_i = 1}`,
:math:`B_i = B(z)|_{h_i = 1}`.  Because every entry of A(z), B(z) is affine in each z_j,
:math:`\\sum_i h_i(z)(A_i\\bar e + B_i u) = A(z)\\bar e + B(z)u` exactly.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import MembershipError
from ..intervals.enclosure import IntervalProgram
from ..text.matrices import format_matrix
from .bounds import SectorBounds
from .factorization import exactness_residual
from .sampling import check_points_for, evaluate_points
from .sectormodel import SectorModel

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Polytope:
    """The quasi-LPV exact convex representation :math:`\\dot{\\bar e} = \\sum_i h_i(z)(A_i\\bar e + B_i u)`."""

    sector: SectorModel
    bounds: SectorBounds
    A: tuple[np.ndarray, ...]
    B: tuple[np.ndarray, ...]
    max_residual: float
    #: rigorous bounds of |A_i - A(z at corner i)| from the float evaluation of the vertices
    vertex_error_A: tuple[np.ndarray, ...] = ()
    vertex_error_B: tuple[np.ndarray, ...] = ()

    def perturbation(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Elementwise bounds of how far the true dynamics may be from vertex i's matrices: vertex rounding
        plus the entry error budget of the bounds.

        Parameters
        ----------
        i : int
            The vertex, 0 .. r - 1 (h order).

        Returns
        -------
        tuple of ndarray
            Bounds of :math:`|\\Delta A_i|` (2n, 2n) and :math:`|\\Delta B_i|` (2n, m), what the shift of the
            stability LMIs covers.
        """
        eA = self.bounds.entry_error_A if self.bounds.entry_error_A is not None else 0.0
        eB = self.bounds.entry_error_B if self.bounds.entry_error_B is not None else 0.0
        vA = self.vertex_error_A[i] if self.vertex_error_A else 0.0
        vB = self.vertex_error_B[i] if self.vertex_error_B else 0.0
        return np.zeros_like(self.A[i]) + vA + eA, np.zeros_like(self.B[i]) + vB + eB

    @property
    def r(self) -> int:
        """Number of vertices, :math:`2^p`."""
        return len(self.A)

    @property
    def z_lower(self) -> np.ndarray:
        """The lower ends :math:`z_j^0` of the z-box, (p,)."""
        return np.array([b.lower for b in self.bounds.z])

    @property
    def z_upper(self) -> np.ndarray:
        """The upper ends :math:`z_j^1` of the z-box, (p,)."""
        return np.array([b.upper for b in self.bounds.z])

    def membership_expr(self, z: ca.SX, premises: tuple[int, ...] | None = None) -> ca.SX:
        """:math:`h(z)` as an SX column (memberships clamped to [0, 1] outside the box), over the premises
        ``premises`` (default all; the tensor product in their order, first the most significant).

        With :math:`w_0^j = (z_j^1 - z_j)/(z_j^1 - z_j^0)` and :math:`w_1^j = 1 - w_0^j`,
        :math:`h_i = \\prod_j w_{b_{ij}}^j` over the corner bits :math:`b_{ij}` of :func:`corner_bits`.

        Parameters
        ----------
        z : casadi.SX (p, 1)
            The scheduling variables (symbols, or expressions of the error state).
        premises : tuple of int, optional
            The z_j the memberships depend on; None: all p.

        Returns
        -------
        casadi.SX (2^len(premises), 1)
            The memberships, non-negative and summing to 1.
        """
        prem = tuple(range(self.sector.p)) if premises is None else tuple(premises)
        lo, hi = self.z_lower, self.z_upper
        w0 = {j: ca.fmin(ca.fmax((hi[j] - z[j]) * (1.0 / (hi[j] - lo[j])), 0.0), 1.0) for j in prem}
        hs = []
        for bits in corner_bits(len(prem)):          # no premises: one corner, the empty product h = 1
            h = ca.SX(1)
            for j, b in zip(prem, bits, strict=True):
                h = h * (w0[j] if b == 0 else 1 - w0[j])
            hs.append(h)
        return ca.vertcat(*hs)

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """``h(ebar)``: the memberships of (11) at error states."""
        e = self.sector.inversion.variables
        z = self.sector.functions["z"](e)
        return {"h": ca.Function("h", [e], [self.membership_expr(z)], ["ebar"], ["h"])}

    def memberships(self, ebar: np.ndarray) -> np.ndarray:
        """h at points (k, 2n) -> (k, r).

        Parameters
        ----------
        ebar : array_like (k, 2n) or (2n,)
            Error states (and reference values, tracking), one per row.

        Returns
        -------
        (k, r) ndarray
            The memberships of (11) at each point.
        """
        E = np.atleast_2d(np.asarray(ebar, float))
        if self.r <= 64:                      # few outputs: vectorized over the points
            return evaluate_points(self.functions["h"], E)
        return np.array(self.functions["h"].map(E.shape[0])(E.T), dtype=float).T

    def __str__(self) -> str:
        sec = self.sector
        name = sec.inversion.plant.name
        out = [f"Polytope of {name!r}: r = {self.r} vertices (h order: {', '.join(_h_names(sec.p))})"]
        if sec.p:
            out.append("  memberships w0^j = (z_j^1 - z_j)/(z_j^1 - z_j^0), w1^j = 1 - w0^j, [z_j^0, z_j^1] the "
                       "enclosure of z_j below")
        heading = f"Nonlinearities of {name!r}" + (" (the paper's Table 2)" if sec.mode == "paper" else "")
        out.append(self.bounds.describe(heading, sec.z_texts))
        for i, (A, B) in enumerate(zip(self.A, self.B, strict=True), start=1):
            out.append(format_matrix(f"A_{i}", A, 6))
            out.append(format_matrix(f"B_{i}", B, 6))
        out.append(f"  sum_i h_i (A_i e + B_i u) vs (10): max relative residual {self.max_residual:.2e}")
        return "\n".join(out)


def corner_bits(p: int) -> np.ndarray:
    """The corners of the z-box as bits: row i is vertex i + 1, column j says which end of
    :math:`[z_j^0, z_j^1]` it takes (0 lower, 1 upper; :math:`z_1` the most significant bit, the paper's h
    order).

    Parameters
    ----------
    p : int
        Number of nonlinearities, p >= 0.

    Returns
    -------
    numpy.ndarray
        Integer array of shape (2^p, p).  For p = 0 one row of no bits: a linear error system is the
        polytope of one vertex, :math:`A_1 = A`, :math:`B_1 = B`, with :math:`h_1 = 1` (the empty product).
    """
    return np.array(list(itertools.product((0, 1), repeat=p)), dtype=np.int64).reshape(2 ** p, p)


def _h_names(p: int) -> list[str]:
    """The printed product of each membership, ``h3 = w1^1 w0^2``, in h order."""
    return [f"h{i + 1} = " + (" ".join(f"w{b}^{j + 1}" for j, b in enumerate(bits)) or "1")
            for i, bits in enumerate(corner_bits(p))]


def build_polytope(sector: SectorModel, bounds: SectorBounds, check_points: int = 10_000) -> Polytope:
    """Vertices :math:`A_i, B_i` at the :math:`2^p` corners of the z-box, in the paper's h order (p = 0, a
    linear error system: the one vertex :math:`A_1, B_1` = A, B of (10), :math:`h_1 = 1`).

    The vertices are evaluated in floats and, alongside, in interval arithmetic (outward rounded) at the
    same corners: the difference bounds their rounding, which the certificate covers.  A sampled search
    for counterexamples (memberships outside [0, 1], or the polytope missing (10)) raises.

    Parameters
    ----------
    sector : SectorModel
        The exact sector model.
    bounds : SectorBounds
        Its enclosures over the box: the z-box's corners and the error budget.
    check_points : int
        The points of the search for counterexamples (:func:`polytope_residual`).

    Returns
    -------
    Polytope
        The :math:`2^p` vertices, their rounding bounds and the residual of the search.

    Raises
    ------
    MembershipError
        The search finds the polytope missing (10) by more than 1e-10 (relative), or memberships outside
        [0, 1].
    """
    lo = np.array([b.lower for b in bounds.z], dtype=float)
    hi = np.array([b.upper for b in bounds.z], dtype=float)
    corners = np.where(corner_bits(sector.p) == 0, lo, hi)    # (2^p, p); p = 0: one corner of no z
    As, Bs, eAs, eBs = [], [], [], []
    prog = IntervalProgram.from_function(sector.functions["AB_z"])
    n2, m = sector.A_of_z.shape[0], sector.B_of_z.shape[1]
    olo, ohi, _ = prog.evaluate(corners, corners)
    sA, sB = sector.A_of_z.sparsity(), sector.B_of_z.sparsity()
    for k, zv in enumerate(corners):
        A, B = sector.A_B(zv)
        A_lo, A_hi = _dense(olo[k, :sA.nnz()], sA, (n2, n2)), _dense(ohi[k, :sA.nnz()], sA, (n2, n2))
        B_lo, B_hi = _dense(olo[k, sA.nnz():], sB, (n2, m)), _dense(ohi[k, sA.nnz():], sB, (n2, m))
        As.append(A)
        Bs.append(B)
        eAs.append(np.maximum(A_hi - A, A - A_lo))
        eBs.append(np.maximum(B_hi - B, B - B_lo))
    poly = Polytope(sector, bounds, tuple(As), tuple(Bs), 0.0, tuple(eAs), tuple(eBs))
    res = polytope_residual(poly, check_points)
    if not res <= 1e-10:
        raise MembershipError(f"the polytope of {sector.inversion.plant.name!r} misses the error dynamics (10) by "
                              f"{res:.3e} (relative) at sampled points: a bug, please report it")
    return Polytope(sector, bounds, tuple(As), tuple(Bs), res, tuple(eAs), tuple(eBs))


def _dense(vals: np.ndarray, sp_, shape: tuple[int, int]) -> np.ndarray:
    """A dense matrix of ``shape`` from the structural nonzeros ``vals`` of sparsity ``sp_`` (column-major)."""
    out = np.zeros(shape[0] * shape[1])
    out[sp_.find()] = vals
    return out.reshape(shape, order="F")


def polytope_residual(poly: Polytope, k: int = 10_000, seed: int = 3) -> float:
    """Max relative error of :math:`\\sum_i h_i(A_i\\bar e + B_iu)` against (10) at random box points;
    also raises if the memberships leave [0, 1] or do not sum to 1 inside the box.

    Parameters
    ----------
    poly : Polytope
        The polytope searched.
    k : int
        The number of points (:func:`lmict.symbolic.sector.sampling.check_points_for`); u uniform in
        [-10, 10]^m.
    seed : int
        The seed of the points.

    Returns
    -------
    float
        The largest relative error :math:`\\|\\sum_i h_i(A_i\\bar e + B_iu) - \\dot{\\bar e}\\|_\\infty /
        (1 + \\|\\dot{\\bar e}\\|_\\infty)` over the points.

    Raises
    ------
    MembershipError
        At a point of the box the memberships leave [0, 1] or do not sum to 1 (to 1e-12).
    """
    sm = poly.sector
    inv = sm.inversion
    rng = np.random.default_rng(seed)
    E = check_points_for(sm.box, rng, k)
    U = rng.uniform(-10, 10, size=(k, inv.m))
    r, n2, m = poly.r, poly.A[0].shape[0], inv.m
    Av = np.stack(poly.A).reshape(r, n2 * n2)
    Bv = np.stack(poly.B).reshape(r, n2 * m)
    true = evaluate_points(inv.functions["ebar_dot"], E, U)
    err = np.zeros(k)
    chunk = max(1, min(k, 2 ** 22 // max(r, 1)))      # H of a chunk: at most 2^22 floats (32 MB)
    for s in range(0, k, chunk):
        sl = slice(s, min(k, s + chunk))
        H = poly.memberships(E[sl])
        if np.abs(H.sum(axis=1) - 1).max() > 1e-12 or H.min() < 0 or H.max() > 1:
            raise MembershipError("memberships left [0, 1] or do not sum to 1 inside the box")
        Az = (H @ Av).reshape(-1, n2, n2)                 # sum_i h_i A_i at each point
        Bz = (H @ Bv).reshape(-1, n2, m)
        model = np.einsum("kij,kj->ki", Az, E[sl, :n2]) + np.einsum("kij,kj->ki", Bz, U[sl])
        err[sl] = np.abs(model - true[sl]).max(axis=1) / (1.0 + np.abs(true[sl]).max(axis=1))
    return float(max(err.max(), exactness_residual(sm, sm.box, 1000, seed=seed + 1)[0]))
