"""Figures of a simulated run: each state, the input, V(t), and the certified ellipsoid's projections.

Generic in the plant: symbols and units are the user's (:mod:`~lmict.symbolic.text.names`,
``plant.units``), file names and titles go by coordinate (``state_theta``, ``state_dtheta``,
``input_torque`` or ``input_voltage``, ``lyapunov``, ``ellipsoid_<i>_<j>``).  Figures of the paper's
own run may carry the paper's numbering and wording: the caller passes ``captions``
(:attr:`lmict.symbolic.library.paper.PaperCase.figure_captions`), nothing here guesses it from a name.

Every mark is named in the legend, which sits outside the axes (constrained layout), and in the
figure's ``caption`` (plain text, e.g. for a report):

* time plots: the trajectory, the design's output bounds :math:`|\\bar e_k| \\le \\lambda` that select one
  coordinate (dashed), the disturbance edges (dotted);
* the input: the commanded torque per actuator, or the paper's interface voltage, with the limits
  :math:`\\pm\\tau_{max}` or :math:`\\pm\\tau_{max}/9.6` (dashed);
* ``lyapunov``: :math:`V(t) = \\bar e^TP\\bar e` (log axis), the decay bound :math:`V(0)e^{-2\\alpha t}`
  and the level 1 — called certified only when the certificate holds and the run is one it covers;
* ``ellipsoid_<i>_<j>``: the projection of :math:`\\{\\bar e^TP\\bar e \\le 1\\}` onto coordinates (i, j),
  the ellipse :math:`y^T((P^{-1})_{[i,j],[i,j]})^{-1}y \\le 1`, with the trajectory and the box edges.

Formats: png, svg, pdf (:data:`~lmict.symbolic.evaluate.plotting.FORMATS`); SVG text is drawn as paths and
carries no date, so a figure renders the same anywhere and is byte-identical when redrawn.  The primitives (the
style, a new figure, rendering, saving) are :mod:`.plotting`, below this module in ``evaluate/``; the stabilized
region (:mod:`.region`) draws with this module's geometry (:func:`ellipse_points`, :func:`box_edges`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..base.output import OutputDir
from ..design.controller import Controller
from ..text.names import axis_label, plain, tex, tex_force
from .plotting import (
    DPI,
    Built,
    Rendered,
    check_format,
    close,
    new_figure,
    outside_legend,
    rendered,
    save_figure,
    slug,
    style,
    tidy_axes,
)
from .simulation import VOLTAGE_GAIN, Trajectory

log = logging.getLogger(__name__)

def ellipse_points(P: np.ndarray, plane: tuple[int, int], level: float = 1.0,
                   k: int = 361, *, slice_: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Boundary of the projection of :math:`\\{e^TPe \\le level\\}` onto coordinates ``plane``.

    The projection is :math:`\\{y : y^TS^{-1}y \\le level\\}` with :math:`S = (P^{-1})_{[i,j],[i,j]}`, so
    :math:`y = \\sqrt{level}\\,L[\\cos s, \\sin s]^T` with :math:`S = LL^T`.  ``slice_``: the slice by the plane
    (every other coordinate 0) instead, :math:`S = (P_{[i,j],[i,j]})^{-1}`: the states of the plane that are
    certified, much smaller than the projection when the ellipsoid is thin and oblique.

    Parameters
    ----------
    P : (d, d) ndarray
        Symmetric positive definite matrix of the ellipsoid.
    plane : (int, int)
        The coordinates (i, j) projected onto.
    level : float
        The level of :math:`e^TPe` (1: the certified ellipsoid).
    k : int
        Number of points on the closed curve (first and last equal).
    slice_ : bool
        The slice (other coordinates 0) instead of the projection.

    Returns
    -------
    x, y : (k,) ndarray
        Coordinates i and j of the boundary.
    """
    i, j = plane
    S = np.linalg.inv(P[np.ix_([i, j], [i, j])]) if slice_ else np.linalg.inv(P)[np.ix_([i, j], [i, j])]
    L = np.linalg.cholesky(S)
    s = np.linspace(0, 2 * np.pi, k)
    y = np.sqrt(level) * (L @ np.vstack([np.cos(s), np.sin(s)]))
    return y[0], y[1]


def _coordinate_bounds(ctrl: Controller) -> dict[int, float]:
    """Plant-state index -> bound, from outputs :math:`|C\\bar e| \\le \\lambda` whose row selects one
    coordinate."""
    out: dict[int, float] = {}
    perm = ctrl.inversion.perm
    for o in ctrl.design.spec.outputs:
        for row in np.atleast_2d(np.asarray(o.C, float)):
            nz = np.flatnonzero(row)
            if nz.size == 1:
                k = int(nz[0])
                out[perm[k]] = float(o.bound) / abs(row[k])
    return out


