"""The short verdict ``lmict design`` prints first: what was proved, how large the region is, how fast to sample.

:func:`verdict` formats, in a dozen lines, what a newcomer needs before the matrices: certified or not,
the decay rate :math:`\\alpha`, the input bound :math:`\\mu`, the size of the certified region
:math:`\\{\\bar e^TP\\bar e \\le 1\\}`, the size of the gains, the proved floating-point bound of the law and the
largest certified sample period :math:`h^*` (the sampled-data certificate of
:mod:`lmict.symbolic.sampled.emulation`), with a warning and what to change when :math:`h^*` is below a practical
period (:data:`PRACTICAL_PERIOD`).  The numbers are those of the design (and of the file ``--json``
writes): :func:`region` computes the per-coordinate half-widths from P.

Per coordinate k the region has two sizes, and they differ by orders of magnitude for a thin ellipsoid:
the **slice** along the axis, :math:`1/\\sqrt{P_{kk}}` (how far the state may start on that axis with every
other coordinate 0), and the **projection** onto it, :math:`\\sqrt{(P^{-1})_{kk}}` (how far any certified
state reaches along it; what a drawing of the ellipsoid's shadow shows).
"""

from __future__ import annotations

import logging
import math
import textwrap
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import VerdictError
from ..model.equilibrium import holding_torque

log = logging.getLogger(__name__)

#: a sample period below this [s] is not practical for a controller on a microcontroller (the warning's threshold)
PRACTICAL_PERIOD = 100e-6


@dataclass(frozen=True)
class Region:
    """The size of the ellipsoid :math:`\\{\\bar e^TP\\bar e \\le 1\\}`.

    Attributes
    ----------
    names
        The error-state coordinates, in P's order.
    slice
        :math:`1/\\sqrt{P_{kk}}`: the half-width of the ellipsoid's slice along axis k.
    projection
        :math:`\\sqrt{(P^{-1})_{kk}}`: the half-width of its projection onto axis k.
    volume
        Its volume in :math:`\\mathbb{R}^{2n}`: :math:`\\pi^{d/2}/\\Gamma(d/2 + 1)/\\sqrt{\\det P}`, d = 2n.
    """

    names: tuple[str, ...]
    slice: tuple[float, ...]
    projection: tuple[float, ...]
    volume: float


def region(P: np.ndarray, names: tuple[str, ...]) -> Region:
    """The slice and projection half-widths and the volume of :math:`\\{\\bar e^TP\\bar e \\le 1\\}`.

    Parameters
    ----------
    P
        The Lyapunov matrix (symmetric positive definite, d x d).
    names
        The d coordinate names.

    Returns
    -------
    Region
        Its sizes (floating point: a description of the certified set, not a claim).

    Raises
    ------
    VerdictError
        P is not square, does not match the names, or is not positive definite.
    """
    P = np.asarray(P, float)
    d = len(names)
    if P.shape != (d, d):
        raise VerdictError(f"P has shape {P.shape}; expected ({d}, {d}) for the coordinates {list(names)}")
    sign, logdet = np.linalg.slogdet(P)
    if not (sign > 0 and np.all(np.diag(P) > 0)):
        raise VerdictError("P is not positive definite: the design has no ellipsoid")
    Pinv = np.linalg.inv(P)
    log_unit_ball = 0.5 * d * math.log(math.pi) - math.lgamma(0.5 * d + 1.0)
    return Region(tuple(names), tuple(float(1.0 / math.sqrt(P[k, k])) for k in range(d)),
                  tuple(float(math.sqrt(max(Pinv[k, k], 0.0))) for k in range(d)),
                  float(math.exp(log_unit_ball - 0.5 * logdet)))


def gain_size(F: tuple[np.ndarray, ...]) -> tuple[float, float]:
    """The gains' size: the largest :math:`|F_{i,jk}|` entry and the largest spectral norm
    :math:`\\|F_i\\|_2` over the r gains.

    Parameters
    ----------
    F : tuple of (m, n) ndarray
        The r PDC gains :math:`F_i`.

    Returns
    -------
    entry : float
        :math:`\\max_{i,j,k} |F_{i,jk}|` (0 without gains).
    norm : float
        :math:`\\max_i \\|F_i\\|_2` (0 without gains).
    """
    if not F:
        return 0.0, 0.0
    return (max(float(np.max(np.abs(Fi))) for Fi in F), max(float(np.linalg.norm(Fi, 2)) for Fi in F))


