"""A rigorous bound on the difference between the single- and the double-precision law over the box.

For every state x of the box (every double, so every float), both laws evaluate the same program
(:mod:`lmict.symbolic.machine.program`) in their precision.  The running error analysis of
:mod:`lmict.symbolic.machine.errorrules` bounds, per value v of the program and over each sub-box of a grid
cut at the law's switches, an enclosure V of the exact value and E >= |v_computed - v_exact| for the single
law, D >= |.| for the double law.

The bound on |tau_single - tau_double| is E + D of tau, the largest over the sub-boxes; the same for V.
It covers rounding completely (no first-order approximation); it is as loose as interval arithmetic
makes it, and a test checks it against the compiled C on states drawn afresh each run.
:func:`double_precision_bound` bounds the double law alone against the exact one (the certificate's claim).
"""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction

import numpy as np

from .errorrules import _analyse, _difference_column, _up
from .program import Program, single_program

#: the relative half-width of the piece around a threshold of a rounded difference (> 4 float roundings)
THICK = 2.0**-20
#: at most this many sub-boxes in the grid
MAX_BOXES = 8192


def _grid(prog: Program, lo: np.ndarray, hi: np.ndarray, max_boxes: int,
          differences: dict[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Sub-boxes (K, n): each input (or difference, see :func:`single_precision_bound`) split at its
    comparisons with constants and then uniformly, up to ``max_boxes`` in all."""
    n = len(lo)
    diff = differences or {}
    cuts = thresholds(prog, lo, hi, diff)
    shifted = offset_thresholds(prog, lo, hi, diff)
    pieces = []
    for j in range(n):
        # every threshold t becomes a piece of its own, [t, t], between the doubles below and above it:
        # then the comparison is decided on every piece, whatever side t belongs to.  A difference is
        # rounded before it is compared: its piece is [t - w, t + w], w = |t| THICK, wide enough to hold
        # every difference whose rounding can fall on either side (the comparison is split into its sides
        # there, :func:`_sided`) and decided on the other pieces
        # (a difference is a real number, not always a double: its pieces share their end points)
        segs, a = [], lo[j]
        for t in sorted(cuts[j] | set(shifted[j])):
            if j in diff or t in shifted[j]:
                w = abs(t) * THICK if j in diff else shifted[j][t]
                if t - w <= a:             # overlapping pieces (two switches close together): one thick piece
                    segs[-1:] = [(segs[-1][0] if segs else a, t + w)] if segs else [(a, t + w)]
                else:
                    segs += [(a, t - w), (t - w, t + w)]
                a = t + w
            else:
                segs += [(a, float(np.nextafter(t, -np.inf))), (t, t)]
                a = float(np.nextafter(t, np.inf))
        segs.append((a, hi[j]))
        pieces.append(segs)
    # uniform subdivision of the widest pieces within the budget
    per = max(1, int(math.floor((max_boxes / math.prod(len(p) for p in pieces)) ** (1.0 / n))))
    axes = []
    for j, segs in enumerate(pieces):
        ax = []
        for a, b in segs:
            if a == b:
                ax.append((a, b))
                continue
            if cuts[j] and (a > 0 and b / a > 4 or b < 0 and a / b > 4):
                # a piece between a threshold near 0 and the box face: geometric (ratio 2), so that a value
                # divided by this coordinate keeps its relative error on every sub-box
                lo_abs, hi_abs = sorted((abs(a), abs(b)))
                m = int(math.ceil(math.log2(hi_abs / lo_abs)))
                edges = np.sort(np.geomspace(lo_abs, hi_abs, m + 1) * np.sign(a))
                edges[0], edges[-1] = a, b
            else:
                m = per if b - a > 1e-3 * (hi[j] - lo[j]) else 1
                edges = np.linspace(a, b, m + 1)
            ax.extend((float(edges[i]), float(edges[i + 1])) for i in range(len(edges) - 1))
        axes.append(ax)
    grid = np.array(np.meshgrid(*[np.arange(len(a)) for a in axes], indexing="ij")).reshape(n, -1).T
    L = np.array([[axes[j][g[j]][0] for j in range(n)] for g in grid])
    H = np.array([[axes[j][g[j]][1] for j in range(n)] for g in grid])
    return L, H


def thresholds(prog: Program, lo: np.ndarray, hi: np.ndarray, diff: dict[int, int]) -> list[set[float]]:
    """Per column, the constants that a comparison of that input (or difference, through -, |.|) meets
    inside (lo, hi): where the grid cuts.  A comparison of a raw input whose column holds a difference
    is not one of them (that column is d, not the input).

    Parameters
    ----------
    prog : Program
        The double-precision law (:func:`lmict.symbolic.machine.floating.law_program` or
        :func:`~lmict.symbolic.machine.floating.track_program`).
    lo, hi : (n,) ndarray
        The bounds of the grid's columns.
    diff : dict of int to int
        The declared differences ``{j: k}`` (column j holds ``y[k] - y[j]``).

    Returns
    -------
    list of set of float
        Per column, the constants ``c`` of its comparisons and their negatives ``-c`` (a comparison through ``-``
        or ``|.|`` switches at either) that lie strictly inside ``(lo, hi)``: where the grid is cut.
    """
    V = prog.values
    cuts: list[set[float]] = [set() for _ in range(len(lo))]

    def root(i):  # the input (or difference column) behind a chain (input, -, |.|)
        v = V[i]
        if v.op == "input":
            return None if int(v.const) in diff else int(v.const)
        col = _difference_column(prog, i, diff)
        if col is not None:
            return col
        if v.op in ("neg", "abs", "copy"):
            return root(v.args[0])
        return None

    for other, cval in _const_comparisons(prog):
        j = root(other)
        if j is None:
            continue
        for t in {cval, -cval}:
            if lo[j] < t < hi[j]:
                cuts[j].add(float(t))
    return cuts


def _const_comparisons(prog: Program):
    """(operand, constant) of every comparison of a value with a constant (the directed constant, if any)."""
    V = prog.values
    directed = dict(prog.directed)
    for v in V:
        if v.op != "lt":
            continue
        for other, c in ((v.args[0], v.args[1]), (v.args[1], v.args[0])):
            if V[c].op == "const":
                yield other, directed.get(c, V[c].const)


def offset_thresholds(prog: Program, lo: np.ndarray, hi: np.ndarray, diff: dict[int, int]
                      ) -> list[dict[float, float]]:
    """Per input column, {x: half-width}: where a comparison of ``x - c`` (an input less a constant: the law's
    input stage about an equilibrium, x - q*; through -, |.|) with a constant t switches, x = c + t, and the
    half-width of the piece around it that holds every x whose rounded difference, or whose exact difference
    with the real q* (within an ulp of c), may fall on either side (the switch is split into its sides there,
    :func:`_sided`, and decided on the other pieces).

    Parameters
    ----------
    prog : Program
        The double-precision law (:func:`lmict.symbolic.machine.floating.law_program` or
        :func:`~lmict.symbolic.machine.floating.track_program`).
    lo, hi : (n,) ndarray
        The bounds of the grid's columns.
    diff : dict of int to int
        The declared differences ``{j: k}`` (column j holds ``y[k] - y[j]``).

    Returns
    -------
    list of dict of float to float
        Per input column, switch point ``x = c + t`` -> the half-width of its piece, ``|t| THICK + 8 ulp(c) +
        8 ulp(x)``; only switches whose piece lies strictly inside ``(lo, hi)``.
    """
    V = prog.values
    out: list[dict[float, float]] = [{} for _ in range(len(lo))]

    def root(i):  # (input, c) behind a chain (input - c, -, |.|)
        v = V[i]
        if v.op in ("neg", "abs", "copy"):
            return root(v.args[0])
        if v.op == "sub":
            a, b = (V[t] for t in v.args)
            if a.op == "input" and b.op == "const" and int(a.const) not in diff:
                return int(a.const), float(b.const)
        return None

    for other, tval in _const_comparisons(prog):
        r = root(other)
        if r is None:
            continue
        j, off = r
        for t in {tval, -tval}:
            x = off + t
            w = abs(t) * THICK + 8 * math.ulp(off) + 8 * math.ulp(x)
            if lo[j] < x - w and x + w < hi[j]:
                out[j][float(x)] = max(out[j].get(float(x), 0.0), w)
    return out


def single_precision_bound(prog: Program, ctrl=None, lo=None, hi=None, *, max_boxes: int = MAX_BOXES,
                           differences: dict[int, int] | None = None, region: str = "the box") -> dict:
    """``{"tau": [bound per actuator], "V": bound, "boxes": K, "method": text}`` for the single-precision
    law vs the double-precision law over the box (plant-state bounds lo, hi, or those of ``ctrl``).
    ``prog`` is the double-precision program (:func:`lmict.codegen.sources.law_program`).

    ``differences`` ``{j: k}`` (the tracking law: j a state, k its reference) declares that column j of
    lo, hi bounds the difference d = y[k] - y[j], not y[j]: the analysis runs over (d, y[k]) with
    y[j] = y[k] - d.  Where y[j] and y[k] reach the law only through y[k] - y[j] (checked on the program),
    y[k] may be unbounded (a cyclic coordinate: the bound holds at every position).

    Parameters
    ----------
    prog : Program
        The double-precision law (:func:`lmict.symbolic.machine.floating.law_program` or
        :func:`~lmict.symbolic.machine.floating.track_program`).
    ctrl : Controller or None
        The stabilizing law whose box gives the bounds when ``lo`` is None (and whose equilibrium's inexact
        constants, if any, are enclosed); None with explicit ``lo, hi``.
    lo, hi : (n_in,) ndarray or None
        Bounds of the law's inputs (a column of ``differences`` bounds the difference); None takes those of
        ``ctrl``.
    max_boxes : int
        At most this many sub-boxes in the grid.
    differences : dict of int to int, or None
        ``{j: k}``: column j holds ``d = y[k] - y[j]`` (see above); None declares none.
    region : str
        What the box is, in the ``method`` text (``"the box"``, ``"the error box and the reference class"``).

    Returns
    -------
    dict
        ``tau`` (list of float, one per actuator) and ``V``: proved bounds of ``|single - double|`` over the box,
        rounded up, or None when a value cannot be enclosed or the box is unbounded; ``boxes`` (the grid's size,
        0 for an unbounded box), ``sided_boxes`` (sub-boxes on which a switch was split into its sides; absent
        for an unbounded box) and ``method`` (in words).
    """
    lo, hi = _state_bounds(ctrl, lo, hi)
    diff = {int(j): int(k) for j, k in (differences or {}).items()}
    sp = single_program(prog)
    exclusive = frozenset(j for j, k in diff.items() if _only_through_difference(sp, j, k, diff))
    for j in exclusive:
        lo[diff[j]] = hi[diff[j]] = 0.0  # not read by the law (but through the difference)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return {"tau": None, "V": None, "boxes": 0, "method": f"not bounded: {region} is unbounded"}
    # the same program with the double constants (the directed comparison constants first, standing for the
    # double constants they replace): the double law, and the exact reference of both
    directed = dict(sp.directed)
    n_extra = len(sp.values) - len(prog.values)
    dp = Program(tuple(replace(v, const=directed[i] if i in directed else prog.values[i - n_extra].const)
                       if v.op == "const" else v for i, v in enumerate(sp.values)), sp.outputs, sp.n_in)
    L, H = _grid(sp, lo, hi, max_boxes, diff)
    outs = [*sp.outputs["tau"], sp.outputs["V"][0]]
    with np.errstate(all="ignore"):
        Ef, sides_f = _sided(sp, "single", L, H, dp, diff, exclusive, outs)
        Ed, sides_d = _sided(dp, "double", L, H, dp, diff, exclusive, outs, _inexact(ctrl))
    tau = [float(_up(np.max(Ef[i] + Ed[i]))) for i in sp.outputs["tau"]]
    Vb = float(_up(np.max(Ef[sp.outputs["V"][0]] + Ed[sp.outputs["V"][0]])))
    ok = all(math.isfinite(t) for t in tau) and math.isfinite(Vb)
    sided = max(sides_f, sides_d)
    return {"tau": tau if ok else None, "V": Vb if ok else None, "boxes": int(L.shape[0]), "sided_boxes": sided,
            "method": f"rigorous running error analysis of both laws in interval arithmetic over {L.shape[0]} "
                      f"sub-boxes of {region} (lmict.symbolic.machine.rounding)" if ok else
                      "not bounded: a value of the law could not be enclosed (lmict.symbolic.machine.rounding)"}


#: at most this many switches undecided somewhere are split into their sides (2^n analyses)
MAX_SIDED = 6


def _sided(prog, precision, L, H, exact, diff, exclusive, outs, inexact=None) -> tuple[dict[int, np.ndarray], int]:
    """Error bounds of the outputs ``outs``; on sub-boxes where a comparison of computed values is undecided
    (a safe form's switch on a rounded difference), the largest over the sides it can take, each side
    forced in the law and in its exact reference alike.  Returns ({output: bound}, sub-boxes split)."""
    V, E = _analyse(prog, precision, L, H, exact, diff, exclusive, inexact=inexact)
    lts = [i for i, v in enumerate(prog.values) if v.op == "lt"]
    und = {i: ~V[i][0] & ~V[i][1] for i in lts}
    und = {i: m for i, m in und.items() if m.any()}
    if not und or len(und) > MAX_SIDED:
        return {o: E[o] for o in outs}, 0
    K = L.shape[0]
    best = {o: np.where(np.any(np.array(list(und.values())), axis=0), 0.0, E[o]) for o in outs}
    idx = sorted(und)
    for combo in range(2 ** len(idx)):
        force = {m: bool(combo >> b & 1) for b, m in enumerate(idx)}
        # a side is possible on a sub-box where its switch is undecided or decided that way
        possible = np.ones(K, bool)
        for m, side in force.items():
            possible &= ~V[m][1] if side else ~V[m][0]
        _, Ec = _analyse(prog, precision, L, H, exact, diff, exclusive, force, inexact)
        for o in outs:
            best[o] = np.maximum(best[o], np.where(possible, Ec[o], 0.0))
    split = np.any(np.array(list(und.values())), axis=0)
    return best, int(split.sum())


def measured_difference(prog: Program, X: np.ndarray) -> dict:
    """The largest |single - double| of tau (per actuator) and V at the float inputs ``X`` (rows), both laws
    replayed as their C computes them: the figure printed beside a proved bound.

    Parameters
    ----------
    prog : Program
        The double-precision law (:func:`lmict.symbolic.machine.floating.law_program` or
        :func:`~lmict.symbolic.machine.floating.track_program`).
    X : ndarray, shape (m, n_in)
        The inputs to replay, converted to float32 (both laws get the same float inputs).

    Returns
    -------
    dict
        ``measured_tau`` (list of float per actuator), ``measured_V`` and ``measured_n`` (``m``): a measurement at
        these inputs, not a bound.
    """
    X = np.asarray(X, np.float32)
    with np.errstate(all="ignore"):
        tf = single_program(prog).evaluate(X, "single")
        td = prog.evaluate(X.astype(np.float64), "double")
    return {"measured_tau": [float(v) for v in np.max(np.abs(tf["tau"].astype(float) - td["tau"]), axis=0)],
            "measured_V": float(np.max(np.abs(tf["V"].astype(float) - td["V"]))), "measured_n": int(len(X))}


def _state_bounds(ctrl, lo, hi, robot: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The bounds of the law's input over the stabilizing law's box (x = -Pi' ebar), or copies of lo, hi.  About
    an equilibrium the input is the state as the robot reports it, x* + x: its bounds rounded outward from the
    exact q* (:func:`lmict.symbolic.model.equilibrium.shifted_threshold`)."""
    if lo is None:
        box = ctrl.sector.box
        perm = list(ctrl.inversion.perm)
        lo = np.empty(ctrl.nx)
        hi = np.empty(ctrl.nx)
        lo[perm] = -np.asarray(box.hi, float)
        hi[perm] = -np.asarray(box.lo, float)
        plant = ctrl.plant
        if plant.equilibrium and robot:
            from ..model.equilibrium import shifted_threshold

            for j in range(plant.n):
                if plant.equilibrium[j] != 0:
                    lo[j] = shifted_threshold(plant, j, float(lo[j]), up=False)
                    hi[j] = shifted_threshold(plant, j, float(hi[j]), up=True)
    return np.array(lo, float), np.array(hi, float)


def _inexact(ctrl) -> dict[float, float] | None:
    """The constants of the law's input stage x - q* that stand for a real q* no double is (None: none)."""
    if ctrl is None or not ctrl.plant.equilibrium:
        return None
    from ..model.equilibrium import offset_constants

    return offset_constants(ctrl.plant) or None


def _only_through_difference(prog: Program, j: int, k: int, diff: dict[int, int]) -> bool:
    """Whether the inputs y[j] and y[k] are read by nothing but values y[k] - y[j]."""
    idx = {int(v.const): i for i, v in enumerate(prog.values) if v.op == "input"}
    if j not in idx or k not in idx:
        return False
    uses = prog.uses()
    return all(_difference_column(prog, u, diff) == j for u in uses[idx[j]] + uses[idx[k]])


#: significant digits of a saved rounding claim: the bound rounded up to these, so that the re-check on another
#: machine (whose libm may move an outward-rounded enclosure by a few ulps) proves the same saved number
CLAIM_DIGITS = 3


def round_up_claim(v: float, digits: int = CLAIM_DIGITS) -> float:
    """The smallest float with ``digits`` significant digits that is >= v * (1 + 1e-3) (0 stays 0).

    Parameters
    ----------
    v : float
        A proved upper bound (non-negative).
    digits : int
        Significant decimal digits of the result.

    Returns
    -------
    float
        A float ``>= v (1 + 1e-3)``, the smallest with ``digits`` significant digits (so still an upper bound,
        with room for a few ulps of another machine's libm); ``v`` itself when 0, negative or not finite.
    """
    if not math.isfinite(v) or v <= 0:
        return v
    w = float(_up(v * (1 + 1e-3)))
    e = math.floor(math.log10(w)) - (digits - 1)
    r = math.ceil(Fraction(w) / Fraction(10) ** e) * Fraction(10) ** e
    f = float(r)
    return f if Fraction(f) >= Fraction(w) else math.nextafter(f, math.inf)


def double_precision_bound(prog: Program, ctrl=None, lo=None, hi=None, *, max_boxes: int = MAX_BOXES,
                           differences: dict[int, int] | None = None, region: str = "the box",
                           precision: str = "double") -> dict:
    """A proved bound on |tau_C - tau_exact| (per actuator) and |V_C - V_exact| over the box for the
    double-precision law: ``prog`` evaluated as its C evaluates it (every + - * / rounded, lmict's sin and
    cos with their proved error) against the same program in real arithmetic with its double constants.

    ``precision="libm"`` bounds the same program with the C library's sin and cos (the Python law).
    Returns ``{"tau": [bound], "V": bound, "boxes": K, "method": text}`` with the bounds rounded up to
    :data:`CLAIM_DIGITS` significant digits (:func:`round_up_claim`); ``tau`` and ``V`` are None when a
    value of the law could not be enclosed.  The same arguments as :func:`single_precision_bound`.

    Parameters
    ----------
    prog : Program
        The double-precision law (:func:`lmict.symbolic.machine.floating.law_program` or
        :func:`~lmict.symbolic.machine.floating.track_program`).
    ctrl : Controller or None
        The stabilizing law whose box gives the bounds when ``lo`` is None (and whose equilibrium's inexact
        constants, if any, are enclosed); None with explicit ``lo, hi``.
    lo, hi : (n_in,) ndarray or None
        Bounds of the law's inputs (a column of ``differences`` bounds the difference); None takes those of
        ``ctrl``.
    max_boxes : int
        At most this many sub-boxes in the grid.
    differences : dict of int to int, or None
        ``{j: k}``: column j holds ``d = y[k] - y[j]`` (see above); None declares none.
    region : str
        What the box is, in the ``method`` text (``"the box"``, ``"the error box and the reference class"``).
    precision : str
        ``"double"`` (the C, lmict's sin and cos) or ``"libm"`` (the Python law, libm's sin and cos to
        :data:`LIBM_TRIG_ERROR`).

    Returns
    -------
    dict
        ``tau`` (list, per actuator) and ``V``: proved bounds of ``|computed - exact|`` over the box, rounded up by
        :func:`round_up_claim`, or None when a value cannot be enclosed or the box is unbounded; ``boxes`` and
        ``method``.
    """
    lo, hi = _state_bounds(ctrl, lo, hi)
    diff = {int(j): int(k) for j, k in (differences or {}).items()}
    exclusive = frozenset(j for j, k in diff.items() if _only_through_difference(prog, j, k, diff))
    for j in exclusive:
        lo[diff[j]] = hi[diff[j]] = 0.0
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return {"tau": None, "V": None, "boxes": 0, "method": f"not bounded: {region} is unbounded"}
    L, H = _grid(prog, lo, hi, max_boxes, diff)
    outs = [*prog.outputs["tau"], prog.outputs["V"][0]]
    with np.errstate(all="ignore"):
        Ed, _ = _sided(prog, precision, L, H, prog, diff, exclusive, outs, _inexact(ctrl))
    tau = [round_up_claim(float(_up(np.max(Ed[i])))) for i in prog.outputs["tau"]]
    Vb = round_up_claim(float(_up(np.max(Ed[prog.outputs["V"][0]]))))
    ok = all(math.isfinite(t) for t in tau) and math.isfinite(Vb)
    return {"tau": tau if ok else None, "V": Vb if ok else None, "boxes": int(L.shape[0]),
            "method": f"rigorous running error analysis of the double-precision C in interval arithmetic over "
                      f"{L.shape[0]} sub-boxes of {region}, against the law in real arithmetic with the same "
                      "constants (lmict.symbolic.machine.rounding)" if ok else
                      "not bounded: a value of the law could not be enclosed (lmict.symbolic.machine.rounding)"}
