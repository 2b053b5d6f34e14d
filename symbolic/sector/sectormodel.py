"""The data of a sector model: :class:`SectorModel` (:math:`\\dot{\\bar e} = A(z)\\bar e + B(z)u`), the exact
form of an entry of an automatic factorization (:class:`EntryForm`) and a user-given factorization
(:class:`UserFactorization`).

:mod:`lmict.symbolic.sector.factorization` builds them; the bounds, the error budget, the polytope and
every later stage read them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property

import casadi as ca
import numpy as np

from ..problem.box import Box
from ..text.matrices import format_matrix, nonlinearity_texts
from .inversion import Inversion
from .nonlinearity import Nonlinearity

__all__ = ["EntryForm", "SectorModel", "UserFactorization"]


@dataclass(frozen=True)
class EntryForm:
    """An entry :math:`\\beta + \\sum_t c_t z_t` with exact coefficients (automatic factorization)."""

    beta: Fraction
    terms: tuple[tuple[int, Fraction], ...] = ()


@dataclass(frozen=True, eq=False)
class UserFactorization:
    """A user-given sector model: nonlinearities z(ebar) and A(z), B(z) in the symbols ``zsym``."""

    z: tuple[Nonlinearity, ...]
    zsym: ca.SX
    A_of_z: ca.SX
    B_of_z: ca.SX
    mode: str = "user"


@dataclass(frozen=True, eq=False)
class SectorModel:
    """:math:`\\dot{\\bar e} = A(z)\\bar e + B(z)u` with :math:`z = z(\\bar e)`, exact on ``box``.

    ``A_of_z`` (2n x 2n) and ``B_of_z`` (2n x m) are multilinear in the symbols ``zsym`` (checked), so the
    tensor-product memberships of the polytope reproduce them.  ``forms`` holds the exact form of each
    entry of an automatic factorization ({("A"|"B", row, col): EntryForm}); ``deviation_A``,
    ``deviation_B`` the rigorous per-entry bounds of what a user factorization leaves of (10) (0 where
    the identity is exact); ``proof`` says how exactness was established.
    """

    inversion: Inversion
    box: Box
    z: tuple[Nonlinearity, ...]
    zsym: ca.SX
    A_of_z: ca.SX
    B_of_z: ca.SX
    mode: str
    proof: str
    forms: dict = field(default_factory=dict)
    deviation_A: np.ndarray | None = None
    deviation_B: np.ndarray | None = None
    max_residual: float = 0.0
    #: per z_j, a rigorous bound of |expr - safe form of numerator/e_var| over the box (user factorizations,
    #: :mod:`lmict.symbolic.sector.zlink`), added to the z-perturbation budget; empty when none is needed
    z_deviation: tuple[float, ...] = ()

    @property
    def p(self) -> int:
        """Number of nonlinearities z_j (the polytope has 2^p vertices)."""
        return len(self.z)

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """``z(ebar)``, ``AB_z(z) -> (A, B)`` and ``AB(ebar) -> (A(z(ebar)), B(z(ebar)))``."""
        e = self.inversion.variables
        zexpr = self.z_expr
        A_e = ca.substitute(self.A_of_z, self.zsym, zexpr) if self.z else self.A_of_z
        B_e = ca.substitute(self.B_of_z, self.zsym, zexpr) if self.z else self.B_of_z
        return {"z": ca.Function("z", [e], [zexpr], ["ebar"], ["z"]),
                "AB_z": ca.Function("AB_z", [self.zsym], [self.A_of_z, self.B_of_z], ["z"], ["A", "B"]),
                "AB": ca.Function("AB", [e], [A_e, B_e], ["ebar"], ["A", "B"])}

    @cached_property
    def z_texts(self) -> tuple[str, ...]:
        """Self-contained display text of each z_j (:func:`lmict.symbolic.text.matrices.nonlinearity_texts`): what the
        printouts, the design file, the report and the C header quote."""
        return tuple(nonlinearity_texts(self.z, self.inversion.ebar))

    @property
    def z_expr(self) -> ca.SX:
        """The column of the z_j (safe forms) as expressions of ebar."""
        return ca.vertcat(*[zj.expr for zj in self.z]) if self.z else ca.SX(0, 1)

    def z_values(self, ebar: np.ndarray) -> np.ndarray:
        """z at points (k, 2n) -> (k, p).

        Parameters
        ----------
        ebar : array_like (k, 2n) or (2n,)
            Points of the error state (and the reference, tracking), one per row.

        Returns
        -------
        (k, p) ndarray
            The safe forms z_j at each point.
        """
        E = np.atleast_2d(np.asarray(ebar, float))
        f = self.functions["z"].map(E.shape[0])
        return np.array(f(E.T), dtype=float).T.reshape(E.shape[0], self.p)

    def A_B(self, z: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """A(z), B(z) at one z.

        Parameters
        ----------
        z : sequence of float
            The p values of the scheduling variables.

        Returns
        -------
        tuple of ndarray
            A (2n, 2n) and B (2n, m) of :math:`\\dot{\\bar e} = A(z)\\bar e + B(z)u`.
        """
        A, B = self.functions["AB_z"](np.asarray(z, float))
        return np.array(A, dtype=float), np.array(B, dtype=float)

    def __str__(self) -> str:
        out = [f"Sector model of {self.inversion.plant.name!r} ({self.mode} factorization, p = {self.p}):"]
        out += [f"  {zj.name} = {t}" for zj, t in zip(self.z, self.z_texts, strict=True)]
        out.append(format_matrix("A(z)", self.A_of_z, velocities=()))
        out.append(format_matrix("B(z)", self.B_of_z, velocities=()))
        out.append(f"  exactness: {self.proof}")
        out.append(f"  sampled residual (a search for counterexamples): {self.max_residual:.2e}")
        return "\n".join(out)
