"""Designing about an equilibrium other than q = 0: the plant in deviation coordinates.

A robot description puts q = 0 where its links hang (URDF); the posture to stabilize is another, e.g. the
acrobot's shoulder at :math:`q^* = \\pi`.  lmict's error system (10) is built about q = 0, so the plant is
rewritten in the deviations :math:`\\tilde q = q - q^*` (:func:`about`):

.. math::  \\tilde M(\\tilde q) = M(q^* + \\tilde q), \\qquad
           \\tilde N(\\tilde q, \\dot q) = N(q^* + \\tilde q, \\dot q),

exactly: the substitution is done in sympy with :math:`q^*` exact (``pi``, ``-pi/2``, ``3*pi/4`` or a
decimal, read by a small grammar, never evaluated as code), the angle sums expanded, so that
:math:`\\sin(\\tilde q + \\pi) = -\\sin\\tilde q` holds symbolically and the unactuated rows of
:math:`\\tilde N(0, 0)` vanish *exactly* at a true equilibrium.  A posture that is not one — the
unactuated rows of :math:`N(q^*, 0)` not exactly 0 (decided by constant folding, else by a 256-bit ball
evaluation) — is refused by name (:class:`~lmict.symbolic.errors.EquilibriumError`).  The actuated rows
of :math:`N(q^*, 0)` are the holding torque :math:`\\tau^*`, which the law (9) supplies (its offset at
e = 0) and which is therefore inside every proved :math:`|\\tau| \\le \\tau_{max}`.

The error state is :math:`e = x^* - x = -\\tilde x`, in the state order and with the box names of today
(``e_<joint>``, ``de_<joint>``).  The shifted plant records :math:`q^*` (``Plant.equilibrium``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import replace
from fractions import Fraction
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import sympy as sp

from ..errors import EquilibriumError, PlantDefinitionError
from ..expr.proofs import NotSymbolicError, to_sympy
from .coordinates import resolve_coordinates

if TYPE_CHECKING:
    from .plant import Plant

_VALUE = re.compile(r"^\s*(?P<sign>[+-]?)\s*(?P<num>(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?)?\s*(?P<star>\*)?\s*"
                    r"(?P<pi>pi)?\s*(/\s*(?P<den>\d+))?\s*$")


def parse_value(text: str | float, what: str = "equilibrium") -> tuple[sp.Expr, float, str]:
    """``"pi"``, ``"-pi/2"``, ``"3*pi/4"``, ``"0.25"`` or a number -> (exact sympy value, double, text).

    A decimal stands for the double nearest to it (the number a robot reports), kept exactly.

    Parameters
    ----------
    text : str or float
        The value: a real number, or a text of the small grammar ``[sign][number][*]pi[/den]`` or a decimal
        (at most 40 characters; nothing is evaluated as code).  Its magnitude must be at most 1e6.
    what : str
        What is being read (``"equilibrium shoulder"``): it opens every message.

    Returns
    -------
    tuple of (sympy.Expr, float, str)
        The exact value (a rational, or a rational times pi), the double nearest to it, and the text
        without blanks (``repr`` of a number given as a number).

    Raises
    ------
    PlantDefinitionError
        A boolean, a text the grammar does not read (or longer than 40 characters), a zero denominator, or a
        value that is not finite or exceeds 1e6 in magnitude.
    """
    if isinstance(text, (bool, np.bool_)):
        raise PlantDefinitionError(f"{what}: {text!r} is not a number")
    if isinstance(text, (int, float, np.floating, np.integer)):
        v = float(text)
        if not math.isfinite(v) or abs(v) > 1e6:
            raise PlantDefinitionError(f"{what}: {text!r} must be a finite number of moderate size")
        return sp.Rational(Fraction(v)), v, repr(v)
    if not isinstance(text, str) or len(text) > 40:
        raise PlantDefinitionError(f"{what}: {text!r} is not a value; write e.g. pi, -pi/2, 3*pi/4 or 0.25")
    m = _VALUE.match(text)
    if m is None or (m["num"] is None and m["pi"] is None) or (m["star"] and not (m["num"] and m["pi"])) \
            or (m["den"] is not None and int(m["den"]) == 0):
        raise PlantDefinitionError(f"{what}: cannot read {text!r}; write pi, -pi/2, 3*pi/4, 2pi or a number "
                                   "such as 0.25 (nothing else is evaluated)")
    if m["num"] and not math.isfinite(float(m["num"])):
        raise PlantDefinitionError(f"{what}: {text!r} must be a finite number of moderate size")
    num = sp.Rational(Fraction(float(m["num"]))) if m["num"] else sp.Integer(1)
    val = num * (sp.pi if m["pi"] else 1) / (int(m["den"]) if m["den"] else 1)
    val = -val if m["sign"] == "-" else val
    f = float(val)
    if not math.isfinite(f) or abs(f) > 1e6:
        raise PlantDefinitionError(f"{what}: {text!r} must be a finite number of moderate size")
    return val, f, text.strip().replace(" ", "")


def _shift_exact(expr: ca.SX, q: ca.SX, offsets: dict[int, sp.Expr]) -> ca.SX:
    """expr(q* + q), substituted and expanded in sympy with q* exact, back to CasADi."""
    from ..expr.trig import _reduce_trig, from_sympy

    syms = list(ca.symvar(ca.SX(expr)))
    names = {s.element_hash(): sp.Symbol(f"s{k}", real=True) for k, s in enumerate(syms)}
    back = {names[s.element_hash()]: s for s in syms}
    subs = {names[q[i].element_hash()]: names[q[i].element_hash()] + c
            for i, c in offsets.items() if q[i].element_hash() in names}
    x = ca.SX(expr)
    out = ca.SX(x.shape[0], x.shape[1])
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            if x[i, j].is_constant():
                out[i, j] = x[i, j]
                continue
            e = _reduce_trig(sp.expand(to_sympy(x[i, j], names).xreplace(subs)))
            # pi outside a sine or cosine (a spring on a revolute joint, say) has no exact double
            e = e.xreplace({sp.pi: sp.Rational(Fraction(math.pi))})
            out[i, j] = from_sympy(e, back)
    return out


def _rows_at_origin(plant: Plant, rows: tuple[int, ...]) -> list:
    """Balls (256-bit) of N's ``rows`` at q = 0, dq = 0, parameters substituted."""
    from ..intervals.enclosure import IntervalProgram

    n0 = ca.substitute(plant.numeric(plant.N_expr), plant.x, ca.SX.zeros(2 * plant.n))
    f = ca.Function("n0", [ca.SX.sym("none", 0)], [ca.vertcat(*[n0[r] for r in rows])])
    return list(IntervalProgram.from_function(f).evaluate_arb([]))


