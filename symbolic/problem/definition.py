"""What a design asks of a plant: the split of (8), the box, the specification, the factorization.

The :class:`~lmict.symbolic.model.plant.Plant` says what the machine *is*.  A :class:`DesignProblem` says what
one design wants of it:

* :class:`Split` — the commanded coordinates :math:`q_1` (whose accelerations u sets, equation (9)) and
  the actuated rows used (by default every row of the plant that has an actuator);
* the box on the error state :math:`\\bar e` over which the sector model and its bounds must hold,
  as ``{"e_theta": 0.2, "de_x": (-10, 10), ...}`` (a half-width or a pair; names ``e_<q>``, ``de_<q>``);
* the :class:`~lmict.symbolic.problem.spec.DesignSpec` (decay rate, actuator limit, outputs, relaxation ...);
* the factorization: ``"auto"``, ``"paper"`` (Table 2 of the paper, for its cart-pole split) or a
  callable ``f(inversion) -> UserFactorization``.

Library plants suggest problems through :data:`lmict.symbolic.library.plants.SUGGESTED`; nothing in the
pipeline looks at a plant's name.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from ..errors import BoxError, FactorizationError, SplitError
from ..model.coordinates import resolve_coordinates
from ..model.equilibrium import about, parse_value
from ..model.plant import Plant
from .box import MAX_HALF_WIDTH, Box
from .spec import DesignSpec
from .uncertain import normalize_uncertain

if TYPE_CHECKING:
    from ..sector.factorization import UserFactorization
    from ..sector.inversion import Inversion

FactorizationFn = Callable[["Inversion"], "UserFactorization"]
BUILTIN_FACTORIZATIONS = ("auto", "paper")


@dataclass(frozen=True)
class Split:
    """The commanded coordinates :math:`q_1` and the actuated rows of (8).

    ``commanded`` has as many coordinates as there are actuated rows (u commands m accelerations).
    ``actuated`` defaults to every actuated row of the plant; a subset leaves the other actuators at 0.
    Collocated: ``commanded == actuated``; non-collocated otherwise (the paper's cart-pole commands the
    pole angle through the cart row).
    """

    commanded: tuple[str, ...]
    actuated: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        for label, v in (("commanded", self.commanded), ("actuated", self.actuated)):
            if v is None and label == "actuated":
                continue
            if isinstance(v, (str, bytes)) or not isinstance(v, Sequence) or not all(isinstance(s, str) for s in v):
                raise SplitError(f"Split.{label} must be a list of coordinate names, got {v!r}")
        object.__setattr__(self, "commanded", tuple(self.commanded))
        if self.actuated is not None:
            object.__setattr__(self, "actuated", tuple(self.actuated))

    def rows(self, plant: Plant) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """(actuated rows, commanded columns) as indices, checked against the plant.

        Parameters
        ----------
        plant : Plant
            The plant the split is applied to.

        Returns
        -------
        tuple of (tuple of int, tuple of int)
            The actuated rows used and the commanded coordinates, indices into q, m of each.

        Raises
        ------
        SplitError
            A row has no actuator, a name is unknown, 1 <= m < n fails, or commanded and actuated differ in
            number.
        """
        a = plant.actuated if self.actuated is None else resolve_coordinates(self.actuated, plant.names, "actuated")
        extra = [plant.names[i] for i in a if i not in plant.actuated]
        if extra:
            raise SplitError(f"the split uses rows {extra} of {plant.name!r}, which have no actuator; the actuated "
                             f"rows are {[plant.names[i] for i in plant.actuated]}")
        c = resolve_coordinates(self.commanded, plant.names, "commanded")
        if not 1 <= len(a) < plant.n:
            raise SplitError(f"the split uses {len(a)} actuated rows; an underactuated design needs "
                             f"1 <= m < n = {plant.n}")
        if len(c) != len(a):
            raise SplitError(f"commanded has {len(c)} coordinates but there are m = {len(a)} actuated rows; "
                             "u commands exactly m accelerations (equation (9))")
        return a, c

    @classmethod
    def collocated(cls, plant: Plant) -> Split:
        """Commanded = actuated (the partial feedback linearization of Spong).

        Parameters
        ----------
        plant : Plant
            The plant whose actuated rows are commanded.

        Returns
        -------
        Split
            ``commanded`` = the names of the plant's actuated rows, ``actuated`` None (all of them).
        """
        return cls(tuple(plant.names[i] for i in plant.actuated))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form, as design files store it.

        Returns
        -------
        dict
            ``{"commanded": [names], "actuated": [names] or None}``.
        """
        return {"commanded": list(self.commanded), "actuated": None if self.actuated is None else list(self.actuated)}


