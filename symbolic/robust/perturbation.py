r"""The parameter box and the perturbation: the declared intervals, the mismatch between the nominal and the true
inversion, its rigorous enclosure over the robust box and its fold into the polytope.

It sits below :mod:`lmict.symbolic.robust.corners` (the enclosure of the mismatch in the corner form) and
:mod:`lmict.symbolic.robust.synthesis` (the robust design); it imports neither the design nor the LMIs.

Robust certificates: every claim holds for every true parameter vector in declared intervals.

The law computes with the nominal parameters :math:`\theta_n` (the plant's values), the true plant has
:math:`\theta` in a box :math:`\Theta = \prod_k [\underline\theta_k, \overline\theta_k] \ni \theta_n`.  With the
nominal torque (9), :math:`\tau = G_n(x)u + o_n(x)`, the true accelerations are
:math:`\ddot q = M_\theta^{-1}(B\tau - N_\theta)` instead of the nominal :math:`M_n^{-1}(B\tau - N_n)`; their
difference is affine in u,

.. math::

    \Delta(x, u, \theta) = \Delta_0(x, \theta) + \Delta_1(x, \theta)u, \quad
    \Delta_0 = (M_\theta^{-1} - M_n^{-1})Bo_n - M_\theta^{-1}N_\theta + M_n^{-1}N_n, \quad
    \Delta_1 = (M_\theta^{-1} - M_n^{-1})BG_n,

and enters the acceleration rows of the error system (10):
:math:`\dot{\bar e} = \sum_i h_i(A_i\bar e + B_iu) + w`, :math:`w = -\Pi\,[0; \Delta]`.  When the origin is an
equilibrium for every :math:`\theta` (:math:`\Delta_0(0, \theta) = 0`, checked: an upright pendulum; a
holding torque that moves with :math:`\theta` is refused by name), the mean-value theorem on the segment
:math:`[0, \bar e]` (inside the box, which contains 0) gives

.. math::

    w = J_1\bar e + J_2u, \qquad J_1 \in [\underline J_1, \overline J_1], \ J_2 \in [\underline J_2, \overline J_2],

with :math:`J_1 = \partial w/\partial\bar e` and :math:`J_2 = \partial w/\partial u` enclosed rigorously over
box :math:`\times\ \Theta` (:func:`~lmict.symbolic.intervals.enclosure.enclose`, outward rounded; in the corner
form of :mod:`lmict.symbolic.robust.corners`, per corner of :math:`\Theta`).  Every entry is then
:math:`\delta_k\rho_k` with :math:`|\delta_k| \le 1`, :math:`\rho_k = \max(|\underline J|, |\overline J|)`: a
structured perturbation :math:`D\Delta E\xi`, :math:`\xi = [\bar e; u]`, :math:`D = [\rho_ke_{r_k}]`,
:math:`E = [e_{b_k}^T]`, the same at every vertex, pointwise in the state.  :mod:`lmict.symbolic.robust.lmis`
designs and checks the stability LMIs with diagonal multipliers for it; the other claims (input and output
bounds, x0, the ellipsoid in the box, the torque bound) involve only X, the gains and the nominal law, so they
hold for every :math:`\theta` as they are.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import casadi as ca
import numpy as np

from ..base.exact import float_up
from ..errors import UncertaintyError
from ..intervals.enclosure import enclose
from ..model.plant import Plant
from ..problem.box import Box
from ..sector.inversion import Inversion, sym_inverse
from ..sector.polytope import Polytope

#: the relative tolerance of the branch and bound of the equilibrium check
ENCLOSE_REL_TOL = 0.02

@dataclass(frozen=True)
class ParameterBox:
    """The declared intervals: names (plant order), lower, upper and the nominal values."""

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    nominal: tuple[float, ...]

    @classmethod
    def of(cls, uncertain: Mapping[str, tuple[float, float]], plant: Plant) -> ParameterBox:
        """The box of checked intervals, in the plant's parameter order.

        Parameters
        ----------
        uncertain : mapping of str to (float, float)
            The intervals (:func:`~lmict.symbolic.problem.uncertain.normalize_uncertain`).
        plant : Plant
            The plant (its parameter order and nominal values).

        Returns
        -------
        ParameterBox
            Names, lower and upper ends, and the nominal values.
        """
        names = tuple(k for k in plant.params if k in uncertain)
        return cls(names, tuple(float(uncertain[k][0]) for k in names), tuple(float(uncertain[k][1]) for k in names),
                   tuple(float(plant.params[k]) for k in names))

    def to_dict(self) -> dict[str, list[float]]:
        """The intervals as the design file stores them.

        Returns
        -------
        dict of str to [float, float]
            name -> [lo, hi].
        """
        return {k: [lo, hi] for k, lo, hi in zip(self.names, self.lower, self.upper, strict=True)}

    def describe(self) -> str:
        """The intervals in words, for messages and the verdict.

        Returns
        -------
        str
            ``name in [lo, hi] (nominal v)`` per parameter, comma-separated.
        """
        return ", ".join(f"{k} in [{lo:g}, {hi:g}] (nominal {n:g})"
                         for k, lo, hi, n in zip(self.names, self.lower, self.upper, self.nominal, strict=True))

    def scaled(self, s: float) -> ParameterBox:
        """The intervals shrunk (s < 1) or grown about the nominal values by the factor s.

        Parameters
        ----------
        s : float
            The factor; the interval of each parameter becomes :math:`[n - s(n - lo), n + s(hi - n)]`.

        Returns
        -------
        ParameterBox
            The scaled intervals (the same nominal values).
        """
        return ParameterBox(self.names, tuple(n - s * (n - lo) for n, lo in zip(self.nominal, self.lower, strict=True)),
                            tuple(n + s * (hi - n) for n, hi in zip(self.nominal, self.upper, strict=True)),
                            self.nominal)

    def corners(self) -> np.ndarray:
        """The 2^k corners, (2^k, k).

        Returns
        -------
        (2^k, k) ndarray
            Every corner (lo or hi per parameter), in ``itertools.product`` order.
        """
        return np.array(list(itertools.product(*zip(self.lower, self.upper, strict=True))), float).reshape(
            -1, len(self.names))


# ------------------------------------------------------------------------------------------ the perturbation
@dataclass(frozen=True)
class Perturbation:
    r"""Rigorous enclosures of :math:`J_1 = \partial w/\partial\bar e` (2n x 2n) and :math:`J_2 = \partial w/\partial u`
    (2n x m) over box x parameter box (module docstring); entries not enclosed are structurally zero."""

    params: ParameterBox
    J1_lower: np.ndarray
    J1_upper: np.ndarray
    J2_lower: np.ndarray
    J2_upper: np.ndarray
    #: the box the enclosures hold over (the design's box with the velocities' half-widths times ``scale``); the
    #: ellipsoid must lie in it (its rows are the certificate's in-box LMIs)
    box: Box | None = None
    scale: float = 1.0
    seconds: float = 0.0
    #: the radii about the centres folded into the vertices (:func:`fold`); None: about 0
    radii: tuple[np.ndarray, np.ndarray] | None = None
    #: the corner form (:mod:`lmict.symbolic.robust.corners`): one enclosure per corner of the parameter box, each
    #: a scenario of the robust LMIs; this one is their hull
    corners: tuple[Perturbation, ...] = ()

    def half_widths(self) -> list[tuple[int, float]]:
        """The in-box rows of the robust box.

        Returns
        -------
        list of (int, float)
            (coordinate, half-width) of the robust box's bounded coordinates (:meth:`Box.half_widths`).
        """
        return self.box.half_widths()

    @property
    def rad1(self) -> np.ndarray:
        """The radii of J1 (2n, 2n): about the folded centres when folded (:func:`fold`), else about 0."""
        if self.radii is not None:
            return self.radii[0]
        return np.maximum(np.abs(self.J1_lower), np.abs(self.J1_upper))

    @property
    def rad2(self) -> np.ndarray:
        """The radii of J2 (2n, m): about the folded centres when folded (:func:`fold`), else about 0."""
        if self.radii is not None:
            return self.radii[1]
        return np.maximum(np.abs(self.J2_lower), np.abs(self.J2_upper))

    def entries(self) -> list[tuple[int, int, float]]:
        r"""The uncertain entries (row r, column b of :math:`\xi = [\bar e; u]`, radius) with radius > 0.

        Returns
        -------
        list of (int, int, float)
            One (r, b, :math:`\rho_k`) per structured entry :math:`\delta_k\rho_k e_{r}\xi_{b}`: J1's columns first
            (b < 2n), then J2's (b = 2n + j).
        """
        n2 = self.J1_lower.shape[0]
        out = [(r, b, float(self.rad1[r, b])) for r in range(n2) for b in range(n2) if self.rad1[r, b] > 0]
        out += [(r, n2 + j, float(self.rad2[r, j])) for r in range(n2) for j in range(self.J2_lower.shape[1])
                if self.rad2[r, j] > 0]
        return out

    def to_dict(self) -> dict[str, Any]:
        """The enclosures as the design file stores them (the radii and the timing are left out: they are recomputed).

        Returns
        -------
        dict
            ``params``, ``scale``, ``box``, and ``J1_lower``, ``J1_upper``, ``J2_lower``, ``J2_upper`` as nested lists.
        """
        return {"params": self.params.to_dict(), "scale": self.scale, "box": self.box.to_dict(),
                "J1_lower": self.J1_lower.tolist(), "J1_upper": self.J1_upper.tolist(),
                "J2_lower": self.J2_lower.tolist(), "J2_upper": self.J2_upper.tolist()}


def _param_split(plant: Plant, pbox: ParameterBox) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(symbols of the uncertain parameters, the other symbols, their nominal values)."""
    syms = {str(s): s for s in ca.vertsplit(plant.param_syms)} if plant.param_syms.numel() else {}
    th = ca.vertcat(*[syms[k] for k in pbox.names])
    rest = [k for k in plant.params if k not in pbox.names]
    return th, ca.vertcat(*[syms[k] for k in rest]) if rest else ca.SX(0, 1), ca.DM([plant.params[k] for k in rest])


