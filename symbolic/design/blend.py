"""A solution the exact re-check accepts when the objective's do not (issue 27).

An objective's solve (log det X) may stop on the boundary of the LMIs (clarabel's AlmostSolved), so that its
solutions fail the exact re-check at every margin.  Then :func:`feasible_fallback` takes the feasibility
solution of the same constraints and moves it toward the objective's as far as the exact re-check allows.
"""

from __future__ import annotations

import time
from dataclasses import replace

from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from .certificate import verify
from .formulation import Formulation

#: the weights lambda tried, in turn, for the blend (1 - lambda) (X, M)_objective + lambda (X, M)_feasibility
BLEND_WEIGHTS = (0.125, 0.25, 0.5)


def feasible_fallback(poly: Polytope, spec: DesignSpec, mu, hw, f: Formulation, failed):
    r"""The objective's solutions failed the exact re-check (a solve that stopped near the boundary): the
    feasibility solution of the same constraints, moved toward the objective's last solution as far as the
    exact re-check allows.  Every LMI is affine in (X, M_j), so the blend
    :math:`(1-\lambda)(X_1, M_1) + \lambda(X_0, M_0)` satisfies each with smallest eigenvalue at least
    :math:`(1-\lambda)s_1 + \lambda s_0`; the weights :data:`BLEND_WEIGHTS` are tried in turn and each blend is
    decided by :func:`~lmict.symbolic.design.certificate.verify` in exact arithmetic, like any solution."""
    from .synthesis import _solve_verified

    alt = _solve_verified(poly, replace(spec, objective="feasibility"), mu, hw, f)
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
