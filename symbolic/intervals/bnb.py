"""Branch and bound for the enclosures of :mod:`lmict.symbolic.intervals.enclosure`.

The range of a scalar expression over a box, bisecting the sub-boxes that may still hold an extremum, and
splitting the sub-boxes on which an operation leaves its domain (a denominator whose enclosure contains 0)
before anything is refused.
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
        """``(upper - lower) / (inner_upper - inner_lower) - 1``; 0 when degenerate.

        Returns
        -------
        float
            How much wider the rigorous range is than the attained one, relative to the latter: 0 when both are the
            same point, ``inf`` when only the inner range is a point.
        """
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


#: at most this many sub-boxes are bisected in one batch (the most promising first)
_BATCH_CAP = 32768


@dataclass(frozen=True)
class _Boxes:
    """The live sub-boxes of the search, one row each, and what each is still needed for.

    ``L, U`` are the ``(k, d)`` corners, ``f_lo, f_hi`` the ``(k,)`` outward-rounded bounds of the function on
    each, ``S`` the ``(k, d)`` split scores, ``F`` the ``(k,)`` domain failures, ``need_max, need_min`` whether a
    sub-box may still hold a point above the best maximum (below the best minimum) found so far.
    """

    L: np.ndarray
    U: np.ndarray
    f_lo: FloatArray
    f_hi: FloatArray
    S: FloatArray
    F: np.ndarray
    need_max: np.ndarray
    need_min: np.ndarray

    @property
    def count(self) -> int:
        """The number of live sub-boxes."""
        return self.L.shape[0]

    def rows(self, mask: np.ndarray) -> _Boxes:
        """The sub-boxes selected by a boolean ``(k,)`` mask."""
        return _Boxes(self.L[mask], self.U[mask], self.f_lo[mask], self.f_hi[mask], self.S[mask], self.F[mask],
                      self.need_max[mask], self.need_min[mask])

    def then(self, other: _Boxes) -> _Boxes:
        """These sub-boxes followed by ``other``'s."""
        return _Boxes(np.vstack([self.L, other.L]), np.vstack([self.U, other.U]),
                      np.concatenate([self.f_lo, other.f_lo]), np.concatenate([self.f_hi, other.f_hi]),
                      np.vstack([self.S, other.S]), np.concatenate([self.F, other.F]),
                      np.concatenate([self.need_max, other.need_max]),
                      np.concatenate([self.need_min, other.need_min]))


def _finite_samples(raw_sample: Sampler) -> Sampler:
    """The sampler with infinite values (at a pole) replaced by NaN: they are no attained value and would
    make the tolerance infinite."""

    def sample(pts: np.ndarray) -> FloatArray:
        v = raw_sample(pts)
        return np.where(np.isfinite(v), v, np.nan)

    return sample


def _initial_range(
    sample: Sampler, lo0: np.ndarray, hi0: np.ndarray, extra_samples: np.ndarray | None
) -> tuple[float, float]:
    """(min, max) of the values attained at the centre, the corners, random points and the polished best."""
    d = lo0.size
    rng = np.random.default_rng(12345)
    width0 = hi0 - lo0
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
    return float(np.nanmin(vals, initial=np.inf)), float(np.nanmax(vals, initial=-np.inf))


def _tolerances(
    best_min: float, best_max: float, rel_tol: float, abs_tol: float | None, mag_tol: float
) -> tuple[float, float]:
    """(pruning tolerance, absolute tolerance) for the inner range ``[best_min, best_max]`` found so far."""
    mag = max(abs(best_max), abs(best_min), 1.0) if np.isfinite(best_max) else 1.0
    atol = max(abs_tol if abs_tol is not None else 0.0, mag_tol * mag, 1e-12 * mag)
    rng_in = best_max - best_min if np.isfinite(best_max - best_min) else 0.0
    return 0.45 * rel_tol * rng_in + 0.45 * atol, atol


