"""The two kinds of reference a tracking law follows: samples (:class:`Reference`) and expressions of time
(:class:`ExpressionReference`); data types only, with the checks of their own shape and values.

Both describe a full-state trajectory :math:`(q_d, \\dot q_d, \\ddot q_d)(t)` in the plant's coordinate order.
Whether it is *feasible* (the unactuated rows of (8) hold along it) and inside a class is decided by
:func:`~lmict.symbolic.tracking.reference.check_reference` at the samples and by
:func:`~lmict.symbolic.tracking.refcheck.enclose_reference` at every instant; this module, at the bottom of
``tracking/``, is what both of them read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..errors import InfeasibleReferenceError, IntervalDomainError
from ..intervals.ops import SMOOTH_OPS, op_name
from ..intervals.program import IntervalProgram

if TYPE_CHECKING:
    from ..sector.inversion import Inversion

#: an expression reference lasts at most this long (s), and has at most this many samples
MAX_DURATION = 1e4
MAX_SAMPLES = 10_000_000


@dataclass(frozen=True)
class Reference:
    """Samples of a reference: ``t`` (K,), uniform; ``q``, ``dq``, ``ddq`` (K, n) in the plant's order."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    def __post_init__(self) -> None:
        for name in ("t", "q", "dq", "ddq"):       # numbers only: "0.1" or True would convert without a word
            try:
                kind = np.asarray(getattr(self, name)).dtype.kind
            except (ValueError, TypeError) as err:
                raise InfeasibleReferenceError(f"reference {name} is not a numeric array ({err})") from None
            if kind not in "iuf":
                raise InfeasibleReferenceError(f"reference {name} holds {np.asarray(getattr(self, name)).dtype} "
                                               "entries (strings, booleans, objects); give real numbers")
        t = np.asarray(self.t, float)
        arrs = [np.asarray(a, float) for a in (self.q, self.dq, self.ddq)]
        if t.ndim != 1 or t.size < 2 or any(a.ndim != 2 or a.shape[0] != t.size for a in arrs) or \
                len({a.shape[1] for a in arrs}) != 1:
            raise InfeasibleReferenceError(f"a reference needs t (K,) with K >= 2 and q, dq, ddq (K, n); got "
                                           f"{t.shape}, {[a.shape for a in arrs]}")
        if not (np.all(np.isfinite(t)) and all(np.all(np.isfinite(a)) for a in arrs)):
            raise InfeasibleReferenceError("a reference has NaN or infinite samples")
        dt = np.diff(t)
        if not (dt[0] > 0 and np.all(np.abs(dt - dt[0]) <= 1e-9 * max(1.0, abs(t[-1])))):
            raise InfeasibleReferenceError("reference times must be increasing and uniformly spaced")
        for name, a in zip(("t", "q", "dq", "ddq"), (t, *arrs), strict=True):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def dt(self) -> float:
        """The sample step (s)."""
        return float(self.t[1] - self.t[0])

    @property
    def n(self) -> int:
        """The number of coordinates n."""
        return int(self.q.shape[1])

    def rho(self, inv: Inversion) -> np.ndarray:
        """The reference symbols :math:`[x_d; \\ddot q_{1d}]` at every sample (K, 2n + m).

        Parameters
        ----------
        inv : Inversion
            The tracking inversion (its commanded coordinates pick :math:`\\ddot q_{1d}` out of ``ddq``).

        Returns
        -------
        (K, 2n + m) ndarray
            ``[q, dq, ddq[:, cols_c]]`` per sample, in the order of the inversion's ``ref_names``.
        """
        return np.hstack([self.q, self.dq, self.ddq[:, list(inv.cols_c)]])

    def then(self, other: Reference) -> Reference:
        """This reference followed by ``other`` (which must start where this one ends, same step).

        Parameters
        ----------
        other : Reference
            Starting at this one's final position and velocity (to 1e-9), with the same step.

        Returns
        -------
        Reference
            The samples of both, the joining sample once (its acceleration ``other``'s first).

        Raises
        ------
        InfeasibleReferenceError
            The steps differ or the second does not start where the first ends.
        """
        if abs(other.dt - self.dt) > 1e-12 * max(1.0, self.dt) or not (
                np.allclose(other.q[0], self.q[-1], atol=1e-9) and np.allclose(other.dq[0], self.dq[-1], atol=1e-9)):
            raise InfeasibleReferenceError("the references do not join: same step, and the second must start at "
                                           "the first one's final position and velocity")
        t = np.concatenate([self.t, self.t[-1] + other.t[1:] - other.t[0]])
        return Reference(t, np.vstack([self.q, other.q[1:]]), np.vstack([self.dq, other.dq[1:]]),
                         np.vstack([self.ddq[:-1], other.ddq]))

    def hold(self, seconds: float) -> Reference:
        """Followed by ``seconds`` at rest at the final position (an equilibrium only if it is one: checked
        by :func:`~lmict.symbolic.tracking.reference.check_reference` like everything else).

        Parameters
        ----------
        seconds : float
            How long at rest (rounded to whole samples, at least one).

        Returns
        -------
        Reference
            These samples, then the final position with zero velocity and acceleration.
        """
        k = max(1, int(round(seconds / self.dt)))
        t = self.t[-1] + self.dt * np.arange(1, k + 1)
        q = np.repeat(self.q[-1:], k, axis=0)
        z = np.zeros_like(q)
        return Reference(np.concatenate([self.t, t]), np.vstack([self.q, q]), np.vstack([self.dq, z]),
                         np.vstack([self.ddq[:-1], z[:1], z]))


