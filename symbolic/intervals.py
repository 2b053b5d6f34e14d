"""Rigorous interval arithmetic over CasADi SX expression graphs.

The module interprets the instruction list of an SX :class:`casadi.Function` in three
modes:

* :meth:`IntervalProgram.evaluate` - vectorized interval evaluation of a batch of ``K``
  boxes at once (one numpy array per work register), rounded outward;
* :meth:`IntervalProgram.evaluate_float` - plain double evaluation (for sampling);
* :meth:`IntervalProgram.evaluate_arb` - rigorous high-precision point evaluation with
  python-flint ``arb`` balls (a reference for testing).

On top of it, :func:`enclose` bounds the range of a scalar expression over a box by branch
and bound (natural interval extension intersected with the mean-value form, bisection of
the boxes that may still hold the extremum), and :func:`enclose_quotient` does the same for
``numerator / x`` with a removable singularity at ``x = 0``.

The rounding model is described in :mod:`symbolic._interval_ops` (constants
:data:`BASIC_ULPS` and :data:`LIBM_ULPS`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ._interval_ops import (
    BASIC_ULPS,
    LIBM_ULPS,
    SMOOTH_OPS,
    EvalContext,
    FloatArray,
    Interval,
    down,
    i_add,
    i_mul,
    op_name,
    up,
)
from .errors import BoxError, IntervalDomainError

__all__ = [
    "BASIC_ULPS",
    "LIBM_ULPS",
    "Enclosure",
    "IntervalProgram",
    "enclose",
    "enclose_quotient",
    "interval_eval",
    "point_eval_arb",
]

from ._interval_program import IntervalProgram, interval_eval, point_eval_arb  # noqa: E402

logger = logging.getLogger(__name__)

# ============================================================================ enclosures


@dataclass(frozen=True)
class Enclosure:
    """Outer and inner range of a scalar expression over a box.

    Attributes
    ----------
    lower, upper
        Rigorous outward-rounded bounds: ``lower <= f(x) <= upper`` on the whole box.
    inner_lower, inner_upper
        Values attained at sample points (``lower <= inner_lower <= inner_upper <= upper``).
    boxes
        Number of sub-boxes evaluated.
    """

    lower: float
    upper: float
    inner_lower: float
    inner_upper: float
    boxes: int

    def width_ratio(self) -> float:
        """``(upper - lower) / (inner_upper - inner_lower) - 1``; 0 when degenerate."""
        inner = self.inner_upper - self.inner_lower
        outer = self.upper - self.lower
        if inner <= 0:
            return 0.0 if outer <= 0 else math.inf
        return outer / inner - 1.0


Bounder = Callable[[np.ndarray, np.ndarray], tuple[FloatArray, FloatArray]]
Sampler = Callable[[np.ndarray], FloatArray]


class _Bounder:
    """Natural interval extension of a scalar program intersected with its mean-value form."""

    def __init__(self, expr: ca.SX, x: ca.SX) -> None:
        self.prog = IntervalProgram.from_function(ca.Function("g", [x], [expr]))
        self.grad: IntervalProgram | None = None
        if self.prog.is_smooth() and x.numel() > 0:
            self.grad = IntervalProgram.from_function(
                ca.Function("dg", [x], [ca.jacobian(expr, x).T]))

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> tuple[FloatArray, FloatArray]:
        f_lo, f_hi, _ = self.prog.evaluate(lo, hi)
        f_lo, f_hi = f_lo[:, 0], f_hi[:, 0]
        if self.grad is None:
            return f_lo, f_hi
        mid = lo + 0.5 * (hi - lo)
        mid = np.clip(mid, lo, hi)
        g_lo, g_hi, bad = self.grad.evaluate(lo, hi, strict=False)
        m_lo, m_hi, bad_m = self.prog.evaluate(mid, mid, strict=False)
        c: Interval = (m_lo[:, 0], m_hi[:, 0])
        ctx = EvalContext(lo.shape[0], strict=False)
        with np.errstate(all="ignore"):
            for j in range(lo.shape[1]):
                dx = (down(lo[:, j] - mid[:, j]), up(hi[:, j] - mid[:, j]))
                c = i_add(ctx, c, i_mul(ctx, (g_lo[:, j], g_hi[:, j]), dx))
        ok = ~(bad | bad_m)
        lo_out = np.where(ok, np.maximum(f_lo, c[0]), f_lo)
        hi_out = np.where(ok, np.minimum(f_hi, c[1]), f_hi)
        return lo_out, hi_out


def _prepare_box(
    syms: ca.SX, lower: Sequence[float], upper: Sequence[float], used: frozenset[int], what: str
) -> tuple[list[int], np.ndarray, np.ndarray]:
    """Validate the box, return the used symbol indices and their (finite) bounds."""
    n = syms.numel()
    if not syms.is_column() or not syms.is_symbolic():
        raise BoxError(f"{what}: syms must be a column of purely symbolic SX, got {syms.shape}")
    lo = np.asarray(lower, dtype=float).reshape(-1)
    hi = np.asarray(upper, dtype=float).reshape(-1)
    if lo.size != n or hi.size != n:
        raise BoxError(f"{what}: box has {lo.size}/{hi.size} bounds for {n} symbols")
    active = sorted(used)
    for i in range(n):
        name = syms[i].name()
        if np.isnan(lo[i]) or np.isnan(hi[i]) or lo[i] > hi[i]:
            raise BoxError(f"{what}: bad bounds [{lo[i]}, {hi[i]}] for symbol {name!r}")
        if i in used and not (np.isfinite(lo[i]) and np.isfinite(hi[i])):
            raise IntervalDomainError(
                f"{what}: the expression depends on symbol {name!r}, whose bounds "
                f"[{lo[i]}, {hi[i]}] are unbounded; give it a finite range"
            )
    return active, lo[active], hi[active]


def _polish(
    sample: Sampler, pts: np.ndarray, vals: FloatArray, lo0: np.ndarray, hi0: np.ndarray,
    starts: int = 3, iters: int = 40,
) -> tuple[np.ndarray, FloatArray]:
    """Vectorized compass search from the best few samples, for both the max and the min.

    Returns the points visited and their values (only used to raise the inner range, so
    no accuracy claim is attached to it).
    """
    d = lo0.size
    finite = np.isfinite(vals)
    if not np.any(finite):
        return pts[:0], vals[:0]
    p, v = pts[finite], vals[finite]
    order = np.argsort(v)
    top, bottom = order[-starts:], order[:starts]
    x = np.concatenate([p[top], p[bottom]])
    fx = np.concatenate([v[top], v[bottom]])
    sgn = np.concatenate([np.ones(top.size), -np.ones(bottom.size)])
    step = np.tile(0.25 * (hi0 - lo0), (x.shape[0], 1))
    eye = np.eye(d)
    seen_p, seen_v = [], []
    for _ in range(iters):
        cand = np.concatenate([x[:, None, :] + step[:, None, :] * eye[None],
                               x[:, None, :] - step[:, None, :] * eye[None]], axis=1)
        cand = np.clip(cand, lo0, hi0)
        cv = sample(cand.reshape(-1, d)).reshape(x.shape[0], 2 * d)
        seen_p.append(cand.reshape(-1, d))
        seen_v.append(cv.ravel())
        score = np.where(np.isfinite(cv), sgn[:, None] * cv, -np.inf)
        j = np.argmax(score, axis=1)
        rows = np.arange(x.shape[0])
        better = score[rows, j] > sgn * fx
        x[better] = cand[rows[better], j[better]]
        fx[better] = cv[rows[better], j[better]]
        step[~better] *= 0.5
        if np.all(step <= 1e-12 * (hi0 - lo0 + 1e-300)):
            break
    return np.vstack(seen_p), np.concatenate(seen_v)


def _branch_and_bound(
    bound: Bounder,
    sample: Sampler,
    lo0: np.ndarray,
    hi0: np.ndarray,
    rel_tol: float,
    max_boxes: int,
    abs_tol: float | None,
    extra_samples: np.ndarray | None = None,
) -> Enclosure:
    """Branch and bound on the max and min of a scalar function over a box."""
    d = lo0.size
    rng = np.random.default_rng(12345)
    width0 = hi0 - lo0
    scale = np.where(width0 > 0, width0, 1.0)
    # -- initial samples: centre, corners, random points
    pts = [lo0 + 0.5 * width0]
    if d <= 10:
        corners = (np.arange(2**d)[:, None] >> np.arange(d)[None, :]) & 1
    else:
        corners = rng.integers(0, 2, size=(1024, d))
    pts.extend(list(np.where(corners == 1, hi0, lo0)))
    pts_arr = np.vstack([np.atleast_2d(p) for p in pts]
                        + [lo0 + rng.random((256, d)) * width0])
    if extra_samples is not None:
        pts_arr = np.vstack([pts_arr, extra_samples])
    vals = sample(pts_arr)
    _, pvals = _polish(sample, pts_arr, vals, lo0, hi0)
    vals = np.concatenate([vals, pvals])
    best_max = float(np.nanmax(vals, initial=-np.inf))
    best_min = float(np.nanmin(vals, initial=np.inf))

    L = lo0[None, :].copy()
    U = hi0[None, :].copy()
    f_lo, f_hi = bound(L, U)
    n_boxes = 1
    need_max = np.ones(1, dtype=bool)
    need_min = np.ones(1, dtype=bool)
    done_hi, done_lo = -np.inf, np.inf
    budget_hit = False
    batch_cap = 32768

    def tols() -> tuple[float, float]:
        mag = max(abs(best_max), abs(best_min), 1.0) if np.isfinite(best_max) else 1.0
        atol = abs_tol if abs_tol is not None else 1e-12 * mag
        rng_in = best_max - best_min if np.isfinite(best_max - best_min) else 0.0
        return 0.45 * rel_tol * rng_in + 0.45 * atol, atol

    while True:
        tol, atol = tols()
        drop_max = need_max & (f_hi <= best_max + tol)
        drop_min = need_min & (f_lo >= best_min - tol)
        if np.any(drop_max):
            done_hi = max(done_hi, float(np.max(f_hi[drop_max])))
        if np.any(drop_min):
            done_lo = min(done_lo, float(np.min(f_lo[drop_min])))
        need_max &= ~drop_max
        need_min &= ~drop_min
        keep = need_max | need_min
        L, U, f_lo, f_hi = L[keep], U[keep], f_lo[keep], f_hi[keep]
        need_max, need_min = need_max[keep], need_min[keep]
        upper = max(done_hi, float(np.max(f_hi[need_max], initial=-np.inf)))
        lower = min(done_lo, float(np.min(f_lo[need_min], initial=np.inf)))
        if L.shape[0] == 0 or upper - lower <= (1 + rel_tol) * (best_max - best_min) + atol:
            break
        room = (max_boxes - n_boxes) // 2
        if room <= 0:
            budget_hit = True
            break
        # -- choose the boxes to split (most promising first when capped)
        n_split = min(L.shape[0], room, batch_cap)
        if n_split < L.shape[0]:
            excess = np.maximum(np.where(need_max, f_hi - best_max, -np.inf),
                                np.where(need_min, best_min - f_lo, -np.inf))
            order = np.argsort(-excess)
            sel = np.zeros(L.shape[0], dtype=bool)
            sel[order[:n_split]] = True
        else:
            sel = np.ones(L.shape[0], dtype=bool)
        Ls, Us = L[sel], U[sel]
        rel = (Us - Ls) / scale
        j = np.argmax(rel, axis=1)
        rows = np.arange(Ls.shape[0])
        mid = Ls[rows, j] + 0.5 * (Us[rows, j] - Ls[rows, j])
        U_left = Us.copy()
        U_left[rows, j] = mid
        L_right = Ls.copy()
        L_right[rows, j] = mid
        CL = np.vstack([Ls, L_right])
        CU = np.vstack([U_left, Us])
        c_lo, c_hi = bound(CL, CU)
        p_lo = np.concatenate([f_lo[sel], f_lo[sel]])
        p_hi = np.concatenate([f_hi[sel], f_hi[sel]])
        c_lo, c_hi = np.maximum(c_lo, p_lo), np.minimum(c_hi, p_hi)
        n_boxes += CL.shape[0]
        # -- samples: child midpoints and midpoints snapped to the faces of the box
        cm = CL + 0.5 * (CU - CL)
        snap = np.where(CL <= lo0, lo0, np.where(CU >= hi0, hi0, cm))
        sv = sample(np.vstack([cm, snap]))
        if np.any(np.isfinite(sv)):
            best_max = max(best_max, float(np.nanmax(sv)))
            best_min = min(best_min, float(np.nanmin(sv)))
        nm = np.concatenate([need_max[sel], need_max[sel]])
        nn = np.concatenate([need_min[sel], need_min[sel]])
        L = np.vstack([L[~sel], CL])
        U = np.vstack([U[~sel], CU])
        f_lo = np.concatenate([f_lo[~sel], c_lo])
        f_hi = np.concatenate([f_hi[~sel], c_hi])
        need_max = np.concatenate([need_max[~sel], nm])
        need_min = np.concatenate([need_min[~sel], nn])

    if budget_hit:
        logger.warning(
            "enclosure stopped at max_boxes=%d with bounds [%g, %g] vs inner range [%g, %g]; "
            "the bounds are rigorous but looser than rel_tol=%g", max_boxes, lower, upper,
            best_min, best_max, rel_tol)
    if not (np.isfinite(best_max) and np.isfinite(best_min)):
        logger.warning("no finite sample value found; inner range set to the outer midpoint")
        best_min = best_max = 0.5 * (lower + upper)
    inner_lo = min(max(best_min, lower), upper)
    inner_hi = max(min(best_max, upper), inner_lo)
    return Enclosure(float(lower), float(upper), float(inner_lo), float(inner_hi), int(n_boxes))


def _column(syms: ca.SX) -> ca.SX:
    return ca.SX(syms)


def enclose(
    expr: ca.SX,
    syms: ca.SX,
    lower: Sequence[float],
    upper: Sequence[float],
    *,
    rel_tol: float = 0.005,
    max_boxes: int = 200_000,
    abs_tol: float | None = None,
) -> Enclosure:
    """Rigorous range of a scalar SX expression over a box, by branch and bound.

    Parameters
    ----------
    expr
        Scalar SX expression.
    syms
        Column SX of ``d`` symbols.
    lower, upper
        Box bounds per symbol; may be infinite for symbols ``expr`` does not depend on.
    rel_tol
        Stop when ``upper - lower <= (1 + rel_tol) * (inner_upper - inner_lower) + abs_tol``.
    max_boxes
        Budget of evaluated sub-boxes; when exhausted the current (valid, looser) bounds are
        returned and a warning is logged.
    abs_tol
        Absolute slack of the stopping rule; default ``1e-12 * max(1, |f|)``.

    Returns
    -------
    Enclosure

    Raises
    ------
    IntervalDomainError
        If ``expr`` depends on an unbounded symbol, or an operation leaves its domain on
        the box (division by an interval containing 0, tan across a pole, ...).
    BoxError
        If the box is malformed.
    """
    expr = ca.SX(expr)
    if expr.numel() != 1:
        raise BoxError(f"enclose: expr must be scalar, got shape {expr.shape}")
    if expr.is_constant():
        v = float(ca.DM(expr))
        return Enclosure(v, v, v, v, 0)
    syms = _column(syms)
    full = IntervalProgram.from_function(ca.Function("f_full", [syms], [expr]))
    active, lo0, hi0 = _prepare_box(syms, lower, upper, full.used_inputs(), "enclose")
    x = ca.vertcat(*[syms[i] for i in active]) if active else ca.SX(0, 1)
    bounder = _Bounder(expr, x)
    if not active:
        lo, hi = bounder(np.zeros((1, 0)), np.zeros((1, 0)))
        v = float(bounder.prog.evaluate_float(np.zeros((1, 0)))[0, 0])
        return Enclosure(float(lo[0]), float(hi[0]), v, v, 1)

    def sample(pts: np.ndarray) -> FloatArray:
        return bounder.prog.evaluate_float(pts)[:, 0]

    return _branch_and_bound(bounder, sample, lo0, hi0, rel_tol, max_boxes, abs_tol)


def enclose_quotient(
    numerator: ca.SX,
    syms: ca.SX,
    var: int,
    lower: Sequence[float],
    upper: Sequence[float],
    *,
    rel_tol: float = 0.005,
    max_boxes: int = 200_000,
    abs_tol: float | None = None,
) -> Enclosure:
    """Rigorous range of ``numerator / syms[var]`` where the numerator vanishes at ``syms[var] = 0``.

    On sub-boxes whose ``var`` interval excludes 0 the quotient is bounded directly; on a
    sub-box whose ``var`` interval contains 0 the mean value theorem gives
    ``numerator / x = d numerator / d x (xi)`` with ``xi`` between 0 and ``x``, so the
    derivative is bounded over the sub-box instead.  Branch and bound as in :func:`enclose`.

    Parameters
    ----------
    numerator
        Scalar SX expression with ``numerator = 0`` whenever ``syms[var] = 0``.
    syms
        Column SX of symbols.
    var
        Index of the divisor symbol in ``syms``.
    lower, upper, rel_tol, max_boxes, abs_tol
        As in :func:`enclose`.

    Returns
    -------
    Enclosure

    Raises
    ------
    IntervalDomainError
        If the numerator does not vanish at ``syms[var] = 0`` (checked symbolically, else
        numerically at sample points), uses a non-smooth operation (fabs, fmin, if_else,
        ...), depends on an unbounded symbol, or on a domain failure.

    Notes
    -----
    The rigour of the bound on sub-boxes containing ``syms[var] = 0`` rests on the
    numerator vanishing on that whole hyperplane.  When CasADi cannot simplify
    ``numerator(syms[var] = 0)`` to a structural zero, this is only checked numerically.
    """
    numerator = ca.SX(numerator)
    syms = _column(syms)
    n = syms.numel()
    if numerator.numel() != 1:
        raise BoxError(f"enclose_quotient: numerator must be scalar, got {numerator.shape}")
    if not 0 <= var < n:
        raise BoxError(f"enclose_quotient: var={var} out of range for {n} symbols")
    xv = syms[var]
    used = set()
    if not numerator.is_constant():
        used = set(IntervalProgram.from_function(
            ca.Function("n_full", [syms], [numerator])).used_inputs())
    used.add(var)
    active, lo0, hi0 = _prepare_box(syms, lower, upper, frozenset(used), "enclose_quotient")
    x = ca.vertcat(*[syms[i] for i in active])
    jv = active.index(var)
    deriv = ca.jacobian(numerator, xv)
    quot = numerator / xv
    n_prog = IntervalProgram.from_function(ca.Function("n", [x], [numerator]))
    if not n_prog.is_smooth():
        bad = sorted(op_name(o) for o in n_prog.ops() - SMOOTH_OPS)
        raise IntervalDomainError(
            f"enclose_quotient: the numerator uses non-smooth operations {bad}, so the mean "
            f"value theorem behind the bound at {xv.name()} = 0 does not apply"
        )
    _check_vanishes(numerator, x, jv, lo0, hi0, xv.name())
    q_bound = _Bounder(quot, x)
    d_bound = _Bounder(deriv, x)

    def bound(lo: np.ndarray, hi: np.ndarray) -> tuple[FloatArray, FloatArray]:
        at0 = (lo[:, jv] <= 0) & (hi[:, jv] >= 0)
        out_lo = np.empty(lo.shape[0])
        out_hi = np.empty(lo.shape[0])
        if np.any(at0):
            out_lo[at0], out_hi[at0] = d_bound(lo[at0], hi[at0])
        if np.any(~at0):
            out_lo[~at0], out_hi[~at0] = q_bound(lo[~at0], hi[~at0])
        return out_lo, out_hi

    def sample(pts: np.ndarray) -> FloatArray:
        vals = q_bound.prog.evaluate_float(pts)[:, 0]
        zero = pts[:, jv] == 0
        if np.any(zero):
            vals[zero] = d_bound.prog.evaluate_float(pts[zero])[:, 0]
        return vals

    return _branch_and_bound(bound, sample, lo0, hi0, rel_tol, max_boxes, abs_tol)


def _check_vanishes(
    numerator: ca.SX, x: ca.SX, jv: int, lo0: np.ndarray, hi0: np.ndarray, name: str
) -> None:
    """Raise unless ``numerator`` vanishes on the hyperplane ``x[jv] = 0`` of the box."""
    if not (lo0[jv] <= 0 <= hi0[jv]):
        return  # the singular hyperplane is outside the box: plain quotient bounds apply
    at0 = ca.substitute(numerator, x[jv], ca.SX(0))
    if at0.is_zero():
        return
    prog = IntervalProgram.from_function(ca.Function("n", [x], [numerator]))
    rng = np.random.default_rng(7)
    pts = lo0 + rng.random((64, lo0.size)) * (hi0 - lo0)
    scale = float(np.nanmax(np.abs(prog.evaluate_float(pts)[:, 0]), initial=0.0))
    pts[:, jv] = 0.0
    vals = prog.evaluate_float(pts)[:, 0]
    bad = ~(np.abs(vals) <= 1e-10 * max(1.0, scale))
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise IntervalDomainError(
            f"enclose_quotient: the numerator does not vanish at {name} = 0 "
            f"(value {vals[k]!r} at {pts[k].tolist()}), so numerator/{name} has a genuine "
            f"pole there, not a removable singularity"
        )
