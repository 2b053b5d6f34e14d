r"""The robust stability LMIs of (12) with diagonal multipliers, solved and re-checked in exact arithmetic.

With the structured perturbation of :mod:`lmict.symbolic.robust.perturbation`,
:math:`w = \sum_k \delta_k\rho_k e_{r_k}\xi_{b_k}`, :math:`|\delta_k| \le 1`, :math:`\xi = [\bar e; u]`, the same
at every vertex, each vertex pair's
:math:`\Gamma_{il} = \mathrm{sym}(A_iX + B_iM_l) + 2\alpha X` of the true loop becomes
:math:`\Gamma_{il} + \mathrm{sym}(D\Delta(E_1X + E_2M_l))`.  A stability LMI of the relaxation is
:math:`S_n = -\frac1{s_n}\sum_t c_t\Gamma_t \succ 0` with :math:`\sum_t c_t = W_n` (the same weight on its A- and
B-terms), so the true one is :math:`S_n - \frac1{s_n}\mathrm{sym}(D\Delta Q_n)` with
:math:`Q_n = W_nE_1X + E_2\sum_t c_tM_{l_t}`.  For diagonal :math:`\Lambda_n \succ 0` and
:math:`\Delta^2 \preceq I`, :math:`\mathrm{sym}(D\Delta Q) \preceq D\Lambda D^T + Q^T\Lambda^{-1}Q`, hence (Schur)

.. math::

    \mathcal{R}_n = \begin{bmatrix} s_nS_n - D\Lambda_nD^T & Q_n^T \\ Q_n & \Lambda_n \end{bmatrix} \succ \sigma_n I

implies the true LMI for every parameter vector in the box and every state of the box.  In the corner form of
:mod:`lmict.symbolic.robust.corners` the true loop is a convex combination (weights :math:`\lambda_c(\theta)`) of
one loop per corner of the parameter box, each a :class:`Scenario` with its own folded vertices, entries and
multipliers: the LMIs of every scenario, with a common X and common :math:`M_l`, imply those of the combination
(they are affine in the vertices).
:math:`D\Lambda D^T = \sum_k\lambda_k\rho_k^2e_{r_k}e_{r_k}^T` and every other entry is a product of the floats
actually used, so :math:`\mathcal R_n - \sigma_nI` is decided in exact integers (Sylvester, fraction-free).  The
shift :math:`\sigma_n = W_n(\mathrm{base} + \rho_g\max_l\|M_l\|_F)` covers the polytope's own error budget (the
:func:`~lmict.symbolic.design.certificate.perturbation_base` of its vertex rounding, entry errors and the gains'
relative error :math:`\rho_g`, with :math:`\|B_i\|` grown by :math:`\|J_2\|`) and that error's effect on
:math:`Q_n`: a perturbation of :math:`\mathcal R_n` of norm below :math:`\sigma_n` keeps it positive definite.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..design.certificate import LMICheck, _exact_other_lmis
from ..design.exactcheck import ExactStability, is_pd_int
from ..design.formulation import Formulation
from ..design.lmis import ConstraintGroup
from ..errors import DesignSpecError, SolverFailedError
from ..problem.spec import DesignSpec
from ..sector.errorbudget import IMPLEMENTATION_REL_ERROR
from ..sector.polytope import Polytope

log = logging.getLogger(__name__)

Entry = tuple[int, int, float]          # (row r, column b of xi = [e; u], radius rho)


@dataclass(frozen=True, eq=False)
class Scenario:
    """One loop the robust LMIs must hold for: a corner of the parameter box (:mod:`lmict.symbolic.robust.corners`)
    with its folded vertices and the structured perturbation about them; every scenario shares X and the gains."""

    A: tuple[np.ndarray, ...]
    B: tuple[np.ndarray, ...]
    entries: tuple[Entry, ...]
    #: the radii of J2 about the folded centres (they grow the norm of B in the shift)
    rad2: np.ndarray


def weights(st) -> np.ndarray:
    """:math:`W_n`: the total weight of the Gammas in each stability LMI (that of its B-terms; its A-terms and
    its alpha-term carry the same).

    Parameters
    ----------
    st : StabilityLMIs
        The stability LMIs of the relaxation (their coefficient arrays ``ax_c``, ``bm_c``, ``x_c``).

    Returns
    -------
    (N,) ndarray
        :math:`W_n` per stability LMI (integers).

    Raises
    ------
    DesignSpecError
        When an LMI's A-, B- and alpha-terms do not carry the same total weight, or its weights are not all of
        one sign (the robust bound needs both).
    """
    w = np.abs(st.bm_c).sum(axis=1)
    if not (np.array_equal(w, np.abs(st.ax_c).sum(axis=1)) and np.array_equal(2 * w, np.abs(st.x_c))):
        raise DesignSpecError("a stability LMI of this relaxation does not weigh its Gammas alike: the robust "
                              "certificate does not apply to it")
    # S_n = -(1/s_n) sum_t c_t Gamma_t with every c_t of one sign (negative): then the Gammas' perturbations add
    # up to -sym(D Delta Q_n) with Q_n built from |c_t|; a relaxation with mixed signs would not
    if any(np.any(np.asarray(a) > 0) for a in (st.bm_c, st.ax_c, st.x_c)):
        raise DesignSpecError("a stability LMI of this relaxation weighs its Gammas with both signs: the robust "
                              "certificate's bound assumes one sign and does not apply to it")
    return w


def _small_base(poly: Polytope, B: Sequence[np.ndarray], X: np.ndarray, M: Sequence[np.ndarray], rad2: np.ndarray
                ) -> float:
    r""":func:`~lmict.symbolic.design.certificate.perturbation_base` of the polytope's own error budget (not the
    parameters'), with :math:`\|B\|_F` grown by :math:`\|J_2\|_F` (the gains' relative error acts on the true B),
    plus :math:`\rho_g\max_l\|M_l\|_F` (the same error in :math:`Q_n`)."""
    r = poly.r
    dA = max(float(np.linalg.norm(Polytope.perturbation(poly, i)[0])) for i in range(r))
    dB = max(float(np.linalg.norm(Polytope.perturbation(poly, i)[1])) for i in range(r))
    nB = max(float(np.linalg.norm(Bi)) for Bi in B) + float(np.linalg.norm(rad2))
    nX = float(np.linalg.norm(X))
    nM = max(float(np.linalg.norm(Mj)) for Mj in M)
    base = 2.0 * (dA * nX + (dB + IMPLEMENTATION_REL_ERROR * nB) * nM) + IMPLEMENTATION_REL_ERROR * nM
    return base * (1 + 1e-6) + 1e-300


def _q_rows(entries: Sequence[Entry], n2: int, Xm, Ms, st, n: int, w: int):
    """The rows of :math:`Q_n` (one per entry): :math:`W X[b]` for a state column, :math:`\\sum_t c_tM_{l_t}[j]`
    for input j (``Xm`` and ``Ms`` are anything indexable the same way: floats or cvxpy expressions)."""
    rows = []
    for _, b, _ in entries:
        if b < n2:
            rows.append(w * Xm[b, :])
        else:
            j = b - n2
            terms = [abs(int(st.bm_c[n, t])) * Ms[int(st.bm_l[n, t])][j, :] for t in range(3) if st.bm_c[n, t]]
            rows.append(sum(terms[1:], terms[0]))
    return rows


# ------------------------------------------------------------------------------------------ the SDP (scaled)
def solve_robust(poly: Polytope, scenarios: Sequence[Scenario], spec: DesignSpec, mu, hw, f: Formulation,
                 eps: float, d: np.ndarray, su: np.ndarray):
    r"""Solve the robust LMIs of every scenario and (13) in scaled coordinates :math:`\bar e = D\tilde e`,
    :math:`u = S_u\tilde u` (a congruence: the radii become :math:`\rho_k s_{b_k}/d_{r_k}`) with cvxpy/Clarabel;
    returns (X, M_l, one lambda (N, K_c) per scenario) mapped back (:math:`\lambda_k \to \tilde\lambda_ks_{b_k}^2`),
    or None when infeasible.

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope (or its robust fold): its plant's name, for messages.
    scenarios : sequence of Scenario
        The loops the LMIs must hold for (one per corner of the parameter box): folded vertices :math:`A_i`
        (2n, 2n), :math:`B_i` (2n, m) and the structured entries (row r, column b of :math:`\xi = [\bar e; u]`,
        radius :math:`\rho`) about them.
    spec : DesignSpec
        The specification (alpha, the outputs, x0, the objective, the solver).
    mu : sequence of float or None
        The input bound :math:`\mu` per actuator of (13); None: no input LMI.
    hw : sequence of (int, float)
        The box's bounded coordinates and half-widths (the ellipsoid-in-box rows).
    f : Formulation
        The relaxation (its stability LMIs' coefficients and the number of gains).
    eps : float
        The margin: every LMI :math:`\succeq \varepsilon I` (the input LMIs :math:`10^{-3}\varepsilon`).
    d : (2n,) ndarray
        The state scaling :math:`\bar e = D\tilde e`.
    su : (m,) ndarray
        The input scaling :math:`u = S_u\tilde u`.

    Returns
    -------
    tuple or None
        (X (2n, 2n) symmetric, the :math:`M_l` (m, 2n), per scenario :math:`\lambda` (N, K_c) non-negative) in the
        original coordinates, or None when the solver reports no optimal solution.

    Raises
    ------
    SolverFailedError
        The solver failed numerically.
    """
    import cvxpy as cp

    n2, m = scenarios[0].A[0].shape[0], scenarios[0].B[0].shape[1]
    st = f.stability
    W = weights(st)
    Di = np.diag(1.0 / d)
    X = cp.Variable((n2, n2), symmetric=True)
    Ms = [cp.Variable((m, n2)) for _ in range(f.r_gains)]
    cons = [X >> eps * np.eye(n2)]
    lams, sbs = [], []
    for sc in scenarios:
        lam, sb, more = _scenario_constraints(sc, X, Ms, st, W, float(spec.alpha), Di, d, su, eps)
        lams.append(lam)
        sbs.append(sb)
        cons += more
    cons += _other_constraints(X, Ms, spec, mu, hw, d, su, eps * 1e-3)
    prob = cp.Problem(_objective(X, spec, d), cons)
    try:
        prob.solve(solver=spec.solver if spec.solver in cp.installed_solvers() else "CLARABEL",
                   **dict(spec.solver_options))
    except cp.error.SolverError as err:
        raise SolverFailedError(f"the SDP solver failed on the robust LMIs of {poly.sector.inversion.plant.name!r} "
                                f"({err}); this is not a proof of infeasibility") from None
    if prob.status not in ("optimal", "optimal_inaccurate"):
        log.info("robust LMIs: solver status %s", prob.status)
        return None
    Xv = np.diag(d) @ np.asarray(X.value) @ np.diag(d)
    Mv = [np.diag(su) @ np.asarray(Ml.value) @ np.diag(d) for Ml in Ms]
    lv = [np.zeros((st.count, 0)) if lam is None else np.maximum(np.asarray(lam.value), 0.0) * (sb ** 2)[None, :]
          for lam, sb in zip(lams, sbs, strict=True)]
    return 0.5 * (Xv + Xv.T), Mv, lv


def _scenario_constraints(sc: Scenario, X, Ms, st, W: np.ndarray, alpha: float, Di: np.ndarray, d: np.ndarray,
                          su: np.ndarray, eps: float):
    """The scaled robust stability LMIs of one scenario: (its multiplier variable or None, the entries' column
    scalings, the cvxpy constraints)."""
    import cvxpy as cp

    n2 = X.shape[0]
    entries = sc.entries
    As = [Di @ A @ np.diag(d) for A in sc.A]
    Bs = [Di @ B @ np.diag(su) for B in sc.B]
    sb = np.array([d[b] if b < n2 else su[b - n2] for _, b, _ in entries])
    rad_s = np.array([rho * sb[k] / d[r] for k, (r, _, rho) in enumerate(entries)])
    K = len(entries)
    G = np.zeros((n2, K))
    for k, (r, _, _) in enumerate(entries):
        G[r, k] = rad_s[k] ** 2
    lam = cp.Variable((st.count, K), nonneg=True) if K else None
    cons = []

    def sym(Z):
        return Z + Z.T

    for n in range(st.count):
        S = int(st.x_c[n]) * alpha * X
        for t in range(2):
            if st.ax_c[n, t]:
                S = S + int(st.ax_c[n, t]) * sym(As[int(st.ax_v[n, t])] @ X)
        for t in range(3):
            if st.bm_c[n, t]:
                S = S + int(st.bm_c[n, t]) * sym(Bs[int(st.bm_v[n, t])] @ Ms[int(st.bm_l[n, t])])
        if not K:
            cons.append(S >> eps * np.eye(n2))
            continue
        TL = S - cp.diag(G @ lam[n])
        Q = cp.vstack(_q_rows(entries, n2, X, Ms, st, n, int(W[n])))
        R = cp.bmat([[TL, Q.T], [Q, cp.diag(lam[n])]])
        cons.append(0.5 * (R + R.T) >> eps * np.eye(n2 + K))
    return lam, sb, cons


def _other_constraints(X, Ms, spec: DesignSpec, mu, hw, d: np.ndarray, su: np.ndarray, weak: float) -> list:
    """The other LMIs of (13) in the scaled coordinates: the input bound, x0, the outputs and the ellipsoid in the
    box (margin ``weak`` on the input and box rows), as cvxpy constraints."""
    import cvxpy as cp

    n2, m = X.shape[0], Ms[0].shape[0]
    cons = []
    if mu is not None:
        for Ml in Ms:
            for k in range(m):
                row = cp.reshape(Ml[k, :], (1, n2), order="C")
                B = cp.bmat([[X, row.T], [row, np.array([[(mu[k] / su[k]) ** 2]])]])
                cons.append(0.5 * (B + B.T) >> weak * np.eye(n2 + 1))
    if spec.x0 is not None:
        x0 = (np.asarray(spec.x0, float) / d).reshape(-1, 1)
        B = cp.bmat([[np.ones((1, 1)), x0.T], [x0, X]])
        cons.append(0.5 * (B + B.T) >> 0)
    for o in spec.outputs:
        for row in np.atleast_2d(np.asarray(o.C, float)):
            c = (row * d).reshape(1, -1)
            B = cp.bmat([[X, X @ c.T], [c @ X, np.array([[o.bound ** 2]])]])
            cons.append(0.5 * (B + B.T) >> 0)
    for k, b in hw:
        cons.append(X[k, k] <= (b / d[k]) ** 2 - weak)
    return cons


def _objective(X, spec: DesignSpec, d: np.ndarray):
    """The spec's objective on the scaled X: max log det, max the trace in the original units, or none."""
    import cvxpy as cp

    if spec.objective == "logdet":
        return cp.Maximize(cp.log_det(X))
    if spec.objective == "trace":
        return cp.Maximize(cp.sum(cp.multiply(d ** 2, cp.diag(X))))
    return cp.Minimize(0)


# ------------------------------------------------------------------------------------------ the exact check
#: the exact stability LMIs, scaled to integer matrices (:meth:`ExactStability.scaled`)
_Stability = ExactStability


def _robust_matrix(entries: Sequence[Entry], X: np.ndarray, F: Sequence[np.ndarray], lam: np.ndarray, n: int, st,
                   W: int, sigma: float, ex: _Stability) -> list[list[Fraction]]:
    r""":math:`\mathcal R_n - \sigma_nI` in exact rationals (module docstring)."""
    n2 = X.shape[0]
    S, E = ex.scaled(st, n)
    sc = Fraction(2) ** E
    Xq = [[Fraction(float(v)) for v in row] for row in X]
    Fq = [[[Fraction(float(v)) for v in row] for row in Fj] for Fj in F]
    Mq = [[[sum((Fl[j][p] * Xq[p][c] for p in range(n2)), Fraction(0)) for c in range(n2)] for j in range(len(Fl))]
          for Fl in Fq]
    K = len(entries)
    N = n2 + K
    R = [[Fraction(0)] * N for _ in range(N)]
    for i in range(n2):
        for j in range(n2):
            R[i][j] = Fraction(int(S[i, j])) * sc
    lq = [Fraction(float(v)) for v in lam]
    for k, (r, _, rho) in enumerate(entries):
        R[r][r] -= lq[k] * Fraction(float(rho)) ** 2
        R[n2 + k][n2 + k] = lq[k]

    class _Rows:        # Q rows from the exact X and M
        def __init__(self, A):
            self.A = A

        def __getitem__(self, ij):
            i, _ = ij
            return np.array(self.A[i], dtype=object)

    rows = _q_rows(entries, n2, _Rows(Xq), [_Rows(Ml) for Ml in Mq], st, n, W)
    for k, row in enumerate(rows):
        for c in range(n2):
            R[n2 + k][c] = R[c][n2 + k] = Fraction(row[c])
    s = Fraction(float(sigma))
    for i in range(N):
        R[i][i] -= s
    return R


def _is_pd_exact(R: list[list[Fraction]]) -> bool:
    """Positive definiteness of a dyadic-rational matrix, in integers (common power-of-two denominator)."""
    import flint

    den = max(v.denominator for row in R for v in row)
    return is_pd_int(flint.fmpz_mat([[int(v * den) for v in row] for row in R]))


def check_robust(poly: Polytope, scenarios: Sequence[Scenario], spec: DesignSpec, X: np.ndarray,
                 F: Sequence[np.ndarray], lams: Sequence[np.ndarray], mu, hw, f: Formulation) -> list[LMICheck]:
    """Every LMI of a robust design re-checked in exact arithmetic with the gains and multipliers used: the robust
    stability LMIs :math:`\\mathcal R_n \\succ \\sigma_nI` of every scenario and the others of (13) and the box (as
    :func:`~lmict.symbolic.design.certificate.verify` does them).

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope or its robust fold (its vertices' own error budget).
    scenarios : sequence of Scenario
        The loops the LMIs hold for (:func:`solve_robust`).
    spec : DesignSpec
        The specification (alpha, the outputs, x0, the objective, the solver).
    X : (2n, 2n) ndarray
        The design's X (symmetrized).
    F : sequence of (m, 2n) ndarray
        The gains :math:`F_l = M_lX^{-1}` as the law uses them.
    lams : sequence of ndarray
        The multipliers per scenario, each reshaped to (N, K_c).
    mu : sequence of float or None
        The input bound :math:`\\mu` per actuator of (13); None: no input LMI.
    hw : sequence of (int, float)
        The box's bounded coordinates and half-widths (the ellipsoid-in-box rows).
    f : Formulation
        The relaxation (its stability LMIs' coefficients and the number of gains).

    Returns
    -------
    list of LMICheck
        The robust stability LMIs (named ``robust <name>``, with ``@c`` the scenario when there are several, and
        their shift :math:`\\sigma_n`), then the other LMIs of (13) and the box, each decided exactly.

    Raises
    ------
    DesignSpecError
        When the multipliers do not match the scenarios, or one is negative or not finite (and, from
        :func:`weights`, for a relaxation that does not weigh its Gammas alike).
    """
    from ..design.exactcheck import is_pd_fractions

    st = f.stability
    W = weights(st)
    Xs = 0.5 * (X + X.T)
    M = [Fj @ Xs for Fj in F]
    if len(lams) != len(scenarios):
        raise DesignSpecError(f"{len(lams)} sets of robust multipliers for {len(scenarios)} scenarios")
    checks = []
    for c, (sc, lam) in enumerate(zip(scenarios, lams, strict=True)):
        base = _small_base(poly, sc.B, Xs, M, sc.rad2)
        ex = _Stability(sc.A, sc.B, Xs, F, spec.alpha)
        lam = np.asarray(lam, float)
        if lam.size != st.count * len(sc.entries):
            raise DesignSpecError(f"scenario {c}: {lam.size} robust multipliers for {st.count} LMIs x "
                                  f"{len(sc.entries)} entries")
        lam = lam.reshape(st.count, len(sc.entries))
        if np.any(lam < 0) or not np.all(np.isfinite(lam)):
            raise DesignSpecError("the robust multipliers must be finite and non-negative")
        tag = f" @{c}" if len(scenarios) > 1 else ""
        for n in range(st.count):
            sigma = float(W[n]) * base
            R = _robust_matrix(sc.entries, Xs, F, lam[n], n, st, int(W[n]), sigma, ex)
            Rf = np.array([[float(v) for v in row] for row in R])
            lo = -math.inf                  # a float image to report (the decision is the exact test)
            if np.all(np.isfinite(Rf)):     # not for a multiplier of 1e308: its square overflows
                try:
                    lo = float(np.linalg.eigvalsh(0.5 * Rf + 0.5 * Rf.T)[0]) + sigma
                except np.linalg.LinAlgError:
                    lo = -math.inf
            ok = bool(lo > sigma) and _is_pd_exact(R)
            checks.append(LMICheck(ConstraintGroup.STABILITY, f"robust {st.names[n]}{tag}", lo, sigma, len(R), ok))
    for group, name, Sq, Sf in _exact_other_lmis(poly, spec, Xs, F, mu, hw):
        lam_o = float(np.linalg.eigvalsh(0.5 * (Sf + Sf.T))[0])
        checks.append(LMICheck(group, name, lam_o, 0.0, len(Sq), bool(lam_o > 0) and is_pd_fractions(Sq)))
    return checks


def solve_checked(poly: Polytope, scenarios: Sequence[Scenario], spec: DesignSpec, mu, hw, f: Formulation,
                  margins: Sequence[float]):
    """Solve with each margin in turn until the exact re-check passes: (X, F, lambdas, checks, seconds) of the last
    solution, or None when the LMIs are infeasible.

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope or its robust fold (the scaling, the vertices' own error budget).
    scenarios : sequence of Scenario
        The loops the LMIs must hold for (:func:`solve_robust`).
    spec : DesignSpec
        The specification (alpha, the outputs, x0, the objective, the solver).
    mu : sequence of float or None
        The input bound :math:`\\mu` per actuator of (13); None: no input LMI.
    hw : sequence of (int, float)
        The box's bounded coordinates and half-widths (the ellipsoid-in-box rows).
    f : Formulation
        The relaxation (its stability LMIs' coefficients and the number of gains).
    margins : sequence of float
        The margins tried, in turn (a failed exact re-check moves to the next).

    Returns
    -------
    tuple or None
        (X, the gains F, the :math:`\\lambda` per scenario, the checks, seconds) of the last solution, None when the
        first solve is already infeasible; a solver failure counts as infeasible (logged).
    """
    from ..design.solve import scaling

    n2, m = poly.A[0].shape[0], poly.B[0].shape[1]
    d, su = scaling(poly, mu) if spec.scale else (np.ones(n2), np.ones(m))
    best = None
    t0 = time.perf_counter()
    for eps in margins:
        try:
            sol = solve_robust(poly, scenarios, spec, mu, hw, f, eps, d, su)
        except SolverFailedError as err:       # numerical failure: no solution at this margin (not a proof)
            log.warning("%s", err)
            sol = None
        if sol is None:
            break
        X, Ms, lams = sol
        P = np.linalg.inv(X)
        F = [Mj @ P for Mj in Ms]
        checks = check_robust(poly, scenarios, spec, X, F, lams, mu, hw, f)
        best = (X, F, lams, checks, time.perf_counter() - t0)
        if all(c.ok for c in checks):
            break
        log.info("robust LMIs: exact re-check failed with margin %g; retrying with a larger one", eps)
    return best
