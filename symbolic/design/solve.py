"""Stage 4, one design's solve: the LMIs in scaled coordinates, clarabel, and the exact re-check loop.

:func:`solve_lmis` assembles the LMIs (12)–(13) of a formulation in coordinates scaled by the box and mu (a
congruence, so feasibility is unchanged) straight into clarabel's conic form (:mod:`lmict.symbolic.design.sdp`)
and maps the solution back; :func:`solve_verified` repeats it with the margins of :func:`margin_schedule`
until :func:`~lmict.symbolic.design.certificate.verify` accepts every LMI in exact arithmetic (falling back to
the feasibility solution, :func:`feasible_fallback`, when an objective's solutions never do: an objective's solve
(log det X) may stop on the boundary of the LMIs, clarabel's AlmostSolved, issue 27).
:func:`input_bound` is the :math:`\\mu` a design is solved with.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator, Sequence
from dataclasses import replace

import numpy as np

from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from .certificate import certified_mu, formulation_of, verify
from .formulation import Formulation
from .lmis import ConstraintGroup
from .result import Run, SolveResult, SolveStatus
from .sdp import ScaledProblem, solve_conic, unsvec_x
from .torquelmi import for_spec, nominal_u, scaled_rows

log = logging.getLogger(__name__)

#: how many times a solution that fails the exact re-check is solved again, each with 10x the margin
RETRIES = 4


def scaling(poly: Polytope, mu: Sequence[float] | None) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal scalings :math:`\\bar e = D\\tilde e`, :math:`u = S_u\\tilde u` (box half-widths and mu).

    Parameters
    ----------
    poly : Polytope
        The polytope whose box half-widths scale the error coordinates (1 for an unbounded coordinate).
    mu : sequence of float or None
        The input bound that scales u (None: 1 for every input).

    Returns
    -------
    d : (n,) ndarray
        The diagonal of D: the box's half-widths.
    su : (m,) ndarray
        The diagonal of :math:`S_u`: mu, or ones.
    """
    d = np.ones(poly.A[0].shape[0])
    for k, b in poly.sector.box.half_widths():
        d[k] = b
    m = poly.B[0].shape[1]
    su = np.array(mu, float) if mu is not None else np.ones(m)
    return d, su


def margin_schedule(spec: DesignSpec) -> Iterator[float]:
    """The LMI margins tried in turn: the spec's, then 10x larger each time (RETRIES in all).

    Parameters
    ----------
    spec : DesignSpec
        Its ``margin``, the strictness :math:`\\varepsilon` of the first solve (each stability LMI
        :math:`S \\succeq \\varepsilon I`).

    Yields
    ------
    float
        :math:`\\varepsilon\\,10^k` for k = 0 .. RETRIES - 1.
    """
    for attempt in range(RETRIES):
        yield spec.margin * 10 ** attempt


def _scaled_problem(poly: Polytope, spec: DesignSpec, f: Formulation, mu, hw, off: frozenset, d, su
                    ) -> ScaledProblem:
    G = ConstraintGroup
    Di = np.diag(1.0 / d)
    As = np.stack([Di @ A @ np.diag(d) for A in poly.A])
    Bs = np.stack([Di @ B @ np.diag(su) for B in poly.B])
    torque = None
    if spec.torque_claim == "lmi" and G.INPUT not in off:       # |tau| <= tau_max as LMIs (issue 27)
        torque = scaled_rows(for_spec(poly, spec), d, su)
    return ScaledProblem(
        As, Bs, f, 0.0 if G.DECAY in off else float(spec.alpha),
        None if (G.INPUT in off or mu is None) else np.array(mu, float) / su,
        None if G.INITIAL in off or spec.x0 is None else np.asarray(spec.x0, float) / d,
        [] if G.OUTPUT in off else [(np.array(o.C, float) * d[None, :], o.bound) for o in spec.outputs],
        [] if G.IN_BOX in off else [(k, b / d[k]) for k, b in hw], torque)


