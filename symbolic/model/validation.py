"""The checks of a plant's input: coordinates, parameters and their values, a symmetric M.

Every refusal is a :class:`~lmict.symbolic.errors.PlantDefinitionError` (or an
:class:`~lmict.symbolic.errors.InertiaError` for M) that names what is wrong and how to write it.
"""

from __future__ import annotations

import logging
import math
import numbers
from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np

from ..errors import InertiaError, PlantDefinitionError

log = logging.getLogger(__name__)

__all__ = ["check_coordinates", "check_values", "collect_params", "refuse_asymmetric"]


def _is_symbol_column(v: object) -> bool:
    """Whether ``v`` is a non-empty casadi.SX column of pure symbols."""
    return isinstance(v, ca.SX) and v.is_column() and v.numel() > 0 and all(
        v[i].is_symbolic() for i in range(v.numel()))


def check_coordinates(q: ca.SX, dq: ca.SX, names: Sequence[str] | None) -> tuple[ca.SX, ca.SX, tuple[str, ...]]:
    """The coordinates of a plant, checked: 2n distinct symbols (n >= 2) and n names.

    Parameters
    ----------
    q, dq : casadi.SX (n, 1)
        The generalized coordinates and velocities, columns of symbols.
    names : sequence of str, optional
        The coordinate names; None: the names of the symbols of ``q``.

    Returns
    -------
    tuple of (casadi.SX, casadi.SX, tuple of str)
        ``q``, ``dq`` as given and the names as a tuple.

    Raises
    ------
    PlantDefinitionError
        q or dq is not a column of symbols, their sizes differ, n < 2, a symbol appears twice, or the names are
        not n distinct ASCII identifiers, or one of them collides with a velocity name ``d<name>``.
    """
    if not _is_symbol_column(q):
        raise PlantDefinitionError("q must be a column casadi.SX of symbols, e.g. ca.SX.sym('q', 2)")
    if not _is_symbol_column(dq):
        raise PlantDefinitionError("dq must be a column casadi.SX of symbols, e.g. ca.SX.sym('dq', 2)")
    if q.numel() != dq.numel():
        raise PlantDefinitionError(f"q has {q.numel()} entries but dq has {dq.numel()}; they must match")
    n = q.numel()
    if n < 2:
        raise PlantDefinitionError("an underactuated manipulator needs n >= 2 coordinates")
    hashes = [s.element_hash() for s in ca.vertsplit(ca.vertcat(q, dq))]
    if len(set(hashes)) != 2 * n:
        raise PlantDefinitionError("q and dq must be 2n distinct symbols (a symbol appears twice)")
    if names is None:
        names = [str(q[i]) for i in range(n)]
    if isinstance(names, (str, bytes)) or not isinstance(names, Sequence):
        raise PlantDefinitionError(f"names must be a list of {n} strings, got {names!r}")
    if not all(isinstance(s, str) for s in names):
        raise PlantDefinitionError(f"names must be strings, got {list(names)!r}")
    names_t = tuple(names)
    if len(names_t) != n or len(set(names_t)) != n:
        raise PlantDefinitionError(f"names must be {n} distinct strings, got {list(names_t)}")
    for nm in names_t:
        if not nm.isidentifier() or not nm.isascii():
            raise PlantDefinitionError(f"coordinate name {nm!r} must be an ASCII identifier")
    clash = {f"d{nm}" for nm in names_t} & set(names_t)
    if clash:
        raise PlantDefinitionError(f"coordinate names {sorted(clash)} collide with the velocity names d<name>; "
                                   "rename them")
    return q, dq, names_t


def check_values(values: Mapping[str, float]) -> None:
    """Every value a real number: an int, a float or a numpy real scalar; a string ("0.2"), a boolean (True, a
    numpy bool), a complex or an int beyond the double range is refused by name, never converted.

    Parameters
    ----------
    values : mapping of str to float
        Parameter name -> value.

    Raises
    ------
    PlantDefinitionError
        A value is not a real number, beyond the double range, or not finite.
    """
    for k, v in values.items():
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            raise PlantDefinitionError(f"parameter {k!r} has value {v!r} ({type(v).__name__}); it must be a real "
                                       "number (int or float), e.g. params={'" + k + "': 0.2}")
        try:
            fv = float(v)
        except (TypeError, ValueError, OverflowError):
            size = f"an integer of {int(v).bit_length()} bits" if isinstance(v, numbers.Integral) else repr(v)[:40]
            raise PlantDefinitionError(f"parameter {k!r} has value {size}, beyond the double range (1.8e308); give "
                                       "a real value a double holds") from None
        if not math.isfinite(fv):
            raise PlantDefinitionError(f"parameter {k!r} = {v!r} is not finite; give a real value")