def _fmt_times(ts) -> str:
    return ", ".join(f"{t:g}" for t in ts) + " s"


def _run_words(traj: Trajectory) -> str:
    mode = "continuous time" if traj.mode == "continuous" else traj.mode
    return f"{mode}, {traj.actuator} actuator"


def fit_time_axis(ax, traj: Trajectory) -> None:
    """The time axis sized to the transient: up to 1.5 times the time V(t) first falls below 1e-6 V(0) (at least
    the last disturbance switch plus as much again), the whole run when V never gets there.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        A time plot; its x limits are set only when the transient ends before the run.
    traj : Trajectory
        The run plotted (its V and disturbance breakpoints).
    """
    V = np.asarray(traj.V, float)
    t = np.asarray(traj.t, float)
    if len(t) < 2 or not np.isfinite(V[0]) or V[0] <= 0:
        return
    below = np.flatnonzero(np.isfinite(V) & (V <= 1e-6 * V[0]))
    if not below.size:
        return
    end = 1.5 * float(t[below[0]])
    if traj.breakpoints:
        end = max(end, 2 * max(traj.breakpoints) - float(t[0]))
    if end < float(t[-1]):
        ax.set_xlim(float(t[0]), end)


def _disturbance_marks(ax, traj: Trajectory) -> str:
    for n, tb in enumerate(traj.breakpoints):
        ax.axvline(tb, ls=":", c="0.45", lw=0.9,
                   label=f"disturbance switched on / off (t = {_fmt_times(traj.breakpoints)})" if n == 0 else None)
    if not traj.breakpoints:
        return ""
    return f" Dotted: the disturbance is switched on and off at t = {_fmt_times(traj.breakpoints)}."


def _planes(n: int) -> list[tuple[int, int]]:
    """The error-state planes of the ellipsoid figures: (first, second coordinate), (first, its rate)."""
    return [(0, 1), (0, n)] if n > 1 else [(0, n)]


def figure_names(ctrl: Controller, fmt: str = "png", *, voltage: bool = False,
                 captions: Mapping | None = None) -> list[str]:
    """The file names :func:`paper_figures` writes, in order (known before the run, to check them first).

    ``voltage``: the run's actuator is not the ideal one (the input figure shows the voltage).

    Parameters
    ----------
    ctrl : Controller
        The design (its plant's state names and the error-state names of the ellipsoid planes).
    fmt : str
        ``"png"``, ``"svg"`` or ``"pdf"`` (checked).
    voltage : bool
        The input figure is the voltage (``input_voltage``) instead of the torque.
    captions : mapping or None
        The paper's numbering and wording (:attr:`lmict.symbolic.library.paper.PaperCase.figure_captions`):
        state name, ``"input_torque"`` or ``"input_voltage"`` -> (file stem, title words); None: the generic
        names and titles.

    Returns
    -------
    list of str
        One name per state, then the input, ``lyapunov`` and the ellipsoid planes, each ``<stem>.<fmt>``.
    """
    check_format(fmt)
    caps = captions or {}
    enames = ctrl.inversion.state_names
    key = "input_voltage" if voltage else "input_torque"
    stems = [caps[nm][0] if nm in caps else f"state_{nm}" for nm in ctrl.plant.state_names]
    stems += [caps[key][0] if key in caps else key, "lyapunov"]
    stems += [f"ellipsoid_{slug(enames[i])}_{slug(enames[j])}" for i, j in _planes(ctrl.plant.n)]
    return [f"{s}.{fmt}" for s in stems]


