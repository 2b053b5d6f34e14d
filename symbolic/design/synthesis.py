"""Stage 4: parallel distributed compensation by LMIs (11)–(13), solved with clarabel.

:func:`synthesize` chooses the formulation (:mod:`lmict.symbolic.design.formulation`: the relaxation of (12)
and the premises the gains are scheduled on), assembles its LMIs in coordinates scaled by the box (a
congruence, so feasibility is unchanged) straight into clarabel's conic form (:mod:`lmict.symbolic.design.sdp`),
solves them (:func:`solve_lmis`, a typed :class:`SolveResult` with construction and solve times), and
hands the solution to :mod:`lmict.symbolic.design.certificate`, which re-checks every claim in exact
arithmetic.  A solution that fails the re-check is solved again with a larger
margin (:func:`margin_schedule`); an infeasible problem is diagnosed by dropping one
:class:`~lmict.symbolic.design.lmis.ConstraintGroup` at a time.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from fractions import Fraction
from typing import Any

import numpy as np

from ..errors import DesignSpecError, InfeasibleDesignError, ProblemSizeError, SolverFailedError
from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from ..text.matrices import format_matrix
from .certificate import Certificate, LMICheck, certified_mu, certify, formulation_of, half_widths_for, verify
from .formulation import Formulation, b_premises, formulation_for
from .lmis import RELAXABLE, ConstraintGroup
from .sdp import MAX_CONSTRUCTION_BYTES, ScaledProblem, construction_bytes, solve_conic, unsvec_x

log = logging.getLogger(__name__)

#: how many times a solution that fails the exact re-check is solved again, each with 10x the margin
RETRIES = 4


class SolveStatus(StrEnum):
    """Outcome of one SDP solve."""

    SOLVED = "solved"
    INFEASIBLE = "infeasible"
    SOLVER_ERROR = "solver error"
    NOT_SOLVED = "not solved"


@dataclass(frozen=True, eq=False)
class SolveResult:
    """One solve of the LMIs: status, X and the M_j (unscaled), the LMIs as built, solver status, time."""

    status: SolveStatus
    X: np.ndarray | None
    M: tuple[np.ndarray, ...] | None
    n_lmis: int
    lmi_sizes: tuple[int, ...]
    solver_status: str
    construct_s: float
    solve_s: float

    @property
    def seconds(self) -> float:
        return self.construct_s + self.solve_s

    @property
    def gains(self) -> tuple[np.ndarray, ...]:
        """:math:`F_j = M_jX^{-1}` (X symmetrized)."""
        if self.X is None or self.M is None:
            return ()
        Xs = 0.5 * (self.X + self.X.T)
        return tuple(np.linalg.solve(Xs.T, Mj.T).T for Mj in self.M)


@dataclass(frozen=True, eq=False)
class Design:
    """PDC gains :math:`F_i = M_iX^{-1}`, Lyapunov matrix :math:`P = X^{-1}` and their certificate."""

    polytope: Polytope
    spec: DesignSpec
    X: np.ndarray
    M: tuple[np.ndarray, ...]
    P: np.ndarray
    F: tuple[np.ndarray, ...]
    mu: tuple[float, ...] | None
    mu_derivation: str
    certificate: Certificate
    formulation: Formulation | None = None
    solve_time: float = 0.0
    n_lmis: int = 0
    lmi_sizes: tuple[int, ...] = ()
    timings: dict = field(default_factory=dict)
    notes: tuple[str, ...] = field(default_factory=tuple)
    #: the sampled-data certificate (:class:`~lmict.symbolic.sampled.emulation.SampledCertificate`) when one was asked for
    sampled: Any = None
    #: the box search of ``--objective volume`` (:class:`~lmict.symbolic.design.regionsearch.RegionSearch`) that found it
    region_search: Any = None

    @property
    def plant(self):
        return self.polytope.sector.inversion.plant

    @property
    def torque_box(self):
        """The :class:`~lmict.symbolic.design.torquebox.TorqueBox` the torque claim is proved over (None: the box)."""
        return self.certificate.torque_box

    def __str__(self) -> str:
        c = self.certificate
        s = self.spec
        f = self.formulation
        out = [f"PDC design of {self.plant.name!r} ({s.mode} mode, alpha = {s.alpha}, objective {s.objective})",
               f"  {f.describe() if f is not None else s.relaxation}",
               f"  {self.n_lmis} LMIs of sizes {sorted(set(self.lmi_sizes))}, solved in {self.solve_time:.3f} s",
               f"  input bound mu: {self.mu_derivation}"]
        out.append(format_matrix("P = X^-1", self.P, 8))
        for i, F in enumerate(self.F, start=1):
            out.append(format_matrix(f"F_{i}", F, 8))
        out.append("Certificate (re-checked by lmict after the solver returned):")
        out.append(f"  LMIs hold in exact integer arithmetic (fraction-free elimination): {c.verified} (largest "
                   f"eigenvalue of the negative-definite forms {c.lmi_max_eig:.3e}, smallest margin over the shift "
                   f"{c.margin:.3e})")
        out.append(f"  ellipsoid inside the box: {c.ellipsoid_in_box}")
        if c.rounding is not None:
            out.append(str(c.rounding))
        if c.input_limit_asked:
            out.append(f"  |u| <= mu implies |tau| <= tau_max (interval enclosures, exact arithmetic): "
                       f"{c.input_limit_guaranteed}" + ("" if c.torque_box is None else
                                                        f" over the torque box {c.torque_box.describe()} (the "
                                                        "ellipsoid lies inside it)"))
        else:
            out.append("  actuator limit: none asked for")
        if c.x0_level is not None:
            out.append(f"  x0' P x0 = {c.x0_level:.6f} ({'inside' if c.x0_level <= 1 else 'OUTSIDE'} the ellipsoid)")
        out.append(f"  CERTIFIED: {c.certified}")
        out += [f"  note: {t}" for t in (*c.notes, *self.notes)]
        if self.sampled is not None:
            out.append(str(self.sampled))
        return "\n".join(out)


def scaling(poly: Polytope, mu: Sequence[float] | None) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal scalings :math:`\\bar e = D\\tilde e`, :math:`u = S_u\\tilde u` (box half-widths and mu)."""
    d = np.ones(poly.A[0].shape[0])
    for k, b in poly.sector.box.half_widths():
        d[k] = b
    m = poly.B[0].shape[1]
    su = np.array(mu, float) if mu is not None else np.ones(m)
    return d, su


