"""The robust design: the robust polytope (the folded perturbation and its multipliers), the robust synthesis over
a parameter box, the bisection for the largest certified scale, the problem's robust solve and its description.

The parameter box, the mismatch and its enclosure (the mathematics of the robust certificate) are in
:mod:`lmict.symbolic.robust.perturbation`, below this module; :mod:`lmict.symbolic.robust.lmis` solves and
checks the robust LMIs, :mod:`lmict.symbolic.robust.saved` and :mod:`lmict.symbolic.robust.simulation` sit above.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import UncertaintyError
from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from .corners import enclose_perturbation
from .lmis import Scenario
from .perturbation import ParameterBox, Perturbation, fold

log = logging.getLogger(__name__)


# ------------------------------------------------------------------------------------------ the robust design
@dataclass(frozen=True)
class RobustData:
    """What a robust certificate adds to a polytope: the perturbation's enclosure (its hull, and one per corner of
    the parameter box), its entries and the diagonal multipliers :math:`\\Lambda_n` of the robust stability LMIs
    (per scenario: one row per LMI, one column per entry)."""

    perturbation: Perturbation
    multipliers: tuple[np.ndarray, ...] | None = None
    #: the exact model's vertices (before the fold)
    nominal_A: tuple[np.ndarray, ...] = ()
    nominal_B: tuple[np.ndarray, ...] = ()

    @property
    def params(self) -> ParameterBox:
        """The declared parameter box (the perturbation's)."""
        return self.perturbation.params

    def entries(self) -> list[tuple[int, int, float]]:
        r"""The uncertain entries of the perturbation (:meth:`Perturbation.entries`).

        Returns
        -------
        list of (int, int, float)
            (row, column of :math:`\xi = [\bar e; u]`, radius) per entry.
        """
        return self.perturbation.entries()

    def to_dict(self) -> dict[str, Any]:
        """The design file's ``robust`` entry.

        Returns
        -------
        dict
            :meth:`Perturbation.to_dict`, with the ``multipliers`` (one row per robust LMI) when solved.
        """
        out = self.perturbation.to_dict()
        if self.multipliers is not None:
            out["multipliers"] = [np.asarray(m, float).tolist() for m in self.multipliers]
        return out


@dataclass(frozen=True, eq=False)
class RobustPolytope(Polytope):
    """A polytope whose true dynamics also carry the parameters' mismatch: :meth:`perturbation` adds the radii of
    J1, J2 to every vertex (what the rounding claim's :math:`\\beta`, which bounds the true
    :math:`\\partial\\dot{\\bar e}/\\partial\\tau`, uses); the robust LMIs (:mod:`lmict.symbolic.robust.lmis`) treat
    them apart from the polytope's own error budget."""

    robust: RobustData | None = None

    def perturbation(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """The vertex's error budget grown by the mismatch's radii.

        Parameters
        ----------
        i : int
            The vertex.

        Returns
        -------
        dA : (2n, 2n) ndarray
            The polytope's elementwise bound on A's error, plus the radii of J1.
        dB : (2n, m) ndarray
            The same for B, plus the radii of J2.
        """
        dA, dB = super().perturbation(i)
        if self.robust is None:
            return dA, dB
        p = self.robust.perturbation
        return dA + p.rad1, dB + p.rad2


def scenarios_of(poly: Polytope, pert: Perturbation) -> list[Scenario]:
    """The loops the robust LMIs must hold for: per corner of the parameter box (:mod:`.corners`) its enclosure
    folded into the exact model's vertices (:func:`~.perturbation.fold`), or the one enclosure when it has no
    corners.

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope (its vertices and their error budget).
    pert : Perturbation
        The enclosure, with its ``corners``.

    Returns
    -------
    list of Scenario
        One per corner (in :meth:`~.perturbation.ParameterBox.corners`'s sign order), each with the folded vertices
        and the entries about them.
    """
    out = []
    for pc in (pert.corners or (pert,)):
        A, B, folded = fold(poly, pc)
        out.append(Scenario(A, B, tuple(folded.entries()), folded.rad2))
    return out


def robust_polytope(poly: Polytope, pert: Perturbation, multipliers: tuple[np.ndarray, ...] | None = None
                    ) -> RobustPolytope:
    """The polytope with the perturbation's midpoints folded into its vertices (:func:`fold`; the vertices'
    rounding errors stay those of the exact model's) and the radii about them attached.

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope (its sector model's inversion and box).
    pert : Perturbation
        The enclosures (folded here unless they carry their radii already, as a loaded file's do).
    multipliers : tuple of ndarray or None
        The diagonal multipliers :math:`\\Lambda_n` per scenario, one row per robust LMI; None before the solve.

    Returns
    -------
    RobustPolytope
        The folded vertices, with the exact model's kept in ``robust.nominal_A`` and ``robust.nominal_B``.
    """
    from dataclasses import fields

    kw = {f.name: getattr(poly, f.name) for f in fields(Polytope)}
    if pert.radii is None:
        kw["A"], kw["B"], pert = fold(poly, pert)
    return RobustPolytope(**kw, robust=RobustData(pert, multipliers, tuple(poly.A), tuple(poly.B)))


def robust_of(design: Any) -> RobustData | None:
    """The robust data of a design (None for a design of the exact model).

    Parameters
    ----------
    design : Design
        Any design.

    Returns
    -------
    RobustData or None
        ``design.polytope.robust`` when the polytope is a :class:`RobustPolytope`.
    """
    return getattr(design.polytope, "robust", None)


#: the robust boxes tried, in turn: the velocities' half-widths times these factors (the first that certifies is
#: kept: the mismatch grows with the velocities, while the ellipsoid usually reaches a fraction of the box)
ROBUST_SCALES = (1.0, 0.25, 0.1)


def robust_synthesize(poly: Polytope, spec: DesignSpec, pbox: ParameterBox, scales: Sequence[float] | None = None):
    """Solve and certify the robust design (module docstring; :mod:`lmict.symbolic.robust.lmis`), over the robust
    boxes of ``scales`` in turn until one certifies.

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope (its sector model's inversion and box).
    spec : DesignSpec
        The specification (certified mode; a torque box is not supported).
    pbox : ParameterBox
        The declared intervals of the uncertain parameters.
    scales : sequence of float or None
        The velocity factors of the robust boxes tried, in turn; None means :data:`ROBUST_SCALES`.

    Returns
    -------
    Design or None
        The first certified design; else the last solved one (``certificate.certified`` false), or None when the
        robust LMIs are infeasible on every robust box.

    Raises
    ------
    UncertaintyError
        When the spec is not in certified mode, or no input bound mu proves |tau| <= tau_max over the box (and,
        from :func:`enclose_perturbation`, when the mismatch cannot be enclosed).
    """
    from dataclasses import replace

    from ..design.assembly import assemble
    from ..design.certificate import formulation_of
    from ..design.solve import input_bound, margin_schedule
    from ..errors import InfeasibleDesignError
    from .lmis import solve_checked

    if spec.mode != "certified":
        raise UncertaintyError("uncertain parameters need the certified mode (a robust certificate); drop --mode "
                               "paper or the intervals")
    f = formulation_of(poly, spec)
    try:
        mu, mu_text = input_bound(poly, spec)
    except InfeasibleDesignError as err:
        raise UncertaintyError(f"{err}; a robust design proves |tau| <= tau_max over the whole box (a torque box "
                               "is not supported with uncertain parameters)") from None
    last = None
    for s in (ROBUST_SCALES if scales is None else scales):
        pert = enclose_perturbation(poly, pbox, s)
        scen = scenarios_of(poly, pert)
        rp = robust_polytope(poly, pert)
        pert = rp.robust.perturbation
        sol = solve_checked(rp, scen, spec, mu, pert.half_widths(), f, list(margin_schedule(spec)))
        log.info("robust box s = %g: %s", s, "infeasible" if sol is None else
                 f"exact re-check {'passed' if all(c.ok for c in sol[3]) else 'failed'}")
        if sol is None:
            continue
        X, F, lam, checks, seconds = sol
        rp = replace(rp, robust=replace(rp.robust, multipliers=tuple(lam)))
        d = assemble(rp, spec, X, F, mu, mu_text, checks=checks, solve_time=seconds, formulation=f)
        note = (f"robust certificate: every claim holds for every true parameter vector in {pbox.describe()} (the "
                f"law computes with the nominal values; mismatch enclosed over the box with the velocities' "
                f"half-widths times {s:g} x the parameter box, as {len(scen)} corner loop(s) with "
                f"{max(len(c.entries) for c in scen)} uncertain residual entries each, diagonal multipliers; the "
                "ellipsoid lies in that box); the sampled-data certificate does not cover them")
        last = replace(d, notes=(*d.notes, note))
        if last.certificate.certified:
            return last
    return last


def _certifies(poly: Polytope, spec: DesignSpec, pbox: ParameterBox):
    try:
        d = robust_synthesize(poly, spec, pbox)
    except UncertaintyError:
        return None
    return d if d is not None and d.certificate.certified else None


#: the bisection of a refused interval box: this many halvings of the scale factor
BISECT_STEPS = 5


def largest_scale(poly: Polytope, spec: DesignSpec, pbox: ParameterBox, steps: int | None = None
                  ) -> tuple[float, Any]:
    """The largest s in (0, 1) found by bisection for which the intervals scaled by s about the nominal values
    certify (0 and None when none of the tried ones does), and that design.

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope (its sector model's inversion and box).
    spec : DesignSpec
        The specification.
    pbox : ParameterBox
        The declared intervals of the uncertain parameters.
    steps : int or None
        Bisection steps; None means :data:`BISECT_STEPS`.

    Returns
    -------
    s : float
        The largest certifying factor found (0 when none).
    design : Design or None
        Its certified design.
    """
    lo, hi, best = 0.0, 1.0, None
    for _ in range(BISECT_STEPS if steps is None else steps):
        s = 0.5 * (lo + hi)
        d = _certifies(poly, spec, pbox.scaled(s))
        if d is not None:
            lo, best = s, d
        else:
            hi = s
    return lo, best


def robust_solve(problem: Any):
    """:func:`lmict.symbolic.pipeline.solve` for a problem with uncertain parameters.

    Parameters
    ----------
    problem : DesignProblem
        A problem whose ``uncertain`` names the intervals (``{name: (lo, hi)}``).

    Returns
    -------
    Design
        The certified robust design.

    Raises
    ------
    UncertainCertificateError
        The robust certificate does not hold over the declared intervals; the message gives the largest box of
        intervals about the nominal values (the declared ones scaled by s) that does certify.
    UncertaintyError, RoundingBoundError
        As :func:`robust_synthesize`; the law's rounding (with the true input map) too large.
    """
    from ..design.controller import Controller
    from ..design.stages import check_user_mu, polytope_of, rounding_refusal
    from ..errors import RoundingBoundError, UncertainCertificateError

    plant = problem.plant
    pbox = ParameterBox.of(problem.uncertain, plant)
    poly = polytope_of(problem)
    check_user_mu(poly, problem.spec)
    design = robust_synthesize(poly, problem.spec, pbox)
    if design is None or not design.certificate.certified:
        claim = None if design is None else design.certificate.rounding
        if claim is not None and design.certificate.verified and not claim.ok:
            raise RoundingBoundError(rounding_refusal(Controller(design), claim.reason))
        why = ("the robust LMIs are infeasible (or the solver failed on them) on every robust box"
               if design is None else
               "; ".join(design.certificate.notes[:2]) or "a claim fails")
        s, _ = largest_scale(poly, problem.spec, pbox)
        if s > 0:
            best = pbox.scaled(s)
            offer = (f"the largest intervals about the nominal values that certify (the declared ones scaled by "
                     f"{s:.4g}, bisection): " + ", ".join(f"--uncertain {k}:{lo:.6g}:{hi:.6g}" for k, lo, hi in
                                                          zip(best.names, best.lower, best.upper, strict=True)))
        else:
            offer = (f"not even the declared intervals scaled by {0.5 ** BISECT_STEPS:g} certify: reduce alpha, the "
                     "box or the uncertain parameters")
        raise UncertainCertificateError(f"{plant.name!r}: the robust certificate does not hold for {pbox.describe()} "
                                        f"({why}); {offer}")
    return design


def describe(design: Any) -> str:
    """The robust certificate of a design in a few lines (empty for a design of the exact model).

    Parameters
    ----------
    design : Design
        Any design.

    Returns
    -------
    str
        Four indented lines (the intervals, the mismatch's enclosure, the robust LMIs, what is not covered), or
        ``""``.
    """
    rd = robust_of(design)
    if rd is None:
        return ""
    p = rd.perturbation
    corners = p.corners or (p,)
    radius = max(max(float(np.max(0.5 * (c.J1_upper - c.J1_lower), initial=0.0)),
                     float(np.max(0.5 * (c.J2_upper - c.J2_lower), initial=0.0))) for c in corners)
    n_lmis = sum(np.asarray(m).shape[0] for m in rd.multipliers) if rd.multipliers is not None else 0
    return (f"  robust: every claim above holds for every true parameter vector in {rd.params.describe()}; the law "
            "computes with the nominal values\n"
            f"    mismatch w = J1 e + J2 u enclosed over the box with the velocities' half-widths x {p.scale:g} (the "
            f"ellipsoid lies in it) x the parameter box: a polytope over {len(corners)} corner(s) of the parameter "
            f"box plus a residual enclosure (largest radius {radius:.4g}); "
            f"{n_lmis} robust LMIs with diagonal multipliers, exact re-check\n"
            "    not covered: the sampled-data certificate (h*) is for the nominal parameters")

