"""The LMIs of a design in clarabel's conic form, assembled with numpy, solved directly.

Each LMI :math:`S(x) \\succeq \\epsilon I` is affine in the unknowns x = (the upper triangle of X, the entries
of every gain :math:`M_l`, objective auxiliaries) and becomes a PSD-triangle cone
:math:`s = b - Ax = \\mathrm{svec}(S(x) - \\epsilon I)` (upper triangle, column-major, off-diagonals times
:math:`\\sqrt2`: clarabel's convention).  The stability LMIs of :mod:`lmict.symbolic.design.formulation` are linear
combinations of the maps :math:`X \\mapsto A_iX + XA_i^T`, :math:`M \\mapsto B_iM + M^TB_i^T` and
:math:`X \\mapsto X`, computed once per vertex in svec coordinates, so thousands of LMIs are assembled by
array indexing in milliseconds: construction costs less than the solve.

Everything is in the coordinates scaled by the box (:math:`\\bar e = D\\tilde e`, :math:`u = S_u\\tilde u`), a
congruence that leaves feasibility unchanged and conditions the problem.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .formulation import Formulation
from .lmis import ConstraintGroup

log = logging.getLogger(__name__)
SQRT2 = float(np.sqrt(2.0))


def svec_indices(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, scale) of the svec order: (0,0), (0,1), (1,1), (0,2), ... with sqrt(2) off the diagonal.

    Parameters
    ----------
    n : int
        The order of the symmetric matrices.

    Returns
    -------
    rows, cols : (n(n+1)/2,) ndarray of int
        The upper triangle, column by column.
    scale : (n(n+1)/2,) ndarray
        1 on the diagonal, :math:`\\sqrt 2` off it.
    """
    rows, cols = [], []
    for j in range(n):
        for i in range(j + 1):
            rows.append(i)
            cols.append(j)
    r, c = np.array(rows), np.array(cols)
    return r, c, np.where(r == c, 1.0, SQRT2)


def svec(S: np.ndarray) -> np.ndarray:
    """svec of (..., n, n) symmetric matrices -> (..., n(n+1)/2).

    Parameters
    ----------
    S : (..., n, n) ndarray
        Symmetric matrices (only the upper triangle is read).

    Returns
    -------
    (..., n(n+1)/2) ndarray
        Their svec (clarabel's PSD-triangle order and scaling).
    """
    r, c, s = svec_indices(S.shape[-1])
    return S[..., r, c] * s


def sym_basis(n: int) -> np.ndarray:
    """(n(n+1)/2, n, n): E_v with X = sum_v x_v E_v, x the upper triangle (svec order, unscaled).

    Parameters
    ----------
    n : int
        The order of X.

    Returns
    -------
    (n(n+1)/2, n, n) ndarray
        The basis matrices :math:`E_v` (1 at (i, j) and (j, i)).
    """
    r, c, _ = svec_indices(n)
    E = np.zeros((r.size, n, n))
    E[np.arange(r.size), r, c] = 1.0
    E[np.arange(r.size), c, r] = 1.0
    return E


def unsvec_x(x: np.ndarray, n: int) -> np.ndarray:
    """The symmetric matrix from its upper-triangle variables.

    Parameters
    ----------
    x : (n(n+1)/2,) ndarray
        The upper triangle of X, in svec order, unscaled (the solver's X variables).
    n : int
        The order of X.

    Returns
    -------
    (n, n) ndarray
        X, symmetric.
    """
    r, c, _ = svec_indices(n)
    X = np.zeros((n, n))
    X[r, c] = x
    X[c, r] = x
    return X