def margin_schedule(spec: DesignSpec) -> Iterator[float]:
    """The LMI margins tried in turn: the spec's, then 10x larger each time (RETRIES in all)."""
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
        from .torquelmi import for_spec, scaled_rows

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
    """
    f = formulation or formulation_of(poly, spec)
    n2, m = poly.A[0].shape[0], poly.B[0].shape[1]
    if mu is None and spec.torque_claim == "lmi" and spec.scale:   # u scaled by tau_max / max|gain|, as mu would
        from .torquelmi import nominal_u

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
    """The :math:`\\mu` of the design and how it was obtained."""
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


def synthesize(poly: Polytope, spec: DesignSpec) -> Design:
    """Solve (12)–(13) (and the box LMIs in certified mode), then verify and certify.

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
    from . import torquebox

    uncovered = None
    try:
        mu, mu_text = input_bound(poly, spec)
    except InfeasibleDesignError as err:      # the offset alone exceeds tau_max over the box
        if not torquebox.applies(poly, spec):
            raise
        mu, mu_text, uncovered = None, "", err
    hw = half_widths_for(poly, spec)
    t0 = time.perf_counter()
    run = _Run() if uncovered is not None else _solve_verified(poly, spec, mu, hw, f)
    tbox = None
    if uncovered is not None:
        # tau_max does not cover the offset over the box: prove |tau| <= tau_max over a sub-box that holds the
        # ellipsoid instead (only then: an infeasible design with a box-wide mu is diagnosed as before, so that
        # the remedies' bisections, which solve with the box-wide mu, agree with what the design does)
        found = torquebox.search(poly, spec, f)
        log.info("torque box: %s", found.note())
        if found.s is None:
            raise InfeasibleDesignError(f"{uncovered}; {found.note()}" + _without_input(poly, spec, hw, f)) from None
        tbox, mu, mu_text, run = found.box, found.mu, found.mu_text, found.run
        run.notes.append(f"the box-wide torque bound does not certify ({uncovered}); {found.note()}")
    notes = ([f.reason] if f.reason else []) + run.notes
    best, last, timings = run.best, run.last, run.timings
    solve_time = time.perf_counter() - t0
    if best is None:
        if last is not None and last.status == SolveStatus.SOLVER_ERROR and not _relaxable_to_feasible(
                poly, spec, mu, hw, f):
            raise SolverFailedError(
                f"the SDP solver clarabel failed numerically on the LMIs of {poly.sector.inversion.plant.name!r} "
                f"({last.solver_status}; this is not a proof of infeasibility): check for extreme values (tau_max, "
                "alpha, box) or try another objective")
        raise InfeasibleDesignError(diagnose(poly, spec, mu, hw, last.solver_status if last else "not solved", f))
    res, checks = best
    d = assemble(poly, spec, res.X, res.gains, mu, mu_text, checks=checks, solve_time=solve_time,
                 n_lmis=res.n_lmis, lmi_sizes=res.lmi_sizes, formulation=f, torque_box=tbox)
    return replace(d, notes=tuple(notes), timings=timings)


