"""The whole method in one place: a design problem -> a certified design -> the controller.

.. code-block:: python

    inv = partial_inversion(problem.plant, problem.split)   # (8)-(10)
    sector = factorize(inv, problem.box_for(inv))           # A(z(e)) e + B(z(e)) u, exact
    bounds = bound_sector(sector)                           # rigorous enclosure of each z_j and of (9)
    poly = build_polytope(sector, bounds)                   # 2^p vertices, memberships h_i
    design = synthesize(poly, problem.spec)                 # LMIs (12)-(13), verified
    return Controller(design)

Also here: :func:`resolve`, which turns what a user types (a library name or ``file.py:function``)
into a :class:`~lmict.symbolic.problem.definition.DesignProblem`, and :func:`load_user_object`, the one place
that runs a user's Python file — only when the user names it, never because a data file says so.
"""

from __future__ import annotations

import importlib.util
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .design.certificate import certified_mu
from .design.controller import Controller
from .design.formulation import b_premises, formulation_for
from .design.synthesis import Design, synthesize
from .errors import (
    DesignSpecError,
    FactorizationError,
    InfeasibleDesignError,
    LmictError,
    PlantDefinitionError,
    RoundingBoundError,
)
from .library import plants as library
from .library.paper import cartpole_paper_factorization
from .model.plant import Plant
from .problem.definition import DesignProblem, Split
from .problem.spec import DesignSpec
from .sector.bounds import bound_sector
from .sector.factorization import SectorModel, UserFactorization, factorize
from .sector.inversion import Inversion, partial_inversion
from .sector.polytope import Polytope, build_polytope
from .tracking.design import TrackingProblem

log = logging.getLogger(__name__)


def user_factorization(problem: DesignProblem, inv: Inversion) -> UserFactorization | None:
    """The problem's factorization evaluated on the inversion: None for ``auto``."""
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


def sector_model(problem: DesignProblem | TrackingProblem, inv: Inversion | None = None) -> SectorModel:
    """Stages 2-3a: partial inversion (8)-(10) and the exact factorization over the box.

    ``inv`` is the inversion to factorize (None: :func:`partial_inversion` of the problem's plant and split,
    regulation); tracking passes its own (:attr:`TrackingProblem.inversion`, the reference as parameters), and
    its ``problem.box_for`` adds the reference class to the error box.

    Parameters
    ----------
    problem : DesignProblem or TrackingProblem
        The box, the split and the factorization (``"auto"``, ``"paper"`` or the user's).
    inv : Inversion, optional
        The inversion to factorize (None: the regulation one).

    Returns
    -------
    SectorModel
        :math:`\\dot{\\bar e} = A(z)\\bar e + B(z)u` over the problem's box, proved exact.
    """
    inv = partial_inversion(problem.plant, problem.split) if inv is None else inv
    return factorize(inv, problem.box_for(inv), user_factorization(problem, inv))


def polytope_of(problem: DesignProblem | TrackingProblem, inv: Inversion | None = None) -> Polytope:
    """Stages 2-3: inversion, factorization, rigorous bounds, the polytope.

    The size of the design (the vertices and the LMIs of the relaxation asked for) is checked right after
    the factorization, before the bounding, which is the expensive part.

    Parameters
    ----------
    problem : DesignProblem or TrackingProblem
        As :func:`sector_model`; its spec's relaxation sizes the pre-check.
    inv : Inversion, optional
        As :func:`sector_model`.

    Returns
    -------
    Polytope
        The :math:`2^p` vertices and memberships (11) over rigorous bounds of the z_j.
    """
    sm = sector_model(problem, inv)
    formulation_for(problem.spec.relaxation, sm.p, b_premises(sm.zsym, sm.B_of_z), problem.plant.name)
    return build_polytope(sm, bound_sector(sm))


def check_user_mu(poly: Polytope, spec: DesignSpec) -> None:
    r"""In certified mode a given :math:`\mu` can only lower the one derived from tau_max (|u| <= mu must imply
    |tau| <= tau_max over the box): one above it, or one without tau_max to derive from, would be replaced
    without a word, so it is refused by name (paper mode uses the given mu as is)."""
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


