"""Certification of a PDC design, independent of the solver that produced it.

Given X and the gains F_j actually used, every claim of a design is re-checked here:

1. every LMI of (12)–(13) (and the ellipsoid-in-box inequalities), rebuilt with :math:`M_j = F_jX`, is
   positive definite in **exact arithmetic** (:mod:`lmict.symbolic.design.exactcheck`: integers, fraction-free
   elimination), with a shift that covers every error of the polytope (:mod:`lmict.symbolic.sector.errorbudget`);
2. the ellipsoid :math:`\\{\\bar e^TP\\bar e \\le 1\\}` lies in the box where the sector model holds;
3. :math:`|u| \\le \\mu` implies :math:`|\\tau| \\le \\tau_{max}` over the box (:func:`certified_mu`,
   :func:`tau_bound_for`, exact rational arithmetic on rigorous enclosures), or over a torque box that holds
   the ellipsoid (:mod:`lmict.symbolic.design.torquebox`);
4. x(0), when given, lies in the ellipsoid;
5. the law as the machine computes it: its rounding, proved over the box, keeps the claims
   (:mod:`lmict.symbolic.machine.floating`; attached by :func:`~lmict.symbolic.design.assembly.assemble`).

The result is a :class:`Certificate` whose ``certified`` is true only when every claim asked for holds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from ..errors import DesignSpecError, InfeasibleDesignError
from ..machine.floating import TAU_RESERVE
from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from .formulation import Formulation, b_premises, formulation_for
from .lmis import ConstraintGroup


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
        """The check as JSON: group, name, float eigenvalue, shift, size, verdict and how it was decided.

        Returns
        -------
        dict
            The design file's ``certificate.checks`` entry.
        """
        return {"group": str(self.group), "name": self.name, "min_eig": self.min_eig, "shift": self.error_bound,
                "size": self.size, "ok": self.ok,
                "method": "exact integer fraction-free elimination (Sylvester), shift covering the error budget"
                if self.group == ConstraintGroup.STABILITY else "exact rational fraction-free elimination"}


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
    #: the floating-point evaluation of the law (:class:`~lmict.symbolic.machine.floating.RoundingClaim`), attached by
    #: :func:`~lmict.symbolic.design.assembly.assemble` to every design (None only before that)
    rounding: Any = None
    #: the :class:`~lmict.symbolic.design.torquebox.TorqueBox` over which |tau| <= tau_max is proved, when the box-wide
    #: bound did not certify (None: proved over the whole box)
    torque_box: Any = None

    @property
    def certified(self) -> bool:
        """True when every claim asked for holds: LMIs, ellipsoid in the box, the actuator limit (if one
        was given), x0 in the ellipsoid (if given) and the law's rounding within its budget."""
        return (self.verified and self.ellipsoid_in_box
                and (self.input_limit_guaranteed or not self.input_limit_asked)
                and (self.x0_level is None or self.x0_level <= 1.0)
                and (self.rounding is None or bool(self.rounding.ok)))

    def to_dict(self) -> dict:
        """The certificate as JSON, the claim ``certified`` included (never trusted on loading).

        Returns
        -------
        dict
            The design file's ``certificate`` object (with ``torque_box`` when there is one).
        """
        return {"verified": self.verified, "lmi_max_eig": self.lmi_max_eig, "margin": self.margin,
                "ellipsoid_in_box": self.ellipsoid_in_box, "input_limit_asked": self.input_limit_asked,
                "input_limit_guaranteed": self.input_limit_guaranteed, "x0_level": self.x0_level,
                "certified": self.certified, "notes": list(self.notes),
                "rounding": None if self.rounding is None else self.rounding.to_dict(),
                **({} if self.torque_box is None else {"torque_box": self.torque_box.to_dict()})}


