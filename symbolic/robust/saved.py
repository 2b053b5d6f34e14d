"""Robust designs in design files (:mod:`lmict.symbolic.robust.synthesis`): what is saved (the exact model's
vertices, the intervals, the robust box and the multipliers) and how loading re-proves it."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import DesignSpecError, UncertaintyError
from ..problem.spec import DesignSpec
from ..problem.uncertain import normalize_uncertain
from ..sector.polytope import Polytope
from .corners import enclose_perturbation
from .perturbation import ParameterBox
from .synthesis import RobustPolytope, robust_polytope, scenarios_of


def nominal_polytope(poly: Polytope) -> Polytope:
    """The exact model's polytope under a robust one (the vertices before the fold): what a design file saves.

    Parameters
    ----------
    poly : Polytope
        Any polytope; a :class:`~lmict.symbolic.robust.synthesis.RobustPolytope` is unfolded.

    Returns
    -------
    Polytope
        ``poly`` itself when it is not robust, else a plain polytope with the exact model's vertices (every other
        field the same).
    """
    if not isinstance(poly, RobustPolytope):
        return poly
    from dataclasses import fields

    kw = {f.name: getattr(poly, f.name) for f in fields(Polytope)}
    kw["A"], kw["B"] = poly.robust.nominal_A, poly.robust.nominal_B
    return Polytope(**kw)


def load_robust(saved: Any, poly: Polytope, spec: DesignSpec, X: np.ndarray, F: Sequence[np.ndarray], mu,
                mu_text: str, P: np.ndarray, where: str):
    """A saved robust design re-proved: the intervals re-checked, the mismatch enclosed afresh over the saved
    robust box, and every LMI re-checked in exact arithmetic with the saved multipliers (a file whose intervals
    were widened by hand no longer passes).

    Parameters
    ----------
    saved : mapping
        The file's ``uncertain`` object: ``params`` (name -> [lo, hi]), ``scale`` and ``multipliers``.
    poly : Polytope
        The exact model's polytope, re-derived from the plant.
    spec : DesignSpec
        The saved specification.
    X : (2n, 2n) ndarray
        The saved X.
    F : sequence of (m, 2n) ndarray
        The saved gains.
    mu : sequence of float or None
        The input bound re-derived for the spec.
    mu_text : str
        How mu was obtained (for the certificate's notes).
    P : (2n, 2n) ndarray
        The saved P (the ellipsoid), as :func:`~lmict.symbolic.design.synthesis.assemble` takes it.
    where : str
        The file's name, to prefix every message.

    Returns
    -------
    Design
        The robust design with a certificate re-proved on the freshly enclosed mismatch.

    Raises
    ------
    DesignFileError
        A malformed section, or a claim that does not hold.
    """
    from dataclasses import replace

    from ..design.assembly import assemble
    from ..design.certificate import formulation_of
    from ..errors import DesignFileError
    from .lmis import check_robust

    if not isinstance(saved, Mapping) or not isinstance(saved.get("params"), Mapping) or not saved["params"]:
        raise DesignFileError(f"{where}: 'uncertain' must be an object with the parameter intervals 'params' "
                              "(at least one)")
    plant = poly.sector.inversion.plant
    try:
        pbox = ParameterBox.of(normalize_uncertain({k: tuple(v) for k, v in saved["params"].items()}, plant), plant)
        s = float(saved.get("scale"))
        raw = saved.get("multipliers")
        lams = [np.array(m, dtype=float) for m in raw] if isinstance(raw, list) else None
    except (UncertaintyError, TypeError, ValueError) as err:
        raise DesignFileError(f"{where}: the saved parameter intervals are not valid: {err}") from None
    if lams is None:
        raise DesignFileError(f"{where}: uncertain.multipliers must be a list (one array per corner loop)")
    if not (0 < s <= 1):
        raise DesignFileError(f"{where}: uncertain.scale {s!r} must be in (0, 1]")
    f = formulation_of(poly, spec)
    try:
        pert = enclose_perturbation(poly, pbox, s)
    except UncertaintyError as err:
        raise DesignFileError(f"{where}: the saved intervals cannot be re-proved: {err}") from None
    scen = scenarios_of(poly, pert)
    rp = robust_polytope(poly, pert)
    pert = rp.robust.perturbation
    shapes = [(f.stability.count, len(sc.entries)) for sc in scen]
    if [m.shape for m in lams] != shapes:
        raise DesignFileError(f"{where}: saved multipliers of shapes {[m.shape for m in lams]} for the corner loops' "
                              f"{shapes} (LMIs x uncertain entries; the intervals, the plant or the file format "
                              "changed); re-run the design")
    try:
        checks = check_robust(rp, scen, spec, X, F, lams, mu, pert.half_widths(), f)
    except DesignSpecError as err:
        raise DesignFileError(f"{where}: the saved robust multipliers are not valid: {err}") from None
    bad = [c.name for c in checks if not c.ok]
    if bad:
        raise DesignFileError(f"{where}: the robust certificate does not hold for the saved intervals "
                              f"({pbox.describe()}): {len(bad)} LMIs fail the exact re-check (first: {bad[0]}); the "
                              "file was changed, or made for other intervals. Re-run the design")
    rp = replace(rp, robust=replace(rp.robust, multipliers=tuple(lams)))
    d = assemble(rp, spec, X, F, mu, mu_text, checks=checks, formulation=f, P=P)
    note = f"robust certificate (re-proved on load): every claim for every parameter vector in {pbox.describe()}"
    return replace(d, notes=(*d.notes, note))