def about(plant: Plant, equilibrium: Mapping[str, str | float]) -> Plant:
    """The plant in the deviations :math:`\\tilde q = q - q^*` from ``equilibrium`` ({joint: value}; joints not
    named stay at 0), checked to be an equilibrium of the unactuated rows (module docstring).

    Parameters
    ----------
    plant : Plant
        The plant in its own coordinates (not already shifted: ``plant.equilibrium`` empty).
    equilibrium : mapping of str to str or float
        Joint name -> :math:`q^*_j`, each read by :func:`parse_value` (``"pi"``, ``"-pi/2"``, ``0.25``).

    Returns
    -------
    Plant
        :math:`\\tilde M(\\tilde q) = M(q^* + \\tilde q)`, :math:`\\tilde N` likewise (exact, sympy), the user's
        forms and the energies shifted by the double :math:`q^*`, ``equilibrium`` and ``equilibrium_text``
        recorded; ``plant`` itself when every value is 0.

    Raises
    ------
    EquilibriumError
        The unactuated rows of :math:`N(q^*, 0)` are not exactly 0 (the message gives their values).
    PlantDefinitionError, SplitError
        An unreadable value or an unknown joint.
    """
    if plant.equilibrium:
        raise EquilibriumError(f"{plant.name!r} is already written about an equilibrium; shift the original plant")
    if not isinstance(equilibrium, Mapping) or not equilibrium:
        raise PlantDefinitionError(f"equilibrium of {plant.name!r}: give {{joint: value}}, got {equilibrium!r}")
    idx = resolve_coordinates(list(equilibrium), plant.names, "equilibrium")
    exact: dict[int, sp.Expr] = {}
    values = [0.0] * plant.n
    texts = ["0"] * plant.n
    for i, (name, v) in zip(idx, equilibrium.items(), strict=True):
        exact[i], values[i], texts[i] = parse_value(v, f"equilibrium {name}")
    exact = {i: c for i, c in exact.items() if c != 0}
    if not exact:
        return plant
    try:
        M, N = _shift_exact(plant.M_expr, plant.q, exact), _shift_exact(plant.N_expr, plant.q, exact)
    except (NotSymbolicError, sp.PolynomialError, RecursionError, KeyError) as err:
        raise EquilibriumError(f"{plant.name!r}: its model could not be rewritten about the equilibrium exactly "
                               f"({err}); write the plant in coordinates that are 0 there") from None
    dbl = ca.DM(values)

    def moved(e):
        return None if e is None else ca.substitute(ca.SX(e), plant.q, plant.q + dbl)

    shifted = replace(plant, M_expr=M, N_expr=N, M_given=moved(plant.M_user), N_given=moved(plant.N_user),
                      T=moved(plant.T), V=moved(plant.V), D=moved(plant.D), H=moved(plant.H),
                      equilibrium=tuple(values), equilibrium_text=tuple(texts))
    unact = tuple(i for i in range(plant.n) if i not in plant.actuated)
    bad = [(plant.names[r], b) for r, b in zip(unact, _rows_at_origin(shifted, unact), strict=True)
           if not (b.is_exact() and b.is_zero())]
    if bad:
        at = ", ".join(f"{plant.names[i]} = {texts[i]}" for i in range(plant.n))
        rows = "; ".join(f"row {nm}: {float(b.mid()):.6g}" + ("" if not b.contains(0) else " (not shown to be 0)")
                         for nm, b in bad)
        hint = _nearest_pi_hint(equilibrium)
        raise EquilibriumError(
            f"{at} is not an equilibrium of {plant.name!r}: the unactuated rows of N(q*, 0) must vanish "
            f"exactly (no actuator can hold them), and {rows}.{hint}")
    shifted._check_inertia()
    return shifted


