"""The largest certified region: ``--objective volume`` (issue 27).

A design certifies the ellipsoid :math:`\\mathcal E_X = \\{\\bar e^TX^{-1}\\bar e \\le 1\\}` inside the box over which
the sector model, the bounds of (9) and the torque claim hold.  The box limits the ellipsoid twice: the
ellipsoid must lie in it, and a larger box widens the polytope and lowers :math:`\\mu` (the computed torque must
hold gravity over the whole box).  So the volume objective searches the box too:

* each candidate box is designed as :func:`~lmict.symbolic.pipeline.solve` designs it (the rigorous bounds of
  the model over the box, :math:`\\log\\det X` maximized, every claim re-checked in exact arithmetic); a box
  where the model is not valid (:math:`M_{22}` not provably invertible, the gain of (9) not bounded away from
  0, the offset above :math:`\\tau_{max}`) or whose design does not certify is rejected by that error or that
  certificate, never by simulation;
* the search is a compass search on the logarithms of the half-widths: every coordinate of the box in turn
  is scaled by :math:`2^{\\pm s}` (rounded to 3 significant digits, clipped to the user's limits), a move
  kept when the certified volume grows by more than :data:`GAIN`; when no move pays, s is halved
  (:data:`STEPS`: 1, 1/2, 1/4, 1/8).  At most :data:`CANDIDATES` designs, none started after
  :data:`SECONDS`: the same problem gives the same candidates, in the same order, on every machine;
* the volume compared and reported is a rigorous lower bound (:func:`region_volume`): the determinant of
  the double matrix P in exact rationals, :math:`\\pi` from below, the square root rounded down;
* with tau_max and no mu, the start box is designed under both torque claims (the box-wide mu, and the
  torque LMIs of :mod:`lmict.symbolic.design.torquelmi`) and the search keeps the claim whose region is larger
  there (its note says which, with both volumes).

One quadratic V: the certified region is :math:`\\mathcal E_X`, and P (:math:`P \\succ X^{-1}` exactly) is
the largest ellipsoid inside it that the law evaluates.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

import numpy as np

from ..errors import (
    BoxError,
    DesignSpecError,
    FactorizationError,
    InfeasibleDesignError,
    LmictError,
    PlantDefinitionError,
    ProblemSizeError,
    SplitError,
    VerificationError,
)
from ..problem.definition import normalize_box
from .stages import check_user_mu, polytope_of
from .synthesis import synthesize

log = logging.getLogger(__name__)

#: at most this many candidate boxes (each one design), none started after this many seconds
CANDIDATES = 40
SECONDS = 600.0
#: the exponent steps s of the compass search (half-widths times 2^(+-s)), in turn
STEPS = (1.0, 0.5, 0.25, 0.125)
#: a move is kept when the certified volume grows by more than this fraction
GAIN = 1e-3
#: a start box that does not certify is halved (every half-width) up to this many times
START_HALVINGS = 3
#: errors that say the problem itself is wrong, whatever the box: raised on the start box (a candidate's
#: ProblemSizeError always), not counted as a box that failed
INPUT_ERRORS = (DesignSpecError, ProblemSizeError, SplitError, FactorizationError, PlantDefinitionError)
#: :math:`\\pi` from below (3.141592653589793 < pi)
PI_LOW = Fraction(3141592653589793, 10 ** 15)


@dataclass(frozen=True)
class RegionVolume:
    """Rigorous lower bounds on the volumes of the design's two ellipsoids in :math:`\\mathbb R^d`.

    :math:`\\mathrm{vol}\\{\\bar e^TP\\bar e \\le 1\\} = c_d/\\sqrt{\\det P}` (the largest ellipsoid inside the
    certified region that the law evaluates) and :math:`\\mathrm{vol}\\,\\mathcal E_X = c_d\\sqrt{\\det X}`
    (the certified region), :math:`c_d = \\pi^{d/2}/\\Gamma(d/2+1)`, with det P and det X of the double matrices
    computed exactly in rationals, :math:`c_d` with :data:`PI_LOW`, square roots and the last division rounded down.
    """

    dimension: int
    inner: float
    region: float
    how: str

    def to_dict(self) -> dict[str, Any]:
        """The bounds as JSON (the design file's ``region_search.volume``).

        Returns
        -------
        dict
            The dimension, both lower bounds and how they were computed.
        """
        return {"dimension": self.dimension, "inner_ellipsoid_volume_lower_bound": self.inner,
                "certified_region_volume_lower_bound": self.region, "how": self.how}


def _det(A: np.ndarray) -> Fraction:
    """The determinant of a double matrix, exactly (Gaussian elimination in rationals)."""
    n = A.shape[0]
    M = [[Fraction(float(A[i, j])) for j in range(n)] for i in range(n)]
    det = Fraction(1)
    for k in range(n):
        piv = next((i for i in range(k, n) if M[i][k] != 0), None)
        if piv is None:
            return Fraction(0)
        if piv != k:
            M[k], M[piv] = M[piv], M[k]
            det = -det
        det *= M[k][k]
        for i in range(k + 1, n):
            c = M[i][k] / M[k][k]
            if c:
                M[i] = [a - c * b for a, b in zip(M[i], M[k], strict=True)]
    return det


def _unit_ball_low(d: int) -> Fraction:
    """:math:`c_d = \\pi^{d/2}/\\Gamma(d/2+1)` from below: :math:`\\pi^k/k!` for d = 2k,
    :math:`2\\,k!\\,(4\\pi)^k/(2k+1)!` for d = 2k + 1."""
    k = d // 2
    if d % 2 == 0:
        return PI_LOW ** k / math.factorial(k)
    return Fraction(2 * math.factorial(k) * 4 ** k, math.factorial(d)) * PI_LOW ** k


def _sqrt_low(v: Fraction, bits: int = 80) -> Fraction:
    """A rational :math:`\\le \\sqrt v` within :math:`2^{-bits}` relative (integer square root, rounded down)."""
    if v <= 0:
        return Fraction(0)
    shift = max(0, bits - (v.numerator.bit_length() - v.denominator.bit_length()) // 2)
    return Fraction(math.isqrt(v.numerator * 4 ** shift // v.denominator), 2 ** shift)


def _float_low(v: Fraction) -> float:
    """The largest double :math:`\\le v`."""
    f = float(v)
    return math.nextafter(f, 0.0) if Fraction(f) > v else f


def region_volume(P: np.ndarray, X: np.ndarray) -> RegionVolume:
    """Rigorous lower bounds on the volumes of :math:`\\{\\bar e^TP\\bar e \\le 1\\}` and :math:`\\mathcal E_X`.

    Parameters
    ----------
    P : (d, d) ndarray
        The Lyapunov matrix the law evaluates.
    X : (d, d) ndarray
        The solution X (symmetrized here); :math:`\\mathcal E_X = \\{\\bar e^TX^{-1}\\bar e \\le 1\\}`.

    Returns
    -------
    RegionVolume
        ``inner`` :math:`\\le c_d/\\sqrt{\\det P}` and ``region`` :math:`\\le c_d\\sqrt{\\det X}`, both rounded down.

    Raises
    ------
    VerificationError
        det P or det X is not positive in exact arithmetic (no ellipsoid).
    """
    P, X = np.asarray(P, float), np.asarray(X, float)
    d = P.shape[0]
    dP, dX = _det(P), _det(0.5 * (X + X.T))
    if not (dP > 0 and dX > 0):
        raise VerificationError("det P or det X is not positive in exact arithmetic: the design has no ellipsoid")
    c = _unit_ball_low(d)
    inner = _float_low(c * _sqrt_low(1 / dP))
    region = _float_low(c * _sqrt_low(dX))
    return RegionVolume(d, inner, region, f"c_d / sqrt(det P) and c_d sqrt(det X), c_d = pi^(d/2)/Gamma(d/2 + 1), "
                        f"d = {d}: det of the double matrices P and X (symmetrized) exactly in rationals, pi from "
                        "below by 3.141592653589793, square roots and the result rounded down")


@dataclass(frozen=True)
class Candidate:
    """One box the search designed: its entries, whether it certified, the inner volume's lower bound, why not."""

    box: tuple[tuple[str, float, float], ...]
    certified: bool
    volume: float
    reason: str
    seconds: float = field(compare=False)

    def describe(self) -> str:
        """The candidate's box in words.

        Returns
        -------
        str
            ``name in [lower, upper]`` for each coordinate, comma-separated.
        """
        return ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, lo, hi in self.box)

    def to_dict(self) -> dict[str, Any]:
        """The candidate as JSON (one entry of ``region_search.candidates``).

        Returns
        -------
        dict
            Its box, whether it certified, its volume bound and the reason.
        """
        return {"box": {k: [lo, hi] for k, lo, hi in self.box}, "certified": self.certified,
                "inner_volume_lower_bound": self.volume, "reason": self.reason}