def certified_mu(poly: Polytope, tau_max: Sequence[float]) -> tuple[tuple[float, ...], str]:
    """The largest uniform :math:`\\mu` such that :math:`|u_j| \\le \\mu` implies :math:`|\\tau_k| \\le \\tau_{max,k}`.

    From (9), :math:`\\tau = G(\\bar e)u + o(\\bar e)` with rigorous elementwise enclosures of G and o over
    the box, :math:`|\\tau_k| \\le \\sum_j \\bar G_{kj}|u_j| + \\bar o_k` where :math:`\\bar G_{kj} = \\max|G_{kj}|`,
    :math:`\\bar o_k = \\max|o_k|`.  Hence

    .. math::  \\mu = \\min_k \\frac{\\tau_{max,k} - \\bar o_k}{\\sum_j \\bar G_{kj}},

    computed in exact rational arithmetic and rounded down, with :math:`\\tau_{max,k}` less the room
    :data:`~lmict.symbolic.machine.floating.TAU_RESERVE` :math:`\\tau_{max,k}` kept for the rounding of the law.
    (The paper instead solved (9) for u at the extreme torques, which gives the range of u that *some*
    state needs, not a bound that keeps every state within the actuator limit.)

    Parameters
    ----------
    poly : Polytope
        Its bounds: the elementwise enclosures of the gain G and offset o of (9) over the box.
    tau_max : sequence of float
        The actuator limit, one for all or one per actuated row (N or N m).

    Returns
    -------
    mu : tuple of float
        The same bound for every input (m entries), rounded down from the exact rational.
    text : str
        The derivation, one term per actuated row (for the report).

    Raises
    ------
    DesignSpecError
        tau_max has neither 1 nor m entries (:func:`mu_bound`).
    InfeasibleDesignError
        The enclosures are not finite, or tau_max does not cover the offset over the box.
    """
    b = poly.bounds
    return mu_bound(b.gain_lower, b.gain_upper, b.offset_lower, b.offset_upper, tau_max)


def mu_bound(gain_lower: np.ndarray, gain_upper: np.ndarray, offset_lower: np.ndarray, offset_upper: np.ndarray,
             tau_max: Sequence[float], region: str = "the box") -> tuple[tuple[float, ...], str]:
    """:func:`certified_mu` from enclosures of the gain and offset of (9) over ``region`` (the box, or a torque
    box :mod:`lmict.symbolic.design.torquebox` encloses them over).

    Parameters
    ----------
    gain_lower, gain_upper : (m, m) ndarray
        Elementwise enclosure of G of (9) over ``region``.
    offset_lower, offset_upper : (m,) ndarray
        Elementwise enclosure of the offset o of (9) over ``region``.
    tau_max : sequence of float
        The actuator limit, one for all or one per actuated row (N or N m).
    region : str
        What the enclosures hold over, named in the messages.

    Returns
    -------
    mu : tuple of float
        :math:`\\mu` for every input (m entries), rounded down so that the float does not exceed the exact value.
    text : str
        The derivation, one term per actuated row.

    Raises
    ------
    DesignSpecError
        tau_max has neither 1 nor m entries.
    InfeasibleDesignError
        The enclosures are not finite, or tau_max does not cover the offset over ``region``.
    """
    m = gain_lower.shape[0]
    if len(tau_max) not in (1, m):
        raise DesignSpecError(f"tau_max has {len(tau_max)} entries; give 1 or one per actuator (m = {m})")
    tau = [float(t) for t in tau_max] if len(tau_max) == m else [float(tau_max[0])] * m
    if not all(math.isfinite(float(v)) for v in np.concatenate([gain_lower.ravel(), gain_upper.ravel(),
                                                                 offset_lower, offset_upper])):
        raise InfeasibleDesignError(f"the gain or offset of (9) is unbounded over {region}; shrink the box")
    Gbar = np.maximum(np.abs(gain_lower), np.abs(gain_upper))
    obar = np.maximum(np.abs(offset_lower), np.abs(offset_upper))
    best: Fraction | None = None
    parts = []
    for k in range(m):
        num = Fraction(tau[k]) * (1 - Fraction(TAU_RESERVE)) - Fraction(float(obar[k]))
        den = sum((Fraction(float(g)) for g in Gbar[k]), Fraction(0))
        if num <= 0:
            raise InfeasibleDesignError(
                f"actuator {k}: tau_max = {tau[k]} cannot even cover the offset N1 - M12 M22^-1 N2 of (9), which "
                f"reaches {obar[k]:.6g} over {region}; shrink the velocity/angle box or raise tau_max")
        val = num / den
        parts.append(f"(tau_max[{k}] = {tau[k]:g} - max|offset| {float(obar[k]):.6g}) / sum max|gain| "
                     f"{float(den):.6g} = {float(val):.6g}")
        best = val if best is None or val < best else best
    mu = float(best)
    if Fraction(mu) > best:
        mu = math.nextafter(mu, 0.0)
    return (mu,) * m, "; ".join(parts)


