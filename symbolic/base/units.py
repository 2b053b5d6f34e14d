"""Units of a plant's coordinates, and those derived from them (velocities, generalized forces).

A coordinate in ``m`` has a velocity in ``m/s`` and a generalized force in ``N``; one in ``rad`` has
``rad/s`` and ``N·m``; any other unit ``u`` gets ``u/s`` and ``J/u`` (the generalized force is the work
per unit of the coordinate).  An unknown unit stays empty: nothing is guessed from a name.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from ..errors import PlantDefinitionError

_FORCE = {"m": "N", "rad": "N·m", "deg": "N·m/deg", "mm": "N·m/mm"}


def velocity_unit(u: str) -> str:
    """``m`` -> ``m/s``; empty stays empty.

    Parameters
    ----------
    u : str
        The unit of a coordinate (``"m"``, ``"rad"``); ``""`` when unknown.

    Returns
    -------
    str
        ``u + "/s"``, or ``""`` for an unknown unit.
    """
    return f"{u}/s" if u else ""


def force_unit(u: str) -> str:
    """The generalized force dual to a coordinate in ``u``: ``m`` -> ``N``, ``rad`` -> ``N·m``.

    Parameters
    ----------
    u : str
        The unit of a coordinate; ``""`` when unknown.

    Returns
    -------
    str
        ``N`` for ``m``, ``N·m`` for ``rad`` (also ``deg``, ``mm`` by the table), ``J/u`` for any other unit (the
        work per unit of the coordinate), ``""`` for an unknown unit.
    """
    if not u:
        return ""
    return _FORCE.get(u, f"J/{u}")


@dataclass(frozen=True)
class UnitTable:
    """Units per coordinate name (``{"x": "m", "theta": "rad"}``); velocities and forces derived."""

    coordinates: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def for_plant(cls, names: Sequence[str], units: Mapping[str, str] | None) -> UnitTable:
        """Validate ``units`` against the coordinate names (every key a coordinate, every value a short
        printable string).

        Parameters
        ----------
        names : sequence of str
            The plant's coordinate names.
        units : mapping of str to str, or None
            Coordinate -> unit as the user gave it; None means no unit is known (every unit ``""``).

        Returns
        -------
        UnitTable
            A unit per coordinate (``""`` for those ``units`` leaves out).

        Raises
        ------
        PlantDefinitionError
            When ``units`` is not a mapping, names something that is not a coordinate, or gives a unit that is not a
            printable string of at most 16 characters, free of ``*``, ``/``, backslashes, braces, ``$``, backquotes and
            newlines.
        """
        if units is None:
            return cls({nm: "" for nm in names})
        if not isinstance(units, Mapping):
            raise PlantDefinitionError(f"units must be a mapping coordinate -> unit, got {type(units).__name__}")
        unknown = set(units) - set(names)
        if unknown:
            raise PlantDefinitionError(f"units given for {sorted(unknown)}, which are not coordinates {list(names)}")
        out = {}
        for nm in names:
            u = units.get(nm, "")
            if not isinstance(u, str) or len(u) > 16 or not u.isprintable() or any(c in u for c in "*/\\{}$\n`"):
                raise PlantDefinitionError(f"unit of {nm!r} = {u!r}: give a short plain string such as 'm' or 'rad'")
            out[nm] = u
        return cls(out)

    def of(self, name: str) -> str:
        """Unit of a coordinate ``q``, a velocity ``dq``, an error ``e_q`` / ``de_q`` (errors share the unit).

        Parameters
        ----------
        name : str
            A coordinate ``q``, its velocity ``dq``, or an error ``e_q`` / ``de_q`` of either.

        Returns
        -------
        str
            The unit (a velocity's derived by :func:`velocity_unit`), ``""`` when unknown or not a name of the
            plant.
        """
        for prefix, fn in (("de_", velocity_unit), ("e_", str), ("d", velocity_unit)):
            if name.startswith(prefix) and name[len(prefix):] in self.coordinates:
                return fn(self.coordinates[name[len(prefix):]])
        return self.coordinates.get(name, "")

    def force(self, name: str) -> str:
        """Unit of the generalized force on coordinate ``name``.

        Parameters
        ----------
        name : str
            A coordinate name.

        Returns
        -------
        str
            :func:`force_unit` of its unit (``""`` when unknown).
        """
        return force_unit(self.coordinates.get(name, ""))

    def label(self, name: str) -> str:
        """``x [m]`` or ``x`` when no unit is known.

        Parameters
        ----------
        name : str
            A name :meth:`of` knows (coordinate, velocity, error).

        Returns
        -------
        str
            ``"name [unit]"``, or ``name`` alone when the unit is unknown.
        """
        u = self.of(name)
        return f"{name} [{u}]" if u else name

    def to_dict(self) -> dict[str, str]:
        """The coordinate -> unit table as a plain dict (for a design file).

        Returns
        -------
        dict of str to str
            A copy of :attr:`coordinates`.
        """
        return dict(self.coordinates)
