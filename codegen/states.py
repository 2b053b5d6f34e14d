"""The law's inputs as the generated C takes them: plant states drawn uniformly from the certified box.

The C law takes the state as the robot reports it.  For a design about the origin that is
:math:`x = -\\Pi^T\\bar e` (the inverse of :math:`\\bar e = -\\Pi x`); about an equilibrium :math:`x^*` it is
:math:`x = x^* - \\Pi^T\\bar e` (the C computes :math:`\\bar e = \\Pi(x^* - x)`).  The benchmarks, the
single-precision report of :func:`lmict.codegen.sources.make_spec` and the tests all draw their states here,
so that "a state of the box" means one thing.  :func:`embedded_states` adds, for the embedded benchmark, the
states that exercise every branch-free path of the C: the box's faces, zeros, subnormals, far outside and
non-finite entries.
"""

from __future__ import annotations

import numpy as np

from ..symbolic.design.controller import Controller


def box_states(ctrl: Controller, k: int, seed: int = 0) -> np.ndarray:
    """k inputs of the law, x = -Pi^T ebar with ebar uniform in the box ([-1, 1] where unbounded); about an
    equilibrium the state as the robot reports it, x* - Pi^T ebar (what the generated C takes).

    Parameters
    ----------
    ctrl : Controller
        The designed controller; its sector model's box (``ctrl.sector.box``, in error coordinates
        :math:`\\bar e`), its inversion's permutation :math:`\\Pi` and its plant's equilibrium are read.
    k : int
        Number of states to draw (``k >= 0``).
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`: the same seed gives the same states.

    Returns
    -------
    (k, nx) ndarray of float64
        One plant state per row, in the plant's units (rad, m, rad/s, m/s, ...), ordered as
        ``ctrl.plant.state_names``; every row's error state lies in the box (the unbounded coordinates in
        [-1, 1]).
    """
    box = ctrl.sector.box
    lo = np.where(np.isfinite(box.lo), box.lo, -1.0)
    hi = np.where(np.isfinite(box.hi), box.hi, 1.0)
    E = np.random.default_rng(seed).uniform(lo, hi, size=(k, ctrl.nx))
    X = ctrl.inversion.x_of_e(E)
    eq = ctrl.plant.equilibrium
    return X + np.array([*eq, *([0.0] * (ctrl.nx - len(eq)))]) if eq else X


def embedded_states(ctrl: Controller, n_box: int = 1000, seed: int = 0) -> tuple[np.ndarray, list[str]]:
    """States x (k, nx) and a label per state: ``box`` (uniform in the box), ``edge`` (faces, zeros,
    subnormals, the Taylor switch at 1e-4, just outside the faces), ``outside`` (1.5x the faces up to
    +-1e308) and ``nonfinite`` (NaN, +-inf in each slot).  Whether a state is in the box is decided
    afterwards from its status.

    Parameters
    ----------
    ctrl : Controller
        The designed controller: its box (in error coordinates, [-1, 1] where unbounded) and its
        permutation, x[perm[k]] = -ebar[k].
    n_box : int, optional
        Number of states drawn uniformly in the box.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    tuple of ((k, nx) ndarray, list of str)
        The states (rows, in the plant's units; may hold NaN, +-inf, subnormals) and one label per row.
    """
    rng = np.random.default_rng(seed)
    box = ctrl.sector.box
    lo = np.where(np.isfinite(box.lo), box.lo, -1.0)
    hi = np.where(np.isfinite(box.hi), box.hi, 1.0)
    nx = ctrl.nx
    perm = list(ctrl.inversion.perm)
    rows, labels = [], []

    def add(E, label):  # x[perm[k]] = -ebar[k], by indexing (a matrix product would spread an inf as NaN)
        E = np.atleast_2d(E)
        X = np.empty_like(E)
        X[:, perm] = -E
        rows.append(X)
        labels.extend([label] * len(E))

    add(rng.uniform(lo, hi, size=(n_box, nx)), "box")
    add(np.zeros(nx), "edge")
    for k in range(nx):
        for v in (lo[k], hi[k], 0.0, -0.0, 1e-9, -1e-9, 1e-4, -1e-4, 5e-324, 1e-300, lo[k] * (1 - 1e-12),
                  hi[k] * (1 - 1e-12), lo[k] * (1 + 1e-9), hi[k] * (1 + 1e-9)):
            E = rng.uniform(lo, hi, size=nx)
            E[k] = v
            add(E, "edge")
        for v in (1.5 * lo[k], 1.5 * hi[k], 1e3, -1e3, 1e22, -1e22, 1e308, -1e308):
            E = rng.uniform(lo, hi, size=nx)
            E[k] = v
            add(E, "outside")
        for v in (np.nan, np.inf, -np.inf):
            E = rng.uniform(lo, hi, size=nx)
            E[k] = v
            add(E, "nonfinite")
    return np.vstack(rows), labels