def tau_bound_for(poly: Polytope, mu: Sequence[float], torque_box: Any = None) -> list[Fraction]:
    """Worst-case :math:`|\\tau_k|` over the box (over ``torque_box``, a
    :class:`~lmict.symbolic.design.torquebox.TorqueBox`, when given) when :math:`|u_j| \\le \\mu_j`, in exact
    rational arithmetic from the (outward-rounded, hence rigorous) enclosures of the gain and offset of (9).

    Parameters
    ----------
    poly : Polytope
        Its bounds of G and o over the box (used when ``torque_box`` is None).
    mu : sequence of float
        The input bound :math:`\\mu_j`, one per input.
    torque_box : TorqueBox, optional
        A sub-box with its own enclosures of G and o; None: the box.

    Returns
    -------
    list of Fraction
        :math:`\\sum_j \\bar G_{kj}\\mu_j + \\bar o_k` for each actuated row k, exactly (N or N m).
    """
    b = poly.bounds if torque_box is None else torque_box
    Gbar = np.maximum(np.abs(b.gain_lower), np.abs(b.gain_upper))
    obar = np.maximum(np.abs(b.offset_lower), np.abs(b.offset_upper))
    return [sum((Fraction(float(Gbar[k, j])) * abs(Fraction(float(mu[j]))) for j in range(len(mu))), Fraction(0))
            + Fraction(float(obar[k])) for k in range(Gbar.shape[0])]


def half_widths_for(poly: Polytope, spec: DesignSpec) -> list[tuple[int, float]]:
    """The ellipsoid-in-box rows of a certified design (none in paper mode).

    Parameters
    ----------
    poly : Polytope
        Its box.
    spec : DesignSpec
        Its mode: the rows are asked for in certified mode only.

    Returns
    -------
    list of (int, float)
        The coordinate index k and half-width :math:`b_k` of each bounded coordinate (:math:`X_{kk} \\le b_k^2`).
    """
    return poly.sector.box.half_widths() if spec.mode == "certified" else []


def perturbation_base(poly: Polytope, X: np.ndarray, M: Sequence[np.ndarray]) -> float:
    """:math:`2(\\|\\Delta A\\|_F\\|X\\|_F + (\\|\\Delta B\\|_F + \\rho\\|B\\|_F)\\|M\\|_F)`: how far one
    :math:`\\Gamma_{kl}` of the true closed loop may be from the polytope's (see :func:`stability_shift`).

    Parameters
    ----------
    poly : Polytope
        Its vertices and their perturbation bounds :math:`\\Delta A_i, \\Delta B_i`.
    X : (n, n) ndarray
        The solution X.
    M : sequence of (m, n) ndarray
        :math:`M_j = F_jX`.

    Returns
    -------
    float
        The bound on the Frobenius norm of the change of one :math:`\\Gamma_{kl}` (rounded up by a relative 1e-6).
    """
    from ..sector.errorbudget import IMPLEMENTATION_REL_ERROR

    r = poly.r
    dA = max(float(np.linalg.norm(poly.perturbation(i)[0])) for i in range(r))
    dB = max(float(np.linalg.norm(poly.perturbation(i)[1])) for i in range(r))
    nB = max(float(np.linalg.norm(B)) for B in poly.B)
    nX = float(np.linalg.norm(X))
    nM = max(float(np.linalg.norm(Mj)) for Mj in M)
    return 2.0 * (dA * nX + (dB + IMPLEMENTATION_REL_ERROR * nB) * nM) * (1 + 1e-6) + 1e-300