def _about(plant: Plant, equilibrium: Mapping[str, str | float]) -> Plant:
    """The plant about ``equilibrium``; a plant already about the same equilibrium is kept (a replace()d problem,
    a design file naming the equilibrium the command line gave too); about another one is refused."""
    if not plant.equilibrium:
        return about(plant, equilibrium)
    want = [0.0] * plant.n
    for k, v in equilibrium.items():
        if k not in plant.names:
            raise SplitError(f"equilibrium: unknown joint {k!r}; the coordinates are {list(plant.names)}")
        want[plant.names.index(k)] = parse_value(v, f"equilibrium {k}")[1]
    if tuple(want) != tuple(plant.equilibrium):
        now = dict(zip(plant.names, plant.equilibrium_text, strict=True))
        raise SplitError(f"{plant.name!r} is written about {now}, not about {dict(equilibrium)}: give one equilibrium")
    return plant


def normalize_box(box: Mapping[str, Any] | None, plant: Plant) -> dict[str, tuple[float, float]]:
    """``{"e_theta": 0.2, "de_x": (-10, 10)}`` -> ``{name: (lo, hi)}``; keys ``e_<q>`` / ``de_<q>``.

    A scalar b means [-b, b] and must be positive; a pair must contain 0.  Every bound is finite and
    at most :data:`~lmict.symbolic.problem.box.MAX_HALF_WIDTH` in magnitude: an infinite box face would leave the
    certificate's region unbounded, so a coordinate without a bound is simply left out of the box
    (then nothing may depend on it, and the ellipsoid alone bounds it).

    Parameters
    ----------
    box : mapping of str to float or (float, float), optional
        ``e_<q>`` / ``de_<q>`` -> half-width or (lower, upper), in the coordinate's unit (per second for
        ``de_``); None: no box.
    plant : Plant
        The plant whose coordinates name the keys.

    Returns
    -------
    dict of str to (float, float)
        The box as pairs, in the order given.

    Raises
    ------
    BoxError
        ``box`` is not a mapping, a key is not an error coordinate of the plant, or an entry is refused by
        :func:`parse_range`.
    """
    if box is None:
        return {}
    if not isinstance(box, Mapping):
        raise BoxError(f"the box must be a mapping name -> half-width or (lower, upper), got {type(box).__name__}")
    allowed = [f"e_{n}" for n in plant.names] + [f"de_{n}" for n in plant.names]
    out: dict[str, tuple[float, float]] = {}
    for k, v in box.items():
        if k not in allowed:
            raise BoxError(f"box key {k!r} is not an error coordinate of {plant.name!r}; use {allowed}")
        out[k] = parse_range(k, v)
    return out


def parse_range(k: str, v: Any, what: str = "box entry") -> tuple[float, float]:
    """A box or range entry ``k``: a positive half-width b (meaning [-b, b]) or a finite pair containing 0.

    Parameters
    ----------
    k : str
        The entry's name, for the messages.
    v : float or (float, float)
        The half-width or the pair (lower, upper).
    what : str
        What the entry is (``"box entry"``, ``"box limit"``), for the messages.

    Returns
    -------
    tuple of (float, float)
        (lower, upper) with lower <= 0 <= upper, lower < upper, both at most
        :data:`~lmict.symbolic.problem.box.MAX_HALF_WIDTH` in magnitude.

    Raises
    ------
    BoxError
        A boolean, a non-positive half-width, something that is neither a number nor a pair, a bound that is
        not finite, an interval without 0 or of zero width, or one beyond MAX_HALF_WIDTH.
    """
    try:
        if isinstance(v, bool):
            raise TypeError
        if isinstance(v, (int, float)):
            b = float(v)
            if not b > 0:
                raise BoxError(f"{what} {k!r} = {v!r}: a half-width must be positive")
            lo, hi = -b, b
        else:
            if isinstance(v, (str, bytes)) or len(v) != 2:
                raise TypeError
            lo, hi = float(v[0]), float(v[1])
    except (TypeError, ValueError):
        raise BoxError(f"{what} {k!r} = {v!r}: give a half-width or a pair (lower, upper)") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise BoxError(f"{what} {k!r} = {v!r} is not finite; leave {k!r} out to leave it unbounded (nothing in "
                       "the sector model may then depend on it)")
    if not lo <= 0.0 <= hi or lo == hi:
        raise BoxError(f"{what} {k!r} = ({lo:g}, {hi:g}) must be an interval of positive width containing 0")
    if max(-lo, hi) > MAX_HALF_WIDTH:
        raise BoxError(f"{what} {k!r} = ({lo:g}, {hi:g}) exceeds {MAX_HALF_WIDTH:g}; use a physically "
                       "meaningful bound")
    return lo, hi