@dataclass
class _Run:
    """What the margin schedule of one design found: the last verified solution (with its checks), the last
    solve, notes on objective fallbacks, and the construction/solve/verify times."""

    best: tuple[SolveResult, list[LMICheck]] | None = None
    last: SolveResult | None = None
    notes: list[str] = field(default_factory=list)
    timings: dict = field(default_factory=lambda: {"construct_s": 0.0, "solve_s": 0.0, "verify_s": 0.0})

    @property
    def verified(self) -> bool:
        """Every LMI of the last solution holds in exact arithmetic."""
        return self.best is not None and all(c.ok for c in self.best[1])


def _solve_verified(poly: Polytope, spec: DesignSpec, mu, hw, f: Formulation) -> _Run:
    """Solve with the margins of :func:`margin_schedule` until the exact re-check passes (the loop of
    :func:`synthesize`, also run by the bisection of an infeasible alpha in :func:`diagnose`)."""
    out = _Run()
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
        from .blend import feasible_fallback

        return feasible_fallback(poly, spec, mu, hw, f, out)
    return out


def assemble(poly: Polytope, spec: DesignSpec, X: np.ndarray, F: Sequence[np.ndarray], mu, mu_text: str, *,
             checks: Sequence[LMICheck] | None = None, solve_time: float = 0.0, n_lmis: int = 0,
             lmi_sizes: tuple[int, ...] = (), formulation: Formulation | None = None,
             P: np.ndarray | None = None, torque_box: Any = None) -> Design:
    """A :class:`Design` from X and the gains, certified by :func:`~lmict.symbolic.design.certificate.certify`.

    ``P`` is the Lyapunov matrix the law evaluates (a saved design's, proved by
    :func:`check_lyapunov_matrix`); None computes it from X (:func:`lyapunov_matrix`).  ``torque_box``
    (:class:`~lmict.symbolic.design.torquebox.TorqueBox`): the torque claim is proved over it instead of the box.
    """
    f = formulation or formulation_of(poly, spec)
    Xs = 0.5 * (X + X.T)
    F = tuple(np.asarray(Fj, float) for Fj in F)
    if len(F) != f.r_gains:
        raise DesignSpecError(f"{len(F)} gains for {f.describe()}")
    P = lyapunov_matrix(Xs) if P is None else P
    cert = certify(poly, spec, Xs, F, mu, checks=checks, formulation=f, P=P, torque_box=torque_box)
    sizes = lmi_sizes or tuple(dict.fromkeys(c.size for c in cert.checks))   # distinct, in order, as synthesize
    d = Design(poly, spec, Xs, tuple(Fj @ Xs for Fj in F), P, F, mu, mu_text, cert, f, solve_time,
               n_lmis or len(cert.checks), sizes)
    return with_rounding(d)


def with_rounding(d: Design) -> Design:
    """The design with the proved rounding of its law in the certificate (:mod:`lmict.symbolic.machine.floating`):
    the law's instruction list is that of the :class:`~lmict.symbolic.design.controller.Controller` (or, for a
    tracking design, the :class:`~lmict.symbolic.tracking.design.TrackingController`) of this design (imported
    here: the controller is the stage above the design, and its law is what is analysed)."""
    if d.polytope.sector.inversion.tracking:
        from ..machine.floating import tracking_rounding_claim
        from ..tracking.design import TrackingController

        claim = tracking_rounding_claim(TrackingController(d))
    else:
        from ..machine.floating import rounding_claim
        from .controller import Controller

        claim = rounding_claim(Controller(d))
    notes = d.certificate.notes if claim.ok else (*d.certificate.notes, "the floating-point evaluation of the law "
                                                  f"is NOT within its budget: {claim.reason}")
    return replace(d, certificate=replace(d.certificate, rounding=claim, notes=notes))