def stability_shift(poly: Polytope, spec: DesignSpec, X: np.ndarray, M: Sequence[np.ndarray],
                    formulation: Formulation | None = None) -> np.ndarray:
    """The shift :math:`\\delta_n` each stability LMI must exceed in exact arithmetic.

    At any state the true error dynamics under the implemented law are those of the polytope with every
    vertex perturbed by :math:`\\Delta A_i, \\Delta B_i` (elementwise bounds from
    :meth:`~lmict.symbolic.sector.polytope.Polytope.perturbation`: vertex rounding, coefficient rounding, a user
    factorization's residual, the safe form and the floating-point budget of z) and the gains by a
    relative :math:`\\rho` = ``IMPLEMENTATION_REL_ERROR``.  Each :math:`\\Gamma_{kl}` then moves by at most
    :func:`perturbation_base`, and LMI n combines :math:`\\kappa_n` of them (the sum of its coefficients:
    c + 2 for Tuan's, 1 or 2 for Wang's, 1 for a common gain), so :math:`\\delta_n = \\kappa_n\\,`base keeps
    every perturbed condition negative definite, pointwise in the state.

    Parameters
    ----------
    poly : Polytope
        The polytope: vertices :math:`A_i` (n, n), :math:`B_i` (n, m), the box and the bounds of (9).
    spec : DesignSpec
        The specification whose LMIs and claims are checked (alpha, tau_max, x0, outputs, mode, torque claim).
    X : (n, n) ndarray
        The solution X.
    M : sequence of (m, n) ndarray
        :math:`M_j = F_jX`.
    formulation : Formulation, optional
        The relaxation and premises (default: the spec's, :func:`formulation_of`).

    Returns
    -------
    (N,) ndarray
        :math:`\\delta_n` for each of the N stability LMIs of the formulation.
    """
    f = formulation or formulation_of(poly, spec)
    return f.stability.kappa * perturbation_base(poly, X, M)


def formulation_of(poly: Polytope, spec: DesignSpec) -> Formulation:
    """The formulation a spec asks for on this polytope (``auto`` chooses by size).

    Parameters
    ----------
    poly : Polytope
        Its sector model: p and the premises of B(z) (the nonlinearities B depends on).
    spec : DesignSpec
        Its ``relaxation`` (``auto``, ``tuan``, ``wang``, ``input``, ``common``).

    Returns
    -------
    Formulation
        The relaxation of (12) and the premises the gains are scheduled on.

    Raises
    ------
    ProblemSizeError
        The relaxation's LMIs would be too many for p (:func:`~lmict.symbolic.design.formulation.formulation_for`).
    """
    sm = poly.sector
    return formulation_for(spec.relaxation, sm.p, b_premises(sm.zsym, sm.B_of_z), sm.inversion.plant.name)


