"""The true plant with parameters drawn from their intervals, under the nominal law: what ``verify`` runs for a
robust design (:mod:`lmict.symbolic.robust.synthesis`).

The law (and V, the status bits) is the design's, computed with the nominal parameters; the plant integrated is
the user's own model with the true parameters substituted (:func:`true_plant`).  The parameter vectors are every
corner of the parameter box and uniform draws inside it (:func:`parameter_draws`); each runs the Monte Carlo of
:func:`~lmict.symbolic.evaluate.montecarlo.monte_carlo` (starts in the certified ellipsoid, every claim checked
along the run).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from ..design.controller import Controller
from ..errors import MonteCarloError, UncertaintyError
from ..model.plant import Plant
from .perturbation import ParameterBox
from .synthesis import robust_of

log = logging.getLogger(__name__)

#: the most corners a verify runs (2^k for k uncertain parameters); beyond, a random subset of them
MAX_CORNERS = 64


def true_plant(plant: Plant, values: Mapping[str, float]) -> Plant:
    """The plant with some parameter values replaced (the true plant of a robust check); names checked.

    Parameters
    ----------
    plant : Plant
        The nominal plant.
    values : mapping of str to float
        The parameters' true values (a subset of ``plant.params``).

    Returns
    -------
    Plant
        A copy with those values; the expressions are the same.

    Raises
    ------
    UncertaintyError
        When a name is not a parameter of the plant.
    """
    unknown = set(values) - set(plant.params)
    if unknown:
        raise UncertaintyError(f"{sorted(unknown)} are not parameters of {plant.name!r}; its parameters are "
                               f"{sorted(plant.params)}")
    return replace(plant, params={**plant.params, **{k: float(v) for k, v in values.items()}})


@dataclass(frozen=True, eq=False)
class TrueLoop(Controller):
    """The design's controller (law, V, status: nominal) closed around a true plant with other parameters."""

    true: Plant | None = None

    @property
    def dynamics(self) -> ca.Function:
        """``f(x, tau) -> xdot`` of the true plant (its parameters), torques on the split's rows."""
        if self.true is None:
            return super().dynamics
        return self.true.dynamics_function(self.inversion.rows_a)


def parameter_draws(pbox: ParameterBox, n_random: int, seed: int = 0) -> np.ndarray:
    """Every corner of the parameter box (at most :data:`MAX_CORNERS`, a random subset beyond) and ``n_random``
    uniform draws inside it: (k, len(names)).

    Parameters
    ----------
    pbox : ParameterBox
        The declared intervals.
    n_random : int
        Uniform draws inside the box (negative counts as 0).
    seed : int
        Seed of ``numpy.random.default_rng`` (the corner subset and the draws).

    Returns
    -------
    (c + n_random, k) ndarray
        The corners first (c <= :data:`MAX_CORNERS`), then the draws, one parameter vector per row in
        ``pbox.names`` order.
    """
    rng = np.random.default_rng(seed)
    corners = pbox.corners()
    if len(corners) > MAX_CORNERS:
        corners = corners[rng.choice(len(corners), MAX_CORNERS, replace=False)]
    lo, hi = np.array(pbox.lower), np.array(pbox.upper)
    inner = lo + (hi - lo) * rng.random((max(0, int(n_random)), len(lo)))
    return np.vstack([corners, inner])


