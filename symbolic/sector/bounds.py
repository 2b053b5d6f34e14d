"""Stage 3b: rigorous bounds over the box, Table 2 of the paper made general.

Each :math:`z_j` gets an outward-rounded enclosure :math:`[z_j^0, z_j^1]` by interval arithmetic with
subdivision (:mod:`lmict.symbolic.intervals.enclosure`).  The same machinery encloses the input map of (9),
:math:`\\tau = G(\\bar e)u + o(\\bar e)`, :math:`\\det M_{22}` and :math:`\\det G` over the box.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import CouplingSingularError, IntervalDomainError, UnboundedNonlinearityError
from ..intervals.enclosure import Enclosure, enclose, enclose_quotient
from ..problem.box import Box
from ..text.matrices import format_matrix
from .errorbudget import entry_errors
from .nonlinearity import Nonlinearity
from .sectormodel import SectorModel

log = logging.getLogger(__name__)

#: relative tolerance (over the attained range) of the enclosures of the scheduling variables z_j: their
#: width sets the size of the polytope, so they are made tight
REL_TOL = 1e-5
#: ... and of the input map of (9) and the determinants (they enter mu and a sign test)
MAP_REL_TOL = 1e-4
#: slack relative to the magnitude (z_j and the map of (9) to 1e-6 of their size)
MAG_TOL = 1e-6
MAP_MAG_TOL = 1e-5
#: the map of (9) gets a smaller budget: where it is spent mu comes out slightly smaller than the tightest
#: bound would give (never larger than is safe)
MAP_MAX_BOXES = 8_000
#: budget of sub-boxes per enclosure (when it is spent the bound is rigorous but looser than the tolerance;
#: the over-estimate is reported with the bound)
MAX_BOXES = 40_000


@dataclass(frozen=True)
class ScalarBound:
    """A rigorous enclosure [lower, upper] of a scalar function over the box, with an attained inner range."""

    name: str
    expression: str
    lower: float
    upper: float
    inner_lower: float
    inner_upper: float

    @classmethod
    def of(cls, name: str, expression: str, enc: Enclosure) -> ScalarBound:
        """The bound of an enclosure.

        Parameters
        ----------
        name : str
            What is bounded (``z1``, ``det M22``).
        expression : str
            Its display text.
        enc : Enclosure
            The rigorous enclosure and its attained inner range.

        Returns
        -------
        ScalarBound
            The four numbers of ``enc`` with the name and text.
        """
        return cls(name, expression, enc.lower, enc.upper, enc.inner_lower, enc.inner_upper)

    @property
    def overestimate(self) -> float:
        """Relative excess width of the enclosure over the inner range."""
        inner = self.inner_upper - self.inner_lower
        return (self.upper - self.lower) / inner - 1.0 if inner > 0 else 0.0

    def to_dict(self) -> dict:
        """The JSON form, as design files store it.

        Returns
        -------
        dict
            Every field by name.
        """
        return {"name": self.name, "expression": self.expression, "lower": self.lower, "upper": self.upper,
                "inner_lower": self.inner_lower, "inner_upper": self.inner_upper}


@dataclass(frozen=True, eq=False)
class SectorBounds:
    """Enclosures over the box: every z_j, the input map of (9) and det M22."""

    z: tuple[ScalarBound, ...]
    gain_lower: np.ndarray
    gain_upper: np.ndarray
    offset_lower: np.ndarray
    offset_upper: np.ndarray
    det_M22: ScalarBound
    #: rigorous bounds of |Delta A|, |Delta B| per entry (:mod:`lmict.symbolic.sector.errorbudget`)
    entry_error_A: np.ndarray | None = None
    entry_error_B: np.ndarray | None = None
    #: how far the implemented z_t may be from the exact one
    z_error: tuple[float, ...] = ()

    def __str__(self) -> str:
        return self.describe()

    def describe(self, heading: str = "Nonlinearities z_j", expressions: Sequence[str] | None = None) -> str:
        """The printout: ``heading``, each z_j (as ``expressions`` writes it, else its stored text) with its
        enclosure, the bounds of (9) and det M22.

        Parameters
        ----------
        heading : str, optional
            What the nonlinearities are, e.g. ``Nonlinearities of 'arm2'``.
        expressions : sequence of str, optional
            One display text per z_j (:func:`lmict.symbolic.text.matrices.nonlinearity_texts`).

        Returns
        -------
        str
            The lines of the printout.
        """
        texts = [b.expression for b in self.z] if expressions is None else list(expressions)
        out = [f"{heading}: rigorous enclosure [lower, upper] over the box, attained [inner]"]
        for b, t in zip(self.z, texts, strict=True):
            out.append(f"  {b.name} = {t}\n      in [{b.lower:.10g}, {b.upper:.10g}]"
                       f"   attained [{b.inner_lower:.10g}, {b.inner_upper:.10g}]")
        out.append(format_matrix("gain of (9), lower", self.gain_lower, 8))
        out.append(format_matrix("gain of (9), upper", self.gain_upper, 8))
        out.append(format_matrix("offset of (9), lower", self.offset_lower[:, None], 8))
        out.append(format_matrix("offset of (9), upper", self.offset_upper[:, None], 8))
        out.append(f"det M22 in [{self.det_M22.lower:.8g}, {self.det_M22.upper:.8g}]")
        if self.entry_error_A is not None:
            out.append(f"error budget covered by the LMI shift: max |Delta A| {float(self.entry_error_A.max()):.2e}, "
                       f"max |Delta B| {float(self.entry_error_B.max()):.2e}, max z perturbation "
                       f"{max(self.z_error, default=0.0):.2e}")
        return "\n".join(out)


def enclose_nonlinearity(nl: Nonlinearity, e: ca.SX, lower, upper) -> Enclosure:
    """The rigorous enclosure of one z_j over a box, to :data:`REL_TOL` (:data:`MAX_BOXES` sub-boxes at most).

    A quotient is enclosed as num / e_var (the exact z, its removable singularity bounded by the mean-value
    theorem, :func:`~lmict.symbolic.intervals.enclosure.enclose_quotient`), anything else as ``expr``.

    Parameters
    ----------
    nl : Nonlinearity
        The nonlinearity.
    e : casadi.SX
        The variables it depends on (the error state, and the reference when tracking).
    lower, upper : sequence of float
        The box, one bound per entry of ``e``.

    Returns
    -------
    Enclosure
        [lower, upper] containing z over the box, and the attained inner range.

    Raises
    ------
    IntervalDomainError
        z is unbounded or undefined somewhere in the box (from the enclosure).
    """
    if nl.numerator is not None and nl.var is not None:
        return enclose_quotient(nl.numerator, e, nl.var, lower, upper, rel_tol=REL_TOL, max_boxes=MAX_BOXES,
                                mag_tol=MAG_TOL)
    return enclose(nl.expr, e, lower, upper, rel_tol=REL_TOL, max_boxes=MAX_BOXES, mag_tol=MAG_TOL)


def _failing_faces(nl: Nonlinearity, e: ca.SX, box: Box) -> list[str]:
    """Faces towards which z blows up: half-segments [lo_k, 0] or [0, hi_k] of one coordinate, the
    others held at 0, over which no finite enclosure exists."""
    faces = []
    n = len(box.names)
    for k, (nm, lo, hi) in enumerate(zip(box.names, box.lower, box.upper, strict=True)):
        for side, a, b in (("lower", lo, 0.0), ("upper", 0.0, hi)):
            if not math.isfinite(a if side == "lower" else b):
                continue
            flo, fhi = [0.0] * n, [0.0] * n
            flo[k], fhi[k] = a, b
            try:
                enclose_nonlinearity(nl, e, flo, fhi)
            except IntervalDomainError:
                faces.append(f"{nm} = {a if side == 'lower' else b:g} ({side} face)")
    return faces


def _scalar(name: str, expr: ca.SX, e: ca.SX, box: Box) -> ScalarBound:
    try:
        enc = enclose(expr, e, box.lower, box.upper, rel_tol=MAP_REL_TOL, max_boxes=MAP_MAX_BOXES,
                      mag_tol=MAP_MAG_TOL)
    except IntervalDomainError as err:
        raise UnboundedNonlinearityError(f"{name} = {expr} has no finite bound over the box {box}: {err}") from None
    if not (math.isfinite(enc.lower) and math.isfinite(enc.upper)):
        raise UnboundedNonlinearityError(f"{name} = {expr} overflows over the box {box} (enclosure [{enc.lower}, "
                                         f"{enc.upper}]); use a box of physically meaningful size")
    return ScalarBound.of(name, str(expr), enc)


def bound_sector(sector: SectorModel) -> SectorBounds:
    """Rigorous enclosures of every z_j, the gain and offset of (9) and det M22 over ``sector.box``.

    Parameters
    ----------
    sector : SectorModel
        The exact sector model; its box is where the bounds hold.

    Returns
    -------
    SectorBounds
        The enclosures, and the error budget of :func:`lmict.symbolic.sector.errorbudget.entry_errors`.

    Raises
    ------
    UnboundedNonlinearityError
        A z_j (or an entry of (9)) is unbounded or undefined over the box; the message names the face.
    CouplingSingularError
        det M22 (or det of the gain of (9)) can vanish in the box.
    """
    inv, box, e = sector.inversion, sector.box, sector.inversion.variables
    M22e = inv.to_e(inv.M22)
    det = ca.det(M22e) if M22e.size1() > 1 else M22e
    _require_bounded(sector, det)
    detb = _scalar("det M22", det, e, box)
    if detb.lower <= 0.0 <= detb.upper:
        raise CouplingSingularError(
            f"det M22 of {inv.plant.name!r} encloses 0 over the box {box} (det M22 in [{detb.lower:.3g}, "
            f"{detb.upper:.3g}], attained [{detb.inner_lower:.3g}, {detb.inner_upper:.3g}]): (9) cannot be formed "
            f"there. {_singular_point(det, e, box)}Choose other commanded coordinates or a smaller box.")
    zb = []
    for j, nl in enumerate(sector.z):
        try:
            enc = enclose_nonlinearity(nl, e, box.lower, box.upper)
        except IntervalDomainError as err:
            faces = _failing_faces(nl, e, box)
            where = f" It blows up on the face(s) {', '.join(faces)}." if faces else ""
            raise UnboundedNonlinearityError(
                f"nonlinearity {nl.name} = {sector.z_texts[j]} is unbounded or undefined over the box {box}.{where} "
                f"({err}) Shrink the box or bound the coordinate it depends on.") from None
        if not (math.isfinite(enc.lower) and math.isfinite(enc.upper)):
            raise UnboundedNonlinearityError(f"nonlinearity {nl.name} = {sector.z_texts[j]} overflows over the box "
                                             f"{box}; use a box of physically meaningful size")
        zb.append(ScalarBound.of(nl.name, nl.label, enc))
    glo, ghi, olo, ohi = bound_input_map(sector, box)
    G = inv.to_e(inv.gain)
    m = inv.m
    gdet = _scalar("det gain", ca.det(G) if m > 1 else G, e, box)
    if gdet.lower <= 0.0 <= gdet.upper:
        raise CouplingSingularError(
            f"the gain M12 M22^-1 M21 - M11 of (9) for {inv.plant.name!r} can be singular in the box {box} "
            f"(det in [{gdet.lower:.3g}, {gdet.upper:.3g}]): u cannot be recovered from tau there. "
            "Choose another split or a smaller box.")
    eA, eB, eps = entry_errors(sector, zb)
    return SectorBounds(tuple(zb), glo, ghi, olo, ohi, detb, eA, eB, eps)


def bound_input_map(sector: SectorModel, box: Box) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rigorous elementwise enclosures of the gain G and the offset o of (9), :math:`\\tau = G(\\bar e)u +
    o(\\bar e)`, over ``box`` (the sector model's box, or a sub-box of it such as a torque box): the lower and
    upper bounds of G (m x m) and of o (m).

    Parameters
    ----------
    sector : SectorModel
        The sector model whose inversion gives G and o.
    box : Box
        The box (in the inversion's variable order) the bounds hold on.

    Returns
    -------
    tuple of ndarray
        Lower and upper bounds of G, (m, m) each, then of o, (m,) each.

    Raises
    ------
    UnboundedNonlinearityError
        An entry has no finite bound over ``box``.
    """
    inv, e = sector.inversion, sector.inversion.variables
    G = inv.to_e(inv.gain)
    O = inv.to_e(inv.offset)
    m = inv.m
    glo, ghi = np.zeros((m, m)), np.zeros((m, m))
    for i, j in itertools.product(range(m), range(m)):
        b = _scalar(f"gain[{i},{j}]", G[i, j], e, box)
        glo[i, j], ghi[i, j] = b.lower, b.upper
    olo, ohi = np.zeros(m), np.zeros(m)
    for i in range(m):
        b = _scalar(f"offset[{i}]", O[i], e, box)
        olo[i], ohi[i] = b.lower, b.upper
    return glo, ghi, olo, ohi