def mismatch(inv: Inversion, pbox: ParameterBox) -> tuple[ca.SX, ca.SX, ca.SX]:
    r"""(:math:`w_0(\bar e, \theta)`, :math:`J_2(\bar e, \theta)`, :math:`\theta`): the error system's mismatch
    :math:`w = w_0 + J_2u` in the error state and the symbols of the uncertain parameters.

    Written without cancellation: with :math:`B\tau = M_n\ddot q_n + N_n` (the nominal loop's accelerations
    :math:`\ddot q_n = a_0(\bar e) + a_1(\bar e)u` of (10)),
    :math:`\Delta = M_\theta^{-1}[(M_n - M_\theta)\ddot q_n + N_n - N_\theta]`, the same function as in the module
    docstring, whose interval enclosure does not subtract two nearly equal accelerations.

    Parameters
    ----------
    inv : Inversion
        The nominal inversion (its plant carries the parameters as symbols, replaced by their nominal values in
        the law).
    pbox : ParameterBox
        Which parameters are uncertain (the others keep their nominal values).

    Returns
    -------
    w0 : casadi.SX (2n, 1)
        The mismatch at u = 0, in :math:`\bar e` and :math:`\theta`.
    J2 : casadi.SX (2n, m)
        Its coefficient of u.
    theta : casadi.SX (k, 1)
        The symbols of the uncertain parameters, in ``pbox`` order.
    """
    plant = inv.plant
    th, rest, rest_val = _param_split(plant, pbox)

    def true_of(e: ca.SX) -> ca.SX:
        return ca.substitute(e, rest, rest_val) if rest.numel() else e

    n = plant.n
    dM = inv.to_e(plant.numeric(plant.M_expr) - true_of(plant.M_expr))
    dN = inv.to_e(plant.numeric(plant.N_expr) - true_of(plant.N_expr))
    Mi_t = sym_inverse(inv.to_e(true_of(plant.M_expr)))
    # the nominal accelerations in coordinate order: ddq[perm[k] - n] = -edot[k] for the velocity slots k >= n
    a0, a1 = [None] * n, [None] * n
    for k in range(n, 2 * n):
        c = inv.perm[k] - n
        a0[c] = -inv.drift[k]
        a1[c] = -inv.input_map[k, :]
    a0s, a1s = ca.vertcat(*a0), ca.vertcat(*a1)
    d0 = ca.mtimes(Mi_t, ca.mtimes(dM, a0s) + dN)
    d1 = ca.mtimes(Mi_t, ca.mtimes(dM, a1s))
    w0 = ca.SX.zeros(2 * n, 1)
    J2 = ca.SX.zeros(2 * n, inv.m)
    for k in range(n, 2 * n):          # w = d(ebar)/dt true - nominal: -Delta in the velocity slots
        c = inv.perm[k] - n
        w0[k] = -d0[c]
        J2[k, :] = -d1[c, :]
    return w0, J2, th


