"""The results of stage 4, below every step that makes them: one solve, one margin schedule, a design.

:class:`SolveResult` is one solve of the LMIs (:func:`~lmict.symbolic.design.solve.solve_lmis`), :class:`Run`
what the margin schedule of one design found (:func:`~lmict.symbolic.design.solve.solve_verified`), and
:class:`Design` the certified design that :func:`~lmict.symbolic.design.synthesis.synthesize`,
:func:`~lmict.symbolic.design.assembly.assemble` (saved or hand-made gains) and the robust, sampled and tracking
variants return.  They live here, under the modules that fill them in, so that none of those imports another
only for a type.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from ..text.matrices import format_matrix
from .certificate import Certificate, LMICheck
from .formulation import Formulation


class SolveStatus(StrEnum):
    """Outcome of one SDP solve."""

    SOLVED = "solved"
    INFEASIBLE = "infeasible"
    SOLVER_ERROR = "solver error"
    NOT_SOLVED = "not solved"


@dataclass(frozen=True, eq=False)
class SolveResult:
    """One solve of the LMIs: status, X and the M_j (unscaled), the LMIs as built, solver status, time."""

    status: SolveStatus
    X: np.ndarray | None
    M: tuple[np.ndarray, ...] | None
    n_lmis: int
    lmi_sizes: tuple[int, ...]
    solver_status: str
    construct_s: float
    solve_s: float

    @property
    def seconds(self) -> float:
        """Construction plus solve time [s]."""
        return self.construct_s + self.solve_s

    @property
    def gains(self) -> tuple[np.ndarray, ...]:
        """:math:`F_j = M_jX^{-1}` (X symmetrized)."""
        if self.X is None or self.M is None:
            return ()
        Xs = 0.5 * (self.X + self.X.T)
        return tuple(np.linalg.solve(Xs.T, Mj.T).T for Mj in self.M)


@dataclass(frozen=True, eq=False)
class Design:
    """PDC gains :math:`F_i = M_iX^{-1}`, Lyapunov matrix :math:`P = X^{-1}` and their certificate."""

    polytope: Polytope
    spec: DesignSpec
    X: np.ndarray
    M: tuple[np.ndarray, ...]
    P: np.ndarray
    F: tuple[np.ndarray, ...]
    mu: tuple[float, ...] | None
    mu_derivation: str
    certificate: Certificate
    formulation: Formulation | None = None
    solve_time: float = 0.0
    n_lmis: int = 0
    lmi_sizes: tuple[int, ...] = ()
    timings: dict = field(default_factory=dict)
    notes: tuple[str, ...] = field(default_factory=tuple)
    #: the sampled-data certificate (:class:`~lmict.symbolic.sampled.emulation.SampledCertificate`) when one was
    #: asked for
    sampled: Any = None
    #: the box search of ``--objective volume`` (:class:`~lmict.symbolic.design.regionsearch.RegionSearch`) that
    #: found it
    region_search: Any = None

    @property
    def plant(self):
        """The plant the design is for (that of the polytope's inversion)."""
        return self.polytope.sector.inversion.plant

    @property
    def torque_box(self):
        """The :class:`~lmict.symbolic.design.torquebox.TorqueBox` the torque claim is proved over (None: the box)."""
        return self.certificate.torque_box

    def __str__(self) -> str:
        c = self.certificate
        s = self.spec
        f = self.formulation
        out = [f"PDC design of {self.plant.name!r} ({s.mode} mode, alpha = {s.alpha}, objective {s.objective})",
               f"  {f.describe() if f is not None else s.relaxation}",
               f"  {self.n_lmis} LMIs of sizes {sorted(set(self.lmi_sizes))}, solved in {self.solve_time:.3f} s",
               f"  input bound mu: {self.mu_derivation}"]
        out.append(format_matrix("P = X^-1", self.P, 8))
        for i, F in enumerate(self.F, start=1):
            out.append(format_matrix(f"F_{i}", F, 8))
        out.append("Certificate (re-checked by lmict after the solver returned):")
        out.append(f"  LMIs hold in exact integer arithmetic (fraction-free elimination): {c.verified} (largest "
                   f"eigenvalue of the negative-definite forms {c.lmi_max_eig:.3e}, smallest margin over the shift "
                   f"{c.margin:.3e})")
        out.append(f"  ellipsoid inside the box: {c.ellipsoid_in_box}")
        if c.rounding is not None:
            out.append(str(c.rounding))
        if c.input_limit_asked:
            out.append(f"  |u| <= mu implies |tau| <= tau_max (interval enclosures, exact arithmetic): "
                       f"{c.input_limit_guaranteed}" + ("" if c.torque_box is None else
                                                        f" over the torque box {c.torque_box.describe()} (the "
                                                        "ellipsoid lies inside it)"))
        else:
            out.append("  actuator limit: none asked for")
        if c.x0_level is not None:
            out.append(f"  x0' P x0 = {c.x0_level:.6f} ({'inside' if c.x0_level <= 1 else 'OUTSIDE'} the ellipsoid)")
        out.append(f"  CERTIFIED: {c.certified}")
        out += [f"  note: {t}" for t in (*c.notes, *self.notes)]
        if self.sampled is not None:
            out.append(str(self.sampled))
        return "\n".join(out)


@dataclass
class Run:
    """What the margin schedule of one design found: the last verified solution (with its checks), the last
    solve, notes on objective fallbacks, and the construction/solve/verify times."""

    best: tuple[SolveResult, list[LMICheck]] | None = None
    last: SolveResult | None = None
    notes: list[str] = field(default_factory=list)
    timings: dict = field(default_factory=lambda: {"construct_s": 0.0, "solve_s": 0.0, "verify_s": 0.0})

    @property
    def verified(self) -> bool:
        """Every LMI of the last solution holds in exact arithmetic."""
        return self.best is not None and all(c.ok for c in self.best[1])


__all__ = ["Design", "Run", "SolveResult", "SolveStatus"]