@dataclass(frozen=True, eq=False)
class RegionSearch:
    """The result of :func:`largest_region`: the best certified design, its volume, every candidate tried."""

    design: Any
    volume: RegionVolume
    candidates: tuple[Candidate, ...]
    limits: Mapping[str, tuple[float, float]]
    seconds: float
    stopped: str
    #: the candidate the search ended on (its design is :attr:`design`; a later candidate within :data:`GAIN`
    #: of its volume does not replace it)
    best: Candidate
    #: how the torque claim was chosen (empty: no choice)
    claim: str = ""

    @property
    def box(self) -> dict[str, tuple[float, float]]:
        """The box of the best candidate: name -> (lower, upper) in the error coordinates."""
        return {k: (lo, hi) for k, lo, hi in self.best.box}

    def note(self) -> str:
        """The search in one sentence: the best box, the candidates tried, why it stopped, the volumes.

        Returns
        -------
        str
            The note the design carries (and the report prints).
        """
        n_ok = sum(c.certified for c in self.candidates)
        return (f"volume search: the box {', '.join(f'{k} in [{lo:g}, {hi:g}]' for k, (lo, hi) in self.box.items())} "
                f"is the best of {len(self.candidates)} candidate boxes ({n_ok} certified, each decided by the "
                f"certificate; {self.stopped}; {self.seconds:.1f} s): the ellipsoid e'Pe <= 1 has volume >= "
                f"{self.volume.inner:.6g}, the certified region e'X^-1 e <= 1 >= {self.volume.region:.6g}{self.claim}")

    def to_dict(self) -> dict[str, Any]:
        """The search as JSON (the design file's ``region_search``), with the rule it followed.

        Returns
        -------
        dict
            The volume, the best box, the torque claim and its choice, every candidate, the limits, why it stopped.
        """
        return {"volume": self.volume.to_dict(), "box": {k: list(v) for k, v in self.box.items()},
                "torque_claim": self.design.spec.torque_claim, "claim_choice": self.claim.lstrip("; "),
                "candidates": [c.to_dict() for c in self.candidates],
                "limits": {k: list(v) for k, v in self.limits.items()}, "stopped": self.stopped,
                "rule": (f"compass search on log2 of the half-widths, steps {list(STEPS)}, a move kept when the "
                         f"volume grows by more than {GAIN:g}, at most {CANDIDATES} designs and none started after "
                         f"{SECONDS:g} s; half-widths rounded to 3 significant digits")}


