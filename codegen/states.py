"""The law's inputs as the generated C takes them: plant states drawn uniformly from the certified box.

The C law takes the state as the robot reports it.  For a design about the origin that is
:math:`x = -\\Pi^T\\bar e` (the inverse of :math:`\\bar e = -\\Pi x`); about an equilibrium :math:`x^*` it is
:math:`x = x^* - \\Pi^T\\bar e` (the C computes :math:`\\bar e = \\Pi(x^* - x)`).  The benchmarks, the
single-precision report of :func:`lmict.codegen.sources.make_spec` and the tests all draw their states here,
so that "a state of the box" means one thing.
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
