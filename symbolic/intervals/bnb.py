"""Branch and bound for the enclosures of :mod:`lmict.symbolic.intervals.enclosure`: the range of a scalar expression over
a box, bisecting the sub-boxes that may still hold an extremum, and splitting the sub-boxes on which an
operation leaves its domain (a denominator whose enclosure contains 0) before anything is refused.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import BoxError, IntervalDomainError
from .ops import FloatArray

logger = logging.getLogger("lmict.symbolic.intervals.enclosure")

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


#: ``bound(lo, hi) -> (lower, upper, split score, domain failure)`` over a batch of boxes
Bounder = Callable[[np.ndarray, np.ndarray], tuple[FloatArray, FloatArray, FloatArray, np.ndarray]]
#: ``explain(lo, hi)``: the domain failure of the first of the boxes, in words
Explainer = Callable[[np.ndarray, np.ndarray], str]
Sampler = Callable[[np.ndarray], FloatArray]


#: a sub-box on which an operation fails its domain (a denominator's enclosure contains 0, ...) is split
#: until the failure goes away; it is refused when the coordinate it would be split in is already thinner
#: than this fraction of the box's width (or its midpoint itself fails: the expression is undefined there)
MIN_REL_WIDTH: float = 2.0**-30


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
    mag_tol: float = 0.0,
    explain: Explainer | None = None,
    names: Sequence[str] = (),
) -> Enclosure:
    """Branch and bound on the max and min of a scalar function over a box.

    A sub-box on which ``bound`` reports a domain failure has no finite bound; it is split (in a coordinate
    whose mid-slab passes, when one does) until the failure goes away, and refused by
    :func:`_refuse_failing` when it cannot be split further, when its midpoint itself fails, or when the
    budget is spent with failing sub-boxes left.  The result covers the union of the sub-boxes, so it stays
    a rigorous enclosure of the whole box.
    """
    d = lo0.size
    rng = np.random.default_rng(12345)
    width0 = hi0 - lo0
    raw_sample = sample

    def sample(pts: np.ndarray) -> FloatArray:
        # an infinite sample (at a pole) is no attained value: it would make the tolerance infinite
        v = raw_sample(pts)
        return np.where(np.isfinite(v), v, np.nan)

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
    f_lo, f_hi, S, F = bound(L, U)
    n_boxes = 1
    need_max = np.ones(1, dtype=bool)
    need_min = np.ones(1, dtype=bool)
    done_hi, done_lo = -np.inf, np.inf
    budget_hit = False
    batch_cap = 32768

    def tols() -> tuple[float, float]:
        mag = max(abs(best_max), abs(best_min), 1.0) if np.isfinite(best_max) else 1.0
        atol = max(abs_tol if abs_tol is not None else 0.0, mag_tol * mag, 1e-12 * mag)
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
        L, U, f_lo, f_hi, S, F = L[keep], U[keep], f_lo[keep], f_hi[keep], S[keep], F[keep]
        need_max, need_min = need_max[keep], need_min[keep]
        upper = max(done_hi, float(np.max(f_hi[need_max], initial=-np.inf)))
        lower = min(done_lo, float(np.min(f_lo[need_min], initial=np.inf)))
        if L.shape[0] == 0 or (upper - lower <= (1 + rel_tol) * (best_max - best_min) + atol
                               and not np.any(F)):
            break
        room = (max_boxes - n_boxes) // 2
        if room <= 0:
            if np.any(F):                    # name the failing sub-box nearest the blow-up
                fl, fu = L[F], U[F]
                with np.errstate(all="ignore"):
                    mv = np.abs(raw_sample(np.clip(fl + 0.5 * (fu - fl), fl, fu)))
                r = int(np.argmax(np.where(np.isnan(mv), np.inf, mv)))
                _refuse_failing(fl[r:r + 1], fu[r:r + 1], lo0, hi0, explain, names,
                                f"the budget of {max_boxes} sub-boxes is spent with "
                                f"{int(np.count_nonzero(F))} of them still failing")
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
        Ss = S[sel] / scale
        rel = (Us - Ls) / scale
        # split the coordinate that explains most of the width; never one that is already negligibly thin
        Ss = np.where(rel > 1e-9, Ss, -1.0)
        j = np.where(np.max(Ss, axis=1) > 0, np.argmax(Ss, axis=1), np.argmax(rel, axis=1))
        Fs = F[sel]
        if np.any(Fs):                       # boxes failing their domain: split where the failure goes
            fr = np.flatnonzero(Fs)
            j[fr] = _split_failing(bound, Ls[fr], Us[fr], rel[fr], lo0, hi0, explain, names)
        rows = np.arange(Ls.shape[0])
        mid = Ls[rows, j] + 0.5 * (Us[rows, j] - Ls[rows, j])
        U_left = Us.copy()
        U_left[rows, j] = mid
        L_right = Ls.copy()
        L_right[rows, j] = mid
        CL = np.vstack([Ls, L_right])
        CU = np.vstack([U_left, Us])
        c_lo, c_hi, c_s, c_f = bound(CL, CU)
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
        S = np.vstack([S[~sel], c_s])
        F = np.concatenate([F[~sel], c_f])
        need_max = np.concatenate([need_max[~sel], nm])
        need_min = np.concatenate([need_min[~sel], nn])

    if budget_hit:
        logger.info(
            "enclosure stopped at max_boxes=%d with bounds [%g, %g] vs inner range [%g, %g]; "
            "the bounds are rigorous but looser than rel_tol=%g", max_boxes, lower, upper,
            best_min, best_max, rel_tol)
    if not (np.isfinite(best_max) and np.isfinite(best_min)):
        logger.warning("no finite sample value found; inner range set to the outer midpoint")
        best_min = best_max = 0.5 * (lower + upper)
    inner_lo = min(max(best_min, lower), upper)
    inner_hi = max(min(best_max, upper), inner_lo)
    return Enclosure(float(lower), float(upper), float(inner_lo), float(inner_hi), int(n_boxes))


def _describe_box(lo: np.ndarray, hi: np.ndarray, names: Sequence[str]) -> str:
    nm = list(names) if len(names) == lo.size else [f"x{i}" for i in range(lo.size)]
    def g(v: float) -> str:                  # the shortest text that reads back as the same double
        return repr(float(v)).removesuffix(".0")

    return "  ".join(f"{n} = {g(a)}" if a == b else f"{n} in [{g(a)}, {g(b)}]"
                     for n, a, b in zip(nm, lo, hi, strict=True))


def _refuse_failing(
    lo: np.ndarray, hi: np.ndarray, lo0: np.ndarray, hi0: np.ndarray, explain: Explainer | None,
    names: Sequence[str], why: str,
) -> None:
    """Raise :class:`IntervalDomainError` for the failing sub-box ``lo[0], hi[0]``, naming it and its op."""
    op = explain(lo[:1], hi[:1]) if explain is not None else ""
    raise IntervalDomainError(
        f"no finite enclosure over the box {_describe_box(lo0, hi0, names)}: {why}; it fails at "
        f"{_describe_box(lo[0], hi[0], names)}" + (f" ({op})" if op else ""))


def _split_failing(
    bound: Bounder, lo: np.ndarray, hi: np.ndarray, rel: np.ndarray, lo0: np.ndarray, hi0: np.ndarray,
    explain: Explainer | None, names: Sequence[str],
) -> np.ndarray:
    """The coordinate to split each box that fails its domain in; refuses the boxes no split can help.

    The midpoint and, per coordinate ``j``, the slab ``x_j = mid_j`` (the other coordinates over the whole
    box) are bounded in one batch.  A failing midpoint means the expression is undefined (or overflows) at
    that point: refused, naming it.  Otherwise the widest coordinate (relative to the box) whose slab passes
    is split - the cut then separates the failure from the rest - else the widest one.  A box whose chosen
    coordinate is already thinner than :data:`MIN_REL_WIDTH` of the box cannot be split further: refused.
    """
    k, d = lo.shape
    mid = np.clip(lo + 0.5 * (hi - lo), lo, hi)
    slab_lo = np.repeat(lo[:, None, :], d, axis=1)
    slab_hi = np.repeat(hi[:, None, :], d, axis=1)
    idx = np.arange(d)
    slab_lo[:, idx, idx] = mid
    slab_hi[:, idx, idx] = mid
    _, _, _, fails = bound(np.vstack([mid, slab_lo.reshape(-1, d)]), np.vstack([mid, slab_hi.reshape(-1, d)]))
    at_mid, slab_fail = fails[:k], fails[k:].reshape(k, d)
    if np.any(at_mid):
        r = int(np.flatnonzero(at_mid)[0])
        _refuse_failing(mid[r:r + 1], mid[r:r + 1], lo0, hi0, explain, names,
                        "the expression fails at a point of the box, so no subdivision can help")
    passing = np.where(~slab_fail & (rel > 0), rel, -1.0)
    j = np.where(np.max(passing, axis=1) > 0, np.argmax(passing, axis=1), np.argmax(rel, axis=1))
    thin = rel[np.arange(k), j] <= MIN_REL_WIDTH
    if np.any(thin):
        r = int(np.flatnonzero(thin)[0])
        _refuse_failing(lo[r:r + 1], hi[r:r + 1], lo0, hi0, explain, names,
                        f"a sub-box thinner than {MIN_REL_WIDTH:.2g} of the box still fails, so the "
                        "expression blows up (or leaves its domain) there")
    logger.debug("splitting %d sub-boxes that fail their domain", k)
    return j
