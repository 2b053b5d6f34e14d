"""Named errors of lmict.

Every error subclasses a built-in exception so that callers can catch either the precise
lmict error or the broad built-in category.  Messages say *what* went wrong, *where*
(which matrix, coordinate, point or box face) and *what to do*.
"""

from __future__ import annotations


class LmictError(Exception):
    """Base class of every lmict error (mixed into the built-in-derived classes below)."""


class PlantDefinitionError(LmictError, ValueError):
    """The plant definition is malformed (shapes, names, symbols, parameter values)."""


class InertiaError(LmictError, ValueError):
    """M(q) is not square, not symmetric or not positive definite somewhere."""


class KineticEnergyError(LmictError, ValueError):
    """T is not a quadratic form in the velocities."""


class SplitError(LmictError, ValueError):
    """The actuated / commanded split has wrong sizes, overlaps or unknown names; also raised for any list of
    coordinates that names an unknown or repeated coordinate (actuated rows, damping, equilibrium)."""


class CouplingSingularError(LmictError, ValueError):
    """M22 is singular somewhere in the box, so (9) and (10) cannot be formed."""


class EquilibriumError(LmictError, ValueError):
    """The origin of the error system is not an equilibrium for u = 0: raised by the partial inversion when
    :math:`M_{22}^{-1}N_2` does not vanish exactly at the origin, and by the shift to an equilibrium when the
    unactuated rows of :math:`N(q^*, 0)` are not exactly 0 (or q* cannot be handled exactly)."""


class FactorizationError(LmictError, ValueError):
    """A(z(e)) e + B(z(e)) u could not be made equal to the error dynamics."""


class IntervalDomainError(LmictError, ArithmeticError):
    """An interval operation left its domain (division by an interval containing 0, tan
    across a pole, log of a non-positive interval, ...) so no finite enclosure exists."""


class UnboundedNonlinearityError(LmictError, ValueError):
    """A nonlinearity z_j is unbounded or undefined over the user box."""


class BoxError(LmictError, ValueError):
    """The user box is malformed: lower > upper, NaN, an interval without 0 or of zero width, a bound that is
    infinite or beyond the largest half-width, or a name that is not an error coordinate."""


class DesignSpecError(LmictError, ValueError):
    """The design specification is malformed (non-finite or non-positive bounds, wrong sizes)."""


class SolverFailedError(LmictError, RuntimeError):
    """The SDP solver failed numerically (not a proof of infeasibility)."""


class InfeasibleDesignError(LmictError, ValueError):
    """The LMIs (12)-(13) have no solution; the message names the constraint group."""


class ProblemSizeError(LmictError, ValueError):
    """The problem is too large to set up: too many polytope vertices for the LMIs, or a robot description
    with more movable joints than the symbolic derivation handles."""


class DesignFileError(LmictError, ValueError):
    """A saved design (JSON) is malformed or does not match the plant."""


class CodegenError(LmictError, RuntimeError):
    """C generation, compilation or loading failed."""


class SimulationError(LmictError, RuntimeError):
    """The integrator failed or the options are inconsistent (message says which)."""


class MonteCarloError(LmictError, ValueError):
    """Bad Monte-Carlo options (sizes, fractions, planes)."""


class BaselineError(LmictError, ValueError):
    """The LQR could not be formed (unstabilizable linearization, bad weights)."""


class MembershipError(LmictError, ArithmeticError):
    """The memberships h_i left [0, 1] or do not sum to 1 inside the box."""


class OutputPathError(LmictError, ValueError):
    """An output path cannot or may not be written (a link, a device, a file lmict did not write ...)."""


class CommandLineError(LmictError, ValueError):
    """A command-line option has a value out of its range or of the wrong form."""


class UncertifiedDesignError(LmictError, ValueError):
    """An uncertified design was asked for where only a certified one is accepted (generate)."""


class InputArrayError(LmictError, ValueError):
    """An array passed to the compiled controller has the wrong shape, type or memory layout."""


class UnsupportedOperationError(LmictError, ValueError):
    """The model uses an operation lmict cannot bound rigorously (erf, fmod, ...)."""


class NonSmoothPlantError(FactorizationError):
    """A term of the model that must be divided by a coordinate is not smooth (fabs, sign, if_else ...)."""


class ZLinkError(FactorizationError):
    """A nonlinearity's ``expr`` (what the law evaluates) is not proved, nor bounded closely enough, to be the
    ``numerator`` / e_var that the exactness proof and the bounds use."""


class VerificationError(LmictError, ArithmeticError):
    """A matrix handed to the exact check is not a finite float matrix (NaN or infinite entries)."""


class InfeasibleReferenceError(LmictError, ValueError):
    """A reference the plant cannot follow (its unactuated rows do not hold), that leaves its declared class,
    or that no planner found."""


class ReferenceClassError(InfeasibleReferenceError):
    """The reference leaves (or cannot be proved to stay in) its declared class."""


class RoundingBoundError(LmictError, ArithmeticError):
    """The law's floating-point rounding, proved over the box, is too large for the certificate's claims."""


__all__ = ["LmictError", "PlantDefinitionError", "InertiaError", "KineticEnergyError", "SplitError",
           "CouplingSingularError", "EquilibriumError", "FactorizationError", "IntervalDomainError",
           "UnboundedNonlinearityError", "BoxError", "DesignSpecError", "SolverFailedError", "InfeasibleDesignError",
           "ProblemSizeError", "DesignFileError", "CodegenError", "SimulationError", "MonteCarloError", "BaselineError",
           "MembershipError", "OutputPathError", "CommandLineError", "UncertifiedDesignError", "InputArrayError",
           "UnsupportedOperationError", "NonSmoothPlantError", "ZLinkError", "VerificationError",
           "InfeasibleReferenceError", "ReferenceClassError", "RoundingBoundError", "UncertaintyError",
           "UncertainCertificateError", "SampledDataError", "SampledDesignError", "VerdictError"]


class UncertaintyError(LmictError, ValueError):
    """A declared parameter interval is malformed (unknown name, empty, not around the nominal value), or the
    robust certificate cannot be formed for it (the equilibrium moves with the parameters, ...)."""


class UncertainCertificateError(LmictError, ValueError):
    """The robust certificate does not hold over the declared parameter box (the message names the largest
    interval around the nominal value that does certify)."""


class SampledDataError(LmictError, ValueError):
    """The sampled-data certificate cannot be formed (an unbounded Jacobian, a non-positive decay rate)."""


class SampledDesignError(LmictError, ValueError):
    """The sampled-data design cannot be formed or certified (no tau_max or mu, an unbounded Jacobian, a
    region the ellipsoid does not fit, LMIs infeasible at this period)."""


class VerdictError(LmictError, ValueError):
    """The verdict cannot be formed (no positive-definite P)."""
