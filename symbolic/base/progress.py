"""Progress bars for long work (Monte Carlo, region scans, baselines; later interval bounding, large designs).

One function, :func:`bar`, makes a ``tqdm`` bar on stderr.  A bar is shown only when the stream is a
terminal and progress is not switched off, so logs, pipes, CI and tests never see control characters::

    from .progress import bar
    with bar(n_steps, "Monte Carlo 1000 x 5 s", unit="step") as pb:
        for i in range(n_steps):
            ...
            pb.update()

Switching off: :func:`set_quiet` (the command line's ``--quiet`` calls it) or the ``quiet`` argument of
one call.  A disabled bar is a real ``tqdm`` object with ``disable=True``: ``update``, ``set_postfix``
and ``close`` cost nothing and print nothing.
"""

from __future__ import annotations

import os
import sys
from typing import TextIO

from tqdm import tqdm

_QUIET = False


def set_quiet(quiet: bool) -> None:
    """Switch every later bar off (``True``) or back to the terminal rule (``False``).

    Parameters
    ----------
    quiet : bool
        True switches every bar off for the rest of the process (the command line's ``--quiet``).
    """
    global _QUIET
    _QUIET = bool(quiet)


def is_quiet() -> bool:
    """Whether :func:`set_quiet` switched the bars off.

    Returns
    -------
    bool
        The value last given to :func:`set_quiet` (False at start).
    """
    return _QUIET


def enabled(stream: TextIO | None = None, quiet: bool | None = None) -> bool:
    """A bar would be drawn on ``stream`` (default stderr): not quiet, and the stream is a terminal.

    Parameters
    ----------
    stream : TextIO or None
        The stream the bar would draw on; None means ``sys.stderr``.
    quiet : bool or None
        Overrides the global setting of :func:`set_quiet` for this question; None means use it.

    Returns
    -------
    bool
        True when not quiet and ``stream.isatty()`` is true (False for a stream without ``isatty`` or a closed
        one).
    """
    s = sys.stderr if stream is None else stream
    if _QUIET if quiet is None else quiet:
        return False
    isatty = getattr(s, "isatty", None)
    try:
        return bool(isatty and isatty())
    except (OSError, ValueError):      # a closed or detached stream
        return False


def bar(total: int | None, desc: str, *, unit: str = "it", quiet: bool | None = None,
        stream: TextIO | None = None, leave: bool = False) -> tqdm:
    """A progress bar of ``total`` steps labelled ``desc`` on stderr (or ``stream``).

    Shown only when :func:`enabled` (a terminal, not quiet); ``quiet`` overrides the global setting
    for this bar.  The bar is removed when done unless ``leave``; use it as a context manager or call
    ``close()``.

    Parameters
    ----------
    total : int or None
        The number of steps; None for a bar without a known end (a counter).
    desc : str
        The label printed before the bar.
    unit : str
        The name of one step (``"step"``, ``"box"``).
    quiet : bool or None
        As in :func:`enabled`.
    stream : TextIO or None
        Where to draw; None means ``sys.stderr``.
    leave : bool
        Keep the finished bar on screen.

    Returns
    -------
    tqdm
        The bar, disabled (drawing nothing, at no cost) when :func:`enabled` is false.
    """
    s = sys.stderr if stream is None else stream
    on = enabled(s, quiet)
    # follow the terminal's size; one that reports none (a bare pty: 0 x 0, where tqdm would hide the bar)
    # gets 80 x 24
    sized = on and min(_size(s)) > 0
    return tqdm(total=total, desc=desc, unit=unit, file=s, disable=not on, leave=leave, dynamic_ncols=sized,
                ncols=None if sized else 80, nrows=None if sized else 24, mininterval=0.2, smoothing=0.1)


def _size(stream: TextIO) -> tuple[int, int]:
    try:
        size = os.get_terminal_size(stream.fileno())
    except (AttributeError, OSError, ValueError):
        return (0, 0)
    return (size.columns, size.lines)


__all__ = ["bar", "enabled", "is_quiet", "set_quiet"]
