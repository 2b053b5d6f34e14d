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

Tracking is the same stages on the tracking inversion (the reference as parameters) over the error box times
a reference class::

    tp = TrackingProblem(problem, SUGGESTED_TRACKING["cartpole"].ranges)
    tctrl = TrackingController(design_tracking(tp))          # tau(x, x_d, ddq1_d), certified over the class

``lmict.symbolic`` never imports ``lmict.codegen``.
"""

from .design.assembly import analyze, compose
from .design.certificate import Certificate, LMICheck, certify, verify
from .design.controller import Controller
from .design.result import Design
from .design.synthesis import synthesize
from .errors import *  # noqa: F403
from .errors import __all__ as _errors_all
from .evaluate.simulation import Scenario, Trajectory, run_scenario, simulate
from .files.designfile import load_controller, load_design, load_tracking_controller
from .files.savefile import save_design
from .library import plants
from .library.paper import PAPER, PaperCase
from .library.tracking import SUGGESTED_TRACKING, TrackingSuggestion
from .model.plant import Plant
from .pipeline import controller_for, design_tracking, polytope_of, resolve, sector_model, solve
from .problem.box import Box
from .problem.definition import DesignProblem, Split
from .problem.spec import DesignSpec, OutputSpec
from .sector.bounds import ScalarBound, SectorBounds, bound_sector
from .sector.factorization import Nonlinearity, SectorModel, UserFactorization, factorize, quotient
from .sector.inversion import Inversion, partial_inversion
from .sector.polytope import Polytope, build_polytope
from .text.matrices import format_matrix
from .tracking.design import TrackingController, TrackingProblem, tracking_inversion
from .tracking.refcheck import ReferenceClaim, enclose_reference, reference_claim
from .tracking.reference import ReferenceCheck, check_reference, plan_move
from .tracking.simulation import TrackingRun, simulate_tracking
from .tracking.trajectory import ExpressionReference, Reference

__all__ = ["PAPER", "Box", "Certificate", "Controller", "Design", "DesignProblem", "DesignSpec", "Inversion",
           "LMICheck", "Nonlinearity", "OutputSpec", "PaperCase", "Plant", "Polytope", "ScalarBound", "Scenario",
           "SectorBounds", "SectorModel", "Split", "Trajectory", "UserFactorization", "analyze", "bound_sector",
           "build_polytope", "certify", "compose", "controller_for", "factorize", "format_matrix", "load_controller",
           "load_design", "partial_inversion", "plants", "polytope_of", "quotient", "resolve", "run_scenario",
           "save_design", "sector_model", "simulate", "solve", "synthesize", "verify",
           "SUGGESTED_TRACKING", "ExpressionReference", "Reference", "ReferenceCheck", "ReferenceClaim",
           "TrackingController", "TrackingProblem", "TrackingRun", "TrackingSuggestion", "check_reference",
           "design_tracking", "enclose_reference", "load_tracking_controller", "plan_move", "reference_claim",
           "simulate_tracking", "tracking_inversion", *_errors_all]
