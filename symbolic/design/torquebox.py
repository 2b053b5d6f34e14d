"""The torque box: :math:`|\\tau| \\le \\tau_{max}` proved over a sub-box that holds the ellipsoid (issue 24).

:func:`~lmict.symbolic.design.certificate.certified_mu` bounds the torque :math:`\\tau = G(\\bar e)u + o(\\bar e)`
of (9) over the whole box.  With viscous damping the offset o grows with the box's largest velocities, which the
certified ellipsoid :math:`\\{\\bar e^TP\\bar e \\le 1\\}` reaches only a fraction of: the offset alone may
exceed :math:`\\tau_{max}` over the box although it does not on the ellipsoid.

A torque box :math:`B_s \\subset` box keeps the box of every coordinate but the velocities that G or o
depends on (:func:`scaled_coordinates`), whose half-widths are scaled by :math:`s \\in (0, 1)`
(:func:`torque_box_at`).  G and o are enclosed rigorously over :math:`B_s`
(:func:`~lmict.symbolic.sector.bounds.bound_input_map`, outward-rounded interval arithmetic), :math:`\\mu(s)` follows
from the same exact-rational formula (:func:`~lmict.symbolic.design.certificate.mu_bound`), and the LMIs are solved
with the ellipsoid-in-box rows on :math:`B_s` while the sector model and the polytope stay on the box.
Sound: the trajectories stay in the invariant ellipsoid :math:`\\subset B_s \\subset` box, where
:math:`|u| \\le \\mu(s)` and :math:`|\\tau_k| \\le \\sum_j \\bar G_{kj}\\mu + \\bar o_k \\le \\tau_{max,k}` with the
enclosures over :math:`B_s`; the certificate re-checks the ellipsoid in :math:`B_s` in exact arithmetic.

:func:`search` bisects s on the certificate (each step one design as
:func:`~lmict.symbolic.design.synthesis.synthesize` solves it; at most :data:`STEPS`, none started after
:data:`SECONDS`) and keeps the largest s that certifies.  Only velocities are scaled (:data:`SCALED`): measured
on the library plants with damping 0.1 on every joint, scaling every coordinate the map depends on loses the
cart-pole (its x0 leaves the smaller box) and gives the pendubot an ellipsoid 4.8 times smaller (the reaction
wheel's 1.2 times larger).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import casadi as ca
import numpy as np

from ..errors import BoxError, LmictError
from ..problem.box import Box
from ..problem.spec import DesignSpec
from ..sector.bounds import bound_input_map
from ..sector.polytope import Polytope
from .certificate import mu_bound
from .solve import solve_verified

log = logging.getLogger(__name__)

#: at most this many candidate torque boxes per search (each one design), none started after this many seconds
STEPS = 8
SECONDS = 60.0
#: which coordinates the torque box scales: the velocities the map (9) depends on ("velocities") or every
#: coordinate it depends on ("all")
SCALED = "velocities"


@dataclass(frozen=True, eq=False)
class TorqueBox:
    """A sub-box :math:`B_s` of the box and the rigorous enclosures of the gain and offset of (9) over it."""

    #: the factor s the half-widths of :attr:`scaled` were multiplied by
    scale: float
    #: :math:`B_s`, in the coordinates of the sector model's box
    box: Box
    #: indices of the coordinates whose half-widths were scaled
    scaled: tuple[int, ...]
    gain_lower: np.ndarray
    gain_upper: np.ndarray
    offset_lower: np.ndarray
    offset_upper: np.ndarray

    def half_widths(self) -> list[tuple[int, float]]:
        """The ellipsoid-in-:math:`B_s` rows :math:`X_{kk} \\le b_k^2` (as :meth:`Box.half_widths`).

        Returns
        -------
        list of (int, float)
            The coordinate index k and half-width :math:`b_k` of each bounded coordinate of :math:`B_s`.
        """
        return self.box.half_widths()

    def within(self, outer: Box) -> bool:
        """:math:`B_s \\subset` ``outer`` (exact comparisons of the doubles).

        Parameters
        ----------
        outer : Box
            The box (the sector model's) that must contain :math:`B_s`, with the same coordinate names.

        Returns
        -------
        bool
            True when the names agree and every interval of :math:`B_s` lies in ``outer``'s.
        """
        return (self.box.names == outer.names and all(
            lo >= olo and hi <= ohi for lo, hi, olo, ohi in zip(self.box.lower, self.box.upper, outer.lower,
                                                                outer.upper, strict=True)))

    def holds(self, X: np.ndarray) -> bool:
        """The ellipsoid :math:`\\{\\bar e^TX^{-1}\\bar e \\le 1\\}` lies in :math:`B_s`: :math:`X_{kk} \\le b_k^2`
        for every bounded coordinate, decided in exact rational arithmetic (as the ellipsoid in the box).

        Parameters
        ----------
        X : (n, n) ndarray
            The solution X of the design (its diagonal is read).

        Returns
        -------
        bool
            True when :math:`X_{kk} \\le b_k^2` holds exactly for every bounded coordinate of :math:`B_s`.
        """
        return all(Fraction(float(X[k, k])) <= Fraction(b) ** 2 for k, b in self.half_widths())

    def describe(self, units: Any = None) -> str:
        """``e_theta in [-0.2, 0.2], de_theta in [-3.75, 3.75], ...`` (every bounded state coordinate).

        Parameters
        ----------
        units : UnitTable, optional
            The plant's units, written after each interval (None: none).

        Returns
        -------
        str
            The intervals of the bounded coordinates, comma-separated.
        """
        def unit(nm: str) -> str:
            u = units.of(nm) if units is not None else ""
            return f" {u}" if u else ""
        return ", ".join(f"{self.box.names[k]} in [{-b:.6g}, {b:.6g}]{unit(self.box.names[k])}"
                         for k, b in self.half_widths())

    def to_dict(self) -> dict:
        """The torque box as the design file saves it (loading re-proves it,
        :func:`~lmict.symbolic.files.savedbox.torque_box_from_dict`).

        Returns
        -------
        dict
            ``scale``, ``scaled`` (coordinate names), ``box``, the ``gain`` and ``offset`` enclosures and the method.
        """
        return {"scale": self.scale, "scaled": [self.box.names[k] for k in self.scaled], "box": self.box.to_dict(),
                "gain": {"lower": self.gain_lower.tolist(), "upper": self.gain_upper.tolist()},
                "offset": {"lower": self.offset_lower.tolist(), "upper": self.offset_upper.tolist()},
                "method": "gain and offset of (9) enclosed over the torque box by outward-rounded interval "
                          "arithmetic; mu and the ellipsoid inside the torque box checked in exact arithmetic"}


def applies(poly: Polytope, spec: DesignSpec) -> bool:
    """Whether a torque box may be searched: a certified, stabilizing design with an actuator limit and
    velocities that the map (9) depends on.

    Parameters
    ----------
    poly : Polytope
        Its inversion (not a tracking one) and the map (9) it encloses.
    spec : DesignSpec
        Its mode and tau_max.

    Returns
    -------
    bool
        True when a torque box may prove the torque claim where the box-wide bound cannot.
    """
    return (spec.mode == "certified" and spec.tau_max is not None and not poly.sector.inversion.tracking
            and bool(scaled_coordinates(poly)))


def scaled_coordinates(poly: Polytope, which: str | None = None) -> tuple[int, ...]:
    """The bounded state coordinates that the gain or the offset of (9) depends on (``"velocities"``: only
    the velocities among them).

    Parameters
    ----------
    poly : Polytope
        Its box and the gain G and offset o of (9) in the error coordinates.
    which : {"velocities", "all"}, optional
        Which of the coordinates G or o depends on are scaled (default :data:`SCALED`).

    Returns
    -------
    tuple of int
        Their indices in the box, in order.
    """
    sm = poly.sector
    inv, e = sm.inversion, sm.inversion.variables
    G, O = inv.to_e(inv.gain), inv.to_e(inv.offset)
    first = inv.n if (which or SCALED) == "velocities" else 0
    return tuple(k for k, _ in sm.box.half_widths()
                 if k >= first and (ca.depends_on(G, e[k]) or ca.depends_on(O, e[k])))


def torque_box_at(poly: Polytope, s: float, scaled: Sequence[int] | None = None) -> TorqueBox:
    """:math:`B_s`: the half-widths :math:`b_k = \\min(-lo_k, hi_k)` of ``scaled`` (default
    :func:`scaled_coordinates`) times s, the other coordinates as in the box; G and o enclosed over it.

    Parameters
    ----------
    poly : Polytope
        The polytope whose box :math:`B_s` is taken in.
    s : float
        The scale, in (0, 1).
    scaled : sequence of int, optional
        The coordinates to scale (default :func:`scaled_coordinates`).

    Returns
    -------
    TorqueBox
        :math:`B_s` (symmetric intervals on the scaled coordinates) with G and o enclosed over it.

    Raises
    ------
    BoxError
        s is not in (0, 1), or :math:`B_s` is not inside the box (:func:`enclose`).
    """
    if not 0.0 < s < 1.0:
        raise BoxError(f"torque box scale s = {s!r} must be in (0, 1)")
    box = poly.sector.box
    scaled = tuple(scaled_coordinates(poly) if scaled is None else scaled)
    lo, hi = list(box.lower), list(box.upper)
    for k in scaled:
        c = s * min(-lo[k], hi[k])
        lo[k], hi[k] = -c, c
    return enclose(poly, Box(box.names, tuple(lo), tuple(hi), box.n_state), s, scaled)


def enclose(poly: Polytope, tbox: Box, s: float, scaled: Sequence[int]) -> TorqueBox:
    """The torque box ``tbox`` with the gain and offset of (9) enclosed over it.

    Parameters
    ----------
    poly : Polytope
        Its sector model, whose map (9) is enclosed.
    tbox : Box
        The torque box, inside the sector model's box.
    s : float
        The scale that gave it (recorded).
    scaled : sequence of int
        The coordinates that were scaled (recorded).

    Returns
    -------
    TorqueBox
        The box with the outward-rounded enclosures of G (m, m) and o (m,) over it
        (:func:`~lmict.symbolic.sector.bounds.bound_input_map`).

    Raises
    ------
    BoxError
        ``tbox`` is not inside the sector model's box.
    """
    tb = TorqueBox(float(s), tbox, tuple(scaled), *(np.zeros(0),) * 4)
    if not tb.within(poly.sector.box):
        raise BoxError(f"the torque box {tbox} is not inside the box {poly.sector.box}")
    glo, ghi, olo, ohi = bound_input_map(poly.sector, tbox)
    return TorqueBox(float(s), tbox, tuple(scaled), glo, ghi, olo, ohi)


def torque_mu(tb: TorqueBox, spec: DesignSpec) -> tuple[tuple[float, ...], str]:
    """:math:`\\mu(s)` over the torque box (a user mu can only lower it), and how it was obtained.

    Parameters
    ----------
    tb : TorqueBox
        The torque box and its enclosures of G and o.
    spec : DesignSpec
        Its tau_max (N or N m per actuated row) and a given mu.

    Returns
    -------
    mu : tuple of float
        :math:`\\mu(s)` for every input, or the user's mu when it is lower.
    text : str
        How it was obtained, with the torque box.

    Raises
    ------
    InfeasibleDesignError
        tau_max does not cover the offset of (9) over the torque box.
    """
    mu, text = mu_bound(tb.gain_lower, tb.gain_upper, tb.offset_lower, tb.offset_upper, spec.tau_max,
                        "the torque box")
    where = f"over the torque box (s = {tb.scale:g}: {tb.describe()}): "
    if spec.mu is not None and spec.mu < mu[0]:
        return (spec.mu,) * len(mu), f"user mu = {spec.mu} (below the certified {mu[0]:.6g} {where}{text})"
    return mu, where + text


@dataclass
class TorqueSearch:
    """What :func:`search` found: the largest certified s (None: none), its torque box, mu and the run of its
    design, the smallest failing s, the number of candidates tried and the time."""

    s: float | None = None
    box: TorqueBox | None = None
    mu: tuple[float, ...] | None = None
    mu_text: str = ""
    run: Any = None
    failed_s: float = 1.0
    tried: int = 0
    solves: int = 0
    seconds: float = 0.0

    def how(self) -> str:
        """How the search went, for the notes.

        Returns
        -------
        str
            ``bisection of s on the certificate, N candidates (M solved), T s``.
        """
        return (f"bisection of s on the certificate, {self.tried} candidate{'s' if self.tried != 1 else ''} "
                f"({self.solves} solved), {self.seconds:.1f} s")

    def note(self) -> str:
        """The outcome in one sentence (the design's note and the infeasibility message).

        Returns
        -------
        str
            The largest certified s and its torque box, or that none certified.
        """
        if self.s is None:
            return (f"no torque box certifies either (the velocities' half-widths scaled by s down to "
                    f"{self.failed_s:g}; {self.how()})")
        return (f"|tau| <= tau_max is proved over the torque box s = {self.s:g} ({self.box.describe()}; the "
                f"ellipsoid lies inside it), the largest certified s found ({self.how()}; s = {self.failed_s:g} "
                "failed)")


def search(poly: Polytope, spec: DesignSpec, f: Any, *, steps: int = STEPS, seconds: float = SECONDS,
           which: str | None = None) -> TorqueSearch:
    """The largest s in (0, 1) whose torque box certifies, by bisection (s = 1, the box, is known to fail).

    Each candidate: :math:`B_s` (:func:`torque_box_at`), :math:`\\mu(s)` (:func:`torque_mu`; an offset not
    covered fails without a solve) and one design as :func:`~lmict.symbolic.design.synthesis.synthesize` solves it (the
    margin loop and the exact re-check of every LMI, the ellipsoid-in-box rows on :math:`B_s`).  The
    candidates are dyadic (s = 1/2, 1/4 or 3/4, ...), so the search is deterministic; at most ``steps``
    candidates, none started after ``seconds``.

    Parameters
    ----------
    poly : Polytope
        The polytope of the design (its box leaves the offset of (9) uncovered).
    spec : DesignSpec
        The design's spec (tau_max, mode, margins).
    f : Formulation
        The relaxation and premises the designs are solved with.
    steps : int
        At most this many candidates (default :data:`STEPS`).
    seconds : float
        None started after this many seconds (default :data:`SECONDS`).
    which : {"velocities", "all"}, optional
        The coordinates to scale (default :data:`SCALED`).

    Returns
    -------
    TorqueSearch
        The largest certified s with its torque box, mu and verified run (s None: none certified), the smallest
        failing s, the candidates tried and solved, and the time.
    """
    t0 = time.perf_counter()
    scaled = scaled_coordinates(poly, which)
    out = TorqueSearch()
    lo, hi = 0.0, 1.0
    while out.tried < steps and time.perf_counter() - t0 < seconds:
        mid = 0.5 * (lo + hi)
        out.tried += 1
        ok = False
        try:
            tb = torque_box_at(poly, mid, scaled)
            mu, text = torque_mu(tb, spec)
            out.solves += 1
            run = solve_verified(poly, spec, mu, tb.half_widths(), f)
            ok = run.verified
        except LmictError as err:        # the offset not covered, or a map not bounded over B_s
            log.info("torque box s = %g refused: %s", mid, err)
        if ok:
            lo = out.s = mid
            out.box, out.mu, out.mu_text, out.run = tb, mu, text, run
        else:
            hi = out.failed_s = mid
    out.seconds = time.perf_counter() - t0
    return out


__all__ = ["SCALED", "SECONDS", "STEPS", "TorqueBox", "TorqueSearch", "applies", "enclose", "scaled_coordinates",
           "search", "torque_box_at", "torque_mu"]