def _prune(
    boxes: _Boxes, best_min: float, best_max: float, tol: float, done_lo: float, done_hi: float
) -> tuple[_Boxes, float, float]:
    """Retire what can no longer beat the inner range by ``tol``; their bounds are kept in ``done_lo, done_hi``."""
    drop_max = boxes.need_max & (boxes.f_hi <= best_max + tol)
    drop_min = boxes.need_min & (boxes.f_lo >= best_min - tol)
    if np.any(drop_max):
        done_hi = max(done_hi, float(np.max(boxes.f_hi[drop_max])))
    if np.any(drop_min):
        done_lo = min(done_lo, float(np.min(boxes.f_lo[drop_min])))
    need_max = boxes.need_max & ~drop_max
    need_min = boxes.need_min & ~drop_min
    boxes = _Boxes(boxes.L, boxes.U, boxes.f_lo, boxes.f_hi, boxes.S, boxes.F, need_max, need_min)
    return boxes.rows(need_max | need_min), done_lo, done_hi


def _refuse_spent_budget(
    raw_sample: Sampler, boxes: _Boxes, lo0: np.ndarray, hi0: np.ndarray, explain: Explainer | None,
    names: Sequence[str], max_boxes: int,
) -> None:
    """Refuse the box when the budget is spent with failing sub-boxes left, naming the one nearest the blow-up."""
    F = boxes.F
    fl, fu = boxes.L[F], boxes.U[F]
    with np.errstate(all="ignore"):
        mv = np.abs(raw_sample(np.clip(fl + 0.5 * (fu - fl), fl, fu)))
    r = int(np.argmax(np.where(np.isnan(mv), np.inf, mv)))
    _refuse_failing(fl[r:r + 1], fu[r:r + 1], lo0, hi0, explain, names,
                    f"the budget of {max_boxes} sub-boxes is spent with "
                    f"{int(np.count_nonzero(F))} of them still failing")


def _select(boxes: _Boxes, n_split: int, best_min: float, best_max: float) -> np.ndarray:
    """The ``(k,)`` mask of the sub-boxes to bisect: all, or the ``n_split`` whose bounds exceed the inner range
    most."""
    if n_split < boxes.count:
        excess = np.maximum(np.where(boxes.need_max, boxes.f_hi - best_max, -np.inf),
                            np.where(boxes.need_min, best_min - boxes.f_lo, -np.inf))
        order = np.argsort(-excess)
        sel = np.zeros(boxes.count, dtype=bool)
        sel[order[:n_split]] = True
    else:
        sel = np.ones(boxes.count, dtype=bool)
    return sel


def _split_coordinates(
    bound: Bounder, parents: _Boxes, scale: np.ndarray, lo0: np.ndarray, hi0: np.ndarray,
    explain: Explainer | None, names: Sequence[str],
) -> np.ndarray:
    """The coordinate to bisect each parent in: the one that explains most of its width, or where a domain
    failure goes (:func:`_split_failing`)."""
    Ls, Us = parents.L, parents.U
    Ss = parents.S / scale
    rel = (Us - Ls) / scale
    # split the coordinate that explains most of the width; never one that is already negligibly thin
    Ss = np.where(rel > 1e-9, Ss, -1.0)
    j = np.where(np.max(Ss, axis=1) > 0, np.argmax(Ss, axis=1), np.argmax(rel, axis=1))
    Fs = parents.F
    if np.any(Fs):                       # boxes failing their domain: split where the failure goes
        fr = np.flatnonzero(Fs)
        j[fr] = _split_failing(bound, Ls[fr], Us[fr], rel[fr], lo0, hi0, explain, names)
    return j