def solve_lmis(poly: Polytope, spec: DesignSpec, mu, hw, *, off: frozenset[ConstraintGroup] = frozenset(),
               margin: float | None = None, formulation: Formulation | None = None) -> SolveResult:
    """Solve the LMIs in scaled coordinates (a congruence, so feasibility is unchanged) and map back:

    .. math:: \\tilde A_i = D^{-1}A_iD,\\ \\tilde B_i = D^{-1}B_iS_u,\\ X = D\\tilde XD,\\ M_j = S_u\\tilde M_jD.

    ``off`` drops constraint groups (for the diagnosis of an infeasible problem).

    Parameters
    ----------
    poly : Polytope
        The polytope of stage 3: vertices :math:`A_i` (n, n), :math:`B_i` (n, m), the box.
    spec : DesignSpec
        The design's alpha, mode, objective, margin, scaling and solver options.
    mu : tuple of float or None
        The input bound :math:`|u_k| \\le \\mu_k` of (13), one per input; None: no input-bound LMIs.
    hw : list of (int, float)
        The ellipsoid-in-box rows: coordinate index k and half-width :math:`b_k` of the box (or torque box),
        :math:`X_{kk} \\le b_k^2`; empty in paper mode.
    off : frozenset of ConstraintGroup
        The constraint groups left out (the diagnosis of an infeasible problem drops them one at a time).
    margin : float, optional
        The strictness :math:`\\varepsilon` of the LMIs (default: ``spec.margin``).
    formulation : Formulation, optional
        The relaxation and premises (default: the spec's, :func:`~lmict.symbolic.design.certificate.formulation_of`).

    Returns
    -------
    SolveResult
        The status, X (n, n) and the :math:`M_j` (m, n) in the unscaled coordinates when solved, the number and sizes
        of the LMIs, clarabel's status and the construction and solve times [s].
    """
    f = formulation or formulation_of(poly, spec)
    n2, m = poly.A[0].shape[0], poly.B[0].shape[1]
    if mu is None and spec.torque_claim == "lmi" and spec.scale:   # u scaled by tau_max / max|gain|, as mu would
        d, su = scaling(poly, nominal_u(poly, spec))
    else:
        d, su = scaling(poly, mu) if spec.scale else (np.ones(n2), np.ones(m))
    pr = _scaled_problem(poly, spec, f, mu, hw, off, d, su)
    eps = spec.margin if margin is None else margin
    sol = solve_conic(pr, off, eps, spec.objective, d, su, dict(spec.solver_options))
    n_other = 1 + (0 if pr.mu is None else f.r_gains * m) + (pr.x0 is not None) + sum(
        len(np.atleast_2d(C)) for C, _ in pr.outputs) + len(pr.in_box) + len(pr.torque or ()) * f.r_gains
    n_lmis = f.n_stability() + n_other
    sizes = (n2, *([n2 + 1] if (pr.mu is not None or pr.torque or pr.x0 is not None or pr.outputs) else []),
             *([1] if pr.in_box else []))
    if sol.status != "solved":
        status = SolveStatus.INFEASIBLE if sol.status == "infeasible" else SolveStatus.SOLVER_ERROR
        return SolveResult(status, None, None, n_lmis, sizes, sol.status, sol.seconds_construct, sol.seconds_solve)
    Xt = unsvec_x(sol.x[:pr.nX], n2)
    Xv = np.diag(d) @ Xt @ np.diag(d)
    Mv = tuple(np.diag(su) @ sol.x[pr.gain_cols(l)].reshape(m, n2) @ np.diag(d) for l in range(f.r_gains))
    return SolveResult(SolveStatus.SOLVED, Xv, Mv, n_lmis, sizes, sol.status, sol.seconds_construct,
                       sol.seconds_solve)


