"""What the user asks of a design: Remark 3 of the paper (decay rate, input and output bounds, x0).

Two modes:

* ``certified`` (default): :math:`\\mu` is derived from the actuator limit so that it *implies*
  :math:`|\\tau_k| \\le \\tau_{max,k}` on the box, and the invariant ellipsoid
  :math:`\\{\\bar e^TP\\bar e \\le 1\\}` is held inside the box where the sector model and the bounds of
  (9) hold.  Every claim asked for is then proved (see :mod:`lmict.symbolic.design.certificate`).
* ``paper``: the paper's problem exactly (a given :math:`\\mu`, no ellipsoid-in-box), so the
  difference can be seen; the certificate then says which guarantees do not hold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import DesignSpecError

MODES = ("certified", "paper")
OBJECTIVES = ("feasibility", "logdet", "trace", "gains", "volume")
#: LMI relaxations of the PDC stability condition (12); "auto" chooses by problem size
RELAXATIONS = ("auto", "tuan", "wang", "input", "common")
#: how |tau| <= tau_max is proved: one bound |u| <= mu from the worst gain and offset over the box ("mu"), or
#: the torque itself bounded by LMIs that keep the correlation of u and the offset ("lmi",
#: :mod:`lmict.symbolic.design.torquelmi`; what --objective volume uses)
TORQUE_CLAIMS = ("mu", "lmi")
#: bounds on the magnitudes of the specification's numbers (beyond them nothing physical is meant, and
#: the LMIs lose all conditioning)
MAX_ALPHA = 1e4
MAX_VALUE = 1e9


def _finite(v: Any) -> bool:
    if isinstance(v, bool):
        return False
    try:
        return math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


@dataclass(frozen=True)
class OutputSpec:
    """A constrained output :math:`|C\\bar e| \\le \\lambda` (each row of C), equation (13)."""

    C: tuple[tuple[float, ...], ...]
    bound: float

    def __post_init__(self) -> None:
        if isinstance(self.C, (str, bytes)) or not isinstance(self.C, Sequence) or not self.C:
            raise DesignSpecError(f"output matrix C = {self.C!r} must be a non-empty list of rows")
        rows = []
        for row in self.C:
            if isinstance(row, (str, bytes)) or not isinstance(row, Sequence) or not all(_finite(c) for c in row):
                raise DesignSpecError(f"output matrix C = {self.C!r} must have finite rows")
            rows.append(tuple(float(c) for c in row))
        if len({len(r) for r in rows}) != 1:
            raise DesignSpecError(f"output matrix C = {self.C!r} has rows of different lengths")
        if any(not any(r) for r in rows):
            raise DesignSpecError(f"output matrix C = {self.C!r} has an all-zero row: it would constrain nothing")
        if not (_finite(self.bound) and 0 < float(self.bound) <= MAX_VALUE):
            raise DesignSpecError(f"output bound {self.bound!r} must be positive and finite (at most {MAX_VALUE:g})")
        object.__setattr__(self, "C", tuple(rows))
        object.__setattr__(self, "bound", float(self.bound))

    def to_dict(self) -> dict:
        """The JSON form, as design files store it.

        Returns
        -------
        dict
            ``{"C": rows as lists, "bound": lambda}``.
        """
        return {"C": [list(r) for r in self.C], "bound": self.bound}


@dataclass(frozen=True)
class DesignSpec:
    """What the user asks of the design (Remark 3 of the paper).

    Attributes
    ----------
    mode : {"certified", "paper"}
    alpha : float
        Decay rate: :math:`V(t) \\le V(0)e^{-2\\alpha t}`.
    tau_max : tuple of float or None
        Actuator limit, one value for all actuators or one each; None: no limit asked for.
    mu : float or None
        A bound on u: in paper mode the one used; in certified mode only a smaller one than derived (a larger
        one, or one without tau_max, is refused by :func:`~lmict.symbolic.pipeline.solve`).
    x0 : tuple of float or None
        An initial error state the ellipsoid must contain, (13).
    outputs : tuple of OutputSpec
        Constrained outputs, (13).
    relaxation : str
        The relaxation of (12): ``tuan`` (as printed), ``wang``, ``input`` (gains depending only on the
        premises of B), ``common`` (one gain), ``auto`` (chosen by size).
    objective : str
        ``feasibility``, ``logdet`` (largest ellipsoid), ``trace``, ``gains`` (smallest gains), ``volume`` (the
        largest certified region: the box searched too, :mod:`lmict.symbolic.design.regionsearch`).
    torque_claim : {"mu", "lmi"}
        How |tau| <= tau_max is proved: |u| <= mu from the worst gain and offset over the box (default), or
        the torque bounded by LMIs (:mod:`lmict.symbolic.design.torquelmi`; certified mode, tau_max, no mu).
    """

    mode: str = "certified"
    alpha: float = 0.5
    tau_max: tuple[float, ...] | None = None
    mu: float | None = None
    x0: tuple[float, ...] | None = None
    outputs: tuple[OutputSpec, ...] = ()
    relaxation: str = "auto"
    objective: str = "feasibility"
    margin: float = 1e-6
    solver: str = "CLARABEL"
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    scale: bool = True
    #: how the torque claim is proved (:data:`TORQUE_CLAIMS`)
    torque_claim: str = "mu"

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise DesignSpecError(f"mode {self.mode!r}: use one of {MODES}")
        if self.objective not in OBJECTIVES:
            raise DesignSpecError(f"objective {self.objective!r}: use one of {OBJECTIVES}")
        if self.torque_claim not in TORQUE_CLAIMS:
            raise DesignSpecError(f"torque_claim {self.torque_claim!r}: use one of {TORQUE_CLAIMS}")
        if self.torque_claim == "lmi" and (self.mode != "certified" or self.tau_max is None or self.mu is not None):
            raise DesignSpecError("torque_claim 'lmi' bounds |tau| <= tau_max directly: it needs certified mode and "
                                  "tau_max, and no mu")
        if self.relaxation not in RELAXATIONS:
            raise DesignSpecError(f"relaxation {self.relaxation!r}: use one of {RELAXATIONS}")
        if not (_finite(self.alpha) and 0 <= float(self.alpha) <= MAX_ALPHA):
            raise DesignSpecError(f"decay rate alpha = {self.alpha!r} must be a finite number in [0, {MAX_ALPHA:g}]")
        if self.tau_max is not None:
            tm = self.tau_max if isinstance(self.tau_max, Sequence) else (self.tau_max,)
            if not tm or any(not (_finite(t) and 0 < float(t) <= MAX_VALUE) for t in tm):
                raise DesignSpecError(f"tau_max = {self.tau_max!r} must be positive and finite (at most "
                                      f"{MAX_VALUE:g})")
            object.__setattr__(self, "tau_max", tuple(float(t) for t in tm))
        if self.mu is not None and not (_finite(self.mu) and 0 < float(self.mu) <= MAX_VALUE):
            raise DesignSpecError(f"input bound mu = {self.mu!r} must be positive and finite")
        if self.x0 is not None:
            if isinstance(self.x0, (str, bytes)) or not isinstance(self.x0, Sequence) or not all(
                    _finite(v) and abs(float(v)) <= MAX_VALUE for v in self.x0):
                raise DesignSpecError(f"initial condition x0 = {self.x0!r} must be a list of finite numbers")
            object.__setattr__(self, "x0", tuple(float(v) for v in self.x0))
        if not (_finite(self.margin) and 0 < float(self.margin) <= 1e-2):
            raise DesignSpecError(f"LMI margin = {self.margin!r} must be in (0, 1e-2]")
        if not all(isinstance(o, OutputSpec) for o in self.outputs):
            raise DesignSpecError("outputs must be OutputSpec objects")
        object.__setattr__(self, "outputs", tuple(self.outputs))
        if not isinstance(self.solver_options, Mapping):
            raise DesignSpecError("solver_options must be a mapping")

    def check_sizes(self, n_states: int, m: int) -> None:
        """x0, the output matrices and tau_max against the error-state size and the number of actuators.

        Parameters
        ----------
        n_states : int
            The size 2n of the error state :math:`\\bar e`.
        m : int
            The number of actuators (actuated rows of the split).

        Raises
        ------
        DesignSpecError
            x0 does not have n_states entries, an output matrix does not have n_states columns, or tau_max
            has neither 1 nor m entries.
        """
        if self.x0 is not None and len(self.x0) != n_states:
            raise DesignSpecError(f"x0 has {len(self.x0)} entries; the error state has {n_states}")
        for o in self.outputs:
            if len(o.C[0]) != n_states:
                raise DesignSpecError(f"output C has {len(o.C[0])} columns; the error state has {n_states}")
        if self.tau_max is not None:
            self.tau_limits(m)

    def tau_limits(self, m: int) -> list[float]:
        """tau_max per actuator: one value for all, or one each.

        Parameters
        ----------
        m : int
            The number of actuators.

        Returns
        -------
        list of float
            m limits, in the units of the actuated rows' generalized forces (N, N m).

        Raises
        ------
        DesignSpecError
            No tau_max was given, or it has neither 1 nor m entries.
        """
        if self.tau_max is None:
            raise DesignSpecError("no tau_max given")
        if len(self.tau_max) == 1:
            return [float(self.tau_max[0])] * m
        if len(self.tau_max) != m:
            raise DesignSpecError(f"tau_max has {len(self.tau_max)} entries; give 1 or one per actuator (m = {m})")
        return [float(t) for t in self.tau_max]

    def summary(self) -> str:
        """One line of the specification for printouts.

        Returns
        -------
        str
            Mode, alpha, tau_max, the number of output bounds, whether x0 is given, relaxation and objective.
        """
        tm = "none" if self.tau_max is None else ", ".join(f"{t:g}" for t in self.tau_max)
        return (f"{self.mode} mode, alpha = {self.alpha:g}, tau_max = {tm}, {len(self.outputs)} output bound(s), "
                f"x0 {'given' if self.x0 is not None else 'none'}, relaxation {self.relaxation}, "
                f"objective {self.objective}")

    def to_dict(self) -> dict:
        """The JSON form, as design files store it.

        Returns
        -------
        dict
            Every field but ``solver_options`` and ``torque_claim``, tuples as lists (None kept).
        """
        return {"mode": self.mode, "alpha": self.alpha, "tau_max": list(self.tau_max) if self.tau_max else None,
                "mu": self.mu, "x0": list(self.x0) if self.x0 is not None else None,
                "outputs": [o.to_dict() for o in self.outputs], "relaxation": self.relaxation,
                "objective": self.objective, "margin": self.margin, "solver": self.solver, "scale": self.scale}