def _seconds(h: float) -> str:
    """A period in s with a readable unit beside it: ``1.702e-03 s (1.702 ms)``."""
    if h <= 0:
        return "0 s"
    for scale, unit in ((1.0, "s"), (1e-3, "ms"), (1e-6, "us"), (1e-9, "ns")):
        if h >= scale or unit == "ns":
            return f"{h:.4g} s" if unit == "s" else f"{h:.4e} s ({h / scale:.4g} {unit})"
    return f"{h:.4e} s"


def _remedies(design: Any) -> str:
    """What to change for a larger h*, without naming an option already in use.

    h* grows roughly as alpha over the square of the loop's gain (the sampled bound's leading term), so the
    remedy is smaller gains; a smaller alpha alone shrinks h*, but lets a smaller-gain design certify."""
    s = design.spec
    out = []
    if s.objective != "gains":
        out.append("smaller gains with --objective gains (with a smaller --alpha than "
                   f"{s.alpha:g} if that is then not certified)")
    else:
        out.append(f"a smaller --alpha than {s.alpha:g} with the smaller gains --objective gains then finds")
    out.append("a smaller --box (the gains and Jacobians over it shrink)")
    if s.tau_max is not None:
        out.append("a smaller --tau-max (it bounds mu and so the gains)")
    return "; ".join(out)


def _torque_unit(design: Any) -> str:
    """The unit of tau when every actuated row has the same one (else "")."""
    inv = design.polytope.sector.inversion
    units = {inv.plant.units.force(inv.plant.names[r]) for r in inv.rows_a}
    return units.pop() if len(units) == 1 else ""


def _headline(design: Any) -> list[str]:
    """Certified or not, in which mode, and (when not) which claims fail."""
    c, s, p = design.certificate, design.spec, design.polytope.sector.inversion.plant
    ok = bool(c.certified)
    out = [f"Verdict for {p.name!r}: {'CERTIFIED' if ok else 'NOT CERTIFIED'} ({s.mode} mode"
           + (", every check re-done in exact arithmetic after the solver returned)" if ok else
              (": the paper's LMI problem and bounds, not a certificate" if s.mode == "paper" else "")
              + "; nothing below is guaranteed)")]
    if not ok:
        failed = [what for what, bad in (
            ("the LMIs", not c.verified), ("the ellipsoid inside the box", not c.ellipsoid_in_box),
            ("|tau| <= tau_max", c.input_limit_asked and not c.input_limit_guaranteed),
            ("x0 inside the ellipsoid", c.x0_level is not None and c.x0_level > 1.0),
            ("the law's rounding", c.rounding is not None and not c.rounding.ok)) if bad]
        out.append(f"  fails: {', '.join(failed) or 'see the notes'}"
                   + "".join(f"; {t}" for t in c.notes))
    return out


def _input_lines(design: Any, tu: str) -> list[str]:
    """alpha, mu and the actuator limit; the torque box when the torque claim is proved over one."""
    c, s = design.certificate, design.spec
    mu = ("none: the torque is bounded by LMIs (torque_claim 'lmi')" if s.torque_claim == "lmi" else
          "none" if design.mu is None else ", ".join(f"{m:.6g}" for m in design.mu))
    if c.input_limit_asked:
        lims = ", ".join(f"{t:g}" for t in s.tau_limits(design.polytope.B[0].shape[1]))
        limit = (f" (|tau| <= tau_max = {lims}{' ' + tu if tu else ''} "
                 f"{'proved' if c.input_limit_guaranteed else 'NOT proved'}"
                 f"{' over the torque box below' if c.torque_box is not None else ''})")
    else:
        limit = " (no actuator limit asked for: tau is not bounded)"
    out = [f"  decay rate alpha = {s.alpha:g} 1/s; input bound mu = {mu}{limit}"]
    tb = c.torque_box
    if tb is not None:
        scaled = ", ".join(tb.box.names[k] for k in tb.scaled)
        out.append(f"  |tau| <= tau_max {'proved' if c.input_limit_guaranteed else 'NOT proved'} over the torque box "
                   f"{tb.describe(design.polytope.sector.inversion.plant.units)} (the ellipsoid lies inside it; the "
                   f"box's half-widths of {scaled} times s = {tb.scale:g}: over the whole box the offset of (9) alone "
                   "exceeds tau_max)")
    return out