class Assembler:
    """Collects cones row by row: ``add(cols_vals_per_row, b, cone)``; rows are numbered as they come."""

    def __init__(self) -> None:
        self.row = 0
        self.r_parts: list[np.ndarray] = []
        self.c_parts: list[np.ndarray] = []
        self.v_parts: list[np.ndarray] = []
        self.b_parts: list[np.ndarray] = []
        self.cones: list = []

    def add(self, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, b: np.ndarray, cones: list) -> None:
        """``rows`` are local (0-based within this group); ``b`` its right-hand side; ``cones`` in order.

        Parameters
        ----------
        rows : ndarray of int
            Local row of each nonzero of A (0-based within this group).
        cols : ndarray of int
            Column (unknown) of each nonzero.
        vals : ndarray
            The nonzeros of A.
        b : ndarray
            The group's right-hand side, one entry per row (its size is the number of rows added).
        cones : list
            The clarabel cones of these rows, in order.
        """
        self.r_parts.append(np.asarray(rows, int).ravel() + self.row)
        self.c_parts.append(np.asarray(cols, int).ravel())
        self.v_parts.append(np.asarray(vals, float).ravel())
        self.b_parts.append(np.asarray(b, float).ravel())
        self.cones.extend(cones)
        self.row += int(np.asarray(b).size)

    def matrices(self, n_var: int) -> tuple[sp.csc_matrix, np.ndarray]:
        """A and b of ``s = b - Ax`` over every group added, the zeros dropped.

        Parameters
        ----------
        n_var : int
            The number of unknowns (columns of A).

        Returns
        -------
        A : scipy.sparse.csc_matrix
            (rows, n_var).
        b : ndarray
            (rows,).
        """
        rows = np.concatenate(self.r_parts) if self.r_parts else np.zeros(0, int)
        cols = np.concatenate(self.c_parts) if self.c_parts else np.zeros(0, int)
        vals = np.concatenate(self.v_parts) if self.v_parts else np.zeros(0)
        keep = vals != 0
        A = sp.csc_matrix((vals[keep], (rows[keep], cols[keep])), shape=(self.row, n_var))
        return A, np.concatenate(self.b_parts) if self.b_parts else np.zeros(0)


@dataclass
class ScaledProblem:
    """The numbers of one solve: scaled vertices, bounds, and the layout of the unknowns."""

    A: np.ndarray            # (r, n2, n2) scaled vertices
    B: np.ndarray            # (r, n2, m)
    formulation: Formulation
    alpha: float
    mu: np.ndarray | None    # scaled input bounds (ones when given)
    x0: np.ndarray | None
    outputs: list            # [(C rows (k, n2), lambda)]
    in_box: list             # [(k, b)]
    #: the torque LMIs (:func:`lmict.symbolic.design.torquelmi.scaled_rows`): [(gain coefficients (m,), X-row
    #: coefficients (n2,), t^2)], each for every gain
    torque: list | None = None

    @property
    def n2(self) -> int:
        """The length n of the (scaled) error state."""
        return self.A.shape[1]

    @property
    def m(self) -> int:
        """The number m of inputs."""
        return self.B.shape[2]

    @property
    def nX(self) -> int:
        """The number of X unknowns, :math:`n(n+1)/2` (its upper triangle)."""
        return self.n2 * (self.n2 + 1) // 2

    def gain_cols(self, l: int) -> np.ndarray:
        """Columns of gain l's entries (row-major m x n2).

        Parameters
        ----------
        l : int
            The gain index (0 .. r_gains - 1).

        Returns
        -------
        (m n,) ndarray of int
            The columns of :math:`M_l`'s entries, after X's and the earlier gains'.
        """
        start = self.nX + l * self.m * self.n2
        return np.arange(start, start + self.m * self.n2)

    @property
    def n_base(self) -> int:
        """The number of unknowns before any objective auxiliary: X's and every gain's."""
        return self.nX + self.formulation.r_gains * self.m * self.n2


#: the largest conic assembly a design builds (bytes, estimated by :func:`construction_bytes`)
MAX_CONSTRUCTION_BYTES = 2 * 2 ** 30


def construction_bytes(f: Formulation, n2: int, m: int) -> int:
    """Peak bytes of the stability assembly (:func:`_maps`, :func:`_add_stability`): the dense images of
    the X basis at every vertex (twice: products and svec), the stacked blocks and their triplets.

    Parameters
    ----------
    f : Formulation
        Its r vertices and number of stability LMIs.
    n2 : int
        The length n of the error state.
    m : int
        The number of inputs.

    Returns
    -------
    int
        The estimated peak bytes (compared with :data:`MAX_CONSTRUCTION_BYTES` before anything is built).
    """
    ns = n2 * (n2 + 1) // 2
    per_vertex = 2 * ns * n2 * n2 + 2 * m * n2 * n2 * n2
    stacked = f.n_stability() * ns * (ns + 3 * m * n2) * 3          # values, rows, cols
    return 8 * (f.r * per_vertex + stacked)


