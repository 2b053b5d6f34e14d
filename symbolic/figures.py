"""The paper's Figs 2-6 from a simulated trajectory, plus V(t) and the certified ellipsoid.

Figures (PNG, matplotlib Agg backend), generic in the plant (coordinate names from the plant):

* ``fig2_<q1>`` ... one figure per coordinate and velocity in the paper's order for the cart-pole
  (pole angle, cart position, pole angular velocity, cart speed), with the design's bounds dashed
  (each constrained output :math:`|C\\bar e| \\le \\lambda` that selects a single coordinate);
* ``fig6_voltage`` (or ``fig6_torque`` for an ideal actuator) with the limits
  :math:`\\pm\\tau_{max}/9.6` dashed;
* ``lyapunov.png``: :math:`V(t) = \\bar e^TP\\bar e` on a log axis with :math:`e^{-2\\alpha t}V(0)` dashed;
* ``ellipsoid_<i>_<j>.png``: the projection of :math:`\\{\\bar e^TP\\bar e \\le 1\\}` onto coordinates
  (i, j), the ellipse :math:`y^T((P^{-1})_{[i,j],[i,j]})^{-1}y \\le 1`, with the trajectory.
"""

from __future__ import annotations

import io
import logging
import re
from pathlib import Path

import numpy as np

from .controller import Controller
from .output import OutputDir
from .simulation import VOLTAGE_GAIN, Trajectory

log = logging.getLogger(__name__)