def input_bound(poly: Polytope, spec: DesignSpec) -> tuple[tuple[float, ...] | None, str]:
    """The :math:`\\mu` of the design and how it was obtained.

    Parameters
    ----------
    poly : Polytope
        The polytope of stage 3: vertices :math:`A_i` (n, n), :math:`B_i` (n, m), the box.
    spec : DesignSpec
        Its mode, tau_max (N or N m per actuated row), a given mu and the torque claim.

    Returns
    -------
    mu : tuple of float or None
        One bound per input; None when there is none (no tau_max, or the torque claimed by LMIs).
    text : str
        How it was obtained (for the report and the design file).

    Raises
    ------
    InfeasibleDesignError
        Certified mode, and the offset of (9) alone exceeds tau_max somewhere in the box
        (:func:`~lmict.symbolic.design.certificate.certified_mu`; the caller may then try a torque box).
    """
    m = poly.B[0].shape[1]
    if spec.mode == "certified":
        if spec.tau_max is None:
            return None, "no actuator limit asked for"
        if spec.torque_claim == "lmi":
            return None, ("none: |tau| <= tau_max is proved by the torque LMIs over the ellipsoid (the gain and "
                          "d offset/d e of (9) enclosed over the box; lmict.symbolic.design.torquelmi)")
        mu, text = certified_mu(poly, spec.tau_max)
        if spec.mu is not None and spec.mu < mu[0]:
            return (spec.mu,) * m, f"user mu = {spec.mu} (below the certified {mu[0]:.6g}: {text})"
        return mu, text
    if spec.mu is not None:
        return (spec.mu,) * m, f"given mu = {spec.mu} (paper mode: not derived from tau_max)"
    return None, "no input bound"


def solve_verified(poly: Polytope, spec: DesignSpec, mu, hw, f: Formulation) -> Run:
    """Solve with the margins of :func:`margin_schedule` until the exact re-check passes (the loop of
    :func:`~lmict.symbolic.design.synthesis.synthesize`, also run by the bisection of an infeasible alpha in
    :func:`~lmict.symbolic.design.remedies.diagnose`).

    Parameters
    ----------
    poly : Polytope
        The polytope of stage 3: vertices :math:`A_i` (n, n), :math:`B_i` (n, m), the box.
    spec : DesignSpec
        The design's alpha, mode, objective, margin, scaling and solver options.
    mu : tuple of float or None
        The input bound :math:`|u_k| \\le \\mu_k` of (13), one per input; None: no input-bound LMIs.
    hw : list of (int, float)
        The ellipsoid-in-box rows: coordinate index k and half-width :math:`b_k` of the box (or torque box),
        :math:`X_{kk} \\le b_k^2`; empty in paper mode.
    f : Formulation
        The relaxation of (12) and the premises the gains are scheduled on.

    Returns
    -------
    Run
        The last solution that was re-checked (``verified`` when every LMI held exactly), the last solve, notes on
        objective fallbacks, and the construction, solve and verify times.
    """
    out = Run()
    run_spec = spec
    for margin in margin_schedule(spec):
        res = solve_lmis(poly, run_spec, mu, hw, margin=margin, formulation=f)
        if res.status != SolveStatus.SOLVED and out.best is None and run_spec.objective != "feasibility":
            # the objective, not the constraints, may be what the solver cannot handle
            alt = replace(run_spec, objective="feasibility")
            res_f = solve_lmis(poly, alt, mu, hw, margin=margin, formulation=f)
            if res_f.status == SolveStatus.SOLVED:
                out.notes.append(f"objective {run_spec.objective!r} could not be solved (solver status "
                                 f"{res.solver_status!r}); this is the feasibility solution of the same constraints")
                log.warning(out.notes[-1])
                run_spec, res = alt, res_f
        out.timings["construct_s"] += res.construct_s
        out.timings["solve_s"] += res.solve_s
        out.last = res
        if res.status != SolveStatus.SOLVED:
            break
        tv = time.perf_counter()
        checks = verify(poly, spec, 0.5 * (res.X + res.X.T), res.gains, mu, hw, f)
        out.timings["verify_s"] += time.perf_counter() - tv
        out.best = (res, checks)
        if all(c.ok for c in checks):
            break
        log.info("exact re-check failed with margin %g; retrying with a larger margin", margin)
    if not out.verified and run_spec.objective != "feasibility" and out.best is not None:
        alt = solve_verified(poly, replace(spec, objective="feasibility"), mu, hw, f)
        return feasible_fallback(poly, spec, mu, hw, f, out, alt)
    return out


