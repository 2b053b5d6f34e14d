"""Figure primitives: the formats, the shared style, a new figure, tidy axes, the outside legend, rendering in
memory and writing through an output folder.

Every lmict figure is drawn with these: the plant's figures (:mod:`.figures`), the stabilized region
(:mod:`.region`), the tracking runs and the basin estimate.  This module sits below :mod:`.figures` and
:mod:`.region` in ``evaluate/`` and imports nothing from them (nor from the simulation): it knows figures, not
plants.  matplotlib is imported only when a figure is drawn.

Formats: png, svg, pdf (:data:`FORMATS`); SVG text is drawn as paths and carries no date, so a figure
renders the same anywhere and is byte-identical when redrawn.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path

from ..base.output import OutputDir
from ..errors import OutputPathError

FORMATS = ("png", "svg", "pdf")
MIME = {"png": "image/png", "svg": "image/svg+xml", "pdf": "application/pdf"}
DPI = 150
#: matplotlib settings of every figure (fonts as paths in SVG, no random ids)
RC = {"svg.fonttype": "path", "svg.hashsalt": "lmict", "font.size": 9, "axes.titlesize": 10,
      "legend.fontsize": 8, "axes.grid": True, "grid.alpha": 0.3}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def slug(s: str) -> str:
    """A file-name part: lower case letters, digits and underscores.

    Parameters
    ----------
    s : str
        Any text, e.g. a coordinate name (``"dtheta"``, ``"x_c"``).

    Returns
    -------
    str
        ``s`` lower-cased, each run of other characters replaced by one ``_``, none at the ends.
    """
    return re.sub(r"[^a-z0-9]+", "_", s.lower()).strip("_")


def check_format(fmt: str) -> str:
    """The figure format, checked against :data:`FORMATS`.

    Parameters
    ----------
    fmt : str
        ``"png"``, ``"svg"`` or ``"pdf"``.

    Returns
    -------
    str
        ``fmt`` unchanged.

    Raises
    ------
    OutputPathError
        When ``fmt`` is not one of :data:`FORMATS`.
    """
    if fmt not in FORMATS:
        raise OutputPathError(f"figure format {fmt!r}: use one of {', '.join(FORMATS)}")
    return fmt


@dataclass(frozen=True, eq=False)
class Built:
    """A drawn figure before it is written: file stem, the matplotlib figure, a plain-text caption."""

    stem: str
    fig: object
    caption: str
    title: str = ""


@dataclass(frozen=True)
class Rendered:
    """A figure rendered in memory, with what it shows (read back from its axes)."""

    name: str
    data: bytes
    fmt: str
    title: str
    xlabel: str
    ylabel: str
    legend: tuple[str, ...]
    caption: str
    heading: str = ""

    @property
    def mime(self) -> str:
        """The MIME type of :attr:`data` (for a ``data:`` URI)."""
        return MIME[self.fmt]


def style():
    """The context every lmict figure is drawn and rendered in (:data:`RC`).

    Returns
    -------
    contextlib.AbstractContextManager
        ``matplotlib.rc_context(RC)``; the settings are restored on leaving it.
    """
    import matplotlib

    return matplotlib.rc_context(RC)


def new_figure(figsize: tuple[float, float]):
    """A figure with one axes and constrained layout (titles, labels and the legend never clipped);
    draw inside :func:`style`.

    Parameters
    ----------
    figsize : (float, float)
        Width and height [inch].

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    ax : matplotlib.axes.Axes
        Its one axes.
    """
    return _plt().subplots(figsize=figsize, layout="constrained")


def tidy_axes(ax, *, log_y: bool = False) -> None:
    """At most 6 ticks an axis, and short tick labels (scientific notation for tiny or huge values).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes to tidy.
    log_y : bool
        The y axis is logarithmic: its locator and labels are left to matplotlib.
    """
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(nbins=5))
    ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=True)
    if not log_y:
        ax.yaxis.set_major_locator(MaxNLocator(nbins=5))
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useMathText=True)
    ax.grid(True, alpha=0.3)


def outside_legend(fig, ax) -> None:
    """The legend below the axes (never on the data, the bounds or the box lines).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure the legend is attached to (below its axes; nothing when the axes has no labelled mark).
    ax : matplotlib.axes.Axes
        The axes whose labelled marks are listed (one column when a label is longer than 60 characters).
    """
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        wide = max(len(lb) for lb in labels) > 60        # two such entries side by side would not fit
        fig.legend(handles, labels, loc="outside lower center", ncols=1 if wide else min(2, len(handles)),
                   frameon=False, fontsize=8)


def render(fig, fmt: str, dpi: int = DPI) -> bytes:
    """The figure's file content in ``fmt`` (no date or software stamp in SVG and PDF).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The drawn figure.
    fmt : str
        ``"png"``, ``"svg"`` or ``"pdf"``.
    dpi : int
        Resolution of the raster (png) [dots per inch].

    Returns
    -------
    bytes
        The file content; byte-identical when the same figure is redrawn (SVG and PDF carry no date).
    """
    check_format(fmt)
    meta = {"svg": {"Date": None}, "pdf": {"CreationDate": None, "Producer": None}}.get(fmt)
    buf = io.BytesIO()
    with style():
        fig.savefig(buf, dpi=dpi, format=fmt, metadata=meta)
    return buf.getvalue()


def save_figure(fig, out: OutputDir, name: str, dpi: int = DPI) -> Path:
    """Render a matplotlib figure in memory and write it through the output folder's checks.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The drawn figure.
    out : OutputDir
        The folder written into (its checks refuse paths outside it).
    name : str
        File name; its extension is the format.
    dpi : int
        Resolution of a png [dots per inch].

    Returns
    -------
    pathlib.Path
        The file written.
    """
    return out.write(name, render(fig, name.rsplit(".", 1)[-1], dpi))


def rendered(built: Built, fmt: str, dpi: int = DPI) -> Rendered:
    """Render a built figure and read its title, labels and legend back from the drawing.

    Parameters
    ----------
    built : Built
        The drawn figure (left open: the caller closes it).
    fmt : str
        ``"png"``, ``"svg"`` or ``"pdf"``.
    dpi : int
        Resolution of a png [dots per inch].

    Returns
    -------
    Rendered
        ``<stem>.<fmt>``, the bytes, the first axes' title and labels, the legend's texts, the caption and the
        heading.
    """
    fig = built.fig
    ax = fig.axes[0]
    legends = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
    data = render(fig, fmt, dpi)
    return Rendered(f"{built.stem}.{fmt}", data, fmt, ax.get_title(), ax.get_xlabel(), ax.get_ylabel(),
                    tuple(legends), built.caption, built.title)


def close(built: Built) -> None:
    """Close a built figure (matplotlib keeps every open figure in memory until it is closed).

    Parameters
    ----------
    built : Built
        The figure to close.
    """
    _plt().close(built.fig)


__all__ = ["DPI", "FORMATS", "MIME", "RC", "Built", "Rendered", "check_format", "close", "new_figure", "outside_legend",
           "render", "rendered", "save_figure", "slug", "style", "tidy_axes"]
