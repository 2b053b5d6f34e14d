"""Why a design is infeasible, and what to change: the constraint group to blame and numbers that certify.

:func:`diagnose` is the message of an infeasible (or numerically failed) design: it drops one
:class:`~lmict.symbolic.design.lmis.ConstraintGroup` at a time to name the groups to blame, and then finds the
remedy by designing again: the largest certified alpha (:func:`largest_alpha`), a less conservative relaxation
of (12), or the searches below, which turn the blame into options that certify, each by a bisection of a scale
factor :math:`s \\in (0, 1)` in which every step is one design as
:func:`~lmict.symbolic.design.synthesis.synthesize` solves it (the margin loop and the exact re-check of the LMIs),
at most :data:`STEPS` designs and none started after :data:`SECONDS`:

* :func:`joint_relaxation` (no single group is to blame): alpha times s, tau_max (or a given mu) and the
  output bounds divided by s, x0 times s, together;
* :func:`smaller_box` (even the stability LMIs (12) alone are infeasible): the half-widths of the
  coordinates the widest nonlinearity depends on times s, the sector model, its bounds and the polytope
  rebuilt on that box.

The values offered are rounded (3 significant digits, in the relaxing direction) before they are tried,
so that what is printed is what was certified.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from ..errors import InfeasibleDesignError, LmictError, ProblemSizeError
from ..problem.box import Box
from ..problem.spec import DesignSpec
from ..sector.bounds import bound_sector
from ..sector.factorization import UserFactorization, factorize
from ..sector.polytope import Polytope, build_polytope
from . import torquebox
from .certificate import formulation_of, half_widths_for
from .formulation import Formulation, b_premises, formulation_for
from .lmis import RELAXABLE, ConstraintGroup
from .result import SolveStatus
from .solve import input_bound, solve_lmis, solve_verified

log = logging.getLogger(__name__)

#: at most this many designs per search, and no new one started after this many seconds
STEPS = 8
SECONDS = 30.0
#: candidate torque boxes per design of a search whose box leaves the offset of (9) uncovered
TORQUE_STEPS = 5
#: significant digits of an offered value
DIGITS = 3


def _round(x: float, up: bool) -> float:
    """|x| rounded to :data:`DIGITS` significant digits away from 0 (``up``) or towards 0, sign kept."""
    if x == 0 or not math.isfinite(x):
        return x
    k = DIGITS - 1 - math.floor(math.log10(abs(x)))
    f = math.ceil if up else math.floor
    return math.copysign(f(abs(x) * 10.0 ** k) / 10.0 ** k, x)


@dataclass(frozen=True)
class Search:
    """A bisection on s: the largest certified s found (None: none) with what it certifies, the smallest
    failing s with what failed, the number of designs and the time."""

    s: float | None
    found: Any
    failed_s: float
    failed: Any
    solves: int
    seconds: float

    def how(self) -> str:
        """How the search went, for the message.

        Returns
        -------
        str
            ``bisection on the certificate, N designs, T s``.
        """
        return (f"bisection on the certificate, {self.solves} design{'s' if self.solves != 1 else ''}, "
                f"{self.seconds:.1f} s")


def bisect(candidate: Callable[[float], Any], certifies: Callable[[Any], bool], *, steps: int = STEPS,
           seconds: float = SECONDS) -> Search:
    """The largest s in (0, 1) whose ``candidate(s)`` ``certifies``, by bisection (s = 1 is known to fail).

    Parameters
    ----------
    candidate : callable
        ``candidate(s)``: the relaxed spec, box, ... at scale s in (0, 1).
    certifies : callable
        ``certifies(c) -> bool``: whether one design of the candidate passes the exact re-check (an lmict error
        counts as not certified).
    steps : int
        At most this many designs.
    seconds : float
        No design started after this many seconds.

    Returns
    -------
    Search
        The largest certified s (None: none) and its candidate, the smallest failing one, the designs and the time.
    """
    t0 = time.perf_counter()
    lo, hi, best, hi_c, n = 0.0, 1.0, None, None, 0
    while n < steps and time.perf_counter() - t0 < seconds:
        mid = 0.5 * (lo + hi)
        c = candidate(mid)
        n += 1
        try:
            ok = certifies(c)
        except LmictError as err:           # e.g. a box over which the model cannot be bounded
            log.info("remedy candidate %s refused: %s", c, err)
            ok = False
        if ok:
            lo, best = mid, (mid, c)
        else:
            hi, hi_c = mid, c
    return Search(None if best is None else best[0], None if best is None else best[1], hi, hi_c, n,
                  time.perf_counter() - t0)


def _verified(poly: Polytope, spec: DesignSpec) -> bool:
    """One design of ``spec`` on ``poly`` as synthesize solves it passes the exact re-check of its LMIs (where
    tau_max does not cover the offset of (9) over the box, as synthesize does: a torque box,
    :func:`lmict.symbolic.design.torquebox.search`, with :data:`TORQUE_STEPS` candidates)."""
    f = formulation_of(poly, spec)
    try:
        mu, _ = input_bound(poly, spec)
    except InfeasibleDesignError:
        if not torquebox.applies(poly, spec):
            raise
        return torquebox.search(poly, spec, f, steps=TORQUE_STEPS, seconds=SECONDS / 4).s is not None
    return solve_verified(poly, spec, mu, half_widths_for(poly, spec), f).verified


# ------------------------------------------------------------------ several groups together
def _relaxed(spec: DesignSpec, s: float, groups: Sequence[ConstraintGroup]) -> DesignSpec:
    G = ConstraintGroup
    ch: dict[str, Any] = {}
    if G.DECAY in groups:
        ch["alpha"] = _round(spec.alpha * s, up=False)
    if G.INPUT in groups:
        if spec.tau_max is not None:
            ch["tau_max"] = tuple(_round(t / s, up=True) for t in spec.tau_max)
        if spec.mu is not None:
            ch["mu"] = _round(spec.mu / s, up=True)
    if G.INITIAL in groups and spec.x0 is not None:
        ch["x0"] = tuple(_round(v * s, up=False) for v in spec.x0)
    if G.OUTPUT in groups and spec.outputs:
        ch["outputs"] = tuple(replace(o, bound=_round(o.bound / s, up=True)) for o in spec.outputs)
    return replace(spec, **ch)


def _vector(v: Sequence[float]) -> str:
    return ",".join(f"{x:g}" for x in v)


def _tuple(v: Sequence[float]) -> str:
    return ", ".join(f"{x:g}" for x in v) + ("," if len(v) == 1 else "")


def _spell(spec: DesignSpec, new: DesignSpec, names: Sequence[str]) -> tuple[str, str]:
    """The CLI options and the DesignSpec fields that take ``spec`` to ``new``."""
    cli, api = [], []
    if new.alpha != spec.alpha:
        cli.append(f"--alpha {new.alpha:g}")
        api.append(f"alpha={new.alpha:g}")
    if new.tau_max != spec.tau_max:
        cli.append(f"--tau-max {' '.join(f'{t:g}' for t in new.tau_max)}")
        api.append(f"tau_max=({_tuple(new.tau_max)})")
    if new.mu != spec.mu:
        cli.append(f"--mu {new.mu:g}")
        api.append(f"mu={new.mu:g}")
    if new.x0 != spec.x0:
        cli.append(f"--x0 {_vector(new.x0)}")
        api.append(f"x0=({_tuple(new.x0)})")
    if new.outputs != spec.outputs:
        for o in new.outputs:
            row = o.C[0] if len(o.C) == 1 else ()
            unit = [k for k, c in enumerate(row) if c != 0]
            if len(unit) == 1 and row[unit[0]] == 1.0 and unit[0] < len(names):
                cli.append(f"--output {names[unit[0]]}:{o.bound:g}")
        specs = [f"OutputSpec(({''.join(f'({_tuple(r)}), ' for r in o.C).rstrip(' ')}), {o.bound:g})"
                 for o in new.outputs]
        api.append(f"outputs=({', '.join(specs)},)")
    return " ".join(cli), ", ".join(api)


def joint_relaxation(poly: Polytope, spec: DesignSpec, groups: Sequence[ConstraintGroup]) -> str:
    """The remedy when only dropping several groups together makes the LMIs feasible: the least joint
    relaxation of the scalable ones (alpha, tau_max or mu, x0, output bounds) by the same factor that
    certifies, as options; the ellipsoid-in-box group is kept (its relaxation is a larger box).

    Parameters
    ----------
    poly : Polytope
        The polytope the design was tried on (vertices, box, bounds of the z_j).
    spec : DesignSpec
        The specification that was infeasible.
    groups : sequence of ConstraintGroup
        The groups that only together make the LMIs feasible.

    Returns
    -------
    str
        The remedy as a sentence (the ``--alpha``, ``--tau-max``, ... options and the DesignSpec fields that
        certify), or "" when none of the groups scales.
    """
    G = ConstraintGroup
    scalable = [g for g in groups if g in (G.DECAY, G.INPUT, G.INITIAL, G.OUTPUT)]
    if not scalable:
        return ""
    names = poly.sector.inversion.state_names
    found = bisect(lambda s: _relaxed(spec, s, scalable), lambda sp: _verified(poly, sp))
    what = ", ".join(map(str, scalable))
    if found.s is None:
        cli, _ = _spell(spec, found.failed, names) if found.failed is not None else ("", "")
        return (f" Relaxing {what} together by the same factor was not certified down to {cli} ({found.how()}): "
                "the ellipsoid-in-box constraint is to blame as well; a larger box or a smaller x0 may help.")
    cli, api = _spell(spec, found.found, names)
    failed = "the asked values" if found.failed is None else _spell(spec, found.failed, names)[0]
    return (f" Relaxing {what} together certifies: design with {cli}, the other options as they are "
            f"(DesignSpec({api})); found by {found.how()}; {failed} failed.")


# ------------------------------------------------------------------ a smaller box
def widest(poly: Polytope) -> tuple[int, list[int]] | None:
    """The z_j whose enclosure is widest relative to its size, and the bounded state coordinates it depends on.

    Parameters
    ----------
    poly : Polytope
        Its bounds of the :math:`z_j` over the box.

    Returns
    -------
    tuple of (int, list of int) or None
        j, and the coordinates of the box :math:`z_j` depends on; None without nonlinearities.
    """
    zs = poly.bounds.z
    if not zs:
        return None
    sector = poly.sector
    e, box = sector.inversion.variables, sector.box

    def width(b) -> float:
        return (b.upper - b.lower) / max(abs(b.lower), abs(b.upper), 1e-300)

    j = max(range(len(zs)), key=lambda k: width(zs[k]))
    deps = [k for k in range(len(box.names)) if ca.depends_on(sector.z[j].expr, e[k])]
    return j, deps


def _scaled_box(box: Box, coords: Sequence[int], s: float) -> Box:
    lo, hi = list(box.lower), list(box.upper)
    for k in coords:
        lo[k], hi[k] = _round(lo[k] * s, up=False), _round(hi[k] * s, up=False)
    return Box(box.names, tuple(lo), tuple(hi), box.n_state)


def _box_polytope(poly: Polytope, box: Box) -> Polytope:
    """The polytope the pipeline builds on ``box``: the factorization (the same user one, else automatic)
    over it, its rigorous bounds, the vertices."""
    sm = poly.sector
    user = None if sm.mode == "auto" else UserFactorization(sm.z, sm.zsym, sm.A_of_z, sm.B_of_z, sm.mode)
    sm2 = factorize(sm.inversion, box, user)
    return build_polytope(sm2, bound_sector(sm2))


def box_options(box: Box, coords: Sequence[int]) -> str:
    """``--box NAME:HALF`` (or ``NAME:LO:HI`` for an asymmetric range) for the given coordinates.

    Parameters
    ----------
    box : Box
        The box to spell.
    coords : sequence of int
        The coordinates to spell.

    Returns
    -------
    str
        The command-line options, space-separated.
    """
    out = []
    for k in coords:
        lo, hi = box.lower[k], box.upper[k]
        out.append(f"--box {box.names[k]}:{hi:g}" if lo == -hi else f"--box {box.names[k]}:{lo:g}:{hi:g}")
    return " ".join(out)


def smaller_box(poly: Polytope, spec: DesignSpec, coords: Sequence[int]) -> str:
    """The remedy when even (12) alone is infeasible: the largest scaling of the half-widths of ``coords``
    (the coordinates the widest nonlinearity depends on) that certifies, as ``--box`` options.

    Parameters
    ----------
    poly : Polytope
        The polytope the design was tried on (vertices, box, bounds of the z_j).
    spec : DesignSpec
        The specification that was infeasible.
    coords : sequence of int
        The coordinates to shrink (:func:`widest`); unbounded ones and the reference coordinates are left out.

    Returns
    -------
    str
        The remedy as a sentence (``--box`` options and the DesignProblem box that certify, or what failed); ""
        when there is nothing to shrink or the design is a tracking one.
    """
    box = poly.sector.box
    coords = [k for k in coords if math.isfinite(box.lower[k]) and k < (box.n_state or len(box.names))]
    if not coords or poly.sector.inversion.tracking:
        return ""
    found = bisect(lambda s: _scaled_box(box, coords, s), lambda b: _verified(_box_polytope(poly, b), spec))
    failed = box_options(found.failed or box, coords)
    if found.s is None:
        return (f" No smaller box certified down to {failed} ({found.how()}): shrink the other coordinates too, "
                "or lower alpha.")
    b = found.found
    fields = ", ".join(f"{b.names[k]!r}: {b.upper[k]:g}" if b.lower[k] == -b.upper[k]
                       else f"{b.names[k]!r}: ({b.lower[k]:g}, {b.upper[k]:g})" for k in coords)
    return (f" A smaller box certifies: design with {box_options(b, coords)}, the other options as they are "
            f"(DesignProblem(box={{{fields}, ...}})); found by {found.how()}; {failed} failed.")


# ------------------------------------------------------------------ the diagnosis
def without_input(poly: Polytope, spec: DesignSpec, hw, f: Formulation) -> str:
    """When the LMIs are infeasible even without the input bound (so no torque bound is to blame), their
    diagnosis (:func:`diagnose`, mu left out).

    Parameters
    ----------
    poly : Polytope
        The polytope the design was tried on (vertices, box, bounds of the z_j).
    spec : DesignSpec
        The specification that was infeasible.
    hw : list of (int, float)
        The ellipsoid-in-box rows (coordinate index, half-width).
    f : Formulation
        The relaxation and gain premises in use.

    Returns
    -------
    str
        "" when the LMIs without an input bound are feasible, else ``. Without any input bound: `` and their diagnosis.
    """
    res = solve_lmis(poly, spec, None, hw, formulation=f)
    if res.status == SolveStatus.SOLVED:
        return ""
    return ". Without any input bound: " + diagnose(poly, spec, None, hw, res.solver_status, f)


def relaxable_to_feasible(poly: Polytope, spec: DesignSpec, mu, hw, f: Formulation) -> bool:
    """A numerical failure of the solver is read as infeasibility when dropping every relaxable group makes
    the problem solvable (interior-point solvers often stall instead of certifying infeasibility).

    Parameters
    ----------
    poly : Polytope
        The polytope the design was tried on (vertices, box, bounds of the z_j).
    spec : DesignSpec
        The specification that was infeasible.
    mu : tuple of float or None
        The input bound the LMIs were solved with (None: none).
    hw : list of (int, float)
        The ellipsoid-in-box rows (coordinate index, half-width).
    f : Formulation
        The relaxation and gain premises in use.

    Returns
    -------
    bool
        True when the LMIs without every :data:`~lmict.symbolic.design.lmis.RELAXABLE` group are solved.
    """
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
    :func:`~lmict.symbolic.design.synthesis.synthesize` solves them, pass the exact re-check.

    Each step is one design (the margins of :func:`~lmict.symbolic.design.solve.margin_schedule`); the candidates
    are rounded down to 3 significant digits, so the alpha offered is one that was tried.  At most ``steps``
    designs, and none started after ``seconds``.

    Parameters
    ----------
    poly : Polytope
        The polytope the design was tried on (vertices, box, bounds of the z_j).
    spec : DesignSpec
        The specification that was infeasible.
    mu : tuple of float or None
        The input bound the LMIs were solved with (None: none).
    hw : list of (int, float)
        The ellipsoid-in-box rows (coordinate index, half-width).
    f : Formulation
        The relaxation and gain premises in use.
    steps : int
        At most this many designs (default :data:`BISECT_STEPS`).
    seconds : float
        None started after this many seconds (default :data:`BISECT_SECONDS`).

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
        if solve_verified(poly, replace(spec, alpha=mid), mu, hw, f).verified:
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

    Parameters
    ----------
    poly : Polytope
        The polytope the design was tried on (vertices, box, bounds of the z_j).
    spec : DesignSpec
        The specification that was infeasible.
    mu : tuple of float or None
        The input bound the LMIs were solved with (None: none).
    hw : list of (int, float)
        The ellipsoid-in-box rows (coordinate index, half-width).
    status : str
        The solver's status of the failed solve (``infeasible`` is a proof; any other is not).
    f : Formulation, optional
        The relaxation in use (default: the spec's).

    Returns
    -------
    str
        The message of the InfeasibleDesignError: what failed, which group to blame and the remedy found.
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

__all__ = ["BISECT_SECONDS", "BISECT_STEPS", "LESS_CONSERVATIVE", "SECONDS", "STEPS", "AlphaSearch", "Search", "bisect",
           "box_options", "diagnose", "joint_relaxation", "largest_alpha", "relaxable_to_feasible", "smaller_box",
           "widest", "without_input"]