def _maps(pr: ScaledProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """svec images of the basis: T_AX (r, ns, nX), T_BM (r, ns, m n2), T_X (ns, nX)."""
    n2, m = pr.n2, pr.m
    E = sym_basis(n2)                                            # (nX, n2, n2)
    AE = np.einsum("rij,vjk->rvik", pr.A, E)
    T_AX = svec(AE + AE.transpose(0, 1, 3, 2)).transpose(0, 2, 1)
    Em = np.zeros((m * n2, m, n2))
    Em[np.arange(m * n2), np.repeat(np.arange(m), n2), np.tile(np.arange(n2), m)] = 1.0
    BE = np.einsum("rij,wjk->rwik", pr.B, Em)                   # B_i M for M = unit
    T_BM = svec(BE + BE.transpose(0, 1, 3, 2)).transpose(0, 2, 1)
    T_X = svec(E).T
    return T_AX, T_BM, T_X


def _add_stability(asm: Assembler, pr: ScaledProblem, eps: float) -> None:
    st = pr.formulation.stability
    n2 = pr.n2
    ns = n2 * (n2 + 1) // 2
    T_AX, T_BM, T_X = _maps(pr)
    N = st.count
    Xblock = np.einsum("nt,ntsv->nsv", st.ax_c.astype(float), T_AX[st.ax_v]) + \
        (st.x_c * pr.alpha)[:, None, None] * T_X[None]
    lrows = (np.arange(N)[:, None] * ns + np.arange(ns)[None, :])       # (N, ns)
    R = np.broadcast_to(lrows[:, :, None], Xblock.shape)
    C = np.broadcast_to(np.arange(pr.nX)[None, None, :], Xblock.shape)
    rows, cols, vals = [R.ravel()], [C.ravel()], [(-Xblock).ravel()]
    mn = pr.m * n2
    for t in range(3):
        c = st.bm_c[:, t].astype(float)
        used = c != 0
        if not np.any(used):
            continue
        blk = c[used, None, None] * T_BM[st.bm_v[used, t]]               # (Nu, ns, mn)
        cols_t = pr.nX + st.bm_l[used, t][:, None, None] * mn + np.arange(mn)[None, None, :]
        rows.append(np.broadcast_to(lrows[used][:, :, None], blk.shape).ravel())
        cols.append(np.broadcast_to(cols_t, blk.shape).ravel())
        vals.append((-blk).ravel())
    b = (-(st.scale * eps)[:, None] * svec(np.eye(n2))[None, :]).ravel()
    import clarabel

    asm.add(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), b,
            [clarabel.PSDTriangleConeT(n2)] * N)


def _block_lmi(asm: Assembler, size: int, entries: list, const: np.ndarray, eps: float) -> None:
    """One LMI of ``size``: ``entries`` = [(i, j, col, coef)] linear terms of S[i, j] (i <= j), ``const`` S0."""
    import clarabel

    r, c, scale = svec_indices(size)
    index = {(int(i), int(j)): k for k, (i, j) in enumerate(zip(r, c, strict=True))}
    rows, cols, vals = [], [], []
    for i, j, col, coef in entries:
        i, j = min(i, j), max(i, j)
        k = index[(i, j)]
        rows.append(k)
        cols.append(col)
        vals.append(-coef * scale[k])
    b = svec(const - eps * np.eye(size))
    asm.add(np.array(rows, int), np.array(cols, int), np.array(vals), b, [clarabel.PSDTriangleConeT(size)])


def _x_entries(n2: int, offset: int = 0) -> list:
    """S[offset+p, offset+q] = X[p, q] for the upper triangle."""
    r, c, _ = svec_indices(n2)
    return [(offset + int(p), offset + int(q), v, 1.0) for v, (p, q) in enumerate(zip(r, c, strict=True))]