def _state_figures(traj: Trajectory, ctrl: Controller, captions: Mapping) -> list[Built]:
    plant = ctrl.plant
    units, coords = plant.units, plant.names
    bounds = _coordinate_bounds(ctrl)
    out = []
    for k, nm in enumerate(plant.state_names):
        fig, ax = new_figure((6.4, 3.6))
        ax.plot(traj.t, traj.x[:, k], lw=1.2, label=f"{tex(nm, coords)}(t), true plant in closed loop")
        cap = f"{plain(nm, coords)}(t) on the simulated run ({_run_words(traj)})."
        if k in bounds:
            b = bounds[k]
            e = "e_" + nm if k < plant.n else "de_" + nm[1:]
            u = units.of(nm)
            txt = f"{b:g}{' ' + u if u else ''}"
            ax.axhline(b, ls="--", c="k", lw=0.9, label=f"design bound $|{tex(e, coords)[1:-1]}|$ ≤ {txt}")
            ax.axhline(-b, ls="--", c="k", lw=0.9)
            cap += f" Dashed: the design's output bound |{plain(e, coords)}| ≤ {txt}."
        cap += _disturbance_marks(ax, traj)
        fit_time_axis(ax, traj)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(axis_label(nm, units, coords))
        if nm in captions:
            ax.set_title(f"{captions[nm][1]} {tex(nm, coords)} ({_run_words(traj)})")
            title = f"{captions[nm][1]} {plain(nm, coords)}"
        else:
            ax.set_title(f"{tex(nm, coords)}(t) ({_run_words(traj)})")
            title = f"{plain(nm, coords)}(t)"
        tidy_axes(ax)
        outside_legend(fig, ax)
        out.append(Built("", fig, cap, title))
    return out


def _input_figure(traj: Trajectory, ctrl: Controller, captions: Mapping) -> Built:
    plant = ctrl.plant
    coords = plant.names
    rows = traj.torque_rows or tuple(ctrl.inversion.rows_a)
    tmax = ctrl.design.spec.tau_limits(len(rows)) if ctrl.design.spec.tau_max is not None else None
    fig, ax = new_figure((6.4, 3.6))
    if traj.v is not None:
        key = "input_voltage"
        for j, r in enumerate(rows):
            who = f" ({tex_force(coords[r])})" if len(rows) > 1 else ""
            ax.plot(traj.t, traj.v[:, j], lw=1.2, label=f"$v${who}, interface $v = -\\tau/{VOLTAGE_GAIN:g}$")
        ax.set_ylabel("$v$ [V]")
        cap = f"Interface voltage v = -τ/{VOLTAGE_GAIN:g} applied on the run ({_run_words(traj)})."
        if tmax is not None:
            for j, lim in enumerate(sorted(set(tmax))):
                vl = lim / VOLTAGE_GAIN
                ax.axhline(vl, ls="--", c="k", lw=0.9,
                           label=f"limits $\\pm\\tau_{{max}}/{VOLTAGE_GAIN:g}$ = ±{vl:.4g} V" if j == 0 else None)
                ax.axhline(-vl, ls="--", c="k", lw=0.9)
            cap += f" Dashed: the limits ±τ_max/{VOLTAGE_GAIN:g} of the voltage."
        words = "voltage input"
    else:
        key = "input_torque"
        fu = [plant.units.force(coords[r]) for r in rows]
        for j, r in enumerate(rows):
            unit = f" [{fu[j]}]" if fu[j] and len(set(fu)) > 1 else ""
            ax.plot(traj.t, traj.tau[:, j], lw=1.2, label=f"commanded {tex_force(coords[r])}{unit}")
        ax.set_ylabel(f"$\\tau$ [{fu[0]}]" if fu[0] and len(set(fu)) == 1 else "$\\tau$")
        cap = (f"Commanded generalized force τ = law(x) on the run ({_run_words(traj)}), on the actuated "
               f"coordinate{'s' if len(rows) > 1 else ''} {', '.join(plain(coords[r]) for r in rows)}.")
        if tmax is not None:
            for j, r in enumerate(rows):
                u = f" {fu[j]}" if fu[j] else ""
                ax.axhline(tmax[j], ls="--", c=f"C{j}" if len(rows) > 1 else "k", lw=0.9,
                           label=f"limits $\\pm\\tau_{{max}}$ = ±{tmax[j]:g}{u}"
                                 + (f" on {tex_force(coords[r])}" if len(rows) > 1 else ""))
                ax.axhline(-tmax[j], ls="--", c=f"C{j}" if len(rows) > 1 else "k", lw=0.9)
            cap += " Dashed: the actuator limits ±τ_max."
        words = "torque input"
    cap += _disturbance_marks(ax, traj)
    fit_time_axis(ax, traj)
    ax.set_xlabel("t [s]")
    if key in captions:
        words = captions[key][1]
    ax.set_title(f"{words} ({_run_words(traj)})")
    tidy_axes(ax)
    outside_legend(fig, ax)
    return Built("", fig, cap, words)


