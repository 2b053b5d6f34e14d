"""Points of a box at which a sector model is searched for a counterexample, and the fast evaluation there.

A search only ever *refutes* (a factorization, a link, a polytope): these points never establish anything.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import IntervalDomainError
from ..intervals.program import IntervalProgram
from ..problem.box import Box

__all__ = ["check_points_for", "evaluate_points"]


def check_points_for(box: Box, rng: np.random.Generator, k: int) -> np.ndarray:
    """Random points of the box plus points with coordinates exactly 0 and 1e-9 from 0.

    Parameters
    ----------
    box : Box
        Where the points lie (clipped to it).
    rng : numpy.random.Generator
        The random source.
    k : int
        The number of points.

    Returns
    -------
    (k, len(box.names)) ndarray
        Uniform points; in each column about k/8 entries set to 0 and k/8 to one of +-1e-9, +-1e-12, +-5e-5,
        +-1e-4 (where removable singularities and their safe-form threshold sit).
    """
    pts = box.sample(rng, k)
    k4 = max(1, k // 8)
    for j in range(pts.shape[1]):
        pts[rng.integers(0, k, k4), j] = 0.0
        idx = rng.integers(0, k, k4)
        pts[idx, j] = rng.choice([-1e-9, 1e-9, -1e-12, 1e-12, 5e-5, -5e-5, 1e-4, -1e-4], size=k4)
    return np.clip(pts, box.lo, box.hi)       # the near-zero probes stay inside thin boxes


def evaluate_points(f: ca.Function, *args: np.ndarray) -> np.ndarray:
    """The (dense) outputs of the SX Function ``f`` at K points: ``args[i]`` has shape (K, nnz_in(i)), the
    result (K, total nnz_out), each output's nonzeros in column-major order.

    The vectorized numpy evaluator of ``f``'s own instruction list (a few numpy calls per operation, not a
    CasADi ``map`` of K copies); CasADi's ``map`` where an operation has no vectorized form.

    Parameters
    ----------
    f : casadi.Function
        An SX function of dense inputs.
    *args : ndarray
        One array per input of ``f``, shape (K, nnz_in(i)) (or (K, ...) reshaped to it).

    Returns
    -------
    (K, total nnz_out) ndarray
        The outputs, point by point.
    """
    X = np.hstack([np.asarray(a, float).reshape(a.shape[0], -1) for a in args])
    try:
        return IntervalProgram.from_function(f).evaluate_float(X)
    except IntervalDomainError:
        k = X.shape[0]
        outs = f.map(k)(*[np.asarray(a, float).T for a in args])
        outs = list(outs) if isinstance(outs, (tuple, list)) else [outs]
        cols = []
        for j, o in enumerate(outs):                # o is (r, c k): point i's output is o[:, i c:(i + 1) c]
            r, c = f.size_out(j)
            full = np.array(ca.densify(o), float).reshape(r, k, c)
            cols.append(full.transpose(1, 2, 0).reshape(k, c * r))
        return np.hstack(cols)
