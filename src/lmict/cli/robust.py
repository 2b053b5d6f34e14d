"""The command-line side of robust certificates (``--uncertain``, :mod:`lmict.symbolic.robust.synthesis`): what
``design`` prints for them and what ``verify`` runs (the true plant at the corners of the parameter box and
inside it)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from ..symbolic.design.controller import Controller
from ..symbolic.errors import CommandLineError
from ..symbolic.robust.synthesis import robust_of

if TYPE_CHECKING:                       # an annotation; the robust Monte Carlo loads when verify runs it
    from ..symbolic.robust.simulation import RobustMCReport


def is_robust(ctrl: Controller) -> bool:
    """True for a design with parameter intervals.

    Parameters
    ----------
    ctrl : Controller
        The designed or loaded controller.

    Returns
    -------
    bool
        Whether its design carries a robust certificate (``--uncertain``,
        :func:`lmict.symbolic.robust.synthesis.robust_of`).
    """
    return robust_of(ctrl.design) is not None


def refuse_sampled(ctrl: Controller | None, h: float | None) -> str:
    """Why a robust design has no sampled-data certificate (and a refusal when a period was asked).

    Parameters
    ----------
    ctrl : Controller or None
        The robust controller (None before it is designed: the refusal does not depend on it).
    h : float or None
        The ``--sample-period`` asked for [s], or None.

    Returns
    -------
    str
        The note printed in place of the sampled-data verdict.

    Raises
    ------
    CommandLineError
        When a sample period is asked for with ``--uncertain``.
    """
    if h is not None:
        raise CommandLineError("--sample-period with --uncertain: the sampled-data certificate is not yet robust to "
                               "the parameter intervals; drop one of them")
    return "not covered by the robust certificate (the sampled-data claim is for the nominal parameters only)"


def verify_robust(args: argparse.Namespace, ctrl: Controller, engine: str, law: Callable | None,
                  tmpdir: Path | None) -> RobustMCReport:
    """The robust Monte Carlo of ``verify``: every corner of the parameter box and ``--param-draws`` vectors
    inside it, ``-n`` starts each (split over them), on the true plant under the nominal law (or ``--c``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``lmict verify`` command line: ``n`` (starts in all, split over the parameter vectors),
        ``t_final``, ``seed``, ``param_draws``, ``sample_period`` (refused).
    ctrl : Controller
        The designed or loaded controller.
    engine : {"compiled", "python"}
        The Monte-Carlo engine (:func:`lmict.codegen.montecarlo.choose_engine`).
    law : callable or None
        The compiled C's batched law for the python engine (``--c``), or None for the design's law.
    tmpdir : Path or None
        With ``--c``, the folder whose ``src`` holds the generated C (the compiled engine closes the loop
        with it); None otherwise.

    Returns
    -------
    RobustMCReport
        One Monte-Carlo report per parameter vector and their summary.
    """
    from ..codegen.montecarlo import monte_carlo_compiled
    from ..symbolic.evaluate.montecarlo import monte_carlo
    from ..symbolic.robust.simulation import MAX_CORNERS, robust_monte_carlo

    if args.sample_period is not None:
        refuse_sampled(ctrl, args.sample_period)
    pbox = robust_of(ctrl.design).params
    k = min(2 ** len(pbox.names), MAX_CORNERS) + args.param_draws
    n_each = max(1, args.n // k)
    if engine == "compiled":
        def run(loop, **kw):
            kw.pop("law", None)
            return monte_carlo_compiled(loop, law_c=None if tmpdir is None else tmpdir / "src", **kw)
    else:
        run = monte_carlo
    print(f"robust verify: {k} parameter vectors x {n_each} starts ({engine} engine)", file=sys.stderr)
    return robust_monte_carlo(ctrl, n=n_each, t_final=args.t_final, seed=args.seed, n_random=args.param_draws,
                              law=law, run=run)
