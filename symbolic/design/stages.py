"""Stages 2-4 of one nominal design, each a function of the problem: the sector model, the polytope, the solve.

These are the steps every variant shares (the volume search, the robust, sampled-data and tracking designs,
the loading of a design file); :mod:`lmict.symbolic.pipeline` on top chooses among the variants.

.. code-block:: python

    sm = sector_model(problem)      # (8)-(10) and the exact factorization over the box
    poly = polytope_of(problem)     # + the size pre-check, the rigorous bounds, the 2^p vertices
    design = solve_nominal(problem) # + the given mu checked, LMIs (12)-(13), the certificate
"""

from __future__ import annotations

import logging

from ..errors import DesignSpecError, FactorizationError, InfeasibleDesignError, LmictError, RoundingBoundError
from ..machine.floating import term_errors
from ..problem.definition import DesignProblem
from ..problem.spec import DesignSpec
from ..sector.bounds import bound_sector
from ..sector.factorization import SectorModel, UserFactorization, factorize
from ..sector.inversion import Inversion, partial_inversion
from ..sector.paperform import cartpole_paper_factorization
from ..sector.polytope import Polytope, build_polytope
from .certificate import certified_mu
from .controller import Controller
from .formulation import b_premises, formulation_for
from .result import Design
from .synthesis import synthesize

log = logging.getLogger(__name__)



def user_factorization(problem: DesignProblem, inv: Inversion) -> UserFactorization | None:
    """The problem's factorization evaluated on the inversion: None for ``auto``.

    ``"paper"`` is the paper's sector model (15) for any plant of the structure of (14)
    (:func:`~lmict.symbolic.sector.paperform.cartpole_paper_factorization`); a callable is the user's own, run
    here and its errors reported as the factorization's.

    Parameters
    ----------
    problem : DesignProblem
        Its ``factorization``: ``"auto"``, ``"paper"``, or ``f(inversion) -> UserFactorization``.
    inv : Inversion
        The partial inversion (8)-(10) of the problem's plant and split, which the factorization writes
        :math:`A(z)\\bar e + B(z)u` for.

    Returns
    -------
    UserFactorization or None
        The nonlinearities :math:`z_j` and :math:`A(z)`, :math:`B(z)` (checked for exactness later, by
        :func:`~lmict.symbolic.sector.factorization.factorize`); None: the automatic factorization.

    Raises
    ------
    FactorizationError
        ``"paper"`` on a plant without the structure of (14); the user's function raised (the cause chained) or
        returned something other than a UserFactorization.
    """
    f = problem.factorization
    if f == "auto":
        return None
    fn = cartpole_paper_factorization if f == "paper" else f
    try:
        out = fn(inv)
    except LmictError:
        raise
    except Exception as err:  # user code: any error is reported as the factorization's, with its cause
        raise FactorizationError(f"the factorization {problem.factorization_ref} raised {type(err).__name__}: "
                                 f"{err}") from err
    if not isinstance(out, UserFactorization):
        raise FactorizationError(f"the factorization {problem.factorization_ref} returned {type(out).__name__}, "
                                 "not a UserFactorization")
    return out


def sector_model(problem: DesignProblem, inv: Inversion | None = None) -> SectorModel:
    """Stages 2-3a: partial inversion (8)-(10) and the exact factorization over the box.

    ``inv`` is the inversion to factorize (None: :func:`partial_inversion` of the problem's plant and split,
    regulation); tracking passes its own (the reference as parameters), and its ``problem.box_for`` adds the
    reference class to the error box.

    Parameters
    ----------
    problem : DesignProblem or TrackingProblem
        The plant, the split of (8), the box and the factorization.
    inv : Inversion, optional
        The inversion to factorize (None: the regulation one).

    Returns
    -------
    SectorModel
        :math:`\\dot{\\bar e} = A(z(\\bar e))\\bar e + B(z(\\bar e))u`, proved equal to the error dynamics (10)
        over the box, with its p nonlinearities :math:`z_j`.
    """
    inv = partial_inversion(problem.plant, problem.split) if inv is None else inv
    return factorize(inv, problem.box_for(inv), user_factorization(problem, inv))


def polytope_of(problem: DesignProblem, inv: Inversion | None = None) -> Polytope:
    """Stages 2-3: inversion, factorization, rigorous bounds, the polytope.

    The size of the design (the vertices and the LMIs of the relaxation asked for) is checked right after
    the factorization, before the bounding, which is the expensive part.

    Parameters
    ----------
    problem : DesignProblem or TrackingProblem
        The plant, split, box, factorization and (for the size pre-check) the relaxation of its spec.
    inv : Inversion, optional
        As :func:`sector_model`: None for regulation, the tracking inversion for tracking.

    Returns
    -------
    Polytope
        The :math:`r = 2^p` vertices :math:`(A_i, B_i)` over the rigorous enclosures of the :math:`z_j` on the
        box, and the memberships :math:`h_i`.

    Raises
    ------
    ProblemSizeError
        The relaxation's LMIs would be too many for the polytope's p (raised before any bounding).
    """
    sm = sector_model(problem, inv)
    formulation_for(problem.spec.relaxation, sm.p, b_premises(sm.zsym, sm.B_of_z), problem.plant.name)
    return build_polytope(sm, bound_sector(sm))


