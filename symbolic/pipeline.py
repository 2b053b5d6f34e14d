"""The whole method in one place: a design problem -> a certified design -> the controller.

.. code-block:: python

    inv = partial_inversion(problem.plant, problem.split)   # (8)-(10)
    sector = factorize(inv, problem.box_for(inv))           # A(z(e)) e + B(z(e)) u, exact
    bounds = bound_sector(sector)                           # rigorous enclosure of each z_j and of (9)
    poly = build_polytope(sector, bounds)                   # 2^p vertices, memberships h_i
    design = synthesize(poly, problem.spec)                 # LMIs (12)-(13), verified
    return Controller(design)

The stages themselves are :mod:`lmict.symbolic.design.stages` (re-exported here: :func:`sector_model`,
:func:`polytope_of`, ...); this module, on top of every variant, only dispatches a problem to the one it asks
for (:func:`solve`: robust, volume search or nominal).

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

from .design.controller import Controller
from .design.regionsearch import largest_region
from .design.result import Design
from .design.stages import check_user_mu, polytope_of, rounding_refusal, sector_model, solve_nominal, user_factorization
from .errors import DesignSpecError, LmictError, PlantDefinitionError
from .library import plants as library
from .model.plant import Plant
from .problem.definition import DesignProblem, Split
from .problem.spec import DesignSpec
from .robust.synthesis import robust_solve
from .sector.factorization import UserFactorization
from .sector.inversion import Inversion
from .tracking.design import design_tracking

log = logging.getLogger(__name__)


def solve(problem: DesignProblem) -> Design:
    """Stages 1-4: the certified (or paper-mode) design of a problem, by the variant the problem asks for.

    The dispatch: uncertain parameters -> the robust certificate over their intervals
    (:func:`~lmict.symbolic.robust.synthesis.robust_solve`); objective ``volume`` -> the largest certified box
    (:func:`~lmict.symbolic.design.regionsearch.largest_region`); otherwise the nominal design
    (:func:`~lmict.symbolic.design.stages.solve_nominal`).

    Parameters
    ----------
    problem : DesignProblem
        The plant, split, box, factorization and specification (:func:`resolve` makes one from a name).

    Returns
    -------
    Design
        The design and its certificate, re-checked in exact arithmetic.

    Raises
    ------
    DesignSpecError
        Box limits without the volume objective; the volume objective with uncertain parameters; a mu above the
        derived one in certified mode (:func:`~lmict.symbolic.design.stages.check_user_mu`).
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
        return robust_solve(problem)
    if problem.spec.objective == "volume":          # the box is searched too (issue 27)
        return largest_region(problem).design
    return solve_nominal(problem)


def controller_for(problem: DesignProblem) -> Controller:
    """The controller of a problem: memberships, PDC (11) and computed torque (9).

    Parameters
    ----------
    problem : DesignProblem
        As for :func:`solve`.

    Returns
    -------
    Controller
        The law of :func:`solve`'s design, as one CasADi function of the state.
    """
    return Controller(solve(problem))


# ------------------------------------------------------------------------------------------ user input
def load_user_object(ref: str, what: str) -> Any:
    """Run ``path/to/file.py`` and call ``function()`` in it, for ``ref = "path/to/file.py:function"``.

    The user asked for this file by name (a command-line argument or an API call); data files never
    lead here.  Any error in the user's code, ``SystemExit`` included, is a named lmict error.

    Parameters
    ----------
    ref : str
        ``path/to/file.py:function``, the file run as a fresh module (removed from ``sys.modules`` after).
    what : str
        What the function is for (``"plant"``, ``"factorization"``), named in every message.

    Returns
    -------
    callable
        The function ``function`` of the file, not yet called.

    Raises
    ------
    PlantDefinitionError
        ``ref`` is not ``file.py:function``, the file does not exist or cannot be imported, importing it raised
        (any error, ``SystemExit`` included, its type and message quoted), or it has no such function.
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
    """``function(*args)`` of ``path/to/file.py:function`` (:func:`load_user_object`), its errors named.

    Parameters
    ----------
    ref : str
        ``path/to/file.py:function``.
    what : str
        What the function is for, named in the messages.
    *args
        The arguments the function is called with.

    Returns
    -------
    Any
        What the user's function returned (its type is the caller's to check).

    Raises
    ------
    PlantDefinitionError
        Loading the file failed (:func:`load_user_object`), or the call raised (any error other than an lmict one,
        which passes through).
    """
    return _call_user(load_user_object(ref, what), ref, *args)


def resolve(ref: str | Plant | DesignProblem, mode: str = "certified", *, actuated: Sequence[str] | None = None,
            gravity: Sequence[float] | None = None) -> DesignProblem:
    """What the user names -> a design problem.

    * a :class:`DesignProblem`: as is;
    * ``path/to/robot.urdf``: the robot (:meth:`Plant.from_urdf`) with the joints
      ``actuated`` carrying actuators (required: a URDF does not say which joints are driven), the
      collocated split, no box, the default ``gravity`` (0, 0, -9.81) unless given;
    * a library name (``cartpole``): the library plant with its suggested problem
      (:data:`~lmict.symbolic.library.plants.SUGGESTED`) in ``mode``;
    * ``path/to/file.py:function`` returning a :class:`DesignProblem`, or a :class:`Plant` (then the
      collocated split, no box: give one on the command line with ``--box``);
    * a :class:`Plant`: the same generic defaults.

    Parameters
    ----------
    ref : str, Plant or DesignProblem
        A library name, ``path/to/robot.urdf``, ``path/to/file.py:function``, a plant or a problem.
    mode : {"certified", "paper"}
        The mode of the specification of a library or URDF problem (a problem or plant given keeps its own).
    actuated : sequence of str, optional
        The driven joints of a URDF robot (required for one, unused otherwise).
    gravity : sequence of float, optional
        The gravity vector of a URDF robot [m/s^2] in its base frame (default (0, 0, -9.81)); refused for any other
        reference, whose gravity is a parameter.

    Returns
    -------
    DesignProblem
        The plant, the split, the box (empty for a URDF, file or Plant: give one with ``--box``) and the spec.

    Raises
    ------
    PlantDefinitionError
        ``gravity`` given for something other than a URDF; a URDF without ``actuated``; a file's function that
        returned neither a Plant nor a DesignProblem; a name not in the library; a reference of another type.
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
        if not actuated:
            raise PlantDefinitionError(f"{ref}: a robot description does not say which joints are driven; name them "
                                       "(--actuated JOINT, repeatable; in the API resolve(..., actuated=[...]))")
        kw = {} if gravity is None else {"gravity": tuple(gravity)}
        plant = Plant.from_urdf(ref, actuated=list(actuated), **kw)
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
    """``path/to/file.py:function`` with ``function(inversion) -> UserFactorization`` (the user's own).

    Parameters
    ----------
    ref : str
        ``path/to/file.py:function``; the file is run now, the function on each call.

    Returns
    -------
    callable
        ``call(inversion) -> UserFactorization`` named ``ref`` (its ``__qualname__``, the factorization's name in
        reports and design files); the user's errors are PlantDefinitionError.
    """
    fn = load_user_object(ref, "factorization")

    def call(inv: Inversion) -> UserFactorization:
        return _call_user(fn, ref, inv)

    call.__qualname__ = ref
    return call


__all__ = ["call_user_function", "check_user_mu", "controller_for", "design_tracking", "load_factorization",
           "load_user_object", "polytope_of", "resolve", "rounding_refusal", "sector_model", "solve",
           "user_factorization"]
