"""Certification of a PDC design, independent of the solver that produced it.

Given X and the gains F_j actually used, every claim of a design is re-checked here:

1. every LMI of (12)–(13) (and the ellipsoid-in-box inequalities), rebuilt with :math:`M_j = F_jX`, is
   positive definite in **exact rational arithmetic** (:func:`is_positive_definite_exact`, the signs of the
   LDL' pivots), with a shift that covers the rounding of the vertex matrices;
2. the ellipsoid :math:`\\{\\bar e^TP\\bar e \\le 1\\}` lies in the box where the sector model holds;
3. :math:`|u| \\le \\mu` implies :math:`|\\tau| \\le \\tau_{max}` over the box (:func:`certified_mu`,
   :func:`tau_bound_for`, exact rational arithmetic on rigorous enclosures);
4. x(0), when given, lies in the ellipsoid.

The result is a :class:`Certificate` whose ``certified`` is true only when every claim asked for holds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .errors import DesignSpecError, InfeasibleDesignError
from .lmis import EXACT, NUMPY, ConstraintGroup, build_lmis
from .polytope import Polytope
from .spec import DesignSpec


@dataclass(frozen=True)
class LMICheck:
    """One LMI re-checked: its smallest float eigenvalue, the shift it must exceed, and the exact verdict."""

    group: ConstraintGroup
    name: str
    min_eig: float
    error_bound: float
    size: int = 1
    ok: bool = False

    def to_dict(self) -> dict:
        return {"group": str(self.group), "name": self.name, "min_eig": self.min_eig, "shift": self.error_bound,
                "size": self.size, "ok": self.ok, "method": "exact rational LDL' pivots"}


@dataclass(frozen=True)
class Certificate:
    """What the design proves, each item checked by lmict after the solver returned."""

    verified: bool
    lmi_max_eig: float
    margin: float
    ellipsoid_in_box: bool
    input_limit_asked: bool
    input_limit_guaranteed: bool
    x0_level: float | None
    checks: tuple[LMICheck, ...]
    notes: tuple[str, ...]

    @property
    def certified(self) -> bool:
        """True when every claim asked for holds: LMIs, ellipsoid in the box, the actuator limit (if one
        was given) and x0 in the ellipsoid (if given)."""
        return (self.verified and self.ellipsoid_in_box
                and (self.input_limit_guaranteed or not self.input_limit_asked)
                and (self.x0_level is None or self.x0_level <= 1.0))

    def to_dict(self) -> dict:
        return {"verified": self.verified, "lmi_max_eig": self.lmi_max_eig, "margin": self.margin,
                "ellipsoid_in_box": self.ellipsoid_in_box, "input_limit_asked": self.input_limit_asked,
                "input_limit_guaranteed": self.input_limit_guaranteed, "x0_level": self.x0_level,
                "certified": self.certified, "notes": list(self.notes)}


def is_positive_definite_exact(S: np.ndarray, shift: Fraction = Fraction(0)) -> bool:
    """Exact test of :math:`S - \\mathrm{shift}\\,I \\succ 0` for a symmetric rational matrix.

    Gaussian elimination without pivoting in exact rational arithmetic: a symmetric matrix is positive
    definite if and only if every pivot is positive (Sylvester's criterion in LDL' form).
    """
    k = S.shape[0]
    A = [[Fraction(S[i, j]) - (shift if i == j else 0) for j in range(k)] for i in range(k)]
    for i in range(k):
        for j in range(i + 1, k):
            if A[i][j] != A[j][i]:
                return False
    for p in range(k):
        piv = A[p][p]
        if piv <= 0:
            return False
        for i in range(p + 1, k):
            f = A[i][p] / piv
            if f:
                row_p = A[p]
                row_i = A[i]
                for j in range(p + 1, k):
                    row_i[j] -= f * row_p[j]
    return True


def certified_mu(poly: Polytope, tau_max: Sequence[float]) -> tuple[tuple[float, ...], str]:
    """The largest uniform :math:`\\mu` such that :math:`|u_j| \\le \\mu` implies :math:`|\\tau_k| \\le \\tau_{max,k}`.

    From (9), :math:`\\tau = G(\\bar e)u + o(\\bar e)` with rigorous elementwise enclosures of G and o over
    the box, :math:`|\\tau_k| \\le \\sum_j \\bar G_{kj}|u_j| + \\bar o_k` where :math:`\\bar G_{kj} = \\max|G_{kj}|`,
    :math:`\\bar o_k = \\max|o_k|`.  Hence

    .. math::  \\mu = \\min_k \\frac{\\tau_{max,k} - \\bar o_k}{\\sum_j \\bar G_{kj}},

    computed in exact rational arithmetic and rounded down.  (The paper instead solved (9) for u at
    the extreme torques, which gives the range of u that *some* state needs, not a bound that keeps
    every state within the actuator limit.)
    """
    b = poly.bounds
    m = b.gain_lower.shape[0]
    if len(tau_max) not in (1, m):
        raise DesignSpecError(f"tau_max has {len(tau_max)} entries; give 1 or one per actuator (m = {m})")
    tau = [float(t) for t in tau_max] if len(tau_max) == m else [float(tau_max[0])] * m
    if not all(math.isfinite(float(v)) for v in np.concatenate([b.gain_lower.ravel(), b.gain_upper.ravel(),
                                                                 b.offset_lower, b.offset_upper])):
        raise InfeasibleDesignError("the gain or offset of (9) is unbounded over the box; shrink the box")
    Gbar = np.maximum(np.abs(b.gain_lower), np.abs(b.gain_upper))
    obar = np.maximum(np.abs(b.offset_lower), np.abs(b.offset_upper))
    best: Fraction | None = None
    parts = []
    for k in range(m):
        num = Fraction(tau[k]) - Fraction(float(obar[k]))
        den = sum((Fraction(float(g)) for g in Gbar[k]), Fraction(0))
        if num <= 0:
            raise InfeasibleDesignError(
                f"actuator {k}: tau_max = {tau[k]} cannot even cover the offset N1 - M12 M22^-1 N2 of (9), which "
                f"reaches {obar[k]:.6g} over the box; shrink the velocity/angle box or raise tau_max")
        val = num / den
        parts.append(f"(tau_max[{k}] = {tau[k]:g} - max|offset| {float(obar[k]):.6g}) / sum max|gain| "
                     f"{float(den):.6g} = {float(val):.6g}")
        best = val if best is None or val < best else best
    mu = float(best)
    if Fraction(mu) > best:
        mu = math.nextafter(mu, 0.0)
    return (mu,) * m, "; ".join(parts)


def tau_bound_for(poly: Polytope, mu: Sequence[float]) -> list[Fraction]:
    """Worst-case :math:`|\\tau_k|` over the box when :math:`|u_j| \\le \\mu_j`, in exact rational arithmetic
    from the (outward-rounded, hence rigorous) enclosures of the gain and offset of (9)."""
    b = poly.bounds
    Gbar = np.maximum(np.abs(b.gain_lower), np.abs(b.gain_upper))
    obar = np.maximum(np.abs(b.offset_lower), np.abs(b.offset_upper))
    return [sum((Fraction(float(Gbar[k, j])) * abs(Fraction(float(mu[j]))) for j in range(len(mu))), Fraction(0))
            + Fraction(float(obar[k])) for k in range(Gbar.shape[0])]


def half_widths_for(poly: Polytope, spec: DesignSpec) -> list[tuple[int, float]]:
    """The ellipsoid-in-box rows of a certified design (none in paper mode)."""
    return poly.sector.box.half_widths() if spec.mode == "certified" else []


def stability_shift(poly: Polytope, spec: DesignSpec, X: np.ndarray, M: Sequence[np.ndarray]) -> float:
    """The shift :math:`\\delta` the stability LMIs must exceed in exact arithmetic.

    At any state the true error dynamics under the implemented law are those of the polytope with every
    vertex perturbed by :math:`\\Delta A_i, \\Delta B_i` (elementwise bounds from
    :meth:`~lmict.symbolic.polytope.Polytope.perturbation`: vertex rounding, coefficient rounding, a user
    factorization's residual, the safe form and the floating-point budget of z) and the gains by a
    relative :math:`\\rho` = ``IMPLEMENTATION_REL_ERROR``.  Each :math:`\\Gamma_{ij}` then moves by at most
    :math:`2(\\|\\Delta A\\|_F\\|X\\|_F + \\|\\Delta B\\|_F\\|M\\|_F + \\rho\\|B\\|_F\\|M\\|_F)`, and a
    condition of (12) combines at most c + 2 of them (c the Tuan coefficient), so
    :math:`\\delta = (c + 2)\\cdot 2(\\ldots)` keeps every perturbed condition negative definite.
    """
    from .errorbudget import IMPLEMENTATION_REL_ERROR

    r = poly.r
    c = 2.0 / (r - 1) if (spec.relaxation == "tuan" and r > 1) else 0.0
    dA = max(float(np.linalg.norm(poly.perturbation(i)[0])) for i in range(r))
    dB = max(float(np.linalg.norm(poly.perturbation(i)[1])) for i in range(r))
    nB = max(float(np.linalg.norm(B)) for B in poly.B)
    nX = float(np.linalg.norm(X))
    nM = max(float(np.linalg.norm(Mj)) for Mj in M)
    return (c + 2.0) * 2.0 * (dA * nX + (dB + IMPLEMENTATION_REL_ERROR * nB) * nM) * (1 + 1e-6) + 1e-300


def verify(poly: Polytope, spec: DesignSpec, X: np.ndarray, F: Sequence[np.ndarray], mu,
           hw: Sequence[tuple[int, float]]) -> list[LMICheck]:
    """Re-check every LMI with the gains actually used (:math:`M_j = F_jX`), independently of the solver.

    Each LMI matrix S is formed twice from the same builder: in floating point, for the reported
    smallest eigenvalue, and in **exact rational arithmetic** (every float input converted exactly),
    where :math:`S - \\delta I \\succ 0` is decided by the signs of the LDL' pivots
    (:func:`stability_shift` gives :math:`\\delta` for the stability LMIs; the others involve no vertex
    data and need no shift).
    """
    Xs = 0.5 * (X + X.T)
    M = [Fj @ Xs for Fj in F]
    kw = dict(alpha=spec.alpha, relaxation=spec.relaxation, mu=mu,
              x0=np.asarray(spec.x0) if spec.x0 is not None else None,
              outputs=[(np.array(o.C), o.bound) for o in spec.outputs], box_halfwidths=hw)
    lmis = build_lmis(NUMPY, poly.A, poly.B, Xs, M, **kw)
    Xq = EXACT.const(Xs)
    Mq = [EXACT.const(Fj) @ Xq for Fj in F]
    exact = build_lmis(EXACT, poly.A, poly.B, Xq, Mq, **kw)
    shift_stab = stability_shift(poly, spec, Xs, M)
    checks = []
    for L, Lq in zip(lmis, exact, strict=True):
        S = np.atleast_2d(np.asarray(L.matrix, float))
        lam = float(np.linalg.eigvalsh(0.5 * (S + S.T))[0])
        shift = shift_stab if L.group == ConstraintGroup.STABILITY else 0.0
        ok = lam > shift and is_positive_definite_exact(np.atleast_2d(Lq.matrix), Fraction(shift))
        checks.append(LMICheck(L.group, L.name, lam, shift, S.shape[0], ok))
    return checks


def certify(poly: Polytope, spec: DesignSpec, X: np.ndarray, F: Sequence[np.ndarray], mu,
            checks: Sequence[LMICheck] | None = None) -> Certificate:
    """Check every claim of a solution (X, F) independently of the solver (see the module docstring)."""
    m = poly.B[0].shape[1]
    Xs = 0.5 * (X + X.T)
    hw = half_widths_for(poly, spec)
    if checks is None:
        checks = verify(poly, spec, Xs, F, mu, hw)
    P = np.linalg.inv(Xs)
    P = 0.5 * (P + P.T)
    hw_all = poly.sector.box.half_widths()
    in_box = all(Fraction(float(Xs[k, k])) <= Fraction(b) ** 2 for k, b in hw_all) and bool(
        np.all(np.linalg.eigvalsh(Xs) > 0))
    verified = all(c.ok for c in checks)
    notes = []
    asked = spec.tau_max is not None
    if mu is not None and asked:
        tb = tau_bound_for(poly, mu)
        tau = spec.tau_limits(m)
        bad = [k for k in range(m) if not (mu[k] > 0 and tb[k] <= Fraction(tau[k]))]
        input_ok = not bad and in_box
        for k in bad:
            notes.append(f"actuator {k}: |u| <= mu = {mu[k]:.6g} allows |tau[{k}]| up to {float(tb[k]):.6g} > "
                         f"tau_max = {tau[k]:g} over the box (gain and offset of (9) enclosed rigorously): the "
                         "actuator limit is NOT guaranteed")
    else:
        input_ok = False
        notes.append("no input bound in the design: |tau| is not bounded by this certificate"
                     + ("" if asked else " (no tau_max was asked for)"))
    if not in_box:
        worst = max(((math.sqrt(max(Xs[k, k], 0.0)) / b, k) for k, b in hw_all), default=(0, 0))
        notes.append(f"the ellipsoid e'Pe <= 1 leaves the box (reaches {worst[0]:.3g} x the half-width of "
                     f"{poly.sector.box.names[worst[1]]}): the sector model, hence (12), is not valid on all of "
                     "it, so invariance and the bounds of (13) are NOT guaranteed")
    if not verified:
        bad_checks = [c for c in checks if not c.ok]
        notes.append(f"{len(bad_checks)} LMIs fail the exact re-check (worst: {bad_checks[0].name}, "
                     f"min eig {bad_checks[0].min_eig:.3e}): NOT certified")
    x0_level = None
    if spec.x0 is not None:
        x0v = np.asarray(spec.x0, float)
        x0_level = float(x0v @ P @ x0v)
    neg = [-c.min_eig for c in checks if c.group == ConstraintGroup.STABILITY]
    return Certificate(verified=verified, lmi_max_eig=float(max(neg)) if neg else float("nan"),
                       margin=float(min(c.min_eig - c.error_bound for c in checks)), ellipsoid_in_box=bool(in_box),
                       input_limit_asked=asked, input_limit_guaranteed=bool(input_ok), x0_level=x0_level,
                       checks=tuple(checks), notes=tuple(notes))