def collect_params(params: Mapping[str, float] | None, exprs, q: ca.SX, dq: ca.SX,
                   names: Sequence[str]) -> tuple[ca.SX, list[float]]:
    """The parameter symbols the expressions use, each matched with its declared value.

    Parameters
    ----------
    params : mapping of str to float, optional
        The declared parameters, name -> value (None: none).
    exprs : iterable of casadi.SX or None
        The expressions of the model (T, V, D or M, N); None entries are skipped.
    q, dq : casadi.SX (n, 1)
        The coordinate and velocity symbols (not parameters).
    names : sequence of str
        The coordinate names, which no parameter may share (nor ``d<name>``).

    Returns
    -------
    tuple of (casadi.SX, list of float)
        The used parameter symbols as a column, sorted by name, and their values in the same order; a
        declared parameter no expression uses is dropped (logged).

    Raises
    ------
    PlantDefinitionError
        ``params`` is not a mapping, a name is not an identifier or is named like a coordinate, a value is
        not a finite real, a symbol of the model is neither a coordinate nor declared, or two different
        symbols share one name.
    """
    if params is not None and not isinstance(params, Mapping):
        raise PlantDefinitionError(f"params must be a mapping name -> value, got {type(params).__name__}")
    params = dict(params or {})
    if not all(isinstance(k, str) and k.isidentifier() for k in params):
        raise PlantDefinitionError(f"parameter names must be identifiers, got {sorted(map(repr, params))}")
    reserved = set(names) | {f"d{nm}" for nm in names}
    if reserved & set(params):
        raise PlantDefinitionError(f"parameters {sorted(reserved & set(params))} are named like a coordinate or "
                                   "velocity; rename them")
    check_values(params)
    coord = {s.element_hash() for s in ca.vertsplit(q)} | {s.element_hash() for s in ca.vertsplit(dq)}
    found: dict[str, ca.SX] = {}
    present = [ca.SX(e) for e in exprs if e is not None]
    for s in ca.symvar(ca.vertcat(*[ca.vec(e) for e in present])) if present else []:
        if s.element_hash() in coord:
            continue
        nm = str(s)
        if nm not in params:
            raise PlantDefinitionError(
                f"symbol {nm!r} appears in the model but is neither a coordinate nor a declared parameter; "
                f"add it to params={{'{nm}': value}} (or use the coordinate symbols q, dq themselves)")
        if nm in found and found[nm].element_hash() != s.element_hash():
            raise PlantDefinitionError(
                f"two different CasADi symbols are both named {nm!r}; create each parameter symbol once")
        found.setdefault(nm, s)
    unused = set(params) - set(found)
    if unused:
        log.info("declared parameters not used by the model: %s", sorted(unused))
    keys = sorted(found)
    syms = ca.vertcat(*[found[k] for k in keys]) if keys else ca.SX(0, 1)
    return syms, [float(params[k]) for k in keys]


def _sample(expr: ca.SX, q: ca.SX, psyms: ca.SX, pvals: list[float], k: int = 16) -> np.ndarray:
    """|expr| at k fixed random q in [-pi, pi]^n with the parameter values: shape (entries, k)."""
    f = ca.Function("chk", [q, psyms], [ca.vec(expr)]).map(k)
    Q = np.random.default_rng(7).uniform(-math.pi, math.pi, (k, q.numel()))
    P = np.tile(np.asarray(pvals, float).reshape(-1, 1), (1, k)) if len(pvals) else np.zeros((0, k))
    return np.abs(np.array(f(Q.T, P), dtype=float))


def refuse_asymmetric(M: ca.SX, q: ca.SX, psyms: ca.SX, pvals: list[float], name: str) -> None:
    """Refuse M when samples find M - M' != 0 (a counterexample; M = M' is a sanity check of the model,
    nothing downstream relies on it).

    Parameters
    ----------
    M : casadi.SX (n, n)
        The inertia matrix, in q and the parameters.
    q : casadi.SX (n, 1)
        The coordinates.
    psyms : casadi.SX (p, 1)
        The parameter symbols, as :func:`collect_params` returns them.
    pvals : list of float
        Their values.
    name : str
        The plant's name, for the message.

    Raises
    ------
    InertiaError
        max |M - M'| at 16 sampled q exceeds 1e-9 of max |M| there (or is NaN).
    """
    diff = M - M.T
    if diff.is_zero():
        return
    d = _sample(diff, q, psyms, pvals)
    s = _sample(M, q, psyms, pvals)
    if np.nanmax(d, initial=0.0) > 1e-9 * max(1e-300, float(np.nanmax(s, initial=0.0))) or np.isnan(d).any():
        raise InertiaError(f"M - M' of {name!r} is {float(np.nanmax(d)):.3e} at a sampled q; M must be symmetric "
                           "(write the rows of the Lagrangian, not a permuted form)")