def _equilibrium_lines(design: Any, tu: str) -> list[str]:
    """The equilibrium the design is about and its holding torque (none for q* = 0)."""
    p = design.polytope.sector.inversion.plant
    if not p.equilibrium:
        return []
    at = ", ".join(f"{nm} = {t}" for nm, t in zip(p.names, p.equilibrium_text, strict=True))
    hold = ", ".join(f"{t:.6g}" for t in holding_torque(p))
    return [f"  about the equilibrium {at} (proved one: the unactuated rows of N(q*, 0) are exactly 0); "
            f"e = x* - x; holding torque tau* = {hold}{' ' + tu if tu else ''}, included in |tau| above"]


def _region_lines(design: Any) -> list[str]:
    """The ellipsoid's volume and, per coordinate, its slice and projection half-widths beside the box."""
    inv, units = design.polytope.sector.inversion, design.polytope.sector.inversion.plant.units
    n = design.P.shape[0]
    names = tuple(inv.state_names[:n]) if len(inv.state_names) >= n else tuple(design.polytope.sector.box.names[:n])
    try:
        reg = region(design.P, names)
    except VerdictError as err:
        return [f"  region: none ({err})"]
    box = design.polytope.sector.box
    out = [f"  region e'Pe <= 1 ({n}-dimensional ellipsoid, volume {reg.volume:.4g}); half-widths:"]
    labels = [f"{nm} [{units.of(nm)}]" if units.of(nm) else nm for nm in names]
    w = max(len("coordinate"), *(len(lb) for lb in labels))
    out.append(f"    {'coordinate':{w}s}  {'slice 1/sqrt(P_kk)':>18s}  {'projection sqrt((P^-1)_kk)':>26s}  box")
    for k, lb in enumerate(labels):
        lo, hi = box.lower[k], box.upper[k]
        bx = f"[{lo:g}, {hi:g}]" if (math.isfinite(lo) or math.isfinite(hi)) else "unbounded"
        out.append(f"    {lb:{w}s}  {reg.slice[k]:>18.4g}  {reg.projection[k]:>26.4g}  {bx}")
    out.append("    (a start on one axis is certified up to its slice; the projection is how far the certified "
               "set reaches,\n     what the ellipse figures draw)" if design.certificate.certified else
               "    (the sizes of the ellipsoid the solver found; as the design is NOT certified, no start in "
               "it is guaranteed)")
    return out


def _solution_lines(design: Any, tu: str) -> list[str]:
    """The LMIs solved, the size of the gains and the proved floating-point bound of the law."""
    f = design.formulation
    out = [f"  LMIs: {design.n_lmis} of sizes {sorted(set(design.lmi_sizes))} over r = {design.polytope.r} vertices"
           + (f" ({f.kind} relaxation)" if f is not None else "")
           + (f", solved in {design.solve_time:.3g} s" if design.solve_time > 0 else "")]
    entry, norm = gain_size(design.F)
    out.append(f"  gains: {len(design.F)} of size {design.F[0].shape[0]}x{design.F[0].shape[1]}" if design.F
               else "  gains: none")
    if design.F:
        out[-1] += f", max |entry| = {entry:.4g}, max ||F_i||_2 = {norm:.4g}"
    r = design.certificate.rounding
    if r is None:
        out.append("  floating point: not analysed")
    elif r.tau is None:
        out.append(f"  floating point: NOT bounded ({r.reason})")
    else:
        taus = ", ".join(f"{t:.3g}" for t in r.tau)
        out.append(f"  floating point (proved over the box): |tau - tau_exact| <= {taus}{' ' + tu if tu else ''}, "
                   f"|V - V_exact| <= {r.V:.3g}" + ("" if r.ok else f": NOT within budget ({r.reason})"))
    return out