#: the weights lambda tried, in turn, for the blend (1 - lambda) (X, M)_objective + lambda (X, M)_feasibility
BLEND_WEIGHTS = (0.125, 0.25, 0.5)


def feasible_fallback(poly: Polytope, spec: DesignSpec, mu, hw, f: Formulation, failed: Run, alt: Run) -> Run:
    r"""The objective's solutions failed the exact re-check (a solve that stopped near the boundary): the
    feasibility solution of the same constraints, moved toward the objective's last solution as far as the
    exact re-check allows.  Every LMI is affine in (X, M_j), so the blend
    :math:`(1-\lambda)(X_1, M_1) + \lambda(X_0, M_0)` satisfies each with smallest eigenvalue at least
    :math:`(1-\lambda)s_1 + \lambda s_0`; the weights :data:`BLEND_WEIGHTS` are tried in turn and each blend is
    decided by :func:`~lmict.symbolic.design.certificate.verify` in exact arithmetic, like any solution.

    Parameters
    ----------
    poly : Polytope
        The polytope of stage 3: vertices :math:`A_i` (n, n), :math:`B_i` (n, m), the box.
    spec : DesignSpec
        The design's alpha, mode, objective, margin, scaling and solver options.
    mu : tuple of float or None
        The input bound :math:`|u_k| \le \mu_k` of (13), one per input; None: no input-bound LMIs.
    hw : list of (int, float)
        The ellipsoid-in-box rows: coordinate index k and half-width :math:`b_k` of the box (or torque box),
        :math:`X_{kk} \le b_k^2`; empty in paper mode.
    f : Formulation
        The relaxation of (12) and the premises the gains are scheduled on.
    failed : Run
        The objective's run, whose solutions failed the exact re-check at every margin.
    alt : Run
        The feasibility run of the same constraints (:func:`solve_verified` with objective ``feasibility``).

    Returns
    -------
    Run
        ``failed`` when the feasibility solution fails too; else ``alt`` with the best blend that passes the re-check
        (or the feasibility solution itself), a note saying which, and the times of both runs.
    """
    for k, v in failed.timings.items():
        alt.timings[k] += v
    if not alt.verified:
        return failed
    what = (f"objective {spec.objective!r}: its solutions fail the exact re-check (solved as "
            f"{failed.best[0].solver_status!r}, then {failed.last.solver_status!r} with a larger margin)")
    res0, obj = alt.best[0], failed.best[0] if failed.best is not None else None
    for lam in BLEND_WEIGHTS if obj is not None else ():
        X = (1 - lam) * obj.X + lam * res0.X
        M = tuple((1 - lam) * a + lam * b for a, b in zip(obj.M, res0.M, strict=True))
        res = replace(obj, X=X, M=M)
        tv = time.perf_counter()
        checks = verify(poly, spec, 0.5 * (X + X.T), res.gains, mu, hw, f)
        alt.timings["verify_s"] += time.perf_counter() - tv
        if all(c.ok for c in checks):
            alt.best = (res, checks)
            alt.notes.append(f"{what}; this is {1 - lam:g} of it blended with {lam:g} of the feasibility solution "
                             "of the same constraints (re-checked exactly)")
            return alt
    alt.notes.append(f"{what}; this is the feasibility solution of the same constraints")
    return alt


__all__ = ["BLEND_WEIGHTS", "RETRIES", "feasible_fallback", "input_bound", "margin_schedule", "scaling", "solve_lmis",
           "solve_verified"]