@dataclass(frozen=True, eq=False)
class ExpressionReference:
    """A reference given exactly: :math:`q_d(t)` as CasADi SX expressions of the scalar symbol ``t`` on
    :math:`[0, duration]` (its velocity and acceleration are their exact derivatives)."""

    t: ca.SX
    q: ca.SX
    duration: float

    def __post_init__(self) -> None:
        t, q = self.t, self.q
        if not (isinstance(t, ca.SX) and t.numel() == 1 and t.is_symbolic()):
            raise InfeasibleReferenceError("an expression reference needs t, one scalar CasADi SX symbol")
        if not isinstance(q, ca.SX) or q.numel() < 1:
            raise InfeasibleReferenceError("an expression reference needs q, a column of CasADi SX expressions of t")
        others = [s for s in ca.symvar(q) if not ca.is_equal(s, t)]
        if others:
            raise InfeasibleReferenceError(f"the reference expressions depend on {[str(s) for s in others]}, not "
                                           f"only on {t}: substitute the values of every other symbol")
        d = self.duration
        if isinstance(d, bool) or not (isinstance(d, (int, float)) and math.isfinite(d) and 0 < d <= MAX_DURATION):
            raise InfeasibleReferenceError(f"duration must be a number in (0, {MAX_DURATION:g}] s, got {d!r}")
        q = ca.densify(ca.reshape(q, q.numel(), 1))
        try:
            prog = IntervalProgram.from_function(ca.Function("q_of_t", [t], [q]))
        except IntervalDomainError as err:
            raise InfeasibleReferenceError(f"the reference expressions use an operation lmict cannot enclose "
                                           f"({err})") from None
        rough = sorted(op_name(o).removeprefix("OP_").lower() for o in prog.ops() - SMOOTH_OPS)
        if rough:
            # fabs, floor, sign, if_else, fmin, atan2 ...: their CasADi derivatives ignore kinks and jumps,
            # so the velocity and acceleration taken from them would not be the reference's
            raise InfeasibleReferenceError(
                f"the reference expressions use {', '.join(rough)}: a reference must be twice continuously "
                "differentiable, and the derivatives of these operations miss their kinks and jumps; write it "
                "with smooth operations only (or give samples)")
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "duration", float(d))

    @property
    def n(self) -> int:
        """The number of coordinates n."""
        return int(self.q.numel())

    def derivatives(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """:math:`q_d, \\dot q_d, \\ddot q_d` as expressions of t.

        Returns
        -------
        tuple of casadi.SX
            Three ``(n, 1)`` columns of expressions of :attr:`t`, the derivatives exact (CasADi's jacobian).
        """
        dq = ca.densify(ca.jacobian(self.q, self.t))
        return self.q, dq, ca.densify(ca.jacobian(dq, self.t))

    def samples(self, dt: float):
        """The :class:`Reference` of its samples :math:`t_k = k\\,dt` in [0, duration] (the last one at or
        before the end, so the samples stay inside what
        :func:`~lmict.symbolic.tracking.refcheck.enclose_reference` proves).

        Parameters
        ----------
        dt : float
            The sample step (s), positive.

        Returns
        -------
        Reference
            The samples of :meth:`derivatives` at :math:`t_k = \\min(k\\,dt, duration)`.

        Raises
        ------
        InfeasibleReferenceError
            dt is not a positive number, or it gives fewer than 2 or more than ``MAX_SAMPLES + 1`` samples.
        """
        if isinstance(dt, bool) or not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise InfeasibleReferenceError(f"dt must be a positive number of seconds, got {dt!r}")
        k = int(math.floor(self.duration / dt * (1 + 1e-12)))
        if not 1 <= k <= MAX_SAMPLES:
            raise InfeasibleReferenceError(f"dt = {dt:g} s gives {k + 1} samples of the {self.duration:g} s reference: "
                                           f"2 to {MAX_SAMPLES + 1} allowed")
        q, dq, ddq = self.derivatives()
        f = ca.Function("ref", [self.t], [q, dq, ddq]).map(k + 1)
        t = np.minimum(dt * np.arange(k + 1), self.duration)
        Q, V, A = (np.array(o, dtype=float).T for o in f(t[None, :]))
        return Reference(t, Q, V, A)