def _round3(x: float) -> float:
    return float(f"{x:.3g}")


def _limited(name: str, lo: float, hi: float, limits: Mapping[str, tuple[float, float]]) -> tuple[float, float]:
    if name in limits:
        llo, lhi = limits[name]
        lo, hi = max(lo, llo), min(hi, lhi)
    return lo, hi


def _scaled(box: Mapping[str, tuple[float, float]], name: str, s: float,
            limits: Mapping[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    lo, hi = box[name]
    f = 2.0 ** s
    out = dict(box)
    out[name] = _limited(name, _round3(lo * f), _round3(hi * f), limits)
    return out


def evaluate(problem, box: Mapping[str, tuple[float, float]], *, start: bool = False) -> tuple[Candidate, Any]:
    """One candidate: the design of ``problem`` on ``box`` (log det X) as :func:`~lmict.symbolic.pipeline.solve`
    makes it, and whether its certificate holds (rounding included).  A box where the model or the design
    fails is a candidate that did not certify, with the error as its reason; on the ``start`` box the errors
    of :data:`INPUT_ERRORS` (and a ProblemSizeError on any box) are raised instead.

    Parameters
    ----------
    problem : DesignProblem
        The problem whose box is replaced by ``box`` (its spec, objective log det X, kept).
    box : mapping of str to (float, float)
        The candidate box: error coordinate -> (lower, upper).
    start : bool
        Whether this is the start box (then the problem's own errors are raised, not recorded).

    Returns
    -------
    candidate : Candidate
        The box, whether it certified, its inner-volume lower bound (0 if not) and why not.
    design : Design or None
        Its design when it certified.

    Raises
    ------
    ProblemSizeError
        On any box (the design is too large whatever the box).
    DesignSpecError, SplitError, FactorizationError, PlantDefinitionError
        On the start box (:data:`INPUT_ERRORS`: the problem itself is wrong).
    """
    t0 = time.perf_counter()
    key = tuple((k, float(lo), float(hi)) for k, (lo, hi) in box.items())
    cand = problem.replace(box=dict(box))
    try:
        poly = polytope_of(cand)
        check_user_mu(poly, cand.spec)
        design = synthesize(poly, cand.spec)
    except LmictError as err:
        if isinstance(err, ProblemSizeError) or (start and isinstance(err, INPUT_ERRORS)):
            raise
        reason = f"{type(err).__name__}: {str(err)[:300]}"
        log.info("volume search: %s does not certify (%s)", key, reason)
        return Candidate(key, False, 0.0, reason, time.perf_counter() - t0), None
    c = design.certificate
    if not c.certified:
        why = "; ".join(c.notes) or "a claim of the certificate fails"
        return Candidate(key, False, 0.0, f"not certified: {why[:300]}", time.perf_counter() - t0), None
    vol = region_volume(design.P, design.X)
    log.info("volume search: %s certified, volume >= %.6g", key, vol.inner)
    return Candidate(key, True, vol.inner, "certified", time.perf_counter() - t0), design


def _start_box(problem, limits: Mapping[str, Any] | None) -> tuple[dict, dict]:
    """The limits (normalized) and the start box: the problem's box within them, each interval around 0."""
    if not problem.box:
        raise BoxError(f"{problem.plant.name!r}: the volume search starts from a box; give one (--box NAME:HALF, "
                       "DesignProblem(box=...))")
    lim = normalize_box(getattr(problem, "box_limits", None) if limits is None else limits, problem.plant)
    start = {k: _limited(k, lo, hi, lim) for k, (lo, hi) in problem.box.items()}
    for k, (lo, hi) in start.items():
        if not lo < 0 < hi:
            raise BoxError(f"the limit {k} in [{lim[k][0]:g}, {lim[k][1]:g}] leaves no interval around 0 of the "
                           f"start box [{problem.box[k][0]:g}, {problem.box[k][1]:g}]")
    return lim, start


def largest_region(problem, limits: Mapping[str, Any] | None = None, *, candidates: int = CANDIDATES,
                   seconds: float = SECONDS, steps: Sequence[float] = STEPS) -> RegionSearch:
    """The certified design of largest volume over the boxes the compass search tries (module docstring).

    Parameters
    ----------
    problem : DesignProblem
        Its box is the start; its spec (alpha, tau_max, outputs such as a rail bound, x0) holds on every
        candidate.  The objective of each design is log det X.
    limits : mapping, optional
        ``{name: half-width | (lower, upper)}``: no candidate box leaves these (default: the problem's
        ``box_limits``; coordinates not named are limited only by the model's validity).
    candidates : int
        At most this many candidate boxes, each one design (default :data:`CANDIDATES`).
    seconds : float
        No candidate is started after this many seconds (default :data:`SECONDS`).
    steps : sequence of float
        The exponent steps of the compass search, in turn: half-widths times :math:`2^{\\pm s}` (default :data:`STEPS`).

    Returns
    -------
    RegionSearch
        The best certified design (its notes and ``region_search`` say how it was found), its volume bounds and
        every candidate tried.

    Raises
    ------
    BoxError
        The problem has no box to start from, or a limit does not contain the start box.
    InfeasibleDesignError
        Neither the start box nor its halvings certify (the reason of the last one).
    """
    t0 = time.perf_counter()
    lim, start = _start_box(problem, limits)
    vproblem = problem.replace(spec={"objective": "volume"})
    tried: dict[tuple, Candidate] = {}
    designs: dict[tuple, Any] = {}
    stopped = ""

    def run(box: dict, first: bool = False) -> Candidate:
        key = tuple((k, float(lo), float(hi)) for k, (lo, hi) in box.items())
        if key not in tried:
            cand, design = evaluate(vproblem, box, start=first)
            tried[key] = cand
            if design is not None:
                designs[key] = design
        return tried[key]

    # the torque claim: with an actuator limit and no mu, the start box is designed with both the box-wide mu
    # and the torque LMIs (lmict.symbolic.design.torquelmi: the mu pays for holding gravity over the whole box, which
    # caps the cart-pole's region), and the search keeps the claim whose region is larger there
    claim_note = ""
    if problem.spec.mode == "certified" and problem.spec.tau_max is not None and problem.spec.mu is None:
        try:
            alt, alt_design = evaluate(problem.replace(spec={"objective": "volume", "torque_claim": "lmi"}), start)
        except ProblemSizeError as err:          # too many vertices for the torque LMIs: mu it is
            key = tuple((k, float(lo), float(hi)) for k, (lo, hi) in start.items())
            alt, alt_design = Candidate(key, False, 0.0, f"ProblemSizeError: {err}", 0.0), None
        by_mu = run(start, first=True)
        if alt.certified and alt.volume > by_mu.volume:
            vproblem = problem.replace(spec={"objective": "volume", "torque_claim": "lmi"})
            tried = {alt.box: alt}
            designs = {alt.box: alt_design}
        claim_note = (f"; torque claim {vproblem.spec.torque_claim!r}, chosen on the start box (volume "
                      f"{alt.volume:.4g} by the torque LMIs, {by_mu.volume:.4g} by mu)")
    best_box, best = start, run(start, first=True)
    halvings = 0
    while not best.certified and halvings < START_HALVINGS:
        halvings += 1
        best_box = {k: (_round3(lo / 2), _round3(hi / 2)) for k, (lo, hi) in best_box.items()}
        best = run(best_box)
    if not best.certified:
        raise InfeasibleDesignError(f"the volume search of {problem.plant.name!r} found no certified box: the start "
                                    f"box and its {halvings} halvings fail (the last: {best.reason})")

    def budget() -> str:
        if len(tried) >= candidates:
            return f"stopped at the limit of {candidates} candidates"
        return f"stopped at the time limit of {seconds:g} s" if time.perf_counter() - t0 > seconds else ""

    moves = [(s, name, sign) for s in steps for name in best_box for sign in (1.0, -1.0)]
    i = 0
    while i < len(moves) and not (stopped := budget()):
        s, name, sign = moves[i]
        box = _scaled(best_box, name, sign * s, lim)
        cand = run(box) if box != best_box else None
        if cand is not None and cand.certified and cand.volume > best.volume * (1.0 + GAIN):
            best_box, best = box, cand
            i = next(j for j, m in enumerate(moves) if m[0] == s)      # a move paid: the pass at this step again
        else:
            i += 1
    stopped = stopped or "converged"
    design = designs[best.box]
    search = RegionSearch(design, region_volume(design.P, design.X), tuple(tried.values()), lim,
                          time.perf_counter() - t0, stopped, best, claim_note)
    design = replace(design, notes=(*design.notes, search.note()), region_search=search)
    return replace(search, design=design)
