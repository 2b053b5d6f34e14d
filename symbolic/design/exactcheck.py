"""Exact positive-definiteness of LMI matrices built from floats, at scale (FLINT integers).

Every float is a dyadic rational :math:`a = k\\,2^e`.  A family of float matrices is written exactly as
integer matrices times one common power of two (:func:`dyadic`), products and sums of such matrices
are exact integer operations (``flint.fmpz_mat``), and a symmetric integer matrix S is positive
definite **if and only if** fraction-free Gaussian elimination (``fflu``, Bareiss) needs no row swap
and every pivot — the k-th pivot is the leading principal minor of order k — is positive
(Sylvester's criterion).  Thousands of 4x4 to 12x12 LMIs are decided in a fraction of a second,
without rounding.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import numpy as np

from ..errors import VerificationError


def dyadic(arrays: Sequence[np.ndarray]) -> tuple[list[list[list[int]]], int]:
    """Integers K_i and one exponent e with arrays[i] == K_i * 2**e exactly (2-D float arrays).

    Parameters
    ----------
    arrays : sequence of 2-D ndarray
        Float matrices (any shapes), every entry finite.

    Returns
    -------
    K : list of list of list of int
        One integer matrix per array, as nested lists.
    e : int
        The common exponent: ``arrays[i] == K[i] * 2**e`` exactly (the smallest exponent of a nonzero entry's last
        mantissa bit; 0 when every entry is 0).

    Raises
    ------
    VerificationError
        An entry is NaN or infinite.
    """
    flat = [np.asarray(a, float) for a in arrays]
    finite = [a[np.isfinite(a) & (a != 0)] for a in flat]
    if any(not np.all(np.isfinite(a)) for a in flat):
        raise VerificationError("non-finite entry in an LMI matrix: nothing can be certified from it")
    exps = [np.frexp(f)[1] - 53 for f in finite if f.size]
    e = int(min(int(x.min()) for x in exps)) if exps else 0
    out = []
    for a in flat:
        m, ex = np.frexp(a)
        mant = (m * 2.0 ** 53).astype(np.int64)
        shift = (ex - 53 - e).astype(np.int64)
        rows = []
        for i in range(a.shape[0]):
            rows.append([int(mant[i, j]) << int(shift[i, j]) if mant[i, j] else 0 for j in range(a.shape[1])])
        out.append(rows)
    return out, e


def is_pd_int(S) -> bool:
    """S (symmetric ``fmpz_mat``) is positive definite: fflu without a row swap, every pivot > 0.

    Parameters
    ----------
    S : flint.fmpz_mat
        A square integer matrix.

    Returns
    -------
    bool
        True exactly when S is symmetric and positive definite (Sylvester's criterion on the fflu pivots); True for
        the empty matrix.
    """
    n = S.nrows()
    if n == 0:
        return True
    if S != S.transpose():
        return False
    P, _, _, U = S.fflu()
    for i in range(n):
        if P[i, i] != 1 or U[i, i] <= 0:
            return False
    return True


def is_pd_fractions(S: Sequence[Sequence[Fraction]]) -> bool:
    """Exact positive definiteness of a symmetric rational matrix (cleared to integers, then fflu).

    Parameters
    ----------
    S : sequence of sequence of Fraction
        A square rational matrix (ints and exactly representable floats are accepted as Fractions).

    Returns
    -------
    bool
        True exactly when S is symmetric positive definite (multiplied by the lcm of its denominators, which
        changes neither, then :func:`is_pd_int`).
    """
    import math

    import flint

    den = 1
    for row in S:
        for v in row:
            den = math.lcm(den, Fraction(v).denominator)
    ints = [[int(Fraction(v) * den) for v in row] for row in S]
    return is_pd_int(flint.fmpz_mat(ints))


def pow2(k: int) -> int:
    """:math:`2^k` as an exact integer for k >= 0, 0 for k < 0.

    Parameters
    ----------
    k : int
        The exponent (the callers pass the difference of a term's exponent and the common one, never negative).

    Returns
    -------
    int
        ``1 << k``, or 0.
    """
    return 1 << k if k >= 0 else 0


class ExactStability:
    """The stability LMIs of a formulation in exact integers for given vertices, X and gains F.

    ``matrix(n, shift)`` returns :math:`s_n (S_n - \\mathrm{shift}\\,I)` times a common power of two (the
    scaled LMI of :class:`~lmict.symbolic.design.formulation.StabilityLMIs`), with :math:`M_l = F_lX` formed
    exactly from the floats actually used.
    """

    def __init__(self, A: Sequence[np.ndarray], B: Sequence[np.ndarray], X: np.ndarray, F: Sequence[np.ndarray],
                 alpha: float) -> None:
        import flint

        self.n2 = X.shape[0]
        (Ai, eA) = dyadic(list(A))
        (Bi, eB) = dyadic(list(B))
        ([Xi], eX) = dyadic([X])
        (Fi, eF) = dyadic(list(F))
        ([[[ai]]], ea) = dyadic([np.array([[alpha]])])
        self._X = flint.fmpz_mat(Xi)
        self._A = [flint.fmpz_mat(a) for a in Ai]
        self._B = [flint.fmpz_mat(b) for b in Bi]
        self._M = [flint.fmpz_mat(f) * self._X for f in Fi]                 # M_l = F_l X, exponent eF + eX
        self.e_ax, self.e_bm, self.e_x = eA + eX, eB + eF + eX, ea + eX
        self.alpha_int = ai
        self._px: dict[int, object] = {}
        self._qm: dict[tuple[int, int], object] = {}

    def _sym(self, M):
        return M + M.transpose()

    def ax(self, v: int):
        """:math:`A_vX + XA_v^T` in integers (exponent ``e_ax``), cached per vertex.

        Parameters
        ----------
        v : int
            The vertex index.

        Returns
        -------
        flint.fmpz_mat
            The symmetric integer matrix, n x n.
        """
        if v not in self._px:
            self._px[v] = self._sym(self._A[v] * self._X)
        return self._px[v]

    def bm(self, v: int, l: int):
        """:math:`B_vM_l + M_l^TB_v^T` in integers (exponent ``e_bm``), cached per vertex and gain.

        Parameters
        ----------
        v : int
            The vertex index.
        l : int
            The gain index (:math:`M_l = F_lX`).

        Returns
        -------
        flint.fmpz_mat
            The symmetric integer matrix, n x n.
        """
        key = (v, l)
        if key not in self._qm:
            self._qm[key] = self._sym(self._B[v] * self._M[l])
        return self._qm[key]

    def is_pd(self, st, n: int, shift: float) -> bool:
        """Is the n-th stability LMI S_n - shift I positive definite (exactly)?

        Parameters
        ----------
        st : StabilityLMIs
            The formulation's stability LMIs (coefficients, vertices, gains and scale :math:`s_n` of each).
        n : int
            Which LMI.
        shift : float
            The shift :math:`\\delta_n` (:func:`~lmict.symbolic.design.certificate.stability_shift`), subtracted
        exactly.

        Returns
        -------
        bool
            True exactly when :math:`s_n S_n - s_n\\delta_n I \\succ 0` in integer arithmetic.
        """
        import flint

        ([[[dint]]], ed) = dyadic([np.array([[shift]])]) if shift else ([[[0]]], 0)
        S, E = self.scaled(st, n, ed)
        if dint:
            ident = flint.fmpz_mat([[1 if i == j else 0 for j in range(self.n2)] for i in range(self.n2)])
            S -= ident * (int(st.scale[n]) * dint * pow2(ed - E))
        return is_pd_int(S)

    def scaled(self, st, n: int, e_floor: int | None = None) -> tuple[object, int]:
        """(S, E): the n-th stability LMI as :math:`s_nS_n = 2^E S` with S an integer matrix (E at most
        ``e_floor``, the exponent of a term to be added).

        Parameters
        ----------
        st : StabilityLMIs
            The formulation's stability LMIs.
        n : int
            Which LMI.
        e_floor : int, optional
            The exponent of a term to be added to the result (the shift's), so that E is at most it.

        Returns
        -------
        S : flint.fmpz_mat
            The integer matrix, n x n.
        E : int
            The exponent: :math:`s_nS_n = 2^E S`.
        """
        import flint

        E = min(self.e_ax, self.e_bm, self.e_x, *(() if e_floor is None else (e_floor,)))
        S = flint.fmpz_mat(self.n2, self.n2)
        for t in range(2):
            c = int(st.ax_c[n, t])
            if c:
                S += self.ax(int(st.ax_v[n, t])) * (c * pow2(self.e_ax - E))
        for t in range(3):
            c = int(st.bm_c[n, t])
            if c:
                S += self.bm(int(st.bm_v[n, t]), int(st.bm_l[n, t])) * (c * pow2(self.e_bm - E))
        xc = int(st.x_c[n])
        if xc and self.alpha_int:
            S += self._X * (xc * self.alpha_int * pow2(self.e_x - E))
        return S, E
