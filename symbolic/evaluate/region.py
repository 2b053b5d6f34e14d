"""The stabilized region: which initial states on a grid of an error-state plane converge, beside the certificate.

A measurement, not a proof: :func:`stabilized_region` integrates a grid of starts in one coordinate plane (the
other coordinates 0) over a multiple of the box on the true plant (:func:`~.batch.integrate_batch`,
saturation on by default) and marks the points whose :math:`\\|\\bar e(T)\\|_\\infty` falls below a tolerance;
:func:`region_figure` draws them with the certified ellipsoid's projection and the box edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from ..base.output import OutputDir
from ..design.controller import Controller
from ..errors import MonteCarloError
from .batch import BatchLaw, integrate_batch


@dataclass(frozen=True, eq=False)
class Region:
    """Which initial states on a grid of a coordinate plane (other coordinates 0) converge."""

    plane: tuple[int, int]
    names: tuple[str, str]
    a: np.ndarray
    b: np.ndarray
    converged: np.ndarray
    in_ellipsoid: np.ndarray
    t_final: float
    saturate: bool
    info: dict = field(default_factory=dict)

    @property
    def fraction(self) -> float:
        """Fraction of the grid points that converge."""
        return float(np.mean(self.converged))

    def measure(self) -> str:
        """What :attr:`fraction` counts, in words.

        Returns
        -------
        str
            The grid size, its extent relative to the box, the plane, the convergence threshold and the saturation.
        """
        g = self.converged.shape
        ext = self.info.get("extent", 1.0)
        tol = self.info.get("tol", 1e-3)
        return (f"a {g[0]} x {g[1]} grid over {ext:g} x the box in the ({self.names[0]}, {self.names[1]}) plane, "
                f"other coordinates 0; a point converges when |ebar({self.t_final:g} s)|inf <= {tol:g} "
                f"(saturation {'on' if self.saturate else 'off'})")

    def __str__(self) -> str:
        return (f"stabilized region: {self.fraction:.1%} of the points converge, on {self.measure()}; the certified "
                f"ellipsoid covers {np.mean(self.in_ellipsoid):.1%} of them; converged outside it: "
                f"{int(np.sum(self.converged & ~self.in_ellipsoid))}; not converged inside it: "
                f"{int(np.sum(~self.converged & self.in_ellipsoid))}")


def _box_limits(ctrl: Controller, k: int, extent: float) -> tuple[float, float]:
    box = ctrl.sector.box
    lo, hi = box.lower[k], box.upper[k]
    if not (math.isfinite(lo) and math.isfinite(hi)):
        Pinv = np.linalg.inv(ctrl.design.P)
        r = math.sqrt(Pinv[k, k])
        lo, hi = -r, r
    return extent * lo, extent * hi


def stabilized_region(ctrl: Controller, grid: int = 41, plane: tuple[int, int] = (0, 1), t_final: float = 5.0,
                      *, extent: float = 1.0, dt: float = 1e-3, saturate: bool = True, tol: float = 1e-3,
                      law: ca.Function | BatchLaw | None = None) -> Region:
    """Grid ``grid x grid`` over ``extent`` times the box in the error-state plane ``plane`` (other
    coordinates 0); a point converges when :math:`\\|\\bar e(T)\\|_\\infty \\le` ``tol``
    (and never diverged).

    Parameters
    ----------
    ctrl : Controller
        The design (box, P, the true plant).
    grid : int
        Points per axis.
    plane : (int, int)
        The two error-state coordinates spanned, indices in the inversion's order.
    t_final : float
        Horizon T [s].
    extent : float
        Multiple of the box spanned on each axis (a coordinate without finite bounds spans the ellipsoid's
        projection :math:`\\pm\\sqrt{(P^{-1})_{kk}}` instead).
    dt : float
        RK4 step [s].
    saturate : bool
        Clip tau to :math:`\\pm\\tau_{max}` (on: what the real actuator does).
    tol : float
        Convergence threshold on :math:`\\|\\bar e(T)\\|_\\infty`.
    law : casadi.Function or callable or None
        The law to run; None means the design's own.

    Returns
    -------
    Region
        The grid, which points converged and which lie in the certified ellipsoid.

    Raises
    ------
    MonteCarloError
        When ``plane`` is not two different coordinate indices of the error state.
    """
    i, j = plane
    nx = ctrl.nx
    if not (0 <= i < nx and 0 <= j < nx and i != j):
        raise MonteCarloError(f"plane {plane} must be two different indices in 0..{nx - 1}")
    a = np.linspace(*_box_limits(ctrl, i, extent), grid)
    b = np.linspace(*_box_limits(ctrl, j, extent), grid)
    A, B = np.meshgrid(a, b, indexing="ij")
    E0 = np.zeros((A.size, nx))
    E0[:, i], E0[:, j] = A.ravel(), B.ravel()
    Xf, alive = integrate_batch(ctrl, ctrl.inversion.x_of_e(E0), t_final, dt, law=law, saturate=saturate,
                                what=f"region {grid}x{grid}")
    fin = np.max(np.abs(ctrl.inversion.e_of_x(Xf)), axis=1)
    conv = (alive & (fin <= tol)).reshape(A.shape)
    V = np.einsum("ki,ij,kj->k", E0, ctrl.design.P, E0).reshape(A.shape)
    names = ctrl.inversion.state_names
    return Region(plane=(i, j), names=(names[i], names[j]), a=a, b=b, converged=conv, in_ellipsoid=V <= 1.0,
                  t_final=t_final, saturate=saturate, info={"extent": extent, "tol": tol, "grid": grid})


def region_figure(region: Region, ctrl: Controller, *, title: str | None = None):
    """Converged grid points beside the certified ellipsoid's projection onto the plane (a
    :class:`~lmict.symbolic.evaluate.plotting.Built`; render or save it, then close it).

    Parameters
    ----------
    region : Region
        The result of :func:`stabilized_region`.
    ctrl : Controller
        The design whose ellipsoid and box edges are drawn.
    title : str or None
        The axes title; None: the plane and the converging fraction.

    Returns
    -------
    Built
        Stem ``region_<i>_<j>``, the open figure, and a plain-text caption saying what every mark is.
    """
    from ..text.names import axis_label, plain, tex
    from .figures import box_edges, ellipse_points
    from .plotting import Built, new_figure, outside_legend, slug, style, tidy_axes

    plant = ctrl.plant
    coords = plant.names
    tol = region.info.get("tol", 1e-3)
    ext = region.info.get("extent", 1.0)
    n0, n1 = region.names
    which = "certified" if ctrl.design.certificate.certified else "NOT certified"
    with style():
        fig, ax = new_figure((5.6, 5.4))
        A, B = np.meshgrid(region.a, region.b, indexing="ij")
        conv = f"converges: $\\|\\bar{{e}}({region.t_final:g}\\,\\mathrm{{s}})\\|_\\infty \\leq$ {tol:g}"
        ax.scatter(A[region.converged], B[region.converged], s=7, c="tab:green", label=conv)
        ax.scatter(A[~region.converged], B[~region.converged], s=9, c="tab:red", marker="x",
                   label="does not converge (or diverges)")
        ex, ey = ellipse_points(ctrl.design.P, region.plane)
        ax.plot(ex, ey, "k-", lw=1.5, label=f"projection of $\\bar{{e}}^TP\\bar{{e}} \\leq 1$ ({which})")
        box_edges(ax, ctrl, region.plane)
        ax.set_xlabel(axis_label(n0, plant.units, coords))
        ax.set_ylabel(axis_label(n1, plant.units, coords))
        g = region.converged.shape
        ax.set_title(title or f"stabilized region on ({tex(n0, coords)}, {tex(n1, coords)}):\n"
                              f"{region.fraction:.0%} of a {g[0]}x{g[1]} grid over {ext:g}x the box converges")
        tidy_axes(ax)
        outside_legend(fig, ax)
    cap = (f"Initial error states on a {g[0]} x {g[1]} grid over {ext:g} x the box in the ({plain(n0, coords)}, "
           f"{plain(n1, coords)}) plane, the other coordinates 0, simulated for {region.t_final:g} s on the true "
           f"plant (saturation {'on' if region.saturate else 'off'}). Green: |ē(T)|∞ ≤ {tol:g}; red crosses: not. "
           f"{region.fraction:.1%} of the grid points converge. Black: the {which} ellipsoid projected onto the "
           "plane (its slice, where the other coordinates are 0, lies inside it). Dashed: the box edges.")
    return Built(f"region_{slug(n0)}_{slug(n1)}", fig, cap,
                 f"stabilized region on ({plain(n0, coords)}, {plain(n1, coords)})")


def region_file_name(ctrl: Controller, plane: tuple[int, int] = (0, 1), fmt: str = "png") -> str:
    """The default file name of the region plot on ``plane`` (``region_<i>_<j>.<fmt>``).

    Parameters
    ----------
    ctrl : Controller
        The design (its error-state names, slugged).
    plane : (int, int)
        The error-state coordinates of the plot.
    fmt : str
        One of :data:`~lmict.symbolic.evaluate.plotting.FORMATS` (checked: OutputPathError otherwise).

    Returns
    -------
    str
        The file name, e.g. ``region_theta_dtheta.png``.
    """
    from .plotting import check_format, slug

    names = ctrl.inversion.state_names
    return f"region_{slug(names[plane[0]])}_{slug(names[plane[1]])}.{check_format(fmt)}"


def plot_region(region: Region, ctrl: Controller, out: OutputDir, name: str | None = None, *, fmt: str = "png",
                title: str | None = None) -> Path:
    """Write :func:`region_figure` as ``name`` (default ``region_<i>_<j>.<fmt>``) into ``out``.

    Parameters
    ----------
    region : Region
        The result of :func:`stabilized_region`.
    ctrl : Controller
        The design drawn with it.
    out : OutputDir
        The folder written into (safe output).
    name : str or None
        File name; None means :func:`region_file_name`.
    fmt : str
        Figure format (png, svg or pdf).
    title : str or None
        Axes title; None: the default of :func:`region_figure`.

    Returns
    -------
    pathlib.Path
        The file written (the figure is closed either way).
    """
    from .plotting import check_format, close, save_figure

    check_format(fmt)
    built = region_figure(region, ctrl, title=title)
    try:
        return save_figure(built.fig, out, name or region_file_name(ctrl, region.plane, fmt))
    finally:
        close(built)

__all__ = ["Region", "plot_region", "region_figure", "region_file_name", "stabilized_region"]