def _nearest_pi_hint(equilibrium: Mapping[str, str | float]) -> str:
    """' Did you mean shoulder=pi?' when a number given is within 1e-3 of a multiple of pi/2."""
    out = []
    for name, v in equilibrium.items():
        try:
            f = float(v)
        except (TypeError, ValueError):
            continue
        k = round(f / (math.pi / 2))
        if k and abs(f - k * math.pi / 2) < 1e-3 and f != k * math.pi / 2:
            frac = Fraction(k, 2)
            sign, num = ("-" if frac < 0 else ""), abs(frac.numerator)
            den = f"/{frac.denominator}" if frac.denominator != 1 else ""
            out.append(f"{name}={sign}{'' if num == 1 else f'{num}*'}pi{den}")
    return f" Did you mean {', '.join(out)} (exact)?" if out else ""


def holding_torque(plant: Plant) -> tuple[float, ...]:
    """:math:`\\tau^*`: the actuated rows of N at the equilibrium (q = 0 of the plant, dq = 0), rounded to nearest
    from a 256-bit ball.

    Parameters
    ----------
    plant : Plant
        A plant, usually written about an equilibrium by :func:`about` (for an unshifted plant: N(0, 0)).

    Returns
    -------
    tuple of float
        One holding torque per actuated row, in the units of the row's generalized force (N or N m).
    """
    return tuple(float(b.mid()) for b in _rows_at_origin(plant, plant.actuated))


__all__ = ["about", "holding_torque", "parse_value"]


# ------------------------------------------------------------------ the equilibrium as the machine computes it
def exact_parts(plant: Plant) -> list[tuple[Fraction, Fraction]]:
    """q*_j = a_j + b_j pi exactly, per coordinate (from the texts the plant keeps, read by :func:`parse_value`).

    Parameters
    ----------
    plant : Plant
        A plant; one not written about an equilibrium gives (0, 0) for every coordinate.

    Returns
    -------
    list of (Fraction, Fraction)
        (a_j, b_j) per coordinate, in coordinate order.

    Raises
    ------
    EquilibriumError
        A recorded value is not of the form a + b pi with rational a, b.
    """
    out = []
    for j, text in enumerate(plant.equilibrium_text or ("0",) * plant.n):
        v = parse_value(text, f"equilibrium {plant.names[j]}")[0] if text != "0" else sp.Integer(0)
        b = v.coeff(sp.pi) if v.has(sp.pi) else sp.Integer(0)
        a = sp.expand(v - b * sp.pi)          # exact: a Rational (nsimplify would turn the double 0.1 into 1/10)
        if not (a.is_Rational and b.is_Rational):
            raise EquilibriumError(f"equilibrium {plant.names[j]} = {text}: not of the form a + b pi")
        out.append((Fraction(int(a.p), int(a.q)), Fraction(int(b.p), int(b.q))))
    return out