def _stability_float(poly: Polytope, st, X: np.ndarray, M: Sequence[np.ndarray], alpha: float) -> np.ndarray:
    """The stability LMI matrices S_n in floats, batched: (N, n2, n2)."""
    A = np.stack(poly.A)
    B = np.stack(poly.B)
    AX = A @ X
    SAX = AX + AX.transpose(0, 2, 1)
    S = np.einsum("nt,ntij->nij", st.ax_c.astype(float), SAX[st.ax_v])
    Mst = np.stack(M)
    for t in range(3):
        c = st.bm_c[:, t].astype(float)
        BM = np.einsum("nij,njk->nik", B[st.bm_v[:, t]], Mst[st.bm_l[:, t]])
        S += c[:, None, None] * (BM + BM.transpose(0, 2, 1))
    S += (st.x_c * alpha)[:, None, None] * X[None]
    return S / st.scale[:, None, None]


def _fr(a) -> list[list[Fraction]]:
    return [[Fraction(float(v)) for v in row] for row in np.atleast_2d(np.asarray(a, float))]


def _exact_other_lmis(poly: Polytope, spec: DesignSpec, Xs: np.ndarray, F: Sequence[np.ndarray], mu, hw
                      ) -> list[tuple[ConstraintGroup, str, list[list[Fraction]], np.ndarray]]:
    """The non-stability LMIs as exact rational matrices (and their float values)."""
    n2 = Xs.shape[0]
    Xq = _fr(Xs)
    out = [(ConstraintGroup.POSITIVITY, "X", Xq, Xs)]
    if mu is not None:
        for j, Fj in enumerate(F):
            Fq = _fr(Fj)
            Mq = [[sum((Fq[k][p] * Xq[p][c] for p in range(n2)), Fraction(0)) for c in range(n2)]
                  for k in range(len(Fq))]
            for k in range(len(Fq)):
                mk = Fraction(float(mu[k])) ** 2
                S = [row + [Mq[k][i]] for i, row in enumerate(Xq)] + [Mq[k] + [mk]]
                Sf = np.block([[Xs, (Fj @ Xs)[k:k + 1].T], [(Fj @ Xs)[k:k + 1], np.array([[float(mu[k]) ** 2]])]])
                out.append((ConstraintGroup.INPUT, f"[X, M{j + 1}[{k}]'; M{j + 1}[{k}], mu{k}^2]", S, Sf))
    if spec.torque_claim == "lmi":               # |tau| <= tau_max as LMIs (lmict.symbolic.design.torquelmi)
        from .torquelmi import exact_lmis, for_spec

        out += [(ConstraintGroup.INPUT, name, S, Sf) for name, S, Sf in exact_lmis(for_spec(poly, spec), Xs, F)]
    if spec.x0 is not None:
        x0 = [Fraction(float(v)) for v in spec.x0]
        S = [[Fraction(1)] + x0] + [[x0[i]] + Xq[i] for i in range(n2)]
        x0f = np.asarray(spec.x0, float)[:, None]
        out.append((ConstraintGroup.INITIAL, "[1, x0'; x0, X]", S, np.block([[np.ones((1, 1)), x0f.T], [x0f, Xs]])))
    for k, o in enumerate(spec.outputs):
        for row in range(len(o.C)):
            c = [Fraction(v) for v in o.C[row]]
            cX = [sum((c[p] * Xq[p][j] for p in range(n2)), Fraction(0)) for j in range(n2)]
            lam2 = Fraction(o.bound) ** 2
            S = [Xq[i] + [cX[i]] for i in range(n2)] + [cX + [lam2]]
            cf = np.asarray(o.C[row], float)[None, :]
            Sf = np.block([[Xs, Xs @ cf.T], [cf @ Xs, np.array([[o.bound ** 2]])]])
            out.append((ConstraintGroup.OUTPUT, f"[X, X C{k}[{row}]'; C X, lambda{k}^2]", S, Sf))
    for k, b in hw:
        S = [[Fraction(b) ** 2 - Xq[k][k]]]
        out.append((ConstraintGroup.IN_BOX, f"b{k}^2 - X[{k},{k}]", S, np.array([[b * b - Xs[k, k]]])))
    return out