@dataclass(frozen=True)
class RobustMCReport:
    """The Monte Carlo of a robust design: one report per true parameter vector."""

    names: tuple[str, ...]
    values: tuple[tuple[float, ...], ...]
    corner: tuple[bool, ...]
    reports: tuple[Any, ...]
    params: ParameterBox | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_violations(self) -> int:
        """The violations summed over every parameter vector's report."""
        return sum(r.n_violations for r in self.reports)

    def to_dict(self) -> dict:
        """Returns
        -------
        dict
            ``parameters`` (names), ``intervals`` (name -> [lo, hi] or None), ``runs`` (values, corner flag and the
            :meth:`~lmict.symbolic.evaluate.montecarlo.MCReport.to_dict` of each) and ``n_violations``.
        """
        return {"parameters": list(self.names), "intervals": None if self.params is None else self.params.to_dict(),
                "runs": [{"values": list(v), "corner": c, "report": r.to_dict()}
                         for v, c, r in zip(self.values, self.corner, self.reports, strict=True)],
                "n_violations": self.n_violations}

    def __str__(self) -> str:
        n = sum(r.n for r in self.reports)
        head = (f"Robust Monte Carlo: the nominal law on the true plant at {len(self.reports)} parameter vectors "
                f"({sum(self.corner)} corners of the box, {len(self.corner) - sum(self.corner)} drawn inside), "
                f"{n} runs in all: {self.n_violations} violations")
        rows = []
        for v, c, r in zip(self.values, self.corner, self.reports, strict=True):
            w = r.worst
            vals = ", ".join(f"{k} = {x:.6g}" for k, x in zip(self.names, v, strict=True))
            extra = (f" (worst decay ratio {w.get('decay_ratio', float('nan')):.4g}, max|tau| "
                     f"{w.get('max_tau', float('nan')):.4g})") if isinstance(w, dict) else ""
            rows.append(f"  {'corner' if c else 'inside'} {vals}: {r.n_violations} violations{extra}")
        return "\n".join([head, *rows, *(f"  note: {t}" for t in self.notes)])


def robust_monte_carlo(ctrl: Controller, n: int = 200, t_final: float = 5.0, seed: int = 0, *,
                       n_random: int = 4, law: Any = None,
                       run: Callable[..., Any] | None = None, **kw) -> RobustMCReport:
    """The Monte Carlo of a robust design on the true plant at every corner of the parameter box and at
    ``n_random`` draws inside it, ``n`` starts each (``run`` the Monte Carlo to use, default
    :func:`~lmict.symbolic.evaluate.montecarlo.monte_carlo`; ``law`` as there: the design's law or the generated C's).

    Parameters
    ----------
    ctrl : Controller
        A robust design's controller (the law computes with the nominal parameters).
    n : int
        Starts in the certified ellipsoid per parameter vector.
    t_final : float
        Horizon [s].
    seed : int
        Seed of the draws; parameter vector j runs with seed + j.
    n_random : int
        Parameter vectors drawn inside the box, besides the corners.
    law : object
        The law passed to ``run`` (None: the design's own; or the generated C's).
    run : callable or None
        The Monte Carlo ``run(ctrl, n=, t_final=, seed=, law=, **kw) -> MCReport``; None means
        :func:`~lmict.symbolic.evaluate.montecarlo.monte_carlo` (codegen passes the compiled kernel's).
    **kw
        Further options of ``run`` (``dt``, ``boundary_fraction``, ...).

    Returns
    -------
    RobustMCReport
        One report per parameter vector, corners flagged.

    Raises
    ------
    MonteCarloError
        The design is not a robust one.
    """
    from ..evaluate.montecarlo import monte_carlo

    rd = robust_of(ctrl.design)
    if rd is None:
        raise MonteCarloError("this design has no parameter intervals (not a robust design): run the ordinary "
                              "Monte Carlo")
    pbox = rd.params
    draws = parameter_draws(pbox, n_random, seed)
    n_corner = min(len(pbox.corners()), MAX_CORNERS)
    run = run or monte_carlo
    reports = []
    for j, vals in enumerate(draws):
        plant = true_plant(ctrl.plant, dict(zip(pbox.names, vals, strict=True)))
        loop = TrueLoop(ctrl.design, plant)
        log.info("robust Monte Carlo %d/%d: %s", j + 1, len(draws), dict(zip(pbox.names, vals, strict=True)))
        reports.append(run(loop, n=n, t_final=t_final, seed=seed + j, law=law, **kw))
    return RobustMCReport(pbox.names, tuple(tuple(float(v) for v in row) for row in draws),
                          tuple(j < n_corner for j in range(len(draws))), tuple(reports), pbox)


__all__ = ["MAX_CORNERS", "RobustMCReport", "TrueLoop", "parameter_draws", "robust_monte_carlo", "true_plant"]