def _ball(a: Fraction, b: Fraction):
    import flint

    return flint.arb(a.numerator) / a.denominator + flint.arb(b.numerator) / b.denominator * flint.arb.pi()


def _directed(a: Fraction, b: Fraction, up: bool) -> float:
    """The smallest double >= a + b pi (``up``) or the largest double <= it, proved (256-bit balls)."""
    import flint

    if b == 0:
        d = float(a)
        if up and Fraction(d) < a:
            d = math.nextafter(d, math.inf)
        if not up and Fraction(d) > a:
            d = math.nextafter(d, -math.inf)
        return d
    old = flint.ctx.prec
    flint.ctx.prec = 256
    try:
        t = _ball(a, b)
        d = float(t.mid())
        for _ in range(4):       # t is irrational: d != t, and one step settles the side
            if up and not flint.arb(d) > t:
                d = math.nextafter(d, math.inf)
            elif not up and not flint.arb(d) < t:
                d = math.nextafter(d, -math.inf)
            else:
                break
        ok = (flint.arb(d) > t and flint.arb(math.nextafter(d, -math.inf)) < t) if up else \
             (flint.arb(d) < t and flint.arb(math.nextafter(d, math.inf)) > t)
    finally:
        flint.ctx.prec = old
    if not ok:
        raise EquilibriumError(f"could not round {a} + {b} pi to a double rigorously")
    return d


def shifted_threshold(plant: Plant, j: int, c: float, up: bool) -> float:
    """The double threshold for comparing the reported coordinate x_j with the real q*_j + c exactly: the
    largest double <= q*_j + c (``up=False``: x > it  <=>  x > q*_j + c for every double x) or the smallest
    double >= it (``up=True``: x < it  <=>  x < q*_j + c).

    Parameters
    ----------
    plant : Plant
        The plant whose equilibrium q* is meant (exact parts: :func:`exact_parts`).
    j : int
        Index into the state x = [q; dq] (taken modulo n); a velocity index j >= n has q*_j = 0.
    c : float
        The offset added to q*_j (a box face, in the coordinate's unit).
    up : bool
        Round up (smallest double >= q*_j + c) rather than down.

    Returns
    -------
    float
        The directed rounding of q*_j + c, proved with 256-bit balls.

    Raises
    ------
    EquilibriumError
        From :func:`exact_parts`, or when the directed rounding cannot be proved.
    """
    a, b = exact_parts(plant)[j % plant.n] if j < plant.n else (Fraction(0), Fraction(0))
    return _directed(a + Fraction(c), b, up)


def offset_constants(plant: Plant) -> dict[float, float]:
    """{fl(q*_j): bound on |q*_j - fl(q*_j)|} for the coordinates whose q* is not a double (multiples of pi):
    the constants of the law's input stage x - q* whose real value the rounding analysis must use.

    Parameters
    ----------
    plant : Plant
        The plant, written about its equilibrium (none: an empty result).

    Returns
    -------
    dict of float to float
        The double q*_j the law subtracts -> an upper bound (rounded up from a 256-bit ball) of its distance
        to the real q*_j; coordinates with b_j = 0 (q* a rational the double holds as given) are left out.

    Raises
    ------
    EquilibriumError
        From :func:`exact_parts`.
    """
    import flint

    out: dict[float, float] = {}
    for (a, b), v in zip(exact_parts(plant), plant.equilibrium or (0.0,) * plant.n, strict=True):
        if b == 0:
            continue
        old = flint.ctx.prec
        flint.ctx.prec = 256
        try:
            err = abs(_ball(a, b) - flint.arb(v))
            bound = math.nextafter(float(err.upper()), math.inf)
        finally:
            flint.ctx.prec = old
        out[v] = max(out.get(v, 0.0), bound)
    return out