def solve(problem: DesignProblem) -> Design:
    """Stages 1-4: the certified (or paper-mode) design of a problem.

    Raises
    ------
    DesignSpecError
        A mu above the derived one in certified mode (:func:`check_user_mu`).
    RoundingBoundError
        Certified mode, and the law's floating-point rounding, proved over the box, is too large for the
        claims (:mod:`lmict.symbolic.machine.floating`); the message names the terms whose rounding is largest.
    """
    if problem.box_limits and problem.spec.objective != "volume":
        raise DesignSpecError("box limits (--box-limit, DesignProblem.box_limits) bound the box the volume objective "
                              f"searches; with objective {problem.spec.objective!r} nothing searches it: add "
                              "--objective volume, or give the box itself (--box)")
    if problem.uncertain:       # robust certificate over parameter intervals (lmict.symbolic.robust.synthesis)
        if problem.spec.objective == "volume":
            raise DesignSpecError("the volume objective (a box search) is not available with uncertain parameters; "
                                  "give the box (--box) and another objective, or drop --uncertain")
        from .robust.synthesis import robust_solve

        return robust_solve(problem)
    if problem.spec.objective == "volume":          # the box is searched too (issue 27)
        from .design.regionsearch import largest_region

        return largest_region(problem).design
    poly = polytope_of(problem)
    check_user_mu(poly, problem.spec)
    design = synthesize(poly, problem.spec)
    claim = design.certificate.rounding
    if problem.spec.mode == "certified" and claim is not None and not claim.ok:
        raise RoundingBoundError(rounding_refusal(Controller(design), claim.reason))
    return design


def rounding_refusal(ctrl: Controller, reason: str) -> str:
    """The message of a law refused for its rounding: the reason and the terms whose error is largest."""
    from .machine.floating import term_errors

    try:
        rows = term_errors(ctrl)[:3]
        worst = "; ".join(f"{name}: error up to {err:.3g} where its value is at most {mag:.3g}"
                          for name, err, mag in rows)
    except (LmictError, ValueError, ArithmeticError) as err:
        worst = f"(the terms could not be analysed: {err})"
    return (f"the law of {ctrl.plant.name!r} is certified in exact arithmetic, but its floating-point evaluation, "
            f"bounded over the box, is not within the certificate's budget: {reason}. The largest rounding: "
            f"{worst}. Rewrite that term in a form that evaluates without cancellation, or shrink the box")


def design_tracking(tp: TrackingProblem) -> Design:
    """The certified tracking design: the LMIs (12)-(13) of the tracking polytope, checked exactly.

    The same stages as :func:`solve`'s regulation path, on the tracking inversion (the reference as
    parameters, :func:`~lmict.symbolic.tracking.design.tracking_inversion`) over the error box times the
    reference class: the problem's factorization (the user's included), the size pre-check, the bounds, the
    given mu checked against the derived one, the synthesis and its exact certificate.

    Parameters
    ----------
    tp : TrackingProblem
        The design problem and its reference class.

    Returns
    -------
    Design
        Certified or not (its certificate's notes say why not); wrap it in
        :class:`~lmict.symbolic.tracking.design.TrackingController` for the law.

    Raises
    ------
    DesignSpecError
        A mu above the derived one in certified mode (:func:`check_user_mu`).
    ProblemSizeError
        The relaxation asked for is too large for the tracking polytope's p (before the bounding).
    FactorizationError, UnboundedNonlinearityError
        As the factorization and bounding stages (a reference symbol the model uses has no range, ...).
    """
    poly = polytope_of(tp, tp.inversion)
    check_user_mu(poly, tp.spec)
    return synthesize(poly, tp.spec)


def controller_for(problem: DesignProblem) -> Controller:
    """The controller of a problem: memberships, PDC (11) and computed torque (9)."""
    return Controller(solve(problem))


# ------------------------------------------------------------------------------------------ user input
def load_user_object(ref: str, what: str) -> Any:
    """Run ``path/to/file.py`` and call ``function()`` in it, for ``ref = "path/to/file.py:function"``.

    The user asked for this file by name (a command-line argument or an API call); data files never
    lead here.  Any error in the user's code, ``SystemExit`` included, is a named lmict error.
    """
    path_s, sep, func = ref.rpartition(":")
    if not sep or not path_s.endswith(".py") or not func.isidentifier():
        raise PlantDefinitionError(f"{what} {ref!r}: write path/to/file.py:function")
    path = Path(path_s)
    if not path.is_file():
        raise PlantDefinitionError(f"{what} file {path} does not exist (from {ref!r})")
    spec = importlib.util.spec_from_file_location(f"lmict_user_{abs(hash(str(path.resolve())))}", path)
    if spec is None or spec.loader is None:
        raise PlantDefinitionError(f"cannot import {path} as a Python module")
    mod = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(mod)
        fn = getattr(mod, func, None)
        if not callable(fn):
            raise PlantDefinitionError(f"{path} has no function {func!r}; write `def {func}(): ...`")
        return fn
    except LmictError:
        raise
    except (Exception, SystemExit) as err:  # user code: report it as the file's, with its cause
        raise PlantDefinitionError(f"importing {path} failed: {type(err).__name__}: {err}") from err
    finally:
        sys.modules.pop(spec.name, None)