#: relative inflations tried for P = (1 + c) fl(X^-1) until {e'Pe <= 1} lies inside {e'X^-1 e <= 1}
_P_INFLATIONS = (0.0, 2.0**-44, 2.0**-36, 2.0**-28, 2.0**-20)


def _inside_certified(P: np.ndarray, X: np.ndarray) -> bool:
    """Exactly: :math:`P \\succ X^{-1}`, i.e. :math:`[P, I; I, X] \\succ 0` (Schur complement in X > 0)."""
    from .exactcheck import is_pd_fractions

    n = X.shape[0]
    S = [[Fraction(float(P[i, j])) for j in range(n)] + [Fraction(int(i == j)) for j in range(n)] for i in range(n)]
    S += [[Fraction(int(i == j)) for j in range(n)] + [Fraction(float(X[i, j])) for j in range(n)] for i in range(n)]
    return is_pd_fractions(S)


def lyapunov_matrix(X: np.ndarray) -> np.ndarray:
    """The matrix P of :math:`V = \\bar e^TP\\bar e` that the law and the C evaluate.

    The LMIs prove the decay of :math:`\\bar e^TX^{-1}\\bar e`; P is the double matrix nearest to
    :math:`X^{-1}`, exactly symmetric, inflated by the least relative amount that makes
    :math:`P \\succ X^{-1}` hold in exact arithmetic, so that every state with :math:`\\bar e^TP\\bar e
    \\le 1` (the law's ellipsoid bit) lies in the certified ellipsoid.

    Raises
    ------
    InfeasibleDesignError
        X is so ill-conditioned that no such P was found.
    """
    Pf = np.linalg.inv(X)
    Pf = 0.5 * (Pf + Pf.T)
    for c in _P_INFLATIONS:
        P = Pf * (1.0 + c) if c else Pf
        P = 0.5 * (P + P.T)
        if _inside_certified(P, X):
            return P
    raise InfeasibleDesignError("X is too ill-conditioned for a double matrix P >= X^-1 to be found (the "
                                "certified ellipsoid is degenerate); shrink the box or lower alpha")


def check_lyapunov_matrix(P: np.ndarray, X: np.ndarray) -> np.ndarray:
    """A saved P, accepted when it is exactly symmetric, near :math:`X^{-1}` (relative 1e-6) and
    :math:`P \\succ X^{-1}` holds in exact arithmetic (the decision: exact, the same on every machine).

    Raises
    ------
    DesignSpecError
        Any of these fails.
    """
    if not np.array_equal(P, P.T):
        raise DesignSpecError("the saved P is not exactly symmetric")
    with np.errstate(all="ignore"):
        dev = float(np.max(np.abs(P @ X - np.eye(X.shape[0]))))
    if not dev <= 1e-6:
        raise DesignSpecError(f"the saved P is not the inverse of X (|P X - I| = {dev:.3g}); re-run the design")
    if not _inside_certified(P, X):
        raise DesignSpecError("the ellipsoid of the saved P is not inside the certified one (P >= X^-1 fails "
                              "in exact arithmetic); re-run the design")
    return P


def _without_input(poly: Polytope, spec: DesignSpec, hw, f: Formulation) -> str:
    """When the LMIs are infeasible even without the input bound (so no torque bound is to blame), their
    diagnosis (:func:`diagnose`, mu left out)."""
    res = solve_lmis(poly, spec, None, hw, formulation=f)
    if res.status == SolveStatus.SOLVED:
        return ""
    return ". Without any input bound: " + diagnose(poly, spec, None, hw, res.solver_status, f)


def _relaxable_to_feasible(poly: Polytope, spec: DesignSpec, mu, hw, f: Formulation) -> bool:
    """A numerical failure of the solver is read as infeasibility when dropping every relaxable group makes
    the problem solvable (interior-point solvers often stall instead of certifying infeasibility)."""
    groups = frozenset(g for g in RELAXABLE)
    return solve_lmis(poly, spec, mu, hw, off=groups, formulation=f).status == SolveStatus.SOLVED


