"""lmict.symbolic: model, partial inversion, sector model, certified PDC design, simulation.

The pipeline (each stage a pure function returning a frozen dataclass)::

    plant = plants.cartpole()                                # (1)  M(q) q'' + N(q, q') = E tau
    problem = DesignProblem(plant, Split(["theta"]), box, spec)
    inv = partial_inversion(plant, problem.split)            # (8)-(10)
    sector = factorize(inv, problem.box_for(inv))            # A(z(e)) e + B(z(e)) u, exact
    bounds = bound_sector(sector)                            # rigorous enclosures (Table 2)
    poly = build_polytope(sector, bounds)                    # 2^p vertices, memberships h_i (11)
    design = synthesize(poly, problem.spec)                  # LMIs (12)-(13), certified
    ctrl = Controller(design)                                # tau by (9) with u by (11)

``lmict.symbolic`` never imports ``lmict.codegen``.
"""

from . import plants
from .analysis import analyze, compose
from .bounds import ScalarBound, SectorBounds, bound_sector
from .box import Box
from .certificate import Certificate, LMICheck, certify, verify
from .controller import Controller
from .design import Design, synthesize
from .designfile import load_controller, load_design, save_design
from .errors import *  # noqa: F403
from .errors import __all__ as _errors_all
from .fmt import format_matrix
from .inversion import Inversion, partial_inversion
from .paper import PAPER, PaperCase
from .pipeline import controller_for, polytope_of, resolve, sector_model, solve
from .plant import Plant
from .polytope import Polytope, build_polytope
from .problem import DesignProblem, Split
from .sector import Nonlinearity, SectorModel, UserFactorization, factorize, quotient
from .simulation import Scenario, Trajectory, run_scenario, simulate
from .spec import DesignSpec, OutputSpec

__all__ = ["PAPER", "Box", "Certificate", "Controller", "Design", "DesignProblem", "DesignSpec", "Inversion",
           "LMICheck", "Nonlinearity", "OutputSpec", "PaperCase", "Plant", "Polytope", "ScalarBound", "Scenario",
           "SectorBounds", "SectorModel", "Split", "Trajectory", "UserFactorization", "analyze", "bound_sector",
           "build_polytope", "certify", "compose", "controller_for", "factorize", "format_matrix", "load_controller",
           "load_design", "partial_inversion", "plants", "polytope_of", "quotient", "resolve", "run_scenario",
           "save_design", "sector_model", "simulate", "solve", "synthesize", "verify", *_errors_all]
