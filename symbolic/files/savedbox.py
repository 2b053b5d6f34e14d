"""The torque box a design file saves (``certificate.torque_box``), read back and re-proved.

The torque box itself, and why it is sound, is :mod:`lmict.symbolic.design.torquebox`; here is only its
reading from a file: the saved scale must give exactly the saved box on this plant's box, the saved
enclosures of G and o must contain fresh ones within :data:`~lmict.symbolic.files.numbers.BOUND_REL_TOL`, and a
saved mu must fit them.  Nothing in the file is trusted that is not re-derived.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..design.certificate import mu_bound
from ..design.torquebox import TorqueBox, scaled_coordinates, torque_box_at
from ..errors import DesignFileError, InfeasibleDesignError, LmictError
from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from .numbers import BOUND_REL_TOL, matrix


def _number(v: Any, what: str, where: str) -> float:
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)):
        raise DesignFileError(f"{where}: {what} = {v!r} is not a finite JSON number; write a number (or re-run "
                              "the design)")
    return float(v)


def saved_part(d: Mapping[str, Any]) -> Any:
    """The torque box a design file records (``certificate.torque_box``), None when there is none.

    Parameters
    ----------
    d : mapping
        The parsed design file.

    Returns
    -------
    Any
        The saved torque box as parsed (checked by :func:`torque_box_from_dict`), or None.
    """
    cert = d.get("certificate")
    return cert.get("torque_box") if isinstance(cert, Mapping) else None


def torque_box_from_dict(saved: Any, poly: Polytope, where: str) -> TorqueBox:
    """The torque box a design file saves, re-proved: the box its scale s gives this plant's box
    (:func:`torque_box_at`, the scaled coordinates those this plant's map (9) depends on) must be the saved box
    exactly, and G and o are enclosed afresh over it; the saved enclosures must contain the fresh ones (they are
    then rigorous too, and what the design uses) within :data:`~lmict.symbolic.files.numbers.BOUND_REL_TOL`.
    Whether mu (:func:`mu_fits`) and the ellipsoid (the certificate) fit it is decided after.

    Parameters
    ----------
    saved : Any
        The saved part (:func:`saved_part`): ``scale``, ``scaled`` (coordinate names), ``box`` (name ->
        [lower, upper]), ``gain`` and ``offset`` (``lower``, ``upper`` matrices of G (m x m) and o (m,)).
    poly : Polytope
        The polytope re-derived from the caller's plant, whose box the scale applies to.
    where : str
        The file's name, the start of every message.

    Returns
    -------
    TorqueBox
        The torque box with the saved enclosures (proved to contain the fresh ones).

    Raises
    ------
    DesignFileError
        Not an object, a number that is not a finite JSON number, other coordinates, a box that is not the one
        s gives, a scale outside (0, 1), or saved enclosures that are not this plant's.
    """
    if not isinstance(saved, Mapping):
        raise DesignFileError(f"{where}: certificate.torque_box must be an object (scale, scaled, box, gain, offset)")
    s = _number(saved.get("scale"), "torque_box.scale", where)
    if not 0.0 < s < 1.0:
        raise DesignFileError(f"{where}: torque_box.scale = {s!r} is not in (0, 1); re-run the design")
    box = poly.sector.box
    names = saved.get("scaled")
    own = [box.names[k] for k in scaled_coordinates(poly)]
    if names != own:
        raise DesignFileError(f"{where}: the torque box scales {names!r}, but this plant's map (9) depends on the "
                              f"velocities {own}; re-run the design")
    try:
        tb = torque_box_at(poly, s)
    except LmictError as err:
        raise DesignFileError(f"{where}: the saved torque box is refused: {err}") from None
    saved_box = saved.get("box")
    if not isinstance(saved_box, Mapping) or set(saved_box) != set(tb.box.to_dict()):
        raise DesignFileError(f"{where}: torque_box.box must give [lower, upper] for each of "
                              f"{sorted(tb.box.to_dict())}")
    for nm, (lo, hi) in tb.box.to_dict().items():
        pair = saved_box[nm]
        if not (isinstance(pair, list) and len(pair) == 2):
            raise DesignFileError(f"{where}: torque_box.box[{nm!r}] = {pair!r} must be [lower, upper]")
        slo, shi = (_number(v, f"torque_box.box[{nm!r}]", where) for v in pair)
        if (slo, shi) != (lo, hi):
            raise DesignFileError(f"{where}: the saved torque box gives {nm} in [{slo!r}, {shi!r}], but its scale "
                                  f"s = {s!r} gives [{lo!r}, {hi!r}] inside the box {box}; the file was edited. "
                                  "Re-run the design")
    out = {}
    for key, fresh in (("gain", (tb.gain_lower, tb.gain_upper)), ("offset", (tb.offset_lower, tb.offset_upper))):
        part = saved.get(key)
        if not isinstance(part, Mapping):
            raise DesignFileError(f"{where}: torque_box.{key} must be an object (lower, upper)")
        for side, f in zip(("lower", "upper"), fresh, strict=True):
            a = matrix(part.get(side), f.shape, f"{where}: torque_box.{key}.{side}")
            tol = BOUND_REL_TOL * np.maximum(1.0, np.abs(f))
            wide = a <= f if side == "lower" else a >= f
            if not (np.all(wide) and np.all(np.abs(a - f) <= tol)):
                raise DesignFileError(f"{where}: the saved torque_box.{key}.{side} {a.tolist()} is not the plant's "
                                      f"enclosure {f.tolist()} over the torque box; the file was edited or the "
                                      "plant changed. Re-run the design")
            out[f"{key}_{side}"] = a
    return TorqueBox(tb.scale, tb.box, tb.scaled, **out)


def mu_fits(mu: Sequence[float], tb: TorqueBox, spec: DesignSpec, where: str) -> None:
    """A saved mu must be at most :math:`\\mu(s)` recomputed over the saved torque box (exactly as designed).

    Parameters
    ----------
    mu : sequence of float
        The saved input bound, one per actuated row.
    tb : TorqueBox
        The saved torque box, re-proved (:func:`torque_box_from_dict`).
    spec : DesignSpec
        The saved specification (its tau_max, N or N m per actuated row).
    where : str
        The file's name, the start of every message.

    Raises
    ------
    DesignFileError
        The torque box is wider than the saved mu allows (tau_max then not proved over it).
    """
    try:
        mu_c, _ = mu_bound(tb.gain_lower, tb.gain_upper, tb.offset_lower, tb.offset_upper, spec.tau_max,
                           "the torque box")
    except InfeasibleDesignError as err:
        raise DesignFileError(f"{where}: the saved torque box ({tb.describe()}) does not prove |tau| <= tau_max: "
                              f"{err}") from None
    if any(a > b for a, b in zip(mu, mu_c, strict=True)):
        raise DesignFileError(f"{where}: saved mu {tuple(mu)} exceeds the bound {mu_c} that the saved torque box "
                              f"({tb.describe()}) proves: |tau| <= tau_max does not follow over it; re-run the "
                              "design")


__all__ = ["mu_fits", "saved_part", "torque_box_from_dict"]