def _lyapunov_figure(traj: Trajectory, ctrl: Controller) -> Built:
    cert = ctrl.design.certificate
    alpha = float(ctrl.design.spec.alpha)
    V0 = float(traj.V[0])
    # the certificate covers a continuous-time loop with the torque applied as commanded (the voltage
    # interface is that torque scaled), from inside the ellipsoid, up to the first disturbance
    covered = cert.certified and V0 <= 1.0 and traj.mode == "continuous" and traj.actuator != "motor"
    fig, ax = new_figure((6.4, 3.6))
    V = np.maximum(traj.V, 1e-300)
    ax.semilogy(traj.t, V, lw=1.2, label="$V = \\bar{e}^TP\\bar{e}$ along the run")
    t_end = min(traj.breakpoints) if traj.breakpoints else traj.t[-1]
    sel = traj.t <= t_end
    if covered:
        why = "certified decay"
    elif not cert.certified:
        why = "aimed at, NOT certified"
    elif V0 > 1.0:
        why = "not guaranteed: the start lies outside the ellipsoid"
    elif traj.actuator == "motor":
        why = "not covered: torque applied through the motor"
    else:
        why = "not covered: this run is sampled"
    ax.semilogy(traj.t[sel], V0 * np.exp(-2 * alpha * traj.t[sel]), "k--", lw=0.9,
                label=f"$V(0)e^{{-2\\alpha t}}$, $\\alpha$ = {alpha:g} 1/s ({why})")
    level = "boundary of the certified ellipsoid" if cert.certified else "the design's ellipsoid (not certified)"
    ax.axhline(1.0, ls=":", c="tab:red", lw=0.9, label=f"$V$ = 1: {level}")
    _disturbance_marks(ax, traj)
    ax.set_ylim(max(V.min(), 1e-16) / 10, max(2.0, V.max() * 2))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("$V = \\bar{e}^TP\\bar{e}$")
    ax.set_title(f"Lyapunov function along the run ({_run_words(traj)})")
    tidy_axes(ax, log_y=True)
    outside_legend(fig, ax)
    cap = (f"V = ēᵀPē on the run (log scale). Dashed: the bound V(0)e^(-2αt), α = {alpha:g} 1/s, drawn "
           f"{'up to the first disturbance' if traj.breakpoints else 'over the run'} ({why}). Dotted red: "
           f"V = 1, {level}.")
    if traj.breakpoints:
        cap += f" Dotted grey: the disturbance is switched on and off at t = {_fmt_times(traj.breakpoints)}."
    return Built("", fig, cap, "Lyapunov function V = ēᵀPē")


def box_edges(ax, ctrl: Controller, plane: tuple[int, int]) -> list[float]:
    """Dashed box edges on both axes of an error-state plane; returns the finite edges drawn.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes of an error-state plane.
    ctrl : Controller
        The design whose box is drawn.
    plane : (int, int)
        The error-state coordinates on the x and y axes.

    Returns
    -------
    list of float
        The finite edges drawn, x-axis ones first (infinite bounds are not drawn).
    """
    box = ctrl.sector.box
    drawn, first = [], True
    for k, fn in ((plane[0], ax.axvline), (plane[1], ax.axhline)):
        for b in (box.lower[k], box.upper[k]):
            if np.isfinite(b):
                fn(b, ls="--", c="0.5", lw=0.8, label="box edge (sector model and bounds hold inside)" if first
                   else None)
                first = False
                drawn.append(float(b))
    return drawn


def _ellipsoid_figure(traj: Trajectory, ctrl: Controller, plane: tuple[int, int]) -> Built:
    i, j = plane
    enames = ctrl.inversion.state_names
    plant = ctrl.plant
    coords = plant.names
    cert = ctrl.design.certificate
    E = ctrl.inversion.e_of_x(traj.x)
    fig, ax = new_figure((5.6, 5.2))
    ex, ey = ellipse_points(ctrl.design.P, plane)
    which = "certified" if cert.certified else "NOT certified"
    ax.plot(ex, ey, "k-", lw=1.4, label=f"projection of $\\bar{{e}}^TP\\bar{{e}} \\leq 1$ ({which})")
    sx, sy = ellipse_points(ctrl.design.P, plane, slice_=True)
    ax.plot(sx, sy, "k:", lw=1.4, label="its slice (the other coordinates 0)")
    ax.plot(E[:, i], E[:, j], lw=1.0, label="trajectory $\\bar{e}(t)$")
    ax.plot(E[0, i], E[0, j], "o", c="tab:green", label="start $\\bar{e}(0)$")
    box_edges(ax, ctrl, plane)
    ax.set_xlabel(axis_label(enames[i], plant.units, coords))
    ax.set_ylabel(axis_label(enames[j], plant.units, coords))
    ax.set_title(f"ellipsoid on ({tex(enames[i], coords)}, {tex(enames[j], coords)})")
    tidy_axes(ax)
    outside_legend(fig, ax)
    cap = (f"The {which} ellipsoid ēᵀPē ≤ 1 projected onto ({plain(enames[i], coords)}, "
           f"{plain(enames[j], coords)}) (solid) and its slice by that plane, the other coordinates 0 (dotted: "
           "the certified states of the plane), with the run's error trajectory (start: green dot). Dashed: the "
           "box edges, inside which the sector model and the bounds of (9) hold.")
    return Built("", fig, cap, f"ellipsoid on ({plain(enames[i], coords)}, {plain(enames[j], coords)})")