def assemble(pr: ScaledProblem, off: frozenset, eps: float, objective: str, d: np.ndarray, su: np.ndarray):
    """(P, q, A, b, cones, n_var, extra) of the conic problem; ``extra`` locates objective variables.

    Parameters
    ----------
    pr : ScaledProblem
        The scaled vertices, bounds and the layout of the unknowns.
    off : frozenset of ConstraintGroup
        The constraint groups left out.
    eps : float
        The margin: each stability LMI :math:`\\succeq \\varepsilon I`, the others
        :math:`\\succeq 10^{-3}\\varepsilon I`.
    objective : {"feasibility", "logdet", "trace", "gains", "volume"}
        What is optimized (volume: log det X, on each box the volume search tries).
    d : (n,) ndarray
        The state scaling (box half-widths), for the trace objective in unscaled coordinates.
    su : (m,) ndarray
        The input scaling, for the gains objective.

    Returns
    -------
    P : scipy.sparse.csc_matrix
        The (zero) quadratic cost.
    q : ndarray
        The linear cost.
    A : scipy.sparse.csc_matrix
        The constraint matrix of ``s = b - Ax``.
    b : ndarray
        Its right-hand side.
    cones : list
        The clarabel cones, in row order.
    n_var : int
        The number of unknowns.
    extra : dict
        Where the objective's auxiliary unknowns are (``t`` for log det, ``kappa`` for gains).
    """
    import clarabel

    G = ConstraintGroup
    n2, m = pr.n2, pr.m
    asm = Assembler()
    _block_lmi(asm, n2, _x_entries(n2), np.zeros((n2, n2)), eps)            # X > 0
    _add_stability(asm, pr, eps)
    weak = eps * 1e-3
    if G.INPUT not in off and pr.mu is not None:
        for l in range(pr.formulation.r_gains):
            cols = pr.gain_cols(l).reshape(m, n2)
            for k in range(m):
                ent = _x_entries(n2) + [(n2, j, int(cols[k, j]), 1.0) for j in range(n2)]
                const = np.zeros((n2 + 1, n2 + 1))
                const[n2, n2] = pr.mu[k] ** 2
                _block_lmi(asm, n2 + 1, ent, const, weak)
    if G.INPUT not in off and pr.torque:
        _add_torque(asm, pr, weak)
    if G.INITIAL not in off and pr.x0 is not None:
        const = np.zeros((n2 + 1, n2 + 1))
        const[0, 0] = 1.0
        const[0, 1:] = const[1:, 0] = pr.x0
        _block_lmi(asm, n2 + 1, _x_entries(n2, 1), const, weak)
    if G.OUTPUT not in off:
        r, c, _ = svec_indices(n2)
        for C, lam in pr.outputs:
            for row in np.atleast_2d(C):
                ent = _x_entries(n2)
                for v, (p_, q_) in enumerate(zip(r, c, strict=True)):     # (C X)[j] = sum_p C_p X[p, j]
                    for j in range(n2):
                        coef = (row[p_] if j == q_ else 0.0) + (row[q_] if (j == p_ and p_ != q_) else 0.0)
                        if coef:
                            ent.append((j, n2, v, coef))
                const = np.zeros((n2 + 1, n2 + 1))
                const[n2, n2] = lam ** 2
                _block_lmi(asm, n2 + 1, ent, const, weak)
    if G.IN_BOX not in off and pr.in_box:
        r, c, _ = svec_indices(n2)
        diag = {int(p): v for v, (p, q) in enumerate(zip(r, c, strict=True)) if p == q}
        ks = [k for k, _ in pr.in_box]
        asm.add(np.arange(len(ks)), np.array([diag[k] for k in ks]), np.ones(len(ks)),
                np.array([b * b - weak for _, b in pr.in_box]), [clarabel.NonnegativeConeT(len(ks))])
    q, n_var, extra = _add_objective(asm, pr, objective, d, su)
    A, b = asm.matrices(n_var)
    P = sp.csc_matrix((n_var, n_var))
    return P, q, A, b, asm.cones, n_var, extra


def _add_objective(asm: Assembler, pr: ScaledProblem, objective: str, d: np.ndarray, su: np.ndarray
                   ) -> tuple[np.ndarray, int, dict]:
    """The linear cost q of ``objective``, with its auxiliary unknowns and cones (the number of unknowns after)."""
    n2, m = pr.n2, pr.m
    n_var = pr.n_base
    q = np.zeros(n_var)
    extra: dict = {}
    if objective == "trace":
        r, c, _ = svec_indices(n2)
        for v, (p_, q_) in enumerate(zip(r, c, strict=True)):
            if p_ == q_:
                q[v] = -(d[p_] ** 2)
    elif objective == "gains":
        kap = n_var
        n_var += 1
        q = np.append(q, 1.0)
        extra["kappa"] = kap
        for l in range(pr.formulation.r_gains):
            cols = pr.gain_cols(l).reshape(m, n2)
            ent = _x_entries(n2) + [(n2 + k, j, int(cols[k, j]), float(su[k])) for k in range(m) for j in range(n2)]
            ent += [(n2 + k, n2 + k, kap, 1.0) for k in range(m)]
            _block_lmi(asm, n2 + m, ent, np.zeros((n2 + m, n2 + m)), 0.0)
    elif objective in ("logdet", "volume"):             # volume: log det X on each box the search tries
        n_var = _add_logdet(asm, pr, n_var, extra)
        q = np.zeros(n_var)
        q[extra["t"]] = -1.0
    return q, n_var, extra


