"""The scalar nonlinearities :math:`z_j(\\bar e)` of a sector model and the telescoping row of (10).

A :class:`Nonlinearity` is what the law evaluates (``expr``, its safe form) and what the proofs use
(``numerator`` / :math:`\\bar e_{var}` for a quotient with a removable singularity).  :func:`quotient` builds
the safe form; :func:`telescope` writes a row :math:`\\phi_k` of (10) as :math:`\\sum_j a_j\\bar e_j` with each
:math:`a_j` an exact expression or such a quotient (the maths: :mod:`lmict.symbolic.sector.factorization`).
The bottom of :mod:`lmict.symbolic.sector` after the inversion: the exactness proof, the bounds, the error
budget and the factorization all build on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from ..errors import NonSmoothPlantError
from ..expr.atoms import operations
from ..expr.series import taylor_coefficients
from ..intervals.ops import SMOOTH_OPS, op_name
from ..text.matrices import quotient_label

__all__ = ["SAFE_DELTA", "SAFE_ORDER", "TRACKING_SAFE_ORDER", "Nonlinearity", "quotient", "telescope"]

#: below this |x| the removable singularity numerator/x is evaluated by its Taylor polynomial
SAFE_DELTA = 1e-4
#: Taylor order of the safe form (terms x^0 .. x^SAFE_ORDER)
SAFE_ORDER = 4
#: the Taylor order of the safe forms of a tracking law
TRACKING_SAFE_ORDER = 1


@dataclass(frozen=True, eq=False)
class Nonlinearity:
    """One scalar nonlinearity :math:`z_j(\\bar e)` of the sector model (Table 2 of the paper).

    ``expr`` is the safe form used for evaluation (Python and C alike).  When ``numerator`` is set,
    :math:`z = \\mathrm{numerator}/\\bar e_{var}` has a removable singularity at :math:`\\bar e_{var} = 0`.
    """

    name: str
    expr: ca.SX
    label: str
    numerator: ca.SX | None = None
    var: int | None = None
    #: the Taylor order K of the safe form near e_var = 0 (its remainder is bounded and covered)
    order: int = SAFE_ORDER
    #: the Taylor coefficients were formed by series arithmetic (:mod:`lmict.symbolic.expr.series`)
    series: bool = False

    @property
    def exact(self) -> ca.SX:
        """The mathematical definition (numerator / e_var for a quotient, else ``expr``); not for evaluation."""
        return self.expr if self.numerator is None else self.numerator

    def __str__(self) -> str:
        return f"{self.name} = {self.label}"


def quotient(name: str, numerator: ca.SX, ebar: ca.SX, var: int, label: str | None = None,
             order: int = SAFE_ORDER, series: bool = False) -> Nonlinearity:
    """A nonlinearity :math:`z = \\mathrm{numerator}/\\bar e_{var}` with its removable singularity made safe.

    .. math::

        z = \\begin{cases} \\sum_{k=0}^{K} c_k x^k, & |x| < \\delta \\\\ \\mathrm{num}/x & \\text{otherwise}\\end{cases}
        \\qquad c_k = \\frac{1}{(k+1)!}\\frac{\\partial^{k+1}\\mathrm{num}}{\\partial x^{k+1}}\\Big|_{x=0}

    with :math:`\\delta` = ``SAFE_DELTA`` and K = ``order`` (default ``SAFE_ORDER``); both branches are
    evaluated and a select picks one (no data-dependent branch, no 0/0).  The truncation error over the box is bounded
    rigorously in :mod:`lmict.symbolic.sector.bounds` and covered by the certificate.

    ``series=True`` forms the :math:`c_k` by truncated series arithmetic (:mod:`lmict.symbolic.expr.series`: small
    expressions where they depend on other symbols, e.g. a tracking law's reference) and evaluates the
    polynomial by Horner's rule; by repeated differentiation otherwise, or when the numerator uses an operation
    the series rules do not cover.

    Parameters
    ----------
    name : str
        The nonlinearity's name (``z1``, ``q0``).
    numerator : casadi.SX (1, 1)
        num, an expression of ``ebar`` (and, tracking, the reference) vanishing at :math:`\\bar e_{var} = 0`.
    ebar : casadi.SX (2n, 1)
        The error-state symbols.
    var : int
        The index of the divisor :math:`x = \\bar e_{var}` in ``ebar``.
    label : str, optional
        Display text; default ``num / x`` (:func:`lmict.symbolic.text.matrices.quotient_label`).
    order : int
        The Taylor order K of the safe form.
    series : bool
        Form the coefficients by series arithmetic (see above).

    Returns
    -------
    Nonlinearity
        ``expr`` the safe form, ``numerator`` and ``var`` set, ``series`` True only when the series rules
        applied.
    """
    x = ebar[var]
    coeffs = taylor_coefficients(numerator, x, order + 2) if series else None
    if coeffs is not None:
        taylor = coeffs[order + 1]
        for k in range(order, 0, -1):
            taylor = coeffs[k] + x * taylor
    else:
        series = False
        taylor = ca.SX(0)
        d = numerator
        for k in range(order + 1):
            d = ca.jacobian(d, x)
            ck = ca.substitute(d, x, ca.SX(0)) / math.factorial(k + 1)
            taylor = taylor + ck * x**k
    small = ca.fabs(x) < SAFE_DELTA
    x_safe = ca.if_else(small, ca.SX(1), x)
    expr = ca.if_else(small, taylor, numerator / x_safe)
    return Nonlinearity(name, expr, label or quotient_label(numerator, x), numerator=numerator, var=var, order=order,
                        series=series)


def _divide_by(D: ca.SX, x: ca.SX) -> ca.SX | None:
    """Exact symbolic D/x when D is a polynomial in x of degree <= 6 vanishing at x = 0, else None."""
    derivs = [D]
    for _ in range(7):
        derivs.append(ca.jacobian(derivs[-1], x))
        if not ca.depends_on(derivs[-1], x):
            deg = len(derivs) - 1
            a = ca.SX(0)
            for k in range(1, deg + 1):
                ck = ca.substitute(derivs[k], x, ca.SX(0)) / math.factorial(k)
                a = a + ck * x ** (k - 1)
            return a
    return None


def telescope(phi_k: ca.SX, ebar: ca.SX, name_base: str, order: int = SAFE_ORDER, series: bool = False
              ) -> list[tuple[ca.SX, Nonlinearity | None]]:
    """Row coefficients a_j with phi_k = sum_j a_j ebar_j exactly; each an exact SX or a quotient.

    The telescoping differences of :mod:`lmict.symbolic.sector.factorization`:
    :math:`D_j = \\phi(\\bar e_1..\\bar e_j, 0..0) - \\phi(\\bar e_1..\\bar e_{j-1}, 0..0) = a_j\\bar e_j`, with
    :math:`a_j` the exact quotient when :math:`D_j` is a polynomial in :math:`\\bar e_j` of degree <= 6, else
    the safe form of :math:`D_j/\\bar e_j` (:func:`quotient`).

    Parameters
    ----------
    phi_k : casadi.SX (1, 1)
        One row of :math:`M_{22}^{-1}N_2`, an expression of ``ebar`` with :math:`\\phi_k(0) = 0`.
    ebar : casadi.SX (2n, 1)
        The error-state symbols.
    name_base : str
        What the row is (``"row 3 of (10)"``), for the messages.
    order : int
        The Taylor order of the quotients' safe forms.
    series : bool
        Form their Taylor coefficients by series arithmetic (tracking).

    Returns
    -------
    list of (casadi.SX, Nonlinearity or None)
        Per coordinate j (2n entries): the coefficient :math:`a_j` (0 when :math:`D_j \\equiv 0`) and, when it
        is a quotient, its nonlinearity (else None).

    Raises
    ------
    NonSmoothPlantError
        A difference D_j that must be divided by e_j uses a non-smooth operation.
    """
    n2 = ebar.numel()
    F = [None] * n2
    for j in range(n2):
        rest = [ebar[i] for i in range(j + 1, n2)]
        F[j] = ca.substitute(phi_k, ca.vertcat(*rest), ca.SX.zeros(len(rest), 1)) if rest else phi_k
    out: list[tuple[ca.SX, Nonlinearity | None]] = []
    prev = ca.SX(0)
    for j in range(n2):
        x = ebar[j]
        D = F[j] - prev
        prev = F[j]
        if not ca.depends_on(D, x):          # F_j does not depend on e_j: D_j is identically 0
            out.append((ca.SX(0), None))
            continue
        a = _divide_by(D, x)
        if a is not None:
            out.append((a, None))
        else:
            rough = sorted(op_name(o).removeprefix("OP_").lower() for o in operations(D) - SMOOTH_OPS)
            if rough:
                raise NonSmoothPlantError(
                    f"{name_base}: the part that must be divided by {x} uses {', '.join(rough)}, which "
                    f"is not smooth at {x} = 0, so its removable singularity cannot be bounded (mean-value "
                    "theorem) nor evaluated safely; lmict needs a smooth model there (write the term without "
                    "abs/sign/if_else, or move its kink away from the equilibrium)")
            q = quotient(f"q{j}", D, ebar, j, label=quotient_label(D, x), order=order,
                         series=series)
            out.append((q.expr, q))
    return out