#: the bisection of an infeasible alpha in :func:`diagnose`: at most this many designs, and no new one started
#: after this many seconds
BISECT_STEPS = 8
BISECT_SECONDS = 30.0

#: for each relaxation, those that schedule the gains on more premises or relax (12) less (the ones to suggest
#: when the stability LMIs alone are infeasible); tuan is the least conservative
LESS_CONSERVATIVE = {"tuan": (), "wang": ("tuan",), "input": ("tuan", "wang"), "common": ("tuan", "wang", "input")}


@dataclass(frozen=True)
class AlphaSearch:
    """The result of :func:`largest_alpha`: the largest certified alpha found (None: none), the smallest
    failing one, the number of designs solved and the time taken."""

    alpha: float | None
    failed: float
    solves: int
    seconds: float


def _round_down(x: float, digits: int = 3) -> float:
    """``x`` rounded down to ``digits`` significant decimal digits (a value that prints exactly as it is tried)."""
    if x <= 0:
        return 0.0
    k = digits - 1 - int(np.floor(np.log10(x)))
    return float(np.floor(x * 10.0 ** k) / 10.0 ** k)


def largest_alpha(poly: Polytope, spec: DesignSpec, mu, hw, f: Formulation, *, steps: int = BISECT_STEPS,
                  seconds: float = BISECT_SECONDS) -> AlphaSearch:
    """Bisect the decay rate on the certificate: the largest alpha in (0, spec.alpha) whose LMIs, solved as
    :func:`synthesize` solves them, pass the exact re-check.

    Each step is one design (the margins of :func:`margin_schedule`); the candidates are rounded down to 3
    significant digits, so the alpha offered is one that was tried.  At most ``steps`` designs, and none
    started after ``seconds``.

    Returns
    -------
    AlphaSearch
        The largest certified alpha (None when none was found), the smallest failing one, the count of
        designs and the time.
    """
    t0 = time.perf_counter()
    lo, hi, best, n = 0.0, float(spec.alpha), None, 0
    while n < steps and time.perf_counter() - t0 < seconds:
        mid = _round_down(0.5 * (lo + hi))
        if not lo < mid < hi:
            break
        n += 1
        if _solve_verified(poly, replace(spec, alpha=mid), mu, hw, f).verified:
            lo = best = mid
        else:
            hi = mid
    return AlphaSearch(best, hi, n, time.perf_counter() - t0)


def _alpha_remedy(poly: Polytope, spec: DesignSpec, mu, hw, f: Formulation) -> str:
    """The largest certified alpha below the asked one, said as a remedy (CLI and API spelling)."""
    s = largest_alpha(poly, spec, mu, hw, f)
    how = f"bisection on the certificate, {s.solves} solve{'s' if s.solves != 1 else ''}, {s.seconds:.1f} s"
    if s.alpha is None:
        return (f" alpha = {spec.alpha:g} is infeasible, and no alpha down to {s.failed:g} was certified ({how}): "
                "relax the other constraint groups too.")
    return (f" alpha = {spec.alpha:g} is infeasible; the largest certified alpha found is {s.alpha:g} ({how}; "
            f"alpha = {s.failed:g} failed): design with --alpha {s.alpha:g} (DesignSpec(alpha={s.alpha:g})).")


def _widest_nonlinearity(poly: Polytope, j: int, deps: list[int]) -> str:
    """The z_j whose enclosure is widest relative to its size (:func:`lmict.symbolic.design.remedies.widest`), with
    its range and the box of the coordinates it depends on (what to shrink)."""
    sector, box, b = poly.sector, poly.sector.box, poly.bounds.z[j]
    where = ", ".join(f"{box.names[k]} in [{box.lower[k]:g}, {box.upper[k]:g}]" for k in deps)
    spell = " ".join(f"--box {box.names[k]}:HALF" for k in deps)
    return (f" The widest nonlinearity is {b.name} = {sector.z_texts[j]}, in [{b.lower:.4g}, {b.upper:.4g}]"
            + (f" over {where}: shrink {'that coordinate' if len(deps) == 1 else 'those coordinates'} "
               f"({spell} with a smaller HALF, or DesignProblem(box=...))." if deps else "."))