def _require_bounded(sector: SectorModel, det: ca.SX) -> None:
    """Refuse, naming them, the coordinates the box leaves unbounded while the model depends on them.

    Raises
    ------
    UnboundedNonlinearityError
        det M22, the input map of (9) or a z_j depends on a coordinate without a (finite) box entry; the
        message names every such coordinate, what depends on it, and how to give its range.
    """
    inv, box, e = sector.inversion, sector.box, sector.inversion.variables
    free = [k for k in range(len(box.names)) if not (math.isfinite(box.lower[k]) and math.isfinite(box.upper[k]))]
    if not free:
        return
    G, O = inv.to_e(inv.gain), inv.to_e(inv.offset)
    parts: list[tuple[str, ca.SX]] = [("det M22", det), *((nl.name, nl.exact) for nl in sector.z),
                                      ("the gain of (9)", G), ("the offset of (9)", O)]
    uses = {k: [name for name, ex in parts if ca.depends_on(ex, e[k])] for k in free}
    uses = {k: v for k, v in uses.items() if v}
    if not uses:
        return
    names = [box.names[k] for k in uses]
    what = "; ".join(f"{box.names[k]} (in {', '.join(v)})" for k, v in uses.items())
    cli = " ".join(f"--box {n}:HALF" for n in names)
    api = ", ".join(f"{n!r}: HALF" for n in names)
    raise UnboundedNonlinearityError(
        f"the box of {inv.plant.name!r} leaves {', '.join(names)} unbounded (no box entry), but the model depends "
        f"on {'it' if len(names) == 1 else 'them'}: {what}. lmict encloses M22, the map (9) and every z_j "
        "rigorously over a finite box only, and the sector model, hence the certificate, holds only inside it "
        f"(bounded terms such as cos too: their vertices come from the range of the coordinate). Give "
        f"{'its' if len(names) == 1 else 'each'} range: on the command line {cli} (HALF the half-width in the "
        f"coordinate's unit, or NAME:LO:HI), in the API DesignProblem(plant, split, box={{{api}, ...}})")


def _singular_point(det: ca.SX, e: ca.SX, box: Box) -> str:
    rng = np.random.default_rng(0)
    pts = box.sample(rng, 4000)
    f = ca.Function("det", [e], [det]).map(pts.shape[0])
    v = np.array(f(pts.T), dtype=float).ravel()
    k = int(np.nanargmin(np.abs(v)))
    return f"Smallest |det M22| sampled: {v[k]:.3g} at ebar = {np.round(pts[k], 5).tolist()}. "