def verify(poly: Polytope, spec: DesignSpec, X: np.ndarray, F: Sequence[np.ndarray], mu,
           hw: Sequence[tuple[int, float]], formulation: Formulation | None = None) -> list[LMICheck]:
    """Re-check every LMI with the gains actually used (:math:`M_j = F_jX`), independently of the solver.

    The stability LMIs of the formulation are formed in floats (batched, for the reported smallest
    eigenvalue) and in exact integers (:class:`~lmict.symbolic.design.exactcheck.ExactStability`), where
    :math:`S_n - \\delta_n I \\succ 0` is decided by fraction-free elimination (:func:`stability_shift`
    gives :math:`\\delta_n`); the other LMIs involve no vertex data, need no shift and are decided in
    exact rationals the same way.

    Parameters
    ----------
    poly : Polytope
        The polytope: vertices :math:`A_i` (n, n), :math:`B_i` (n, m), the box and the bounds of (9).
    spec : DesignSpec
        The specification whose LMIs and claims are checked (alpha, tau_max, x0, outputs, mode, torque claim).
    X : (n, n) ndarray
        The solution :math:`X \\succ 0` (symmetrized here); the LMIs are decided on it.
    F : sequence of (m, n) ndarray
        The PDC gains actually used; :math:`M_j = F_jX` is formed from them, not taken from the solver.
    mu : tuple of float or None
        The input bound of (13), one per input; None: no input-bound LMIs.
    hw : sequence of (int, float)
        The ellipsoid-in-box rows (coordinate index, half-width) of the box or of a torque box.
    formulation : Formulation, optional
        The relaxation and premises (default: the spec's, :func:`formulation_of`).

    Returns
    -------
    list of LMICheck
        One per LMI: the stability LMIs of (12) first, then X > 0, the input, torque, x0, output and in-box LMIs;
        each with its float eigenvalue, its shift and the exact verdict.

    Raises
    ------
    DesignSpecError
        The number of gains is not the formulation's.
    """
    from .exactcheck import ExactStability, is_pd_fractions

    f = formulation or formulation_of(poly, spec)
    if len(F) != f.r_gains:
        raise DesignSpecError(f"{len(F)} gains for a formulation with {f.r_gains} ({f.describe()})")
    Xs = 0.5 * (X + X.T)
    M = [Fj @ Xs for Fj in F]
    st = f.stability
    shifts = stability_shift(poly, spec, Xs, M, f)
    S = _stability_float(poly, st, Xs, M, spec.alpha)
    lam = np.linalg.eigvalsh(0.5 * (S + S.transpose(0, 2, 1)))[:, 0]
    exact = ExactStability(poly.A, poly.B, Xs, F, spec.alpha)
    checks = []
    for n in range(st.count):
        ok = bool(lam[n] > shifts[n]) and exact.is_pd(st, n, float(shifts[n]))
        checks.append(LMICheck(ConstraintGroup.STABILITY, st.names[n], float(lam[n]), float(shifts[n]),
                               poly.A[0].shape[0], ok))
    for group, name, Sq, Sf in _exact_other_lmis(poly, spec, Xs, F, mu, hw):
        lam_o = float(np.linalg.eigvalsh(0.5 * (Sf + Sf.T))[0])
        checks.append(LMICheck(group, name, lam_o, 0.0, len(Sq), bool(lam_o > 0) and is_pd_fractions(Sq)))
    return checks