def _add_torque(asm: Assembler, pr: ScaledProblem, eps: float) -> None:
    """[X, r'; r, t^2] >= eps I with r = g M_l + o X (each row of :attr:`ScaledProblem.torque`, each gain l)."""
    n2, m = pr.n2, pr.m
    r, c, _ = svec_indices(n2)
    var = {}
    for v, (p_, q_) in enumerate(zip(r, c, strict=True)):
        var[(int(p_), int(q_))] = var[(int(q_), int(p_))] = v
    for g, o, t2 in pr.torque:
        for l in range(pr.formulation.r_gains):
            cols = pr.gain_cols(l).reshape(m, n2)
            ent = _x_entries(n2)
            for col in range(n2):
                ent += [(n2, col, int(cols[i, col]), float(g[i])) for i in range(m) if g[i] != 0]
                ent += [(n2, col, var[(p_, col)], float(o[p_])) for p_ in range(n2) if o[p_] != 0]
            const = np.zeros((n2 + 1, n2 + 1))
            const[n2, n2] = t2
            _block_lmi(asm, n2 + 1, ent, const, eps)


def _add_logdet(asm: Assembler, pr: ScaledProblem, n_var: int, extra: dict) -> int:
    """maximize log det X as sum t_i with [X, Z; Z', diag(Z)] >= 0, Z lower triangular, exp(t_i) <= Z_ii."""
    import clarabel

    n2 = pr.n2
    zcols = {}
    for i in range(n2):
        for j in range(i + 1):
            zcols[(i, j)] = n_var
            n_var += 1
    tcols = list(range(n_var, n_var + n2))
    n_var += n2
    ent = _x_entries(n2)
    for (i, j), col in zcols.items():
        ent.append((i, n2 + j, col, 1.0))                  # Z block (upper right)
    for i in range(n2):
        ent.append((n2 + i, n2 + i, zcols[(i, i)], 1.0))    # diag(Z) block
    _block_lmi(asm, 2 * n2, ent, np.zeros((2 * n2, 2 * n2)), 0.0)
    for i in range(n2):                                      # s = (t_i, 1, Z_ii) in K_exp
        asm.add(np.array([0, 2]), np.array([tcols[i], zcols[(i, i)]]), np.array([-1.0, -1.0]),
                np.array([0.0, 1.0, 0.0]), [clarabel.ExponentialConeT()])
    extra["t"] = tcols
    return n_var


@dataclass
class ConicSolution:
    """One clarabel solve: the status (``solved``, ``infeasible`` or ``error: ...``), the unknowns x (None unless
    solved), the construction and solve times [s] and the iterations.
    """
    status: str
    x: np.ndarray | None
    seconds_construct: float
    seconds_solve: float
    iterations: int


@contextlib.contextmanager
def native_output_logged(who: str) -> Iterator[None]:
    """What compiled code writes to the process's stdout and stderr (file descriptors 1 and 2) while the block
    runs goes to the log (INFO, ``who: line``) instead of the terminal: clarabel's Rust core prints lines such
    as ``Eigval error: Eigen(1)`` itself when an iterate breaks down, before lmict can report the failure in
    its one line.  Python's own streams are flushed first and are not affected otherwise.  (Process-wide
    while the block runs: another thread writing to fd 1 or 2 meanwhile is logged too.)

    Parameters
    ----------
    who : str
        The name the logged lines start with (``clarabel``).

    Yields
    ------
    None
        While the block runs, fds 1 and 2 go to a temporary file, logged when it ends.
    """
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    saved: list[tuple[int, int]] = []
    with tempfile.TemporaryFile() as sink:
        try:
            for fd in (1, 2):
                saved.append((fd, os.dup(fd)))
                os.dup2(sink.fileno(), fd)
        except OSError as err:          # no such descriptor (a daemon): nothing to keep off the terminal
            log.debug("native output of %s not redirected: %s", who, err)
        try:
            yield
        finally:
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            for line in sink.read(1 << 16).decode("utf-8", "replace").splitlines():
                if line.strip():
                    log.info("%s: %s", who, line.rstrip())


