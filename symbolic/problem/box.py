"""A box on the error state :math:`\\bar e`, the compact set on which the sector model holds."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import BoxError

#: largest finite box bound accepted (larger ones are not physical and break the scaling of the LMIs)
MAX_HALF_WIDTH = 1e6


@dataclass(frozen=True)
class Box:
    """Per-coordinate bounds ``lower[k] <= ebar[k] <= upper[k]``, in error-state order.

    A coordinate left out of the user's box has infinite bounds here: nothing in the sector model may
    depend on it (the enclosures refuse), and only the certified ellipsoid bounds it.
    """

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    #: how many leading coordinates are the error state (the rest, when tracking, are reference ranges:
    #: the sector model holds on them, the ellipsoid does not have to lie in them); None: all
    n_state: int | None = None

    def __post_init__(self) -> None:
        if not (len(self.names) == len(self.lower) == len(self.upper)):
            raise BoxError("box names, lower and upper must have the same length")
        if self.n_state is not None and not 0 <= self.n_state <= len(self.names):
            raise BoxError(f"box n_state = {self.n_state} outside 0..{len(self.names)}")
        for nm, lo, hi in zip(self.names, self.lower, self.upper, strict=True):
            if math.isnan(lo) or math.isnan(hi):
                raise BoxError(f"box bound of {nm!r} is NaN")
            if lo > hi:
                raise BoxError(f"box of {nm!r} has lower {lo} > upper {hi}")
            if not lo <= 0.0 <= hi:
                raise BoxError(f"box of {nm!r} = [{lo}, {hi}] must contain 0 (the equilibrium)")
            if math.isfinite(lo) != math.isfinite(hi):
                raise BoxError(f"box of {nm!r} = [{lo}, {hi}] is bounded on one side only; bound both sides "
                               "or leave the coordinate out")
            if math.isfinite(lo) and max(-lo, hi) > MAX_HALF_WIDTH:
                raise BoxError(f"box of {nm!r} = [{lo:g}, {hi:g}] exceeds {MAX_HALF_WIDTH:g}")

    @classmethod
    def from_mapping(cls, names: Sequence[str], bounds: Mapping[str, tuple[float, float]],
                     n_state: int | None = None) -> Box:
        """Build from ``{"e_theta": (-0.2, 0.2), ...}`` (pairs, as normalized by the problem).

        Parameters
        ----------
        names : sequence of str
            The error-state coordinates in order (``e_<q>``, ``de_<q>``; then reference ranges when tracking).
        bounds : mapping of str to (float, float)
            Name -> (lower, upper) for the bounded coordinates; the others get (-inf, inf).
        n_state : int, optional
            How many leading coordinates are the error state (None: all).

        Returns
        -------
        Box
            The box, checked by its constructor.

        Raises
        ------
        BoxError
            A name of ``bounds`` is not among ``names``, an entry is not a pair of numbers, or the box is
            invalid (see the class).
        """
        names = tuple(names)
        unknown = set(bounds) - set(names)
        if unknown:
            raise BoxError(f"box names {sorted(unknown)} are not error-state coordinates; use {list(names)}")
        lo = [-math.inf] * len(names)
        hi = [math.inf] * len(names)
        for k, nm in enumerate(names):
            if nm in bounds:
                try:
                    lo[k], hi[k] = (float(v) for v in bounds[nm])
                except (TypeError, ValueError):
                    raise BoxError(f"box entry {nm!r} = {bounds[nm]!r}: give (lower, upper)") from None
        return cls(names, tuple(lo), tuple(hi), n_state)

    @property
    def lo(self) -> np.ndarray:
        """The lower bounds as a (len(names),) float array (-inf where unbounded)."""
        return np.array(self.lower, dtype=float)

    @property
    def hi(self) -> np.ndarray:
        """The upper bounds as a (len(names),) float array (inf where unbounded)."""
        return np.array(self.upper, dtype=float)

    @property
    def bounded(self) -> np.ndarray:
        """Mask of coordinates with finite bounds."""
        return np.isfinite(self.lo) & np.isfinite(self.hi)

    def half_widths(self) -> list[tuple[int, float]]:
        """Symmetric half-widths :math:`b_k = \\min(|lo_k|, hi_k)` of the bounded coordinates: the ellipsoid
        :math:`\\{\\bar e^TP\\bar e \\le 1\\}` lies in the box when :math:`X_{kk} \\le b_k^2` for each of them.

        Returns
        -------
        list of (int, float)
            (index, b_k) for each bounded coordinate of the error state (reference ranges left out).
        """
        k_state = len(self.names) if self.n_state is None else self.n_state
        return [(k, min(-lo, hi)) for k, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True))
                if math.isfinite(lo) and k < k_state]

    def sample(self, rng: np.random.Generator, k: int, unbounded_scale: float = 1.0) -> np.ndarray:
        """k uniform points; unbounded coordinates drawn from [-scale, scale].

        Parameters
        ----------
        rng : numpy.random.Generator
            The random source.
        k : int
            The number of points.
        unbounded_scale : float
            Half-width of the interval an unbounded coordinate is drawn from.

        Returns
        -------
        (k, len(names)) ndarray
            The points, one per row.
        """
        lo = np.where(np.isfinite(self.lo), self.lo, -unbounded_scale)
        hi = np.where(np.isfinite(self.hi), self.hi, unbounded_scale)
        return rng.uniform(lo, hi, size=(k, len(self.names)))

    def contains(self, ebar: np.ndarray) -> np.ndarray:
        """Boolean mask (last axis is the coordinate).

        Parameters
        ----------
        ebar : array_like (..., len(names))
            Points of the error state.

        Returns
        -------
        ndarray of bool (...)
            True where every coordinate lies within its bounds (faces included).
        """
        e = np.asarray(ebar, float)
        return np.all((e >= self.lo) & (e <= self.hi), axis=-1)

    def to_dict(self) -> dict[str, list[float]]:
        """The bounded coordinates as ``{name: [lo, hi]}``.

        Returns
        -------
        dict of str to list of float
            The JSON form of the box (unbounded coordinates left out), as design files store it.
        """
        return {n: [lo, hi] for n, lo, hi in zip(self.names, self.lower, self.upper, strict=True)
                if math.isfinite(lo)}

    def __str__(self) -> str:
        return "  ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in zip(self.names, self.lower, self.upper,
                                                                         strict=True))