def diagnose(poly: Polytope, spec: DesignSpec, mu, hw, status: str, f: Formulation | None = None) -> str:
    """The message of an infeasible design: which constraint group, dropped alone, makes the LMIs feasible,
    and what to do, with numbers lmict finds.

    When the decay rate is one such group, the largest certified alpha is found by bisection on the
    certificate (:func:`largest_alpha`: a few designs, bounded in time); when only dropping several groups
    does, the least joint relaxation of alpha, tau_max, x0 and the output bounds that certifies
    (:func:`lmict.symbolic.design.remedies.joint_relaxation`).  When even the stability LMIs alone are infeasible,
    only relaxations less conservative than the one in use are suggested, and the widest nonlinearity is
    named with the coordinates to shrink and the ``--box`` that certifies
    (:func:`lmict.symbolic.design.remedies.smaller_box`).
    """
    G = ConstraintGroup
    f = f or formulation_of(poly, spec)
    present = {G.DECAY: spec.alpha > 0, G.INPUT: mu is not None, G.INITIAL: spec.x0 is not None,
               G.OUTPUT: bool(spec.outputs), G.IN_BOX: bool(hw)}
    groups = [g for g in RELAXABLE if present[g]]
    fixes = [g for g in groups
             if solve_lmis(poly, spec, mu, hw, off=frozenset({g}), formulation=f).status == SolveStatus.SOLVED]
    base = (f"the LMIs of {poly.sector.inversion.plant.name!r} "
            + ("are infeasible (solver status 'infeasible'). " if status == "infeasible" else
               f"could not be solved (solver status {status!r}: not a proof of infeasibility). "))
    if fixes:
        msg = base + ("Dropping any one of these constraint groups makes them feasible: "
                      + ", ".join(map(str, fixes)) + ". Relax it: a smaller alpha, a larger tau_max or output "
                      "bound, an x0 nearer 0, or a larger box.")
        return msg + (_alpha_remedy(poly, spec, mu, hw, f) if G.DECAY in fixes else "")
    alone = solve_lmis(poly, spec, mu, hw, off=frozenset(groups), formulation=f) if groups else None
    if alone is not None and alone.status == SolveStatus.SOLVED:
        from .remedies import joint_relaxation

        return base + ("No single group is to blame; only dropping all of " + ", ".join(map(str, groups))
                       + " gives a solution." + (joint_relaxation(poly, spec, groups) or " Relax several of them."))
    # what the solver said of the stability LMIs alone: a certificate of infeasibility, or only a failure
    proved = (alone.status if alone is not None else
              SolveStatus.INFEASIBLE if status == "infeasible" else SolveStatus.SOLVER_ERROR) == SolveStatus.INFEASIBLE
    verdict = ("are infeasible" if proved else
               f"have no solution the solver could find either (status {alone.solver_status if alone else status!r}: "
               "not a proof of infeasibility)")
    fits = [k for k in LESS_CONSERVATIVE.get(f.kind, ()) if _fits(poly, k)]
    least = "; tuan is the least" if "tuan" in fits else ""
    other = ("" if not fits else " or try " + " or ".join(f"--relaxation {k}" for k in fits)
             + f" (less conservative than the {f.kind} relaxation in use{least})")
    return base + (f"Even the stability LMIs (12) alone {verdict} under the {f.kind} relaxation"
                   + (" (the least conservative)" if f.kind == "tuan" else "")
                   + (": the polytope is too wide for a common quadratic Lyapunov function" if proved else "")
                   + ". Shrink the box"
                   + other + "." + _box_remedy(poly, spec))


def _box_remedy(poly: Polytope, spec: DesignSpec) -> str:
    """The widest nonlinearity and a smaller box that certifies (:func:`lmict.symbolic.design.remedies.smaller_box`)."""
    from .remedies import smaller_box, widest

    w = widest(poly)
    return "" if w is None else _widest_nonlinearity(poly, *w) + smaller_box(poly, spec, w[1])


def _fits(poly: Polytope, kind: str) -> bool:
    """Whether the relaxation ``kind`` is within the size limits for this polytope."""
    sm = poly.sector
    try:
        formulation_for(kind, sm.zsym.numel(), b_premises(sm.zsym, sm.B_of_z), sm.inversion.plant.name)
    except ProblemSizeError:
        return False
    return True