def check_equilibrium(w0: ca.SX, e: ca.SX, th: ca.SX, pbox: ParameterBox, name: str) -> None:
    """:math:`w_0(0, \\theta) = 0` for every theta in the box (the origin stays an equilibrium): structurally
    zero after substituting e = 0, or enclosed as exactly [0, 0].

    Parameters
    ----------
    w0 : casadi.SX
        The mismatch at u = 0 (:func:`mismatch`).
    e : casadi.SX
        The error state's symbols.
    th : casadi.SX
        The uncertain parameters' symbols.
    pbox : ParameterBox
        Their intervals.
    name : str
        The plant's name, for the message.

    Raises
    ------
    UncertaintyError
        A row of the mismatch is not zero at the origin for some parameter vector.
    """
    at0 = ca.substitute(w0, e, ca.DM.zeros(e.numel()))
    for r in range(at0.numel()):
        x = at0[r]
        if x.is_zero():
            continue
        enc = enclose(x, th, pbox.lower, pbox.upper, rel_tol=ENCLOSE_REL_TOL)
        if not (enc.lower == 0.0 and enc.upper == 0.0):
            raise UncertaintyError(
                f"{name!r}: with the parameters in their intervals ({pbox.describe()}) the origin of the error "
                f"system is no longer an equilibrium (row {r} of the mismatch is in [{enc.lower:.3g}, {enc.upper:.3g}] "
                "at e = 0: a holding torque that depends on them): the robust certificate needs the equilibrium fixed; "
                "narrow or drop the intervals of the parameters the equilibrium depends on")


