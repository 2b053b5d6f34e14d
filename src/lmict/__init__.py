"""lmict — LMI computed-torque control of underactuated manipulators.

One import name.  The stages live in :mod:`lmict.symbolic` (the design card's ``symbolic/`` folder:
model, inversion, sector model, bounds, polytope, LMIs, certificate, controller, simulation) and
:mod:`lmict.codegen` (``codegen/``: C code, build, ctypes, benchmark); the command line,
:mod:`lmict.cli`, sits above both.  The common names are re-exported here::

    from lmict import plants, solve, Controller
    problem = plants.problem("cartpole")          # the paper's design problem
    ctrl = Controller(solve(problem))             # certified, or a named error says why not

Every named error is exported too, under :class:`LmictError` (``except lmict.LmictError``).
"""

from importlib.metadata import version as _version

from .symbolic import *  # noqa: F403
from .symbolic import __all__ as _symbolic_all

#: the one version number is pyproject.toml's ``[project] version``, read from the installed metadata (an
#: editable install records it when it is made: reinstall after changing it; the Makefile's targets do)
__version__ = _version("lmict")
__all__ = [*_symbolic_all, "__version__"]