def build_figures(traj: Trajectory, ctrl: Controller, *, captions: Mapping | None = None) -> list[Built]:
    """Draw every figure of a run (see the module docstring); the caller renders and closes them.

    Parameters
    ----------
    traj : Trajectory
        The simulated run.
    ctrl : Controller
        The design it ran (bounds, P, box, certificate).
    captions : mapping or None
        The paper's numbering and wording (:attr:`lmict.symbolic.library.paper.PaperCase.figure_captions`):
        state name, ``"input_torque"`` or ``"input_voltage"`` -> (file stem, title words); None: the generic
        names and titles.

    Returns
    -------
    list of Built
        In the order of :func:`figure_names`, each with its stem, open figure, caption and title.
    """
    caps = captions or {}
    names = figure_names(ctrl, "png", voltage=traj.v is not None, captions=caps)
    with style():
        out = _state_figures(traj, ctrl, caps)
        out.append(_input_figure(traj, ctrl, caps))
        out.append(_lyapunov_figure(traj, ctrl))
        out += [_ellipsoid_figure(traj, ctrl, plane) for plane in _planes(ctrl.plant.n)]
    return [Built(nm.rsplit(".", 1)[0], b.fig, b.caption, b.title) for nm, b in zip(names, out, strict=True)]


def render_figures(traj: Trajectory, ctrl: Controller, *, fmt: str = "svg",
                   captions: Mapping | None = None) -> list[Rendered]:
    """The figures of a run rendered in memory (for a report page).

    Parameters
    ----------
    traj : Trajectory
        The simulated run.
    ctrl : Controller
        The design it ran.
    fmt : str
        ``"png"``, ``"svg"`` or ``"pdf"`` (checked).
    captions : mapping or None
        The paper's numbering and wording (:attr:`lmict.symbolic.library.paper.PaperCase.figure_captions`):
        state name, ``"input_torque"`` or ``"input_voltage"`` -> (file stem, title words); None: the generic
        names and titles.

    Returns
    -------
    list of Rendered
        The figures of :func:`build_figures` as bytes with what they show; every figure is closed.
    """
    check_format(fmt)
    out = []
    for b in build_figures(traj, ctrl, captions=captions):
        try:
            out.append(rendered(b, fmt))
        finally:
            close(b)
    return out


def paper_figures(traj: Trajectory, ctrl: Controller, out_dir: str | Path | OutputDir, *, fmt: str = "png",
                  dpi: int = DPI, captions: Mapping | None = None) -> list[Path]:
    """Write the figures of a run (one file each, in ``fmt``) into ``out_dir``; return the paths.

    Parameters
    ----------
    traj : Trajectory
        The simulated run.
    ctrl : Controller
        The design it ran.
    out_dir : str or pathlib.Path or OutputDir
        The folder written into (every name checked before the first file is written).
    fmt : str
        ``"png"``, ``"svg"`` or ``"pdf"`` (checked).
    dpi : int
        Resolution of a png [dots per inch].
    captions : mapping or None
        The paper's numbering and wording (:attr:`lmict.symbolic.library.paper.PaperCase.figure_captions`):
        state name, ``"input_torque"`` or ``"input_voltage"`` -> (file stem, title words); None: the generic
        names and titles.

    Returns
    -------
    list of pathlib.Path
        The files written, in the order of :func:`figure_names`; every figure is closed.
    """
    check_format(fmt)
    out = out_dir if isinstance(out_dir, OutputDir) else OutputDir(out_dir)
    built = build_figures(traj, ctrl, captions=captions)
    paths: list[Path] = []
    try:
        out.check_all([f"{b.stem}.{fmt}" for b in built])
        for b in built:
            paths.append(save_figure(b.fig, out, f"{b.stem}.{fmt}", dpi))
    finally:
        for b in built:
            close(b)
    log.info("wrote %d figures to %s", len(paths), out.root)
    return paths


__all__ = ["box_edges", "build_figures", "ellipse_points", "figure_names", "paper_figures", "render_figures"]