def _sampled_lines(design: Any, sampled: Any, sampled_note: str) -> list[str]:
    """h*, the claim at the asked period, and the warning with its remedies when h* is not practical."""
    if sampled is None:
        return [f"  sampled data: no certificate{' (' + sampled_note + ')' if sampled_note else ''}"]
    if hasattr(sampled, "verdict_lines"):        # gains designed for the period (lmict.symbolic.sampled.synthesis)
        return list(sampled.verdict_lines())
    out = [f"  sampled data (zero-order hold, emulation bound): largest certified sample period "
           f"h* = {_seconds(sampled.h_star)}"]
    if sampled.h is not None:
        at = f"at h = {sampled.h * 1e3:.4g} ms"
        if sampled.certified:
            out.append(f"    {at}: CERTIFIED (V(t_k+1) <= {sampled._contraction()} V(t_k), the ellipsoid invariant "
                       "between samples)")
        else:
            g = (f"gamma(h) <= {sampled.gamma:.6g} is not < 1" if math.isfinite(sampled.gamma)
                 else "gamma(h) is not bounded below 1")
            out.append(f"    {at}: NOT certified ({g}); certified for h <= h*")
    if sampled.h_star < PRACTICAL_PERIOD:
        out.append(textwrap.fill(
            f"WARNING: h* = {_seconds(sampled.h_star)} is below a practical period ({PRACTICAL_PERIOD * 1e6:g} us): "
            "the certificate holds only for a controller sampled at least that fast. For a larger h*: "
            f"{_remedies(design)}. h* is a lower bound (emulation); 'lmict verify --sample-period H' simulates "
            "the sampled loop (a sample, not a proof).", width=110, initial_indent="  ", subsequent_indent="    "))
    return out


def verdict(design: Any, sampled: Any = None, *, sampled_note: str = "") -> str:
    """The short verdict of a design, the first block ``lmict design`` prints.

    In order: the headline (certified or not, the failing claims), alpha, mu and the actuator limit (and the
    torque box), the equilibrium, the certified region, the LMIs, the gains and the proved rounding, then the
    sampled-data certificate.

    Parameters
    ----------
    design : Design
        A :class:`~lmict.symbolic.design.result.Design`.
    sampled : SampledCertificate, optional
        Its :class:`~lmict.symbolic.sampled.emulation.SampledCertificate` (h* and, if a period was asked, the claim at
        it), or the certificate of gains designed for the period; None when there is none (then ``sampled_note``
        says why).
    sampled_note : str
        Why there is no sampled-data certificate (printed in its place).

    Returns
    -------
    str
        The verdict, one item per line.
    """
    tu = _torque_unit(design)
    return "\n".join([*_headline(design), *_input_lines(design, tu), *_equilibrium_lines(design, tu),
                      *_region_lines(design), *_solution_lines(design, tu),
                      *_sampled_lines(design, sampled, sampled_note)])


def sampled_warning(design: Any, sampled: Any) -> str | None:
    """The one-line h* warning of ``lmict generate`` (None when h* is practical or there is no certificate).

    Parameters
    ----------
    design : Design
        The design (its spec names the remedies that do not repeat an option in use).
    sampled : SampledCertificate or None
        Its sampled-data certificate (:mod:`lmict.symbolic.sampled.emulation`), None when there is none.

    Returns
    -------
    str or None
        One line for stderr: h*, the practical period, and what to change for a larger h*.
    """
    if sampled is None or sampled.h_star >= PRACTICAL_PERIOD:
        return None
    return (f"lmict: warning: the sampled loop is certified only for periods h <= h* = {_seconds(sampled.h_star)} "
            f"(below {PRACTICAL_PERIOD * 1e6:g} us): run the C at least that fast, or redesign for a larger h* "
            f"({_remedies(design)}); 'lmict design' prints the verdict")


__all__ = ["PRACTICAL_PERIOD", "Region", "gain_size", "region", "sampled_warning", "verdict"]