def fold(poly: Polytope, pert: Perturbation) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...], Perturbation]:
    r"""The midpoints of J1, J2 folded into the vertices: :math:`A_i' = \mathrm{fl}(A_i + c_1)`,
    :math:`B_i' = \mathrm{fl}(B_i + c_2)`, and the radii about what was actually added,
    :math:`\max_i\max(\overline J - (A_i' - A_i), (A_i' - A_i) - \underline J)` in exact rationals rounded up (the
    true dynamics :math:`\sum_ih_i(A_i + J)` are :math:`\sum_ih_i(A_i' + (J - (A_i' - A_i)))`).

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope (vertices :math:`A_i` (2n, 2n), :math:`B_i` (2n, m)).
    pert : Perturbation
        The enclosures of J1 and J2 (entries enclosed as [0, 0] are left out of the fold).

    Returns
    -------
    A : tuple of (2n, 2n) ndarray
        The folded vertices :math:`A_i'`.
    B : tuple of (2n, m) ndarray
        The folded :math:`B_i'`.
    pert : Perturbation
        ``pert`` with ``radii`` the rigorous radii about what was added.
    """
    from dataclasses import replace

    out, radii = [], []
    for V, lo, hi in ((poly.A, pert.J1_lower, pert.J1_upper), (poly.B, pert.J2_lower, pert.J2_upper)):
        c = 0.5 * (lo + hi)
        zero = (lo == 0) & (hi == 0)
        Vs = tuple(np.where(zero, Vi, Vi + c) for Vi in V)
        rad = np.zeros_like(lo)
        for idx in zip(*np.nonzero(~zero), strict=True):
            worst = Fraction(0)
            for Vi, Wi in zip(V, Vs, strict=True):
                eff = Fraction(float(Wi[idx])) - Fraction(float(Vi[idx]))
                worst = max(worst, Fraction(float(hi[idx])) - eff, eff - Fraction(float(lo[idx])))
            rad[idx] = float_up(worst)
        out.append(Vs)
        radii.append(rad)
    return out[0], out[1], replace(pert, radii=(radii[0], radii[1]))


def robust_box(poly: Polytope, s: float) -> Box:
    """The polytope's box with the half-widths of the bounded velocity coordinates times s (0 < s <= 1).

    Parameters
    ----------
    poly : Polytope
        The exact model's polytope (its sector model's inversion and box).
    s : float
        The factor in (0, 1] on the velocities' half-widths (unbounded velocities stay unbounded).

    Returns
    -------
    Box
        The box the mismatch is enclosed over.
    """
    box = poly.sector.box
    n = poly.sector.inversion.n
    lo, hi = list(box.lower), list(box.upper)
    for k in range(n, 2 * n):
        if math.isfinite(lo[k]):
            lo[k], hi[k] = s * lo[k], s * hi[k]
    return Box(box.names, tuple(lo), tuple(hi), box.n_state)
