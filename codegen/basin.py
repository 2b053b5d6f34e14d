"""The certified region beside the true basin, estimated by simulation (issue 27).

The certificate proves that every start in :math:`\\{\\bar e^TP\\bar e \\le 1\\}` converges with
:math:`|\\tau| \\le \\tau_{max}`.  How much of the true basin that is, a simulation can estimate (an estimate,
not a claim): starts on a grid of a plane of the error state the user names (the other coordinates 0), each
integrated on the true plant by the compiled Monte-Carlo kernel (:class:`~lmict.codegen.montecarlo.MCKernel`:
the user's expressions, RK4, the design's law, no saturation), kept when it never diverged, ends with
:math:`\\|\\bar e(T)\\|_\\infty \\le` ``tol`` and :math:`\\max_t|\\tau_k(t)| \\le \\tau_{max,k}` throughout.

On the plane the certified states are the ellipsoid's *slice* (:math:`\\bar e_{other} = 0`):
:attr:`Basin.fraction` is the share of the kept grid points that lie in it, the fraction of the basin's slice
that is certified.  A certified start need not be kept (the certificate proves the decay rate alpha, not
convergence to ``tol`` within ``t_final``); one that diverges, exceeds tau_max or breaks
:math:`V(t) \\le V(0)e^{-2\\alpha t}` would contradict the certificate: those are counted
(:attr:`Basin.contradictions`) and printed.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..symbolic.base.output import OutputDir
from ..symbolic.design.controller import Controller
from ..symbolic.errors import MonteCarloError
from .montecarlo import MCKernel, choose_engine

if TYPE_CHECKING:                       # annotations only: the figures module loads matplotlib
    from ..symbolic.evaluate.plotting import Built

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Basin:
    """Grid points of a plane that converge within the torque limit, and those that are certified."""

    plane: tuple[int, int]
    names: tuple[str, str]
    a: np.ndarray
    b: np.ndarray
    kept: np.ndarray
    certified: np.ndarray
    #: grid points where the run diverged, exceeded tau_max or broke the decay bound
    broken: np.ndarray
    t_final: float
    tol: float
    extent: float
    engine: str
    seconds: float

    @property
    def fraction(self) -> float:
        """Share of the kept grid points inside the certified slice (nan when none is kept)."""
        n = int(np.sum(self.kept))
        return float(np.sum(self.kept & self.certified)) / n if n else math.nan

    @property
    def contradictions(self) -> int:
        """Certified grid points whose run broke a claim of the certificate (each a counterexample)."""
        return int(np.sum(self.certified & self.broken))

    def __str__(self) -> str:
        g = self.kept.shape
        return (f"basin on ({self.names[0]}, {self.names[1]}), other coordinates 0: {int(self.kept.sum())} of the "
                f"{g[0]} x {g[1]} grid over {self.extent:g} x the box converge (|e({self.t_final:g} s)|inf <= "
                f"{self.tol:g}) with |tau| <= tau_max throughout; {int(self.certified.sum())} lie in the certified "
                f"slice e'Pe <= 1: {self.fraction:.1%} of the simulated basin is certified"
                + (f"; {self.contradictions} certified points broke a claim (contradicting the certificate)"
                   if self.contradictions else "") + f" ({self.engine}, {self.seconds:.1f} s)")

    def to_dict(self) -> dict:
        """The basin's figures as JSON-ready data (the report's and ``simulate --basin``'s record).

        Returns
        -------
        dict
            The plane's names, the grid shape, extent, horizon [s] and tolerance, the number of kept and of
            certified grid points, the certified fraction (None when no point is kept), the contradictions
            and the engine.
        """
        return {"plane": list(self.names), "grid": list(self.kept.shape), "extent": self.extent,
                "t_final": self.t_final, "tol": self.tol, "kept": int(self.kept.sum()),
                "certified": int(self.certified.sum()),
                "fraction_certified": None if math.isnan(self.fraction) else self.fraction,
                "contradictions": self.contradictions, "engine": self.engine}


def plane_of(ctrl: Controller, names: str | Sequence[str]) -> tuple[int, int]:
    """``"e_theta,de_theta"`` or a pair of error-state names -> their indices.

    Parameters
    ----------
    ctrl : Controller
        The designed controller; its inversion names the error-state coordinates.
    names : str or sequence of str
        Two different error-state names, comma-separated or as a pair.

    Returns
    -------
    tuple of (int, int)
        Their indices in the error state :math:`\\bar e`.

    Raises
    ------
    MonteCarloError
        Not two different error-state names.
    """
    parts = [p.strip() for p in names.split(",")] if isinstance(names, str) else list(names)
    known = list(ctrl.inversion.state_names)
    if len(parts) != 2 or parts[0] == parts[1] or not all(p in known for p in parts):
        raise MonteCarloError(f"basin plane {names!r}: name two different error-state coordinates, e.g. "
                              f"{known[0]},{known[len(known) // 2]} (the coordinates are {known})")
    return known.index(parts[0]), known.index(parts[1])


def estimate_basin(ctrl: Controller, plane: tuple[int, int] | str | Sequence[str] = (0, 1), *, grid: int = 41,
                   extent: float = 2.0, t_final: float = 10.0, tol: float = 1e-3, dt: float = 1e-3,
                   kernel: MCKernel | None = None) -> Basin:
    """Simulate a ``grid x grid`` of starts over ``extent`` times the box in ``plane`` (module docstring).

    Parameters
    ----------
    ctrl : Controller
        The designed controller; the runs are on the true plant, without saturation.
    plane : tuple of (int, int), str or sequence of str, optional
        The two error-state coordinates of the plane (indices, or names for :func:`plane_of`); the other
        coordinates start at 0.
    grid : int, optional
        Points per axis, 2 .. 401.
    extent : float, optional
        The grid spans ``extent`` times the box's bounds on each axis, (0, 100].
    t_final : float, optional
        Simulated time of each run [s], (0, 1000].
    tol : float, optional
        A run converges when :math:`\\|\\bar e(T)\\|_\\infty \\le` ``tol`` (in the error state's units).
    dt : float, optional
        RK4 step [s] of a kernel built here.
    kernel : MCKernel, optional
        A compiled kernel of this controller at its dt; None builds one.

    Returns
    -------
    Basin
        The kept (converged with |tau| <= tau_max throughout), certified (:math:`\\bar e^TP\\bar e \\le 1`)
        and broken grid points, with the run's settings and wall time.

    Raises
    ------
    MonteCarloError
        A bad plane, grid, extent or horizon, or no C compiler for the kernel.
    """
    i, j = plane_of(ctrl, plane) if not (isinstance(plane, tuple) and all(isinstance(v, int) for v in plane)) \
        else plane
    nx = ctrl.nx
    if not (0 <= i < nx and 0 <= j < nx and i != j):
        raise MonteCarloError(f"plane {plane} must be two different indices in 0..{nx - 1}")
    if not (isinstance(grid, int) and 2 <= grid <= 401):
        raise MonteCarloError(f"grid = {grid!r} must be an integer from 2 to 401")
    if not (math.isfinite(extent) and 0 < extent <= 100 and math.isfinite(t_final) and 0 < t_final <= 1e3):
        raise MonteCarloError(f"extent = {extent!r} must be in (0, 100], t_final = {t_final!r} in (0, 1000] s")
    choose_engine("compiled")
    t0 = time.perf_counter()
    box = ctrl.sector.box
    a = np.linspace(extent * box.lower[i], extent * box.upper[i], grid)
    b = np.linspace(extent * box.lower[j], extent * box.upper[j], grid)
    A, B = np.meshgrid(a, b, indexing="ij")
    E0 = np.zeros((A.size, nx))
    E0[:, i], E0[:, j] = A.ravel(), B.ravel()
    kernel = kernel or MCKernel(ctrl, dt)
    alpha = float(ctrl.design.spec.alpha)
    Xf, alive, st = kernel.run(ctrl.inversion.x_of_e(E0), t_final, alpha, what=f"basin {grid}x{grid}")
    fin = np.where(alive, np.max(np.abs(ctrl.inversion.e_of_x(Xf)), axis=1), np.inf)
    tmax = ctrl.design.spec.tau_limits(ctrl.nu) if ctrl.design.spec.tau_max is not None else None
    within = np.ones(len(E0), bool) if tmax is None else st["tau"] <= min(tmax) * (1 + 1e-12)
    kept = (alive & (fin <= tol) & within).reshape(A.shape)
    broken = (~alive | ~within | ~(st["decay"] <= 1 + 1e-6)).reshape(A.shape)
    V = np.einsum("ki,ij,kj->k", E0, np.asarray(ctrl.design.P, float), E0).reshape(A.shape)
    names = ctrl.inversion.state_names
    out = Basin((i, j), (names[i], names[j]), a, b, kept, V <= 1.0, broken, float(t_final), float(tol), float(extent),
                kernel.describe(), time.perf_counter() - t0)
    log.info("%s", out)
    return out


def basin_figure(basin: Basin, ctrl: Controller) -> Built:
    """The kept grid points, the certified slice and projection, the box (a
    :class:`~lmict.symbolic.evaluate.plotting.Built`).

    Parameters
    ----------
    basin : Basin
        The estimate to draw (:func:`estimate_basin`).
    ctrl : Controller
        The controller it was estimated for (P, the box, the plant's names and units).

    Returns
    -------
    Built
        The figure, its file stem ``basin_<i>_<j>``, its caption and its title.
    """
    from ..symbolic.evaluate.figures import box_edges, ellipse_points
    from ..symbolic.evaluate.plotting import Built, new_figure, outside_legend, slug, style, tidy_axes
    from ..symbolic.text.names import axis_label, plain, tex

    coords = ctrl.plant.names
    n0, n1 = basin.names
    with style():
        fig, ax = new_figure((5.6, 5.4))
        A, B = np.meshgrid(basin.a, basin.b, indexing="ij")
        ax.scatter(A[basin.kept], B[basin.kept], s=7, c="tab:green",
                   label=f"converges with $|\\tau| \\leq \\tau_{{max}}$ (simulated, {basin.t_final:g} s)")
        ax.scatter(A[~basin.kept], B[~basin.kept], s=9, c="tab:red", marker="x", label="does not")
        for slice_, ls, what in ((True, "k-", "certified: slice of $\\bar{e}^TP\\bar{e} \\leq 1$"),
                                 (False, "k:", "its projection")):
            ex, ey = ellipse_points(np.asarray(ctrl.design.P, float), basin.plane, slice_=slice_)
            ax.plot(ex, ey, ls, lw=1.5, label=what)
        box_edges(ax, ctrl, basin.plane)
        ax.set_xlabel(axis_label(n0, ctrl.plant.units, coords))
        ax.set_ylabel(axis_label(n1, ctrl.plant.units, coords))
        ax.set_title(f"basin on ({tex(n0, coords)}, {tex(n1, coords)}): {basin.fraction:.1%} of it certified")
        tidy_axes(ax)
        outside_legend(fig, ax)
    cap = (f"Starts on a {basin.kept.shape[0]} x {basin.kept.shape[1]} grid over {basin.extent:g} x the box in the "
           f"({plain(n0, coords)}, {plain(n1, coords)}) plane, other coordinates 0, simulated on the true plant "
           f"without saturation. Green: the run converges (|ē(T)|∞ ≤ {basin.tol:g}) with |τ| ≤ τ_max throughout. "
           f"Solid: the certified slice; dotted: the certified ellipsoid's projection. {basin.fraction:.1%} of the "
           "green points are certified (an estimate of the basin, not a claim).")
    return Built(f"basin_{slug(n0)}_{slug(n1)}", fig, cap, f"basin on ({plain(n0, coords)}, {plain(n1, coords)})")


def plot_basin(basin: Basin, ctrl: Controller, out: OutputDir, *, fmt: str = "png") -> Path:
    """Write :func:`basin_figure` as ``basin_<i>_<j>.<fmt>`` into ``out`` (an OutputDir); returns the path.

    Parameters
    ----------
    basin : Basin
        The estimate to draw.
    ctrl : Controller
        The controller it was estimated for.
    out : OutputDir
        The figures' folder.
    fmt : str, optional
        A format of :data:`lmict.symbolic.evaluate.plotting.FORMATS`.

    Returns
    -------
    Path
        The file written.
    """
    from ..symbolic.evaluate.plotting import check_format, close, save_figure, slug

    built = basin_figure(basin, ctrl)
    try:
        return save_figure(built.fig, out, f"basin_{slug(basin.names[0])}_{slug(basin.names[1])}.{check_format(fmt)}")
    finally:
        close(built)