def certify(poly: Polytope, spec: DesignSpec, X: np.ndarray, F: Sequence[np.ndarray], mu,
            checks: Sequence[LMICheck] | None = None, formulation: Formulation | None = None,
            P: np.ndarray | None = None, torque_box: Any = None) -> Certificate:
    """Check every claim of a solution (X, F) independently of the solver (see the module docstring).

    ``P`` is the law's Lyapunov matrix (:func:`~lmict.symbolic.design.assembly.lyapunov_matrix`), used for the
    level of x0; the LMIs, hence every claim, are decided on X in exact arithmetic.  With a ``torque_box``
    (:class:`~lmict.symbolic.design.torquebox.TorqueBox`) the torque claim is proved over it, and the ellipsoid must
    lie in it (exactly, as in the box; its rows are the in-box LMIs).

    Parameters
    ----------
    poly : Polytope
        The polytope: vertices :math:`A_i` (n, n), :math:`B_i` (n, m), the box and the bounds of (9).
    spec : DesignSpec
        The specification whose LMIs and claims are checked (alpha, tau_max, x0, outputs, mode, torque claim).
    X : (n, n) ndarray
        The solution :math:`X \\succ 0` (symmetrized here); the LMIs are decided on it.
    F : sequence of (m, n) ndarray
        The PDC gains actually used; :math:`M_j = F_jX` is formed from them, not taken from the solver.
    mu : tuple of float or None
        The input bound of (13), one per input; None: no input-bound LMIs.
    checks : sequence of LMICheck, optional
        The LMI checks already made (:func:`verify`); None makes them.
    formulation : Formulation, optional
        The relaxation and premises (default: the spec's, :func:`formulation_of`).
    P : (n, n) ndarray, optional
        The law's Lyapunov matrix, for the level :math:`x_0^TPx_0`; None: :math:`X^{-1}` in floats.
    torque_box : TorqueBox, optional
        The sub-box the torque claim is proved over; None: the box.

    Returns
    -------
    Certificate
        Each claim decided (LMIs, ellipsoid in the box, the actuator limit, x0 level) with a note for each that fails;
        the rounding of the law is added later (:func:`~lmict.symbolic.design.assembly.with_rounding`).
    """
    m = poly.B[0].shape[1]
    Xs = 0.5 * (X + X.T)
    hw = half_widths_for(poly, spec) if torque_box is None else torque_box.half_widths()
    if checks is None:
        checks = verify(poly, spec, Xs, F, mu, hw, formulation)
    if P is None:
        P = np.linalg.inv(Xs)
        P = 0.5 * (P + P.T)
    hw_all = poly.sector.box.half_widths()
    in_box = all(Fraction(float(Xs[k, k])) <= Fraction(b) ** 2 for k, b in hw_all) and bool(
        np.all(np.linalg.eigvalsh(Xs) > 0))
    verified = all(c.ok for c in checks)
    notes = []
    asked = spec.tau_max is not None
    in_tbox = True
    if torque_box is not None:
        in_tbox = torque_box.within(poly.sector.box) and torque_box.holds(Xs)
        if not in_tbox:
            notes.append(f"the ellipsoid e'Pe <= 1 is not inside the torque box ({torque_box.describe()}), or that "
                         "is not inside the box: |tau| <= tau_max is NOT guaranteed")
    if spec.torque_claim == "lmi" and asked:
        inputs = [c for c in checks if c.group == ConstraintGroup.INPUT]
        input_ok = bool(inputs) and all(c.ok for c in inputs) and in_box
        if not input_ok:
            notes.append("the torque LMIs do not all hold in exact arithmetic (or the ellipsoid leaves the box): "
                         "the actuator limit is NOT guaranteed")
    elif mu is not None and asked:
        tb = tau_bound_for(poly, mu, torque_box)
        tau = spec.tau_limits(m)
        bad = [k for k in range(m) if not (mu[k] > 0 and tb[k] <= Fraction(tau[k]))]
        input_ok = not bad and in_box and in_tbox
        where = "the box" if torque_box is None else "the torque box"
        for k in bad:
            notes.append(f"actuator {k}: |u| <= mu = {mu[k]:.6g} allows |tau[{k}]| up to {float(tb[k]):.6g} > "
                         f"tau_max = {tau[k]:g} over {where} (gain and offset of (9) enclosed rigorously): the "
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
                       checks=tuple(checks), notes=tuple(notes), torque_box=torque_box)