def _bisect(bound: Bounder, parents: _Boxes, j: np.ndarray) -> _Boxes:
    """The two halves of each parent, cut at the midpoint of coordinate ``j``: all the left halves, then all the
    right ones, each bounded and its bounds intersected with its parent's."""
    Ls, Us = parents.L, parents.U
    rows = np.arange(Ls.shape[0])
    mid = Ls[rows, j] + 0.5 * (Us[rows, j] - Ls[rows, j])
    U_left = Us.copy()
    U_left[rows, j] = mid
    L_right = Ls.copy()
    L_right[rows, j] = mid
    CL = np.vstack([Ls, L_right])
    CU = np.vstack([U_left, Us])
    c_lo, c_hi, c_s, c_f = bound(CL, CU)
    p_lo = np.concatenate([parents.f_lo, parents.f_lo])
    p_hi = np.concatenate([parents.f_hi, parents.f_hi])
    c_lo, c_hi = np.maximum(c_lo, p_lo), np.minimum(c_hi, p_hi)
    return _Boxes(CL, CU, c_lo, c_hi, c_s, c_f, np.concatenate([parents.need_max, parents.need_max]),
                  np.concatenate([parents.need_min, parents.need_min]))


def _widen_inner(
    sample: Sampler, children: _Boxes, lo0: np.ndarray, hi0: np.ndarray, best_min: float, best_max: float
) -> tuple[float, float]:
    """The inner range widened by the values at the children's midpoints and at those snapped to the box's
    faces."""
    CL, CU = children.L, children.U
    cm = CL + 0.5 * (CU - CL)
    snap = np.where(CL <= lo0, lo0, np.where(CU >= hi0, hi0, cm))
    sv = sample(np.vstack([cm, snap]))
    if np.any(np.isfinite(sv)):
        best_max = max(best_max, float(np.nanmax(sv)))
        best_min = min(best_min, float(np.nanmin(sv)))
    return best_min, best_max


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
    raw_sample = sample
    sample = _finite_samples(raw_sample)
    width0 = hi0 - lo0
    scale = np.where(width0 > 0, width0, 1.0)
    best_min, best_max = _initial_range(sample, lo0, hi0, extra_samples)
    L, U = lo0[None, :].copy(), hi0[None, :].copy()
    boxes = _Boxes(L, U, *bound(L, U), need_max=np.ones(1, dtype=bool), need_min=np.ones(1, dtype=bool))
    n_boxes = 1
    done_hi, done_lo = -np.inf, np.inf
    budget_hit = False
    while True:
        tol, atol = _tolerances(best_min, best_max, rel_tol, abs_tol, mag_tol)
        boxes, done_lo, done_hi = _prune(boxes, best_min, best_max, tol, done_lo, done_hi)
        upper = max(done_hi, float(np.max(boxes.f_hi[boxes.need_max], initial=-np.inf)))
        lower = min(done_lo, float(np.min(boxes.f_lo[boxes.need_min], initial=np.inf)))
        if boxes.count == 0 or (upper - lower <= (1 + rel_tol) * (best_max - best_min) + atol
                                and not np.any(boxes.F)):
            break
        room = (max_boxes - n_boxes) // 2
        if room <= 0:
            if np.any(boxes.F):
                _refuse_spent_budget(raw_sample, boxes, lo0, hi0, explain, names, max_boxes)
            budget_hit = True
            break
        sel = _select(boxes, min(boxes.count, room, _BATCH_CAP), best_min, best_max)
        parents = boxes.rows(sel)
        j = _split_coordinates(bound, parents, scale, lo0, hi0, explain, names)
        children = _bisect(bound, parents, j)
        n_boxes += children.count
        best_min, best_max = _widen_inner(sample, children, lo0, hi0, best_min, best_max)
        boxes = boxes.rows(~sel).then(children)
    return _result(lower, upper, best_min, best_max, n_boxes, budget_hit, max_boxes, rel_tol)


def _result(
    lower: float, upper: float, best_min: float, best_max: float, n_boxes: int, budget_hit: bool,
    max_boxes: int, rel_tol: float,
) -> Enclosure:
    """The enclosure ``[lower, upper]`` with the inner range clipped into it (logged when the budget was hit)."""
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
