"""The law as it is computed: its floating-point rounding, proved over the box, in the certificate's budget.

The LMIs (12)-(13) prove :math:`\\dot V \\le -2\\alpha V` for :math:`V = \\bar e^TX^{-1}\\bar e` when the torque is
the exact law :math:`\\tau^*(\\bar e) = G(\\bar e)u^*(\\bar e) + o(\\bar e)` of (9) with the PDC :math:`u^*` of (11).
The machine computes :math:`\\tau = \\tau^* + \\delta` instead.  Here :math:`|\\delta_k| \\le \\Delta_k` is proved
over the whole box by a running error analysis in interval arithmetic of the law's instruction list
(:mod:`lmict.symbolic.machine.rounding`), for the C (lmict's sin and cos, with their proved error) and for the
Python law (CasADi, the C library's sin and cos), against the same instruction list in real arithmetic.

From (9), :math:`\\ddot e_1 = G^{-1}(\\tau - o) = u^* + G^{-1}\\delta`: the rounding enters (10) as the input
:math:`K\\delta` with :math:`K = B(z)G^{-1} = \\partial\\dot{\\bar e}/\\partial\\tau`.  With
:math:`W = \\sqrt V` and :math:`\\|P^{1/2}K\\| \\le \\beta` over the box (from the vertices :math:`B_i`, their error
budget and a rigorous bound of :math:`\\|G^{-1}\\|`, all in exact rational arithmetic),

.. math::  \\dot W \\le -\\alpha W + \\omega, \\qquad \\omega = \\beta\\,\\|\\Delta\\|_2,

so the certified ellipsoid stays invariant when :math:`\\omega < \\alpha`, and
:math:`W(t) \\le e^{-\\alpha t}W(0) + (\\omega/\\alpha)(1 - e^{-\\alpha t})`: the decay claim holds down to the
radius :math:`\\omega/\\alpha` (about 1e-12 for the library plants).  A design is certified only when
:math:`\\omega \\le` :data:`ROUNDING_FRACTION` :math:`\\alpha` and, with an actuator limit,
:math:`\\Delta_k \\le` :data:`TAU_RESERVE` :math:`\\tau_{max,k}` (the room that :func:`~.certificate.certified_mu`
leaves).  Otherwise the design is refused by name (:class:`~.errors.RoundingBoundError`), with the terms of
the law whose rounding is largest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import casadi as ca
import numpy as np

from ..errors import DesignFileError
from .errorrules import _analyse, _mag
from .program import Program, build_program
from .rounding import MAX_BOXES, _grid, _state_bounds, double_precision_bound, round_up_claim

#: the rounding may move sqrt(V) by at most this fraction of alpha (the ultimate radius omega/alpha)
ROUNDING_FRACTION = 1e-4
#: the room left below tau_max for the rounding of tau (relative; see certificate.certified_mu)
TAU_RESERVE = 2.0**-20


def law_program(ctrl, *, check_contract: bool = True) -> Program:
    """The control law ``x -> (tau, V, w)`` as a :class:`~lmict.symbolic.machine.program.Program`: the
    instruction list the C performs.  ``check_contract`` checks the C's contract on non-finite values (a
    concern of the generated code, which refuses a law that could hide an overflow; the rounding analysis
    over the box does not need it).

    Parameters
    ----------
    ctrl : Controller
        A stabilizing law (:class:`lmict.symbolic.design.controller.Controller`): its ``expressions`` (``x``,
        ``tau``, ``V``, ``w``), plant and box.
    check_contract : bool
        Run :meth:`~lmict.symbolic.machine.program.Program.check_nonfinite_contract` on the program.

    Returns
    -------
    Program
        The straight-line program with outputs ``tau`` (one per actuator), ``V`` (one) and ``w`` (the unclamped
        memberships of the PDC law); about an equilibrium its input is the state as reported, ``x* + x``, the
        shift ``x - x*`` its first instructions.

    Raises
    ------
    CodegenError
        From :func:`~lmict.symbolic.machine.program.build_program`, for an operation without a C form in lmict or a
        NaN constant; from :meth:`~lmict.symbolic.machine.program.Program.check_nonfinite_contract` (when
        ``check_contract``), when a non-finite value could escape the law's status.
    """
    ex = ctrl.expressions
    x, outs = ex["x"], [ex["tau"], ex["V"], ex["w"]]
    plant = ctrl.plant
    if plant.equilibrium:
        # about an equilibrium the law takes the state as the robot reports it: x - x* first (x* in double;
        # the rounding analysis encloses its real value, lmict.symbolic.model.equilibrium.offset_constants)
        xr = ca.SX.sym("x", x.numel())
        shift = ca.DM([*plant.equilibrium, *([0.0] * (x.numel() - plant.n))])
        outs = ca.substitute(outs, [x], [xr - shift])
        x = xr
    f = ca.Function("law", [x], outs, ["x"], ["tau", "V", "w"], {"cse": True})
    prog = build_program(f, ("tau", "V", "w"))
    if check_contract:
        prog.check_nonfinite_contract()
    return prog


@dataclass(frozen=True)
class RoundingClaim:
    """What the certificate proves about the floating-point evaluation of the law (module docstring)."""

    #: |tau_k computed - tau_k exact| <= tau[k] anywhere in the box (the C and the Python law)
    tau: tuple[float, ...] | None
    #: |V computed - V exact| <= V (the ellipsoid bit may differ from the exact law's only where |V - 1| <= V)
    V: float | None
    #: beta >= |P^(1/2) K| over the box, K = d(ebar dot)/d tau
    beta: float
    #: omega = beta |Delta|_2, the bound on the rounding's effect on d sqrt(V)/dt
    omega: float
    #: the radius omega / alpha (in sqrt V) that the decay claim holds down to (inf without decay)
    ultimate: float
    boxes: int
    ok: bool
    reason: str = ""

    @property
    def method(self) -> str:
        """How the bounds were proved, in words (quoted by the design file and the report).
        """
        return (f"running error analysis of the law's {self.boxes}-sub-box grid in interval arithmetic, against the "
                "same instructions in real arithmetic (lmict.symbolic.machine.rounding), for the C (lmict's sin and "
                "cos) and the Python law (libm's, to 4 ulps)")

    def to_dict(self) -> dict:
        """The claim as the design file stores it (JSON-ready; :attr:`method` included).

        Returns
        -------
        dict
            ``tau`` (a list, or None when not bounded), ``V``, ``beta``, ``omega``, ``ultimate``, ``boxes``, ``ok``,
            ``reason`` and ``method``.
        """
        return {"tau": None if self.tau is None else list(self.tau), "V": self.V, "beta": self.beta,
                "omega": self.omega, "ultimate": self.ultimate, "boxes": self.boxes, "ok": self.ok,
                "reason": self.reason, "method": self.method}

    def __str__(self) -> str:
        if self.tau is None:
            return f"  floating-point evaluation: NOT bounded ({self.reason})"
        taus = ", ".join(f"{t:.3g}" for t in self.tau)
        return (f"  floating-point evaluation (proved over the box): |tau - tau_exact| <= [{taus}], "
                f"|V - V_exact| <= {self.V:.3g}; sqrt(V) decays at rate alpha down to {self.ultimate:.3g}"
                + ("" if self.ok else f": NOT certified ({self.reason})"))


def _sqrt_up(q: Fraction) -> float:
    """A float >= sqrt(q), q >= 0 rational."""
    if q <= 0:
        return 0.0
    try:
        s = math.sqrt(float(q))
    except OverflowError:
        return math.inf
    if not math.isfinite(s):
        return math.inf
    while Fraction(s) * Fraction(s) < q:
        s = math.nextafter(s, math.inf)
    return s


def _fr(a: np.ndarray) -> list[list[Fraction]]:
    return [[Fraction(float(v)) for v in row] for row in np.atleast_2d(np.asarray(a, float))]


def _quad_trace(B: list[list[Fraction]], P: list[list[Fraction]]) -> Fraction:
    """trace(B' P B) >= |P^(1/2) B|_2^2 (P > 0), exactly."""
    n, m = len(B), len(B[0]) if B else 0
    return sum((B[i][k] * P[i][j] * B[j][k] for k in range(m) for i in range(n) for j in range(n)), Fraction(0))


def _inverse_norm(lo: np.ndarray, hi: np.ndarray) -> float:
    """An upper bound of |G^-1|_2 over every G with lo <= G <= hi entrywise (inf when one may be singular):
    with Y ~ inv(Gc), theta = |I - Y Gc|_F + |Y|_F |R|_F < 1, |G^-1| <= |Y|_F / (1 - theta), exactly."""
    lo, hi = np.atleast_2d(lo), np.atleast_2d(hi)
    m = lo.shape[0]
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return math.inf
    if m == 1:
        a, b = Fraction(float(lo[0, 0])), Fraction(float(hi[0, 0]))
        g = min(abs(a), abs(b)) if (a > 0 or b < 0) else Fraction(0)
        if g == 0:
            return math.inf
        f = float(1 / g)
        return f if Fraction(f) >= 1 / g else math.nextafter(f, math.inf)
    Lq, Hq = _fr(lo), _fr(hi)
    Gc = [[(Lq[i][j] + Hq[i][j]) / 2 for j in range(m)] for i in range(m)]
    R2 = sum(((Hq[i][j] - Lq[i][j]) / 2) ** 2 for i in range(m) for j in range(m))
    try:
        Y = _fr(np.linalg.inv(np.array([[float(v) for v in row] for row in Gc])))
    except np.linalg.LinAlgError:
        return math.inf
    E2 = sum(((1 if i == j else 0) - sum(Y[i][k] * Gc[k][j] for k in range(m))) ** 2
             for i in range(m) for j in range(m))
    Y2 = sum(v * v for row in Y for v in row)
    theta = Fraction(_sqrt_up(E2)) + Fraction(_sqrt_up(Y2)) * Fraction(_sqrt_up(R2))
    if theta >= 1:
        return math.inf
    q = Fraction(_sqrt_up(Y2)) / (1 - theta)
    f = float(q)
    return f if Fraction(f) >= q else math.nextafter(f, math.inf)


def input_effect_bound(design) -> float:
    """beta >= sup |P^(1/2) B(z) G^-1| over the box, from the vertices B_i with their error budget (B(z) is
    their convex combination plus a perturbation) and the enclosure of the gain G of (9).

    Parameters
    ----------
    design : Design
        The certified design (:class:`lmict.symbolic.design.synthesis.Design`): ``P``, ``polytope`` and ``spec``
        (``alpha``, ``tau_max``).

    Returns
    -------
    float
        ``beta``, rounded up: :math:`\\max_i (\\|P^{1/2}B_i\\|_F + \\|P^{1/2}|\\Delta B_i|\\|_F)` (exact rationals,
        square roots rounded up) times the bound of :math:`\\|G^{-1}\\|_2` over the gain's enclosure; ``inf`` when
        G may be singular on the box.
    """
    poly = design.polytope
    P = _fr(design.P)
    Pabs = [[abs(v) for v in row] for row in P]
    worst = 0.0
    for i in range(poly.r):
        nb = _sqrt_up(_quad_trace(_fr(poly.B[i]), P))
        nd = _sqrt_up(_quad_trace(_fr(np.abs(poly.perturbation(i)[1])), Pabs))
        worst = max(worst, float(np.nextafter(nb + nd, np.inf)))
    g = _inverse_norm(poly.bounds.gain_lower, poly.bounds.gain_upper)
    return float(np.nextafter(worst * g, np.inf)) if math.isfinite(g) else math.inf


def _norm2_up(v) -> float:
    return _sqrt_up(sum((Fraction(float(t)) ** 2 for t in v), Fraction(0)))


def rounding_claim(ctrl) -> RoundingClaim:
    """The proved bound on the rounding of the law of a stabilizing controller and its place in the claims
    (module docstring).

    Parameters
    ----------
    ctrl : Controller
        A stabilizing law (:class:`lmict.symbolic.design.controller.Controller`): its ``expressions`` (``x``,
        ``tau``, ``V``, ``w``), plant and box.

    Returns
    -------
    RoundingClaim
        The larger of the C's bound (lmict's sin and cos) and the Python law's (libm's) per output, with beta,
        omega, the ultimate radius and the verdict of :func:`claim_from`; not ``ok`` with ``tau = None`` when a
        value of the law cannot be enclosed.
    """
    prog = law_program(ctrl, check_contract=False)
    return _claim_of_bounds(ctrl.design, [double_precision_bound(prog, ctrl, precision=p) for p in ("double", "libm")])


def _claim_of_bounds(design, bounds: list[dict]) -> RoundingClaim:
    """The claim of the per-law bounds (the C's and the Python law's): the larger of each."""
    boxes = bounds[0]["boxes"]
    if any(b["tau"] is None for b in bounds):
        why = next(b["method"] for b in bounds if b["tau"] is None)
        return RoundingClaim(None, None, math.inf, math.inf, math.inf, boxes, False, why)
    tau = tuple(max(a, b) for a, b in zip(bounds[0]["tau"], bounds[1]["tau"], strict=True))
    V = max(bounds[0]["V"], bounds[1]["V"])
    return claim_from(design, tau, V, boxes)


def claim_from(design, tau: tuple[float, ...], V: float, boxes: int) -> RoundingClaim:
    """The claim of rounding bounds ``tau``, ``V`` for ``design``: beta, omega, the radius and the verdict.

    Parameters
    ----------
    design : Design
        The certified design (:class:`lmict.symbolic.design.synthesis.Design`): ``P``, ``polytope`` and ``spec``
        (``alpha``, ``tau_max``).
    tau : tuple of float
        Proved bounds of ``|tau_k computed - tau_k exact|`` over the box, one per actuator (in the torque's units).
    V : float
        The proved bound of ``|V computed - V exact|``.
    boxes : int
        The number of sub-boxes of the analysis, recorded in the claim.

    Returns
    -------
    RoundingClaim
        ``beta`` (:func:`input_effect_bound`, rounded up to 6 digits), ``omega = beta |tau|_2`` and
        ``omega / alpha`` rounded up; ``ok`` when ``omega <= ROUNDING_FRACTION alpha`` and, with ``tau_max``, every
        ``tau_k <= TAU_RESERVE tau_max,k``, else ``reason`` says which fails.
    """
    b0 = input_effect_bound(design)
    beta = round_up_claim(b0, 6) if math.isfinite(b0) else math.inf
    omega = float(np.nextafter(beta * _norm2_up(tau), np.inf)) if math.isfinite(beta) else math.inf
    alpha = float(design.spec.alpha)
    ultimate = float(np.nextafter(omega / alpha, np.inf)) if alpha > 0 else math.inf
    reasons = []
    if not math.isfinite(beta):
        reasons.append("the effect of a torque error on V cannot be bounded (the gain G of (9) may be singular)")
    elif not omega <= ROUNDING_FRACTION * alpha:
        reasons.append(f"its effect on d sqrt(V)/dt, {omega:.3g}, exceeds {ROUNDING_FRACTION:g} alpha "
                       f"= {ROUNDING_FRACTION * alpha:.3g}")
    if design.spec.tau_max is not None:
        limits = design.spec.tau_limits(len(tau))
        for k, (t, lim) in enumerate(zip(tau, limits, strict=True)):
            if not t <= TAU_RESERVE * lim:
                reasons.append(f"|tau[{k}]| may be off by {t:.3g}, more than the room {TAU_RESERVE * lim:.3g} "
                               "left below tau_max")
    return RoundingClaim(tau, V, beta, omega, ultimate, boxes, not reasons, "; ".join(reasons))


def recheck_claim(saved: Any, fresh: RoundingClaim, design, where: str) -> RoundingClaim:
    """A saved claim, kept when the fresh one proves it (each saved bound >= the fresh bound): so the file's
    numbers are what the C and the report quote on every machine; the verdict is that of the saved numbers.

    Parameters
    ----------
    saved : Any
        The ``rounding`` object read from a design file (not yet validated).
    fresh : RoundingClaim
        The claim proved now for the same law (:func:`rounding_claim` or :func:`tracking_rounding_claim`).
    design : Design
        The design the file describes, for :func:`claim_from`.
    where : str
        The file and key, the head of every message.

    Returns
    -------
    RoundingClaim
        ``fresh`` when neither bounds the law; else the claim of the saved numbers (:func:`claim_from`), so the
        verdict and the quoted numbers are the file's.

    Raises
    ------
    DesignFileError
        When ``saved`` is not an object, or does not prove itself against ``fresh``: a bound given where the law
        is not bounded, a ``tau`` of another length or smaller than the fresh one, a ``V`` below the fresh one or
        beyond 1e100, or another number of sub-boxes (the file was edited, or lmict changed).
    """
    if not isinstance(saved, Mapping):
        raise DesignFileError(f"{where}: the rounding claim must be an object")
    st, sv = saved.get("tau"), saved.get("V")
    if fresh.tau is None:
        if st is not None:
            raise DesignFileError(f"{where}: the saved rounding claim is not what lmict proves (the law's rounding is "
                             f"not bounded: {fresh.reason})")
        return fresh

    def real(v) -> bool:           # a bound at most 1e100: beyond that no claim is made anyway
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and 0 <= v <= 1e100

    ok = (isinstance(st, list) and len(st) == len(fresh.tau) and all(real(a) and a >= b for a, b in
                                                                     zip(st, fresh.tau, strict=True))
          and real(sv) and sv >= fresh.V and saved.get("boxes") == fresh.boxes)
    if not ok:
        raise DesignFileError(f"{where}: the saved rounding claim (tau {st!r}, V {sv!r}) is not proved by the re-check "
                         f"(tau {list(fresh.tau)}, V {fresh.V}); the file was edited or lmict changed: re-run the "
                         "design")
    return claim_from(design, tuple(float(v) for v in st), float(sv), fresh.boxes)


def term_errors(ctrl, max_boxes: int = MAX_BOXES) -> list[tuple[str, float, float]]:
    """(term, largest rounding error, largest magnitude) over the box for each part of the law — every z_j,
    u, the gain and the offset of (9), tau — largest error relative to magnitude first: what a refusal names.

    Parameters
    ----------
    ctrl : Controller
        A stabilizing law (:class:`lmict.symbolic.design.controller.Controller`): its ``expressions`` (``x``,
        ``tau``, ``V``, ``w``), plant and box.
    max_boxes : int
        At most this many sub-boxes in the analysis grid.

    Returns
    -------
    list of (str, float, float)
        ``(term, error, magnitude)`` per part of the law, sorted by ``error / magnitude`` descending: the largest
        double-precision rounding error over the box and the largest magnitude of its exact enclosure.
    """
    ex = ctrl.expressions
    inv = ctrl.inversion
    names, outs = [], []
    for j, (b, full) in enumerate(zip(ctrl.polytope.bounds.z, ctrl.polytope.sector.z_texts, strict=True)):
        text = full if len(full) <= 60 else full[:57] + "..."
        names.append(f"{b.name} = {text}")
        outs.append(ex["z"][j])
    for k in range(ex["u"].numel()):
        names.append(f"u[{k}] of (11)")
        outs.append(ex["u"][k])
    G, o = inv.gain, inv.offset
    for k in range(o.numel()):
        names.append(f"the offset N1 - M12 M22^-1 N2 of (9), row {k}")
        outs.append(o[k])
        for j in range(G.shape[1]):
            names.append(f"the gain M12 M22^-1 M21 - M11 of (9), entry {k},{j}")
            outs.append(G[k, j])
    for k in range(ex["tau"].numel()):
        names.append(f"tau[{k}]")
        outs.append(ex["tau"][k])
    f = ca.Function("terms", [ex["x"]], [ca.vertcat(*outs), ex["V"], ex["w"]], ["x"], ["tau", "V", "w"],
                    {"cse": True})
    prog = build_program(f, ("tau", "V", "w"))
    lo, hi = _state_bounds(ctrl, None, None, robot=False)    # the terms take the deviations x - x*
    L, H = _grid(prog, lo, hi, max_boxes)
    with np.errstate(all="ignore"):
        Vals, E = _analyse(prog, "double", L, H, prog)
    rows = []
    for name, idx in zip(names, prog.outputs["tau"], strict=True):
        rows.append((name, float(np.max(E[idx])), float(np.max(_mag(Vals[idx])))))
    rows.sort(key=lambda r: -(r[1] / r[2] if r[2] > 0 else (math.inf if r[1] > 0 else 0)))
    return rows


def track_program(tctrl, *, check_contract: bool = True, rewrite: bool = True) -> Program:
    """The tracking law ``y -> (tau, V, w)``, y = [x; xd; ddq1d], as the C computes it: the instruction list
    with the two rewrites of :mod:`~lmict.symbolic.machine.reassociate` (the step is latency-bound).
    ``rewrite=False``: CasADi's own instruction list, as the Python law evaluates it; ``check_contract`` as in
    :func:`law_program`.

    Parameters
    ----------
    tctrl : TrackingController
        A tracking law (:class:`lmict.symbolic.tracking.design.TrackingController`): its expressions in
        ``y = [x; xd; ddq1d]``, inversion, design and reference class ``ranges``.
    check_contract : bool
        As in :func:`law_program`.
    rewrite : bool
        Apply :func:`~lmict.symbolic.machine.reassociate.fold_constants` and
        :func:`~lmict.symbolic.machine.reassociate.rebalance` (and shared reciprocals), as the generated C does.

    Returns
    -------
    Program
        The straight-line program of inputs ``y`` (``n_in = nx + nx + the accelerations``) and outputs ``tau``,
        ``V``, ``w``.

    Raises
    ------
    CodegenError
        As for :func:`law_program`.
    """
    from .reassociate import fold_constants, rebalance

    ex = tctrl.expressions
    y = ca.vertcat(ex["x"], ex["ref"])
    f = ca.Function("track", [y], [ex["tau"], ex["V"], ex["w"]], ["y"], ["tau", "V", "w"], {"cse": True})
    prog = build_program(f, ("tau", "V", "w"), reciprocals=rewrite)  # the Taylor terms divide often by one cos
    if rewrite:
        prog = rebalance(fold_constants(prog))                         # a shorter chain: roundings, not the law
    if check_contract:
        prog.check_nonfinite_contract()
    return prog


def track_bounds(tctrl, n_in: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the tracking law's inputs y = [x; xd; ddq1d] for the rounding analysis: column p (< NX) bounds
    the error d_p = xd_p - x_p (from the box on ebar = Pi d), column NX + p the reference xd_p, then the
    commanded accelerations (the class; a coordinate the class leaves free is unbounded).

    Parameters
    ----------
    tctrl : TrackingController
        A tracking law (:class:`lmict.symbolic.tracking.design.TrackingController`): its expressions in
        ``y = [x; xd; ddq1d]``, inversion, design and reference class ``ranges``.
    n_in : int
        The number of inputs of the tracking program (:attr:`Program.n_in`).

    Returns
    -------
    tuple of (n_in,) ndarray
        ``(lo, hi)``: the error columns from the box (``d = Pi' ebar`` for each state), the reference columns from
        the class, ``+-inf`` where the class leaves a coordinate free.
    """
    inv, nx = tctrl.inversion, tctrl.nx
    box = tctrl.design.polytope.sector.box
    Pi = np.asarray(inv.Pi, float)
    lo, hi = np.empty(n_in), np.empty(n_in)
    for p in range(nx):
        k = int(np.flatnonzero(Pi[:, p])[0])
        a, b = Pi[k, p] * float(box.lower[k]), Pi[k, p] * float(box.upper[k])
        lo[p], hi[p] = min(a, b), max(a, b)
    for j, (a, b) in enumerate(tctrl.ranges):
        lo[nx + j], hi[nx + j] = a, b
    return lo, hi


def tracking_rounding_claim(tctrl) -> RoundingClaim:
    """The rounding claim of a tracking law over the error box (widened by a relative 2^-20 per face, for the
    rounded face tests) and the reference class, the analysis run over d = xd - x and xd (a coordinate read only
    through its error may be anywhere); it adds omega to the residual W of each reference's claim.

    Parameters
    ----------
    tctrl : TrackingController
        A tracking law (:class:`lmict.symbolic.tracking.design.TrackingController`): its expressions in
        ``y = [x; xd; ddq1d]``, inversion, design and reference class ``ranges``.

    Returns
    -------
    RoundingClaim
        As :func:`rounding_claim`: the larger of the C's bound (the rewritten program, lmict's sin and cos) and the
        Python law's (CasADi's program, libm) over the widened error box and the reference class.
    """
    from .rounding import THICK

    nx = tctrl.nx
    bounds = []
    for rewrite, precision in ((True, "double"), (False, "libm")):     # the C's program, the Python law's
        prog = track_program(tctrl, check_contract=False, rewrite=rewrite)
        lo, hi = track_bounds(tctrl, prog.n_in)
        lo[:nx] -= np.abs(lo[:nx]) * THICK
        hi[:nx] += np.abs(hi[:nx]) * THICK
        bounds.append(double_precision_bound(prog, lo=lo, hi=hi, differences={p: nx + p for p in range(nx)},
                                             precision=precision, region="the error box and the reference class"))
    return _claim_of_bounds(tctrl.design, bounds)