#: the paper's wording for the cart-pole coordinates
PAPER_LABELS = {"theta": ("pole angle", "rad"), "x": ("cart position", "m"),
                "dtheta": ("pole angular velocity", "rad/s"), "dx": ("cart speed", "m/s")}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _slug(s: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", s.lower()).strip("_")


def ellipse_points(P: np.ndarray, plane: tuple[int, int], level: float = 1.0,
                   k: int = 361) -> tuple[np.ndarray, np.ndarray]:
    """Boundary of the projection of :math:`\\{e^TPe \\le level\\}` onto coordinates ``plane``.

    The projection is :math:`\\{y : y^TS^{-1}y \\le level\\}` with :math:`S = (P^{-1})_{[i,j],[i,j]}`, so
    :math:`y = \\sqrt{level}\\,L[\\cos s, \\sin s]^T` with :math:`S = LL^T`.
    """
    i, j = plane
    S = np.linalg.inv(P)[np.ix_([i, j], [i, j])]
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


def save_figure(fig, out: OutputDir, name: str, dpi: int = 120) -> Path:
    """Render a matplotlib figure in memory and write it through the output folder's checks."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format=name.rsplit(".", 1)[-1])
    return out.write(name, buf.getvalue())


def paper_figures(traj: Trajectory, ctrl: Controller, out_dir: str | Path | OutputDir, *,
                  dpi: int = 120) -> list[Path]:
    """Write the paper's Figs 2-6 (one PNG each) plus V(t) and ellipsoid projections; return the paths."""
    plt = _plt()
    out = out_dir if isinstance(out_dir, OutputDir) else OutputDir(out_dir)
    names = list(traj.names)
    state_names = names + [f"d{n}" for n in names]
    nx = len(state_names)
    # the paper's order for the cart-pole: q1, q2, dq1, dq2 (Figs 2, 3, 4, 5) = coordinate order
    bounds = _coordinate_bounds(ctrl)
    paths: list[Path] = []
    t = traj.t

    def finish(fig, ax, name: str, time_axis: bool = True) -> None:
        ax.grid(True, alpha=0.3)
        if time_axis:
            ax.set_xlabel("t [s]")
        fig.tight_layout()
        paths.append(save_figure(fig, out, name, dpi))
        plt.close(fig)

    for k in range(nx):
        nm = state_names[k]
        label, unit = PAPER_LABELS.get(nm, (nm, ""))
        fig, ax = plt.subplots(figsize=(7, 3))
        ax.plot(t, traj.x[:, k], lw=1.2, label=nm)
        if k in bounds:
            b = bounds[k]
            ax.axhline(b, ls="--", c="k", lw=0.9, label=f"design bound +-{b:g}")
            ax.axhline(-b, ls="--", c="k", lw=0.9)
        for tb in traj.breakpoints:
            ax.axvline(tb, ls=":", c="gray", lw=0.8)
        ax.set_ylabel(f"{nm} [{unit}]" if unit else nm)
        ax.set_title(f"Fig. {k + 2}: {label} ({traj.mode})")
        ax.legend(loc="upper right", fontsize=8)
        finish(fig, ax, f"fig{k + 2}_{_slug(label)}.png")

    tmax = ctrl.design.spec.tau_max
    fig, ax = plt.subplots(figsize=(7, 3))
    if traj.v is not None:
        ax.plot(t, traj.v, lw=1.2, label="v")
        if tmax is not None:
            for lim in tmax:
                ax.axhline(lim / VOLTAGE_GAIN, ls="--", c="k", lw=0.9,
                           label=f"+-tau_max/9.6 = {lim / VOLTAGE_GAIN:.4g} V")
                ax.axhline(-lim / VOLTAGE_GAIN, ls="--", c="k", lw=0.9)
        ax.set_ylabel("v [V]")
        ax.set_title(f"Fig. {nx + 2}: voltage input ({traj.mode})")
        name = f"fig{nx + 2}_voltage.png"
    else:
        ax.plot(t, traj.tau, lw=1.2, label="tau")
        if tmax is not None:
            for lim in tmax:
                ax.axhline(lim, ls="--", c="k", lw=0.9, label=f"+-tau_max = {lim:g}")
                ax.axhline(-lim, ls="--", c="k", lw=0.9)
        ax.set_ylabel("tau")
        ax.set_title(f"Fig. {nx + 2}: torque input ({traj.mode})")
        name = f"fig{nx + 2}_torque.png"
    ax.legend(loc="upper right", fontsize=8)
    finish(fig, ax, name)

    alpha = float(ctrl.design.spec.alpha)
    fig, ax = plt.subplots(figsize=(7, 3))
    V = np.maximum(traj.V, 1e-300)
    ax.semilogy(t, V, lw=1.2, label="V = e'Pe")
    # the guarantee holds without disturbance: draw it up to the first disturbance edge
    t_end = min(traj.breakpoints) if traj.breakpoints else t[-1]
    sel = t <= t_end
    ax.semilogy(t[sel], traj.V[0] * np.exp(-2 * alpha * t[sel]), "k--", lw=0.9,
                label=f"V(0) exp(-2 alpha t), alpha = {alpha:g}")
    ax.axhline(1.0, ls=":", c="tab:red", lw=0.9, label="certified level 1")
    ax.set_ylim(max(V.min(), 1e-16) / 10, max(2.0, V.max() * 2))
    ax.set_ylabel("V")
    ax.set_title("Lyapunov function along the trajectory")
    ax.legend(loc="lower left", fontsize=8)
    finish(fig, ax, "lyapunov.png")

    E = ctrl.inversion.e_of_x(traj.x)
    enames = ctrl.inversion.state_names
    n = ctrl.plant.n
    planes = [(0, 1), (0, n)] if n > 1 else [(0, n)]
    for plane in planes:
        i, j = plane
        fig, ax = plt.subplots(figsize=(5, 4.5))
        ex, ey = ellipse_points(ctrl.design.P, plane)
        ax.plot(ex, ey, "k-", lw=1.4, label="certified e'Pe <= 1 (projection)")
        ax.plot(E[:, i], E[:, j], lw=1.0, label="trajectory")
        ax.plot(E[0, i], E[0, j], "o", c="tab:green", label="start")
        box = ctrl.sector.box
        for k, fn in ((i, ax.axvline), (j, ax.axhline)):
            for b in (box.lower[k], box.upper[k]):
                if np.isfinite(b):
                    fn(b, ls="--", c="gray", lw=0.8)
        ax.set_xlabel(enames[i])
        ax.set_ylabel(enames[j])
        ax.set_title(f"ellipsoid projection on ({enames[i]}, {enames[j]}); box dashed")
        ax.legend(loc="upper right", fontsize=7)
        finish(fig, ax, f"ellipsoid_{_slug(enames[i])}_{_slug(enames[j])}.png", time_axis=False)
    log.info("wrote %d figures to %s", len(paths), out)
    return paths


__all__ = ["PAPER_LABELS", "ellipse_points", "paper_figures"]
