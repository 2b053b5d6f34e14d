"""lmict — LMI computed-torque control of underactuated manipulators.

One import name.  The stages live in :mod:`lmict.symbolic` (the design card's ``symbolic/`` folder:
model, inversion, sector model, bounds, polytope, LMIs, certificate, controller, simulation) and
:mod:`lmict.codegen` (``codegen/``: C code, build, ctypes, benchmark); the command line,
:mod:`lmict.cli`, sits above both.  The common names are re-exported here::

    from lmict import plants, solve, Controller
    problem = plants.problem("cartpole")          # the paper's design problem
    ctrl = Controller(solve(problem))             # certified, or a named error says why not
"""

from .symbolic import *  # noqa: F403
from .symbolic import __all__ as _symbolic_all

__version__ = "0.2.0"
__all__ = [*_symbolic_all, "__version__"]