def check_user_mu(poly: Polytope, spec: DesignSpec) -> None:
    r"""In certified mode a given :math:`\mu` can only lower the one derived from tau_max (|u| <= mu must imply
    |tau| <= tau_max over the box): one above it, or one without tau_max to derive from, would be replaced
    without a word, so it is refused by name (paper mode uses the given mu as is).

    Parameters
    ----------
    poly : Polytope
        The polytope whose box the derived mu (:func:`~lmict.symbolic.design.certificate.certified_mu`) holds over.
    spec : DesignSpec
        Its ``mu`` (the given bound, None: none), ``tau_max`` (N or N m per actuated row) and ``mode``.

    Raises
    ------
    DesignSpecError
        Certified mode and a mu given without tau_max, or above the mu derived from tau_max over the box.
    """
    if spec.mode != "certified" or spec.mu is None:
        return
    if spec.tau_max is None:
        raise DesignSpecError(f"mu = {spec.mu:g} was given without tau_max: in certified mode mu is derived from "
                              "the actuator limit and a given one can only lower it; give tau_max (--tau-max), "
                              "or use mode 'paper' (--mode paper) to design with this mu as is")
    try:
        derived = certified_mu(poly, spec.tau_max)[0][0]
    except InfeasibleDesignError:
        return      # tau_max does not cover the offset over the box: a torque box's mu (which mu lowers) or nothing
    if spec.mu > derived:
        raise DesignSpecError(f"mu = {spec.mu:g} is above the mu = {derived:.6g} derived from tau_max = "
                              f"{', '.join(f'{t:g}' for t in spec.tau_max)} over the box (certified mode: |u| <= mu "
                              "must imply |tau| <= tau_max, so a given mu can only lower it); give mu <= "
                              f"{derived:.6g}, drop it, or use mode 'paper' (--mode paper) to design with it as is")


def rounding_refusal(ctrl: Controller, reason: str) -> str:
    """The message of a law refused for its rounding: the reason and the terms whose error is largest.

    Parameters
    ----------
    ctrl : Controller
        The law whose floating-point evaluation is not within the certificate's budget.
    reason : str
        Why (the rounding claim's ``reason``: which bound exceeds which budget).

    Returns
    -------
    str
        The reason, the three terms of the law with the largest proved rounding error (each with the largest
        value it takes over the box), and what to do.
    """
    try:
        rows = term_errors(ctrl)[:3]
        worst = "; ".join(f"{name}: error up to {err:.3g} where its value is at most {mag:.3g}"
                          for name, err, mag in rows)
    except (LmictError, ValueError, ArithmeticError) as err:
        worst = f"(the terms could not be analysed: {err})"
    return (f"the law of {ctrl.plant.name!r} is certified in exact arithmetic, but its floating-point evaluation, "
            f"bounded over the box, is not within the certificate's budget: {reason}. The largest rounding: "
            f"{worst}. Rewrite that term in a form that evaluates without cancellation, or shrink the box")


def solve_nominal(problem: DesignProblem) -> Design:
    """Stages 2-4 of a problem with fixed parameters and a fixed box: the polytope, the given mu checked, the
    design of :func:`~lmict.symbolic.design.synthesis.synthesize`, and in certified mode the refusal of a law
    whose rounding does not fit.

    Parameters
    ----------
    problem : DesignProblem
        A problem without uncertain parameters, whose objective is not ``volume``.

    Returns
    -------
    Design
        The certified (or paper-mode) design.

    Raises
    ------
    DesignSpecError
        A mu above the derived one in certified mode (:func:`check_user_mu`).
    RoundingBoundError
        Certified mode, and the law's floating-point rounding, proved over the box, is too large for the
        claims (:mod:`lmict.symbolic.machine.floating`); the message names the terms whose rounding is largest.
    """
    poly = polytope_of(problem)
    check_user_mu(poly, problem.spec)
    design = synthesize(poly, problem.spec)
    claim = design.certificate.rounding
    if problem.spec.mode == "certified" and claim is not None and not claim.ok:
        raise RoundingBoundError(rounding_refusal(Controller(design), claim.reason))
    return design


__all__ = ["check_user_mu", "polytope_of", "rounding_refusal", "sector_model", "solve_nominal",
           "user_factorization"]
