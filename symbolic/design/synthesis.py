"""Stage 4: parallel distributed compensation by LMIs (11)–(13), solved with clarabel.

:func:`synthesize` chooses the formulation (:mod:`lmict.symbolic.design.formulation`: the relaxation of (12)
and the premises the gains are scheduled on), assembles its LMIs in coordinates scaled by the box (a
congruence, so feasibility is unchanged) straight into clarabel's conic form (:mod:`lmict.symbolic.design.sdp`),
solves them (:func:`~lmict.symbolic.design.solve.solve_lmis`, a typed
:class:`~lmict.symbolic.design.result.SolveResult` with construction and solve times), and hands the solution to
:mod:`lmict.symbolic.design.certificate`, which re-checks every claim in exact arithmetic.  A solution that fails
the re-check is solved again with a larger margin (:func:`~lmict.symbolic.design.solve.margin_schedule`); where
tau_max does not cover the offset of (9) over the box, the torque claim is proved over a sub-box
(:mod:`lmict.symbolic.design.torquebox`); an infeasible problem is diagnosed by dropping one
:class:`~lmict.symbolic.design.lmis.ConstraintGroup` at a time (:mod:`lmict.symbolic.design.remedies`).

This module is the orchestration only: the steps live in the modules it imports, below it.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

from ..errors import InfeasibleDesignError, ProblemSizeError, SolverFailedError
from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from . import torquebox
from .assembly import RoundingOf, assemble
from .certificate import formulation_of, half_widths_for
from .remedies import diagnose, relaxable_to_feasible, without_input
from .result import Design, Run, SolveStatus
from .sdp import MAX_CONSTRUCTION_BYTES, construction_bytes
from .solve import input_bound, solve_verified

log = logging.getLogger(__name__)


def synthesize(poly: Polytope, spec: DesignSpec, rounding: RoundingOf | None = None) -> Design:
    """Solve (12)–(13) (and the box LMIs in certified mode), then verify and certify.

    The steps: the formulation and its size (:func:`~lmict.symbolic.design.certificate.formulation_of`), the
    input bound mu (:func:`~lmict.symbolic.design.solve.input_bound`), the solve and exact re-check over the
    margin schedule (:func:`~lmict.symbolic.design.solve.solve_verified`) — or, when tau_max does not cover the
    offset of (9) over the box, the largest torque box that certifies (:func:`~lmict.symbolic.design.torquebox.search`)
    — then the design (:func:`~lmict.symbolic.design.assembly.assemble`) or the diagnosis of its failure.

    Parameters
    ----------
    poly : Polytope
        The polytope of stage 3 (:math:`2^p` vertices :math:`A_i, B_i`, the box, the memberships).
    spec : DesignSpec
        alpha, tau_max or mu, x0, output bounds, relaxation, objective and mode of the design.
    rounding : callable, optional
        ``rounding(design) -> RoundingClaim``: the proved rounding of the law that will evaluate the design
        (:func:`~lmict.symbolic.design.assembly.with_rounding`); None: the stabilizing law's. The tracking design
        passes its tracking law's.

    Returns
    -------
    Design
        The gains, X and P, and the certificate re-checked in exact arithmetic (``certificate.certified`` may be
        False, e.g. a rounding beyond its budget; the notes say why).

    Raises
    ------
    ProblemSizeError
        Too many vertices for the relaxation (the message names the relaxations that fit).
    InfeasibleDesignError
        No solution; the message says which constraint groups, when dropped, restore feasibility.
    SolverFailedError
        The solver failed numerically (not a proof of infeasibility).
    """
    n2, m = poly.A[0].shape[0], poly.B[0].shape[1]
    f = formulation_of(poly, spec)
    log.info("%s", f.describe())
    spec.check_sizes(n2, m)
    need = construction_bytes(f, n2, m)
    if need > MAX_CONSTRUCTION_BYTES:
        raise ProblemSizeError(
            f"{poly.sector.inversion.plant.name!r}: the {f.kind} relaxation's {f.n_stability()} LMIs of size {n2} "
            f"(r = {f.r} vertices) would take about {need / 2 ** 30:.1f} GiB to assemble (limit "
            f"{MAX_CONSTRUCTION_BYTES / 2 ** 30:.0f} GiB); reduce p or the state, use a relaxation with fewer LMIs "
            "(--relaxation common), or certify gains found otherwise without a solver (lmict.analyze; "
            "lmict.compose places subsystem designs block-diagonally)")
    uncovered = None
    try:
        mu, mu_text = input_bound(poly, spec)
    except InfeasibleDesignError as err:      # the offset alone exceeds tau_max over the box
        if not torquebox.applies(poly, spec):
            raise
        mu, mu_text, uncovered = None, "", err
    hw = half_widths_for(poly, spec)
    t0 = time.perf_counter()
    run = Run() if uncovered is not None else solve_verified(poly, spec, mu, hw, f)
    tbox = None
    if uncovered is not None:
        # tau_max does not cover the offset over the box: prove |tau| <= tau_max over a sub-box that holds the
        # ellipsoid instead (only then: an infeasible design with a box-wide mu is diagnosed as before, so that
        # the remedies' bisections, which solve with the box-wide mu, agree with what the design does)
        found = torquebox.search(poly, spec, f)
        log.info("torque box: %s", found.note())
        if found.s is None:
            raise InfeasibleDesignError(f"{uncovered}; {found.note()}" + without_input(poly, spec, hw, f)) from None
        tbox, mu, mu_text, run = found.box, found.mu, found.mu_text, found.run
        run.notes.append(f"the box-wide torque bound does not certify ({uncovered}); {found.note()}")
    notes = ([f.reason] if f.reason else []) + run.notes
    best, last, timings = run.best, run.last, run.timings
    solve_time = time.perf_counter() - t0
    if best is None:
        if last is not None and last.status == SolveStatus.SOLVER_ERROR and not relaxable_to_feasible(
                poly, spec, mu, hw, f):
            raise SolverFailedError(
                f"the SDP solver clarabel failed numerically on the LMIs of {poly.sector.inversion.plant.name!r} "
                f"({last.solver_status}; this is not a proof of infeasibility): check for extreme values (tau_max, "
                "alpha, box) or try another objective")
        raise InfeasibleDesignError(diagnose(poly, spec, mu, hw, last.solver_status if last else "not solved", f))
    res, checks = best
    d = assemble(poly, spec, res.X, res.gains, mu, mu_text, checks=checks, solve_time=solve_time,
                 n_lmis=res.n_lmis, lmi_sizes=res.lmi_sizes, formulation=f, torque_box=tbox, rounding=rounding)
    return replace(d, notes=tuple(notes), timings=timings)


__all__ = ["synthesize"]
