"""Writing a design file: the JSON of a sector model and of a design, its canonical text and its hash.

:func:`save_design` writes the canonical JSON (sorted keys, no timing) whose sha256 generated C quotes
(:func:`design_hash`).  It sits below :mod:`.designfile` in ``files/``: the loader uses this module's
:data:`FORMAT` and hashes; this module imports nothing from the loader (nor from :mod:`.report` or
:mod:`.verdict` above it).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..design.result import Design
from ..sector.polytope import Polytope

FORMAT = "lmict-design/2"


def _l(a: np.ndarray) -> list:
    return np.asarray(a, float).tolist()


def sector_to_dict(poly: Polytope, plant_ref: str | None = None) -> dict[str, Any]:
    """The sector report: nonlinearities with both bounds, vertices in h order, input-map bounds.

    Parameters
    ----------
    poly : Polytope
        The sector polytope (its sector model, bounds and vertices).
    plant_ref : str or None
        How the plant was named on the command line (``PLANT``), recorded to say how to load the file; None means
        the plant's name.

    Returns
    -------
    dict
        JSON-ready: ``format``, ``plant`` (name, ref, coordinates, units, params, actuated, ``model_sha256``, the
        equilibrium if any), ``split``, ``factorization``, ``state_order``, ``box``, ``nonlinearities`` with their
        bounds and expressions, ``vertices`` (A, B), ``input_map`` bounds, ``det_M22`` and ``exactness_residual``.
    """
    sm = poly.sector
    inv = sm.inversion
    b = poly.bounds
    p = inv.plant
    return {
        "format": FORMAT,
        "plant": {"name": p.name, "ref": plant_ref or p.name, "coordinates": list(p.names),
                  "units": p.units.to_dict(), "params": dict(p.params),
                  "actuated": [p.names[i] for i in p.actuated],
                  "model_sha256": hashlib.sha256(p.fingerprint().encode()).hexdigest(),
                  **({"equilibrium": {nm: t for nm, t, v in zip(p.names, p.equilibrium_text, p.equilibrium,
                                                                 strict=True) if v != 0}} if p.equilibrium else {})},
        "split": {"actuated": list(inv.torque_names), "commanded": [p.names[i] for i in inv.cols_c]},
        "factorization": sm.mode,
        "state_order": list(inv.state_names),
        "box": sm.box.to_dict(),
        "nonlinearities": [{**zb.to_dict(), "expression": t} for zb, t in zip(b.z, sm.z_texts, strict=True)],
        "vertices": [{"A": _l(A), "B": _l(B)} for A, B in zip(poly.A, poly.B, strict=True)],
        "input_map": {"gain": {"lower": _l(b.gain_lower), "upper": _l(b.gain_upper)},
                      "offset": {"lower": _l(b.offset_lower), "upper": _l(b.offset_upper)}},
        "det_M22": {"lower": b.det_M22.lower, "upper": b.det_M22.upper},
        "exactness_residual": poly.max_residual,
    }


def design_to_dict(design: Design, plant_ref: str | None = None, factorization_ref: str | None = None) -> dict:
    """The design report (extends :func:`sector_to_dict`).

    Parameters
    ----------
    design : Design
        The design (a robust one is saved with the exact model's vertices and its ``uncertain`` entry).
    plant_ref : str or None
        How the plant was named on the command line (``PLANT``), recorded to say how to load the file; None means
        the plant's name.
    factorization_ref : str or None
        The user factorization's ``FILE.py:FUNC`` recorded in place of the mode; None keeps the sector model's.

    Returns
    -------
    dict
        :func:`sector_to_dict` with the spec, mu, the formulation, P, F, X, the certificate with its checks and the
        LMI counts; ``torque_claim``, ``certified_region``, ``sampled`` (gamma rounded up), ``uncertain`` and
        ``tracking`` when they apply.
    """
    from ..robust.saved import nominal_polytope
    from ..robust.synthesis import robust_of

    d = sector_to_dict(nominal_polytope(design.polytope), plant_ref)       # the exact model's vertices
    s = design.spec
    if factorization_ref is not None:
        d["factorization"] = factorization_ref
    d.update({
        "mode": s.mode, "alpha": s.alpha, "relaxation": s.relaxation, "objective": s.objective, "scale": s.scale,
        "mu": None if design.mu is None else list(design.mu), "mu_derivation": design.mu_derivation,
        "tau_max": None if s.tau_max is None else list(s.tau_max), "user_mu": s.mu,
        "x0": None if s.x0 is None else list(s.x0),
        "outputs": [o.to_dict() for o in s.outputs],
        "formulation": design.formulation.to_dict() if design.formulation is not None else None,
        "P": _l(design.P), "F": [_l(F) for F in design.F], "X": _l(design.X),
        "certificate": {**design.certificate.to_dict(), "checks": [c.to_dict() for c in design.certificate.checks]},
        "lmis": {"count": design.n_lmis, "sizes": list(design.lmi_sizes), "solve_time_s": design.solve_time},
    })
    if s.torque_claim != "mu":                       # issue 27: |tau| <= tau_max by the torque LMIs
        d["torque_claim"] = s.torque_claim
    if s.objective == "volume":                      # issue 27: the region's volume, and the search if made here
        from ..design.regionsearch import region_volume

        d["certified_region"] = {**region_volume(design.P, design.X).to_dict(), **(
            {"search": design.region_search.to_dict()} if design.region_search is not None else {})}
    if design.sampled is not None:
        d["sampled"] = design.sampled.to_dict()
        if d["sampled"].get("gamma") is not None:      # an upper bound, kept with room (see _recheck_sampled)
            d["sampled"]["gamma"] = _round_up(d["sampled"]["gamma"])
    if robust_of(design) is not None:           # the intervals, the robust box and the multipliers (re-proved on load)
        d["uncertain"] = robust_of(design).to_dict()
    inv = design.polytope.sector.inversion
    if inv.tracking:            # the box then holds the error box and the reference class (ranges of these)
        d["tracking"] = {"reference_names": list(inv.ref_names)}
    return d


def canonical_json(d: Mapping[str, Any]) -> str:
    """Deterministic JSON text (sorted keys, repr floats); timing fields are dropped.

    Parameters
    ----------
    d : mapping
        A design dict (:func:`design_to_dict`).

    Returns
    -------
    str
        Indented JSON (one space), keys sorted, ending in a newline; without ``lmis.solve_time_s``.
    """
    clean = json.loads(json.dumps(d))
    clean.get("lmis", {}).pop("solve_time_s", None)
    return json.dumps(clean, sort_keys=True, indent=1) + "\n"


def design_hash_of_text(text: str) -> str:
    """sha256 of a design file's text (what generated C quotes).

    Parameters
    ----------
    text : str
        The file's text, as written (UTF-8 encoded for the hash).

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    return hashlib.sha256(text.encode()).hexdigest()


def design_hash(design: Design, plant_ref: str | None = None, factorization_ref: str | None = None) -> str:
    """sha256 of the canonical design JSON.

    Parameters
    ----------
    design : Design
        The design.
    plant_ref : str or None
        How the plant was named on the command line (``PLANT``), recorded to say how to load the file; None means
        the plant's name.
    factorization_ref : str or None
        The user factorization's ``FILE.py:FUNC`` recorded in place of the mode; None keeps the sector model's.

    Returns
    -------
    str
        64 hexadecimal digits: the hash of the file :func:`save_design` writes with the same arguments.
    """
    return design_hash_of_text(canonical_json(design_to_dict(design, plant_ref, factorization_ref)))


def save_design(design: Design, path: str | Path, plant_ref: str | None = None,
                factorization_ref: str | None = None) -> Path:
    """Write the canonical JSON of a design (the caller validates the path).

    Parameters
    ----------
    design : Design
        The design.
    path : str or pathlib.Path
        The file written (overwritten).
    plant_ref : str or None
        How the plant was named on the command line (``PLANT``), recorded to say how to load the file; None means
        the plant's name.
    factorization_ref : str or None
        The user factorization's ``FILE.py:FUNC`` recorded in place of the mode; None keeps the sector model's.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.write_text(canonical_json(design_to_dict(design, plant_ref, factorization_ref)))
    return path


def _round_up(v: float, digits: int = 10) -> float:
    """A float >= v with ``digits`` significant digits (a claim with room for another machine's rounding)."""
    if not math.isfinite(v) or v == 0:
        return v
    r = float(f"{v:.{digits - 1}e}")
    while r < v:
        r = math.nextafter(r, math.inf)
    return r


def jsonable(x: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats for JSON output.

    Parameters
    ----------
    x : object
        Nested dicts, lists and tuples of numbers, numpy scalars and arrays.

    Returns
    -------
    object
        The same structure with lists for tuples and arrays, Python numbers for numpy ones, and None for every
        NaN or infinity.
    """
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        f = float(x)
        return f if math.isfinite(f) else None
    if isinstance(x, np.integer):
        return int(x)
    return x