@dataclass(frozen=True, eq=False)
class DesignProblem:
    """A plant and what one design asks of it (see the module docstring).

    Attributes
    ----------
    plant : Plant
    split : Split
    box : dict
        ``{"e_<q>" | "de_<q>": (lower, upper)}`` (normalized at construction).
    spec : DesignSpec
    factorization : str or callable
        ``"auto"``, ``"paper"`` or ``f(inversion) -> UserFactorization``.
    factorization_ref : str
        How the factorization is named in reports and design files (``"auto"``, ``"paper"``,
        ``"file.py:func"``).
    """

    plant: Plant
    split: Split
    box: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    spec: DesignSpec = field(default_factory=DesignSpec)
    factorization: str | FactorizationFn = "auto"
    factorization_ref: str = ""
    #: the posture to stabilize, ``{joint: "pi" | "-pi/2" | number}`` (None: q = 0); the plant is then written
    #: in deviations from it (:func:`lmict.symbolic.model.equilibrium.about`), the box in e = x* - x
    equilibrium: Mapping[str, str | float] | None = None
    #: limits of the box the volume objective searches, ``{name: half-width | (lower, upper)}`` as the box
    #: (:mod:`lmict.symbolic.design.regionsearch`); other objectives ignore them
    box_limits: Mapping[str, Any] = field(default_factory=dict)
    #: robust design (:mod:`lmict.symbolic.robust.synthesis`): ``{parameter: (lo, hi)}``, the intervals the true
    #: parameters lie in (the law computes with the plant's nominal values, which must lie inside them); None:
    #: exact model (:func:`lmict.symbolic.problem.uncertain.normalize_uncertain` checks them)
    uncertain: Mapping[str, tuple[float, float]] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.plant, Plant):
            raise SplitError(f"DesignProblem.plant must be a Plant, got {type(self.plant).__name__}")
        if self.equilibrium:
            object.__setattr__(self, "plant", _about(self.plant, self.equilibrium))
        if not isinstance(self.split, Split):
            raise SplitError(f"DesignProblem.split must be a Split, got {type(self.split).__name__}")
        if not isinstance(self.spec, DesignSpec):
            raise SplitError(f"DesignProblem.spec must be a DesignSpec, got {type(self.spec).__name__}")
        self.split.rows(self.plant)
        object.__setattr__(self, "box", normalize_box(self.box, self.plant))
        object.__setattr__(self, "box_limits", normalize_box(self.box_limits, self.plant))
        f = self.factorization
        if isinstance(f, str):
            if f not in BUILTIN_FACTORIZATIONS:
                raise FactorizationError(f"factorization {f!r}: use one of {BUILTIN_FACTORIZATIONS} or a callable "
                                         "(FILE.py:FUNC on the command line)")
            ref = f
        elif callable(f):
            ref = self.factorization_ref or getattr(f, "__qualname__", "user")
        else:
            raise FactorizationError(f"factorization must be 'auto', 'paper' or a callable, got {type(f).__name__}")
        object.__setattr__(self, "factorization_ref", ref)
        if self.uncertain is not None:
            object.__setattr__(self, "uncertain", normalize_uncertain(self.uncertain, self.plant) or None)

    def box_for(self, inv: Inversion) -> Box:
        """The box in the inversion's error-state order.

        Parameters
        ----------
        inv : Inversion
            The partial inversion of this problem; its ``state_names`` order the box.

        Returns
        -------
        Box
            Coordinates the problem's box leaves out get (-inf, inf).
        """
        return Box.from_mapping(inv.state_names, self.box)

    def replace(self, **changes: Any) -> DesignProblem:
        """A copy with some fields changed (``spec`` may be given as a dict of DesignSpec changes).

        Parameters
        ----------
        **changes
            Field name -> new value; ``spec`` a DesignSpec or a mapping of changes to the current one.

        Returns
        -------
        DesignProblem
            The new problem, checked again (box, split, equilibrium, uncertain) by its constructor.
        """
        spec = changes.pop("spec", self.spec)
        if isinstance(spec, Mapping):
            spec = replace(self.spec, **spec)
        return replace(self, spec=spec, **changes)

    def __str__(self) -> str:
        a, c = self.split.rows(self.plant)
        nm = self.plant.names
        lines = [f"Design problem for {self.plant.name!r}: actuated rows {[nm[i] for i in a]}, "
                 f"commanded {[nm[i] for i in c]} ({'collocated' if set(a) == set(c) else 'non-collocated'}), "
                 f"factorization {self.factorization_ref}",
                 "  box: " + ("  ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in self.box.items()) or "(none)"),
                 f"  spec: {self.spec.summary()}"]
        return "\n".join(lines)
