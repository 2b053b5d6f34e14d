"""``lmict track`` as a library function: design (or load) a tracking law, make its references, prove them,
exercise the law on the true plant, and render its figure and its C.

:func:`run_tracking` is what the command line's ``track`` does and what ``bench/bench_tracking.py`` measures;
both call it, so that the benchmark measures the command.  Its steps, in order:

1. the :class:`~lmict.symbolic.tracking.design.TrackingProblem` (the error box and the reference class, or a
   saved design's, re-derived and re-certified by
   :func:`~lmict.symbolic.files.designfile.load_tracking_controller`);
2. a given reference checked before the design's long work (samples at every instant of their interpolant,
   an :class:`~lmict.symbolic.tracking.trajectory.ExpressionReference` exactly);
3. the design, :func:`~lmict.symbolic.pipeline.design_tracking` (stopped here when it is not certified);
4. the references: the given one or the planned moves (:func:`~lmict.symbolic.tracking.reference.plan_moves`)
   and ``n_refs`` random members of the class (the moves scaled by a factor in [-1, 1], slowed by up to
   1.5x), all held at rest to one length;
5. each reference proved between its samples and its claim :math:`W/\\alpha`
   (:func:`~lmict.symbolic.tracking.refcheck.reference_claim`);
6. the Monte Carlo on the true plant from the certified ellipsoid
   (:func:`~lmict.symbolic.tracking.simulation.simulate_tracking`), the figure, and the C
   (:func:`~lmict.codegen.tracking.make_track_spec`, rendered).

Nothing is written or printed here: the caller writes the files and prints the result.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..symbolic.design.synthesis import Design
from ..symbolic.errors import DesignSpecError, InfeasibleReferenceError, LmictError
from ..symbolic.evaluate.plotting import Built
from ..symbolic.pipeline import design_tracking
from ..symbolic.problem.definition import DesignProblem
from ..symbolic.tracking.design import TrackingController, TrackingProblem
from ..symbolic.tracking.refcheck import ReferenceClaim, ReferenceEnclosure, enclose_reference, reference_claim
from ..symbolic.tracking.reference import ReferenceCheck, check_reference, pad_references, plan_moves
from ..symbolic.tracking.simulation import TrackingRun, ellipsoid_starts, reference_step_for, simulate_tracking
from ..symbolic.tracking.trajectory import ExpressionReference, Reference
from .sources import CSpec, render
from .tracking import make_track_spec

log = logging.getLogger(__name__)

#: the format tag of :meth:`TrackingResult.summary`
SUMMARY_FORMAT = "lmict-tracking/1"
#: at most this many runs along the main reference are drawn in the figure
FIGURE_RUNS = 40

Moves = Sequence[tuple[Mapping[str, float], float]]


@dataclass(frozen=True)
class TrackingResult:
    """What :func:`run_tracking` found, step by step (None for a step not run).

    Attributes
    ----------
    problem : TrackingProblem
        The problem designed (or the saved design's: its error box and reference class).
    design : Design
        The tracking design; when it is not certified, nothing after it was run.
    loaded : bool
        True when the design was loaded from a file (re-derived and re-certified), False when designed.
    design_s : float
        Wall time (s) of the design or of the loading, including the check of a given reference.
    proved : ReferenceEnclosure or None
        The exact check of a given expression reference (None for samples or planned moves).
    controller : TrackingController or None
        The law (None when the design is not certified).
    references : list of Reference
        The main reference first, then the random members of the class, all of one step and length.
    checks : list of ReferenceCheck
        Each reference's check, proved between the samples too, in the order of ``references``.
    claims : list of ReferenceClaim
        What the certificate proves along each reference.
    check : ReferenceCheck or None
        The main reference's check (an expression reference's carries its exact enclosure).
    claim : ReferenceClaim or None
        The main reference's claim (an expression reference's from its exact enclosure).
    ratios : (k,) ndarray
        :math:`W/\\alpha` per reference (the main one's at least its expression's), the Monte Carlo's decay slack.
    skipped : list of str
        Why random references were skipped (a scaled goal that is no equilibrium, a move not planned).
    run : TrackingRun or None
        The Monte Carlo (None for ``n = 0``).
    mc_s : float
        Its wall time (s).
    figure : Built or None
        The figure of the runs along the main reference (when asked for and ``n > 0``).
    c_spec : CSpec or None
        The spec of the C tracking law (when asked for).
    c_files : dict of str to str
        Its files ``{name: text}`` (empty when not asked for).
    timings : dict of str to float
        Wall times (s) of the steps: ``plan_s``, ``check_s``.
    """

    problem: TrackingProblem
    design: Design
    loaded: bool
    design_s: float
    proved: ReferenceEnclosure | None = None
    controller: TrackingController | None = None
    references: list[Reference] = field(default_factory=list)
    checks: list[ReferenceCheck] = field(default_factory=list)
    claims: list[ReferenceClaim] = field(default_factory=list)
    check: ReferenceCheck | None = None
    claim: ReferenceClaim | None = None
    ratios: np.ndarray = field(default_factory=lambda: np.zeros(0))
    skipped: list[str] = field(default_factory=list)
    run: TrackingRun | None = None
    mc_s: float = 0.0
    figure: Built | None = None
    c_spec: CSpec | None = None
    c_files: dict[str, str] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def certified(self) -> bool:
        """True when the design is certified (and the steps after it were run)."""
        return bool(self.design.certificate.certified)

    @property
    def n_violations(self) -> int:
        """Monte-Carlo runs that violated a claim (0 without a Monte Carlo)."""
        return 0 if self.run is None else self.run.n_violations

    def summary(self) -> dict[str, Any]:
        """The JSON of ``lmict track --json``: the certificate's numbers, the main reference's check and claim,
        and the Monte Carlo's worst values.

        Returns
        -------
        dict
            ``format`` (:data:`SUMMARY_FORMAT`), ``certified``, ``alpha``, ``mu``, ``ranges``,
            ``reference_check``, ``reference_claim``, ``references_proved``, ``max_W_over_alpha`` and, after a
            Monte Carlo, ``monte_carlo``; ``{"certified": False}`` alone for a design that is not certified.
        """
        d = self.design
        if not self.certified:
            return {"format": SUMMARY_FORMAT, "certified": False}
        out: dict[str, Any] = {
            "format": SUMMARY_FORMAT, "certified": True, "alpha": d.spec.alpha, "mu": list(d.mu or ()),
            "ranges": {k: list(v) for k, v in self.problem.ranges.items()}, "reference_check": self.check.to_dict(),
            "reference_claim": self.claim.to_dict(), "references_proved": len(self.references),
            "max_W_over_alpha": float(self.ratios.max())}
        if self.run is not None:
            out["monte_carlo"] = {"n": int(self.run.x.shape[0]), "references": len(self.references),
                                  **self.run.worst, "violations": self.run.n_violations}
        return out


def run_tracking(problem: DesignProblem, ranges: Mapping[str, Any] | None = None, *, moves: Moves | None = None,
                 reference: Reference | ExpressionReference | None = None, design: str | Path | None = None,
                 factorization: Callable | None = None, n: int = 1000, n_refs: int = 8, seed: int = 0,
                 hold: float = 1.0, plan_tau: float = 0.5, figure: bool = False,
                 c_precision: str | None = None) -> TrackingResult:
    """``lmict track``: the certified tracking law of ``problem`` over a reference class, exercised.

    Parameters
    ----------
    problem : DesignProblem
        The error box (a library suggestion's already merged in, :meth:`TrackingSuggestion.with_box`), the
        specification, the split and the factorization.
    ranges : Mapping of str to float or (float, float), optional
        The reference class (half-width or (lower, upper) per reference symbol); ignored with ``design``,
        whose class is the saved one.
    moves : sequence of ({coordinate: goal}, seconds), optional
        The moves to plan from rest (one of ``moves`` and ``reference``).
    reference : Reference or ExpressionReference, optional
        A given reference, checked before the design (samples: at every instant of their interpolant;
        expressions: exactly, then sampled at the law's step).
    design : str or Path, optional
        A saved tracking design to load (re-derived for the plant, re-certified) instead of designing; its
        error box replaces the problem's.
    factorization : callable, optional
        The user factorization the saved design was made with (with ``design`` only).
    n : int
        Monte-Carlo runs (half start on the ellipsoid's boundary, the first exactly on the reference; 0: none).
    n_refs : int
        Random references of the class besides the main one (planned moves only).
    seed : int
        The seed of the random references, starts and assignments.
    hold : float
        Seconds at rest after the longest planned reference.
    plan_tau : float
        Planned moves use at most this fraction of tau_max.
    figure : bool
        Draw the figure of the runs along the main reference (needs ``n > 0``).
    c_precision : {"double", "single"} or None
        Render the C tracking law in this precision (None: no C).

    Returns
    -------
    TrackingResult
        Every step's result; after an uncertified design only the design (``certified`` is False).

    Raises
    ------
    DesignSpecError
        No reference class (no range given, and the saved design or the suggestion has none).
    InfeasibleReferenceError
        No reference (neither ``moves`` nor ``reference``), or one that is not feasible, not in the class, or
        not certified along (W > alpha); as :func:`~lmict.symbolic.tracking.reference.check_reference`.
    """
    tp, loaded, t0 = _tracking_problem(problem, ranges, design, factorization)
    if reference is None and not moves:
        raise InfeasibleReferenceError("no reference: give moves to plan (--move Q=V:SECONDS) or a reference "
                                       "(--reference FILE.json)")
    proved = None
    if isinstance(reference, ExpressionReference):        # every input is checked before the long work
        proved = enclose_reference(tp.inversion, reference, tp.ranges)
    elif reference is not None:
        check_reference(tp.inversion, reference, tp.ranges)
    if loaded is None:
        t0 = time.perf_counter()
    d = design_tracking(tp) if loaded is None else loaded.design
    result = TrackingResult(tp, d, loaded is not None, time.perf_counter() - t0, proved)
    if not d.certificate.certified:
        return result
    ctrl = TrackingController(d) if loaded is None else loaded
    rng = np.random.default_rng(seed)
    refs, skipped, plan_s = _references(ctrl, tp, moves, reference, rng, n_refs, hold, plan_tau)
    result = replace(result, controller=ctrl, references=refs, skipped=skipped, timings={"plan_s": plan_s})
    result = _proved(result)
    if n:
        result = _monte_carlo(result, n, rng, figure)
    if c_precision is not None:
        spec = make_track_spec(ctrl, precision=c_precision)
        result = replace(result, c_spec=spec, c_files=render(spec))
    return result


def _tracking_problem(problem: DesignProblem, ranges: Mapping[str, Any] | None, design: str | Path | None,
                      factorization: Callable | None) -> tuple[TrackingProblem, TrackingController | None, float]:
    """The tracking problem (a saved design's box and class when loading), the loaded law, the start time."""
    from ..symbolic.files.designfile import load_tracking_controller

    t0 = time.perf_counter()
    loaded = None
    if design is not None:
        loaded = load_tracking_controller(design, problem.plant, factorization)
        box = loaded.design.polytope.sector.box
        names = loaded.inversion.ref_names
        ranges = {k: r for k, r in zip(names, loaded.ranges, strict=True) if math.isfinite(r[0])}
        k_state = box.n_state if box.n_state is not None else len(box.names)
        problem = problem.replace(box={k: (lo, hi) for k, lo, hi in zip(box.names[:k_state], box.lower, box.upper,
                                                                        strict=False) if math.isfinite(lo)})
    if not ranges:
        names = TrackingProblem(problem).inversion.ref_names
        raise DesignSpecError(f"no reference class: give --range for the reference symbols the model uses "
                              f"({', '.join(names)})")
    return TrackingProblem(problem, ranges), loaded, t0


def _references(ctrl: TrackingController, tp: TrackingProblem, moves: Moves | None,
                reference: Reference | ExpressionReference | None, rng: np.random.Generator, n_refs: int,
                hold: float, plan_tau: float) -> tuple[list[Reference], list[str], float]:
    """The main reference and the random members of the class at the law's step, held to one length."""
    t0 = time.perf_counter()
    inv, d = tp.inversion, ctrl.design
    tau = [plan_tau * t for t in d.spec.tau_limits(inv.m)] if d.spec.tau_max is not None else None
    dt = reference_step_for(ctrl)              # fine enough for RK4 on this closed loop (1 ms or less)
    if isinstance(reference, ExpressionReference):  # its samples drive the simulation; the claim is the expression's
        ref = reference.samples(dt)
    else:
        ref = reference if reference is not None else plan_moves(inv, moves, tp.ranges, tau, dt)
    refs, skipped = [ref], []
    if reference is None:
        for _ in range(n_refs):
            try:
                refs.append(plan_moves(inv, moves, tp.ranges, tau, dt, scale=float(rng.uniform(-1, 1)),
                                       slow=float(rng.uniform(1.0, 1.5))))
            except LmictError as err:       # a scaled goal that is no equilibrium, or no plan: said, not fatal
                skipped.append(str(err)[:100])
    if not isinstance(reference, ExpressionReference) or not (np.any(ref.dq[-1]) or np.any(ref.ddq[-1])):
        refs = pad_references(refs, hold)
    elif ref.t.size % 2 == 0:                  # an expression that ends in motion is not held at rest
        refs = [Reference(ref.t[:-1], ref.q[:-1], ref.dq[:-1], ref.ddq[:-1])]
    return refs, skipped, time.perf_counter() - t0


def _proved(result: TrackingResult) -> TrackingResult:
    """Every reference proved between its samples, and the claim along each (the main one's first)."""
    t0 = time.perf_counter()
    ctrl, tp = result.controller, result.problem
    checks = [check_reference(tp.inversion, r, tp.ranges) for r in result.references]
    claims = [reference_claim(ctrl, c.enclosure) for c in checks]
    chk, claim = checks[0], claims[0]
    if result.proved is not None:
        chk, claim = replace(chk, enclosure=result.proved), reference_claim(ctrl, result.proved)
    ratios = np.array([c.ratio for c in claims])           # per reference, for the Monte Carlo's decay check
    ratios[0] = max(ratios[0], claim.ratio)
    return replace(result, checks=checks, claims=claims, check=chk, claim=claim, ratios=ratios,
                   timings={**result.timings, "check_s": time.perf_counter() - t0})


def _monte_carlo(result: TrackingResult, n: int, rng: np.random.Generator, figure: bool) -> TrackingResult:
    """n runs of the true plant from the ellipsoid along the references (and the figure of the main one's)."""
    ctrl, refs, ratios = result.controller, result.references, result.ratios
    E0 = ellipsoid_starts(ctrl.design.P, n, rng)
    E0[0] = 0.0                                         # one run starts exactly on the reference
    which = np.zeros(n, int)
    which[n // 2:] = rng.integers(0, len(refs), n - n // 2)
    t0 = time.perf_counter()
    run = simulate_tracking(ctrl, refs, E0, which, w_over_alpha=ratios)
    mc_s = time.perf_counter() - t0
    built = None
    if figure:
        from ..symbolic.tracking.figures import tracking_figure

        main = np.flatnonzero(which == 0)
        sub = (simulate_tracking(ctrl, [refs[0]], E0[main[:FIGURE_RUNS]], w_over_alpha=ratios[0]) if main.size
               else run)
        built = tracking_figure(sub, refs[0], ctrl)
    return replace(result, run=run, mc_s=mc_s, figure=built)


__all__ = ["SUMMARY_FORMAT", "TrackingResult", "run_tracking"]
