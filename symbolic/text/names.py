"""How the user's names are written: mathtext for figures, HTML for the report, plain text for printouts.

Coordinate names are ASCII identifiers (the plant checks this).  A name is read as a base and a subscript:

* a greek letter spelled out is the letter (``theta`` -> θ, ``alpha`` -> α, ``phi`` -> φ, ``Phi`` -> Φ);
* trailing digits and ``_``-separated parts are the subscript (``theta1`` -> θ₁, ``q_tip`` -> q_tip);
* one latin letter is italic, a longer word upright (``beam`` -> beam).

State names follow the plant's conventions: ``d<q>`` is the velocity :math:`\\dot q`, ``e_<q>`` the error
coordinate :math:`\\bar e_q`, ``de_<q>`` its rate :math:`\\dot{\\bar e}_q`; the Lyapunov function is
:math:`V = \\bar e^TP\\bar e`.  A name that is none of these is written as a coordinate.
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence

from ..base.units import UnitTable

#: spelled-out greek letters and their mathtext commands (``phi`` is the round φ, U+03C6)
GREEK_TEX = {nm: f"\\{nm}" for nm in (
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda", "mu", "nu",
    "xi", "pi", "rho", "sigma", "tau", "upsilon", "chi", "psi", "omega",
    "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon", "Phi", "Psi", "Omega")}
GREEK_TEX["phi"] = "\\varphi"
_GREEK_UNI = {
    "alpha": "α", "beta": "β", "gamma": "γ", "delta": "δ", "epsilon": "ε", "zeta": "ζ", "eta": "η", "theta": "θ",
    "iota": "ι", "kappa": "κ", "lambda": "λ", "mu": "μ", "nu": "ν", "xi": "ξ", "pi": "π", "rho": "ρ", "sigma": "σ",
    "tau": "τ", "upsilon": "υ", "phi": "φ", "chi": "χ", "psi": "ψ", "omega": "ω", "Gamma": "Γ", "Delta": "Δ",
    "Theta": "Θ", "Lambda": "Λ", "Xi": "Ξ", "Pi": "Π", "Sigma": "Σ", "Upsilon": "Υ", "Phi": "Φ", "Psi": "Ψ",
    "Omega": "Ω"}
_DOT = "\u0307"       # combining dot above
_HEAD = re.compile(r"^([A-Za-z]+?)(\d*)$")


def _parts(name: str) -> tuple[str, list[str]]:
    """``theta1_tip`` -> ("theta", ["1", "tip"])."""
    head, *rest = name.split("_")
    m = _HEAD.match(head)
    base, digits = (m.group(1), m.group(2)) if m else (head, "")
    subs = ([digits] if digits else []) + [r for r in rest if r]
    return base, subs


def _tex_word(w: str) -> str:
    if w in GREEK_TEX:
        return GREEK_TEX[w]
    if w.isdigit() or len(w) == 1:
        return w
    return f"\\mathrm{{{w}}}"


def _uni_word(w: str) -> str:
    return _GREEK_UNI.get(w, w)


def _tex_coordinate(name: str) -> tuple[str, str]:
    base, subs = _parts(name)
    return _tex_word(base), ",".join(_tex_word(s) for s in subs)


def _join_tex(base: str, sub: str) -> str:
    return f"{base}_{{{sub}}}" if sub else base


def _split_state(name: str, coordinates: Sequence[str]) -> tuple[str, str]:
    """(kind, coordinate): kind in "q", "dq", "e", "de" (``coordinates`` decides what a prefix means)."""
    coords = set(coordinates)
    if name in coords:
        return "q", name
    for prefix, kind in (("de_", "de"), ("e_", "e"), ("d", "dq")):
        if name.startswith(prefix) and name[len(prefix):] in coords:
            return kind, name[len(prefix):]
    return "q", name


def tex(name: str, coordinates: Sequence[str] = ()) -> str:
    """Mathtext of a coordinate or state name, with the dollars: ``dtheta`` -> ``$\\dot{\\theta}$``.

    Parameters
    ----------
    name : str
        A coordinate ``q``, a velocity ``dq``, an error ``e_q`` or its rate ``de_q``.
    coordinates : sequence of str
        The plant's coordinate names, which decide how ``name`` is read (``dx`` is the velocity of ``x`` only
        when ``x`` is a coordinate and ``dx`` is not); with none, every name is written as a coordinate.

    Returns
    -------
    str
        The mathtext, between dollars: a dot for a velocity, :math:`\\bar e` for an error, greek letters spelled
        out as such, the subscript from trailing digits and ``_`` parts.
    """
    kind, q = _split_state(name, coordinates)
    base, sub = _tex_coordinate(q)
    if kind == "q":
        body = _join_tex(base, sub)
    elif kind == "dq":
        body = _join_tex(f"\\dot{{{base}}}", sub)
    else:
        e = "\\bar{e}" if kind == "e" else "\\dot{\\bar{e}}"
        body = f"{e}_{{{_join_tex(base, sub)}}}"
    return f"${body}$"


def tex_force(coordinate: str) -> str:
    """The generalized force on ``coordinate``: ``x`` -> ``$\\tau_{x}$``.

    Parameters
    ----------
    coordinate : str
        A coordinate name.

    Returns
    -------
    str
        :math:`\\tau` subscripted by the coordinate's mathtext, between dollars.
    """
    return f"$\\tau_{{{_join_tex(*_tex_coordinate(coordinate))}}}$"


def axis_label(name: str, units: UnitTable, coordinates: Sequence[str] = ()) -> str:
    """``$\\dot{\\theta}$ [rad/s]`` (no brackets when the unit is unknown).

    Parameters
    ----------
    name : str
        A coordinate, velocity or error name, as for :func:`tex`.
    units : UnitTable
        The plant's units (:meth:`lmict.symbolic.base.units.UnitTable.of` gives the unit of ``name``).
    coordinates : sequence of str
        As for :func:`tex`.

    Returns
    -------
    str
        The mathtext of :func:`tex` followed by ``[unit]`` when the unit is known.
    """
    u = units.of(name)
    return f"{tex(name, coordinates)} [{u}]" if u else tex(name, coordinates)


def _html_coordinate(name: str) -> tuple[str, str]:
    base, subs = _parts(name)
    return html.escape(_uni_word(base)), ",".join(html.escape(_uni_word(s)) for s in subs)


def html_symbol(name: str, coordinates: Sequence[str] = ()) -> str:
    """HTML of a coordinate or state name: ``dtheta`` -> ``θ̇``, ``e_x`` -> ``ē<sub>x</sub>``.

    Parameters
    ----------
    name : str
        A coordinate ``q``, a velocity ``dq``, an error ``e_q`` or its rate ``de_q``.
    coordinates : sequence of str
        The plant's coordinate names, which decide how ``name`` is read (``dx`` is the velocity of ``x`` only
        when ``x`` is a coordinate and ``dx`` is not); with none, every name is written as a coordinate.

    Returns
    -------
    str
        HTML, escaped: one-letter bases in italics, a combining dot (one letter) or ``d.../dt`` (a word) for a
        velocity, ``ē`` subscripted by the coordinate for an error.
    """
    kind, q = _split_state(name, coordinates)
    base, sub = _html_coordinate(q)
    sub_html = f"<sub>{sub}</sub>" if sub else ""
    if kind == "q":
        return f"<i>{base}</i>{sub_html}" if len(base) == 1 else f"{base}{sub_html}"
    if kind == "dq":
        if len(base) == 1:
            return f"<i>{base}{_DOT}</i>{sub_html}"
        return f"d{base}{sub_html}/dt"
    inner = f"<i>{base}</i>{sub_html}" if len(base) == 1 else f"{base}{sub_html}"
    return f"<i>ē</i><sub>{inner}</sub>" if kind == "e" else f"d<i>ē</i><sub>{inner}</sub>/dt"


def plain(name: str, coordinates: Sequence[str] = ()) -> str:
    """Unicode text of a name for titles and printouts: ``theta`` -> ``θ``, ``dtheta`` -> ``θ̇``,
    ``de_x`` -> ``dē_x/dt``.

    Parameters
    ----------
    name : str
        A coordinate ``q``, a velocity ``dq``, an error ``e_q`` or its rate ``de_q``.
    coordinates : sequence of str
        The plant's coordinate names, which decide how ``name`` is read (``dx`` is the velocity of ``x`` only
        when ``x`` is a coordinate and ``dx`` is not); with none, every name is written as a coordinate.

    Returns
    -------
    str
        Unicode text without markup: greek letters as letters, ``_`` before a subscript, a combining dot or
        ``d.../dt`` for a velocity, ``ē_`` for an error.
    """
    kind, q = _split_state(name, coordinates)
    base, subs = _parts(q)
    b = _uni_word(base)
    sub = f"_{','.join(_uni_word(s) for s in subs)}" if subs else ""
    if kind == "q":
        return b + sub
    if kind == "dq":
        return f"{b}{_DOT}{sub}" if len(b) == 1 else f"d{b}{sub}/dt"
    return f"ē_{b}{sub}" if kind == "e" else f"dē_{b}{sub}/dt"


__all__ = ["GREEK_TEX", "axis_label", "html_symbol", "plain", "tex", "tex_force"]