def solve_conic(pr: ScaledProblem, off: frozenset, eps: float, objective: str, d: np.ndarray, su: np.ndarray,
                options: dict | None = None) -> ConicSolution:
    """Assemble and solve; status one of solved / infeasible / error.  A log-det (or volume) solve that stops
    short of a solution is tried again with the settings :data:`EXP_CONE_RETRIES`, in turn.

    Parameters
    ----------
    pr : ScaledProblem
        The scaled vertices, bounds and the layout of the unknowns.
    off : frozenset of ConstraintGroup
        The constraint groups left out.
    eps : float
        The margin: each stability LMI :math:`\\succeq \\varepsilon I`, the others
        :math:`\\succeq 10^{-3}\\varepsilon I`.
    objective : {"feasibility", "logdet", "trace", "gains", "volume"}
        What is optimized (volume: log det X, on each box the volume search tries).
    d : (n,) ndarray
        The state scaling (box half-widths), for the trace objective in unscaled coordinates.
    su : (m,) ndarray
        The input scaling, for the gains objective.
    options : dict, optional
        clarabel settings to set (the spec's ``solver_options``).

    Returns
    -------
    ConicSolution
        The last try's status and x, the construction time and the total solve time.
    """
    t0 = time.perf_counter()
    P, q, A, b, cones, _, _ = assemble(pr, off, eps, objective, d, su)
    t1 = time.perf_counter()
    tries = (options or {},) + (tuple({**alt, **(options or {})} for alt in EXP_CONE_RETRIES)
                                if objective in ("logdet", "volume") else ())
    spent = 0.0
    for n, opts in enumerate(tries):
        out = _solve_once(P, q, A, b, cones, opts)
        spent += out.seconds_solve
        if out.status in ("solved", "infeasible"):
            break
        if n + 1 < len(tries):
            log.info("clarabel: %s on the %s objective; again with %s", out.status, objective, tries[n + 1])
    return ConicSolution(out.status, out.x, t1 - t0, spent, out.iterations)


#: the settings a log-det solve is tried again with, in turn, when clarabel stops short of a solution
#: (InsufficientProgress on several acrobot boxes: its equilibration of the exponential cones' rows; measured
#: to solve them, issue 27); the solution is re-checked in exact arithmetic as any other
EXP_CONE_RETRIES = ({"static_regularization_constant": 1e-7}, {"equilibrate_enable": False},
                    {"static_regularization_constant": 1e-7, "equilibrate_enable": False})


def _solve_once(P, q, A, b, cones, options: dict) -> ConicSolution:
    """One clarabel solve with ``options`` set on its default settings (its construction time left 0)."""
    import clarabel

    t0 = t1 = time.perf_counter()
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for k, v in (options or {}).items():
        setattr(settings, k, v)
    try:
        with native_output_logged("clarabel"):
            sol = clarabel.DefaultSolver(P, q, A, b, cones, settings).solve()
    except (RuntimeError, ValueError, TypeError) as err:
        log.info("clarabel failed: %s", err)
        return ConicSolution(f"error: {err}", None, t1 - t0, time.perf_counter() - t1, 0)
    except BaseException as err:
        # a Rust panic inside clarabel arrives as pyo3's PanicException, a BaseException: a solver failure,
        # reported as such; everything else (KeyboardInterrupt, SystemExit ...) propagates
        if type(err).__name__ != "PanicException":
            raise
        log.info("clarabel panicked: %s", err)
        return ConicSolution(f"error: solver panic ({err})", None, t1 - t0, time.perf_counter() - t1, 0)
    t2 = time.perf_counter()
    status = str(sol.status)
    log.info("clarabel: %s in %d iterations (construct %.3f s, solve %.3f s, %d rows)", status, sol.iterations,
             t1 - t0, t2 - t1, A.shape[0])
    if status in ("Solved", "AlmostSolved"):
        return ConicSolution("solved", np.asarray(sol.x, float), t1 - t0, t2 - t1, int(sol.iterations))
    if "Infeasible" in status:
        return ConicSolution("infeasible", None, t1 - t0, t2 - t1, int(sol.iterations))
    return ConicSolution(f"error: {status}", None, t1 - t0, t2 - t1, int(sol.iterations))
