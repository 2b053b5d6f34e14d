"""Figures of tracking runs: reference against response per coordinate, the torque, and V(t) with its bound.

One figure ``tracking`` with a panel per coordinate (the reference :math:`q_d` dashed, the runs from the
ellipsoid thin, the run that starts on the reference bold), the torque with :math:`\\pm\\tau_{max}`, and
:math:`V(t) = \\bar e^TP\\bar e` of every run divided by its certified bound :math:`V(0)e^{-2\\alpha t}`
(the certificate says at most 1).  Symbols and units are the user's (:mod:`~lmict.symbolic.text.names`).
"""

from __future__ import annotations

import numpy as np

from ..evaluate.plotting import Built, _plt, style
from ..text.names import tex, tex_force
from .design import TrackingController
from .reference import Reference
from .simulation import TrackingRun

#: at most this many runs are drawn (all are checked)
DRAWN = 40


def tracking_figure(run: TrackingRun, ref: Reference, ctrl: TrackingController, bold: int = 0,
                    title: str = "") -> Built:
    """The figure of runs along ONE reference ``ref`` (every run of ``run`` follows it).

    Parameters
    ----------
    run : TrackingRun
        Runs along ``ref`` (at most :data:`DRAWN` are drawn).
    ref : Reference
        The reference they follow (drawn dashed, sampled at the runs' kept times).
    ctrl : TrackingController
        The law (plant names and units, tau_max, alpha).
    bold : int
        The run drawn bold (by the callers: the one that starts exactly on the reference).
    title : str
        The figure's title ("" for one naming the plant, the runs and the violations).

    Returns
    -------
    Built
        The figure ``tracking``: a panel per coordinate, the torque with its limits, and
        :math:`V/V(0)e^{-2\\alpha t}` (at most 1 where certified), with its caption.
    """
    plant, inv, d = ctrl.plant, ctrl.inversion, ctrl.design
    n, m = plant.n, inv.m
    coords = plant.names
    t = run.t
    idx = np.minimum(np.round(t / ref.dt).astype(int), ref.t.size - 1)     # the kept times on the reference
    tr = ref.t[idx]
    with style():
        fig, axes = _plt().subplots(n + 2, 1, figsize=(6.4, 1.7 * (n + 2)), sharex=True, layout="constrained")
        drawn = range(min(DRAWN, run.x.shape[0]))
        for i, ax in enumerate(axes[:n]):
            for b in drawn:
                ax.plot(t, run.x[b, :, i], color="C0", lw=0.5, alpha=0.35,
                        label="runs from the certified ellipsoid" if b == (1 if bold == 0 else 0) else None)
            ax.plot(t, run.x[bold, :, i], color="C0", lw=1.6, label="run from the reference's start")
            ax.plot(tr, ref.q[idx, i], "k--", lw=1.0, label="reference $q_d$")
            u = plant.units.of(coords[i])
            ax.set_ylabel(f"{tex(coords[i], coords)}" + (f" [{u}]" if u else ""))
        ax = axes[n]
        lim = d.spec.tau_limits(m) if d.spec.tau_max is not None else None
        for k in range(m):
            for b in drawn:
                ax.plot(t, run.tau[b, :, k], color=f"C{k + 1}", lw=0.5, alpha=0.35)
            ax.plot(t, run.tau[bold, :, k], color=f"C{k + 1}", lw=1.6, label=tex_force(coords[inv.rows_a[k]]))
            if lim is not None:
                for s in (-1, 1):
                    ax.axhline(s * lim[k], color=f"C{k + 1}", ls=":", lw=1.0,
                               label=r"$\pm\tau_{max}$" if s == 1 and k == 0 else None)
        units = {plant.units.force(coords[j]) for j in inv.rows_a} - {""}
        ax.set_ylabel("torque" + (f" [{units.pop()}]" if len(units) == 1 else ""))
        ax = axes[n + 1]
        bound = run.V[:, :1] * np.exp(-2 * d.spec.alpha * t)[None, :]
        ratio = np.divide(run.V, bound, out=np.zeros_like(run.V), where=bound > 1e-300)
        for b in drawn:
            ax.plot(t, ratio[b], color="C0", lw=0.5, alpha=0.35)
        ax.axhline(1.0, color="k", ls="--", lw=1.0, label="certified: at most 1")
        ax.set_ylabel(r"$V\,/\,V(0)e^{-2\alpha t}$")
        ax.set_xlabel("t [s]")
        ax.set_ylim(0.0, 1.15)
        for ax in axes:
            ax.grid(True, alpha=0.3)
        handles, labels = [], []
        for ax in axes:
            for h, lb in zip(*ax.get_legend_handles_labels(), strict=True):
                if lb not in labels:
                    handles.append(h)
                    labels.append(lb)
        fig.legend(handles, labels, loc="outside lower center", ncols=3, frameon=False, fontsize=8)
        axes[0].set_title(title or f"{plant.name}: tracking a feasible reference ({run.x.shape[0]} runs, "
                          f"{run.n_violations} violations)")
    caption = (f"{plant.name}: the reference (dashed) and {run.x.shape[0]} closed-loop runs of the true plant "
               f"from the certified error ellipsoid (half on its boundary); the torque with its limits; V(t) "
               f"over its certified bound V(0) exp(-2 alpha t), alpha = {d.spec.alpha:g} 1/s.")
    return Built("tracking", fig, caption, axes[0].get_title())