def _call_user(fn, ref: str, *args) -> Any:
    try:
        return fn(*args)
    except LmictError:
        raise
    except (Exception, SystemExit) as err:  # user code, as above
        raise PlantDefinitionError(f"{ref}() raised {type(err).__name__}: {err}") from err


def call_user_function(ref: str, what: str, *args) -> Any:
    """``function(*args)`` of ``path/to/file.py:function`` (:func:`load_user_object`), its errors named."""
    return _call_user(load_user_object(ref, what), ref, *args)


def resolve(ref: str | Plant | DesignProblem, mode: str = "certified", *, actuated: Sequence[str] | None = None,
            gravity: Sequence[float] | None = None) -> DesignProblem:
    """What the user names -> a design problem.

    * a :class:`DesignProblem`: as is;
    * ``path/to/robot.urdf``: the robot (:func:`lmict.symbolic.model.urdf.plant_from_urdf`) with the joints
      ``actuated`` carrying actuators (required: a URDF does not say which joints are driven), the
      collocated split, no box, the default ``gravity`` (0, 0, -9.81) unless given;
    * a library name (``cartpole``): the library plant with its suggested problem
      (:data:`~lmict.symbolic.library.plants.SUGGESTED`) in ``mode``;
    * ``path/to/file.py:function`` returning a :class:`DesignProblem`, or a :class:`Plant` (then the
      collocated split, no box: give one on the command line with ``--box``);
    * a :class:`Plant`: the same generic defaults.
    """
    if gravity is not None and not (isinstance(ref, str) and ref.lower().endswith(".urdf")):
        who = ref if isinstance(ref, str) else type(ref).__name__
        raise PlantDefinitionError(f"--gravity applies to a robot.urdf PLANT only; {who!r} has its gravity among its "
                                   "parameters (lmict model prints them): edit the plant, or drop --gravity")
    if isinstance(ref, DesignProblem):
        return ref
    if isinstance(ref, Plant):
        return DesignProblem(ref, Split.collocated(ref), {})
    if not isinstance(ref, str):
        raise PlantDefinitionError(f"a plant reference must be a library name or file.py:function, got {ref!r}")
    if ref.lower().endswith(".urdf"):
        from .model.urdf import plant_from_urdf

        if not actuated:
            raise PlantDefinitionError(f"{ref}: a robot description does not say which joints are driven; name them "
                                       "(--actuated JOINT, repeatable; in the API resolve(..., actuated=[...]))")
        kw = {} if gravity is None else {"gravity": tuple(gravity)}
        plant = plant_from_urdf(ref, actuated=list(actuated), **kw)
        return DesignProblem(plant, Split.collocated(plant), {}, DesignSpec(mode=mode))
    if ":" in ref and ref.rpartition(":")[0].endswith(".py"):
        obj = _call_user(load_user_object(ref, "plant"), ref)
        if isinstance(obj, DesignProblem):
            return obj
        if isinstance(obj, Plant):
            return DesignProblem(obj, Split.collocated(obj), {})
        raise PlantDefinitionError(f"{ref} returned {type(obj).__name__}, not an lmict Plant or DesignProblem")
    if ref not in library.LIBRARY:
        raise PlantDefinitionError(f"no plant {ref!r} in the library; available: {sorted(library.LIBRARY)} "
                                   "(or give path/to/file.py:function)")
    return library.problem(ref, mode)


def load_factorization(ref: str):
    """``path/to/file.py:function`` with ``function(inversion) -> UserFactorization`` (the user's own)."""
    fn = load_user_object(ref, "factorization")

    def call(inv: Inversion) -> UserFactorization:
        return _call_user(fn, ref, inv)

    call.__qualname__ = ref
    return call


__all__ = ["controller_for", "design_tracking", "load_factorization", "load_user_object", "polytope_of", "resolve",
           "sector_model", "solve", "user_factorization"]
