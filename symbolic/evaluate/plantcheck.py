"""A high-precision spot check of the simulated plant's right-hand side (issue 22).

The simulations (``simulate``, ``verify``, the Monte Carlo, the figures) integrate the true plant
:math:`\\ddot q = M^{-1}(E\\tau - N)` from the user's own expressions (:attr:`~lmict.symbolic.model.plant.Plant.M_user`,
not the normalized model the law is built from), evaluated in double.  Before trusting them this module
checks, at a few states, that the double accelerations satisfy (5) when M and N are evaluated in 256-bit
ball arithmetic (:func:`~lmict.symbolic.intervals.enclosure.point_eval_arb`): the residual
:math:`|M\\ddot q + N - E\\tau|` relative to :math:`|M||\\ddot q| + |N| + |\\tau|` must be below
:data:`RHS_REL_TOL`.  A model that double cannot evaluate (catastrophic cancellation in the user's own
expressions) is then refused by name instead of being simulated wrongly.  A spot check finds a fault; it
proves nothing, and nothing certified rests on it.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..errors import SimulationError
from ..intervals.enclosure import point_eval_arb

log = logging.getLogger(__name__)

#: largest relative residual of (5) at the double accelerations, M and N in 256-bit arithmetic
RHS_REL_TOL = 1e-9


def spot_check_dynamics(plant, rows: Sequence[int], X: np.ndarray, taus: np.ndarray) -> float:
    """The largest relative residual of (5) at the states ``X`` (k, 2n) and torques ``taus`` (k, m) on ``rows``.

    Parameters
    ----------
    plant : Plant
        The plant as the user wrote it (``M_user``, ``N_user``), which the simulations integrate.
    rows : sequence of int
        The plant rows the m torques act on (the actuated coordinates, in the law's order).
    X : (k, 2n) array_like
        Plant states :math:`[q; \\dot q]`; rows with a non-finite entry are skipped.
    taus : (k, m) array_like
        The torques at those states.

    Returns
    -------
    float
        The worst relative residual :math:`|M\\ddot q + N - E\\tau| / (|M||\\ddot q| + |N| + |\\tau|)` over the
        states and rows, an upper bound from ball arithmetic (0 when every row was skipped).

    Raises
    ------
    SimulationError
        The residual exceeds :data:`RHS_REL_TOL` at some state: the plant's expressions evaluate inaccurately
        in double there; or the double acceleration is not finite.
    """
    import flint

    n = plant.n
    f = plant.dynamics_function(tuple(rows))
    MN = ca.Function("MN", [plant.x], [ca.vertcat(ca.vec(plant.numeric(plant.M_user)), plant.numeric(plant.N_user))])
    worst = 0.0
    for x, t in zip(np.atleast_2d(X), np.atleast_2d(taus), strict=True):
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(t))):
            continue
        xdot = np.array(f(x, t), dtype=float).ravel()
        qdd = xdot[n:]
        if not np.all(np.isfinite(qdd)):
            raise SimulationError(f"the plant {plant.name!r} has a non-finite acceleration at x = {x.tolist()}")
        balls = point_eval_arb(MN, [float(v) for v in x])
        M = [[balls[j * n + i] for j in range(n)] for i in range(n)]        # column-major vec
        N = balls[n * n:]
        tau_full = [flint.arb(0)] * n
        for j, r in enumerate(rows):
            tau_full[r] = flint.arb(float(t[j]))
        for i in range(n):
            res = sum((M[i][j] * flint.arb(float(qdd[j])) for j in range(n)), flint.arb(0)) + N[i] - tau_full[i]
            scale = sum((abs(M[i][j]) * abs(flint.arb(float(qdd[j]))) for j in range(n)), flint.arb(0)) \
                + abs(N[i]) + abs(tau_full[i])
            r_hi = float(abs(res).upper())
            s_lo = max(float(scale.lower()), 1e-300)
            rel = r_hi / s_lo
            worst = max(worst, rel)
            if not rel <= RHS_REL_TOL:
                raise SimulationError(
                    f"the plant {plant.name!r} evaluates inaccurately in double: at x = {x.tolist()} row {i} of "
                    f"M q'' + N = E tau is off by {rel:.3g} (relative, against 256-bit arithmetic); rewrite its "
                    "T, V or D in a form without cancellation before simulating it")
    log.info("spot check of %r's right-hand side: worst relative residual %.3g", plant.name, worst)
    return worst
