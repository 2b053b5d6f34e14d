"""Reading a design file: parsing it strictly and loading a saved design back by re-proving it.

A saved design holds the problem it solved (split, box, factorization, specification), X and the gains
F, and, for comparison, the vertices and the certificate.  Loading never runs code named in the file:
the caller supplies the plant (and a user factorization, if the design used one).  The polytope is
re-derived from that plant, the file is refused if its vertices differ from the saved ones, and every
claim is re-certified with the saved X and F (no solver involved); a ``certified`` flag in the file is
never trusted.  The writing side (the JSON, its canonical text and hash) is :mod:`.savefile`, below this
module in ``files/``; this module imports its :data:`~.savefile.FORMAT`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..design.assembly import assemble, check_lyapunov_matrix
from ..design.controller import Controller
from ..design.result import Design
from ..errors import DesignFileError, LmictError
from ..model.plant import Plant
from ..problem.definition import DesignProblem, Split
from ..problem.spec import DesignSpec, OutputSpec
from ..sector.polytope import Polytope
from ..tracking.design import tracking_rounding
from .numbers import BOUND_REL_TOL
from .numbers import matrix as _matrix
from .numbers import only_numbers as _only_numbers
from .savedbox import mu_fits, saved_part, torque_box_from_dict
from .savefile import FORMAT

log = logging.getLogger(__name__)

#: a design file larger than this is refused before it is parsed
MAX_BYTES = 20_000_000


def _reject_constant(name: str) -> None:
    raise DesignFileError(f"non-finite number {name} in the design file")


def read_design_text(source: str | Path) -> tuple[dict, str]:
    """Parse a design file strictly: size limit, UTF-8, no NaN/Infinity, no deep nesting, an object.

    Parameters
    ----------
    source : str or pathlib.Path
        The design file.

    Returns
    -------
    d : dict
        The JSON object (:func:`parse_design_text`).
    text : str
        The file's text (what :func:`~lmict.symbolic.files.savefile.design_hash_of_text` hashes).

    Raises
    ------
    DesignFileError
        When the file is larger than :data:`MAX_BYTES`, cannot be read or is not UTF-8 (and as
        :func:`parse_design_text`).
    """
    where = str(source)
    try:
        p = Path(source)
        if p.stat().st_size > MAX_BYTES:
            raise DesignFileError(f"{where} is larger than {MAX_BYTES} bytes; not a design file")
        text = p.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise DesignFileError(f"cannot read design file {where}: {type(err).__name__}: {err}") from None
    return parse_design_text(text, where), text


def parse_design_text(text: str, where: str = "design text") -> dict:
    """The JSON object of a design file; every number a finite double (an integer literal beyond the double
    range, ``1e400``, NaN or Infinity is refused by name with its line).

    Parameters
    ----------
    text : str
        The JSON text.
    where : str
        What the text is (a file name), to prefix the messages.

    Returns
    -------
    dict
        The parsed object.

    Raises
    ------
    DesignFileError
        When the text is not JSON, a number is not a finite double, the nesting is too deep, or the top level is
        not an object.
    """
    from ..base.jsonnum import strict_loads

    try:
        d = strict_loads(text, where, DesignFileError)
    except DesignFileError:
        raise
    except (json.JSONDecodeError, ValueError, RecursionError) as err:
        raise DesignFileError(f"{where} is not a valid design file: {type(err).__name__}: {str(err)[:200]}") from None
    if not isinstance(d, dict):
        raise DesignFileError(f"{where}: a design file holds a JSON object, not {type(d).__name__}")
    return d


def problem_from_dict(d: Mapping[str, Any], plant: Plant,
                      factorization: Callable | None = None) -> DesignProblem:
    """The design problem a saved design solved, for the plant the caller supplies.

    Parameters
    ----------
    d : mapping
        The design file's object.
    plant : Plant
        The plant the caller supplies (about the file's equilibrium).
    factorization : callable or None
        The user factorization the design used, if it used one (lmict never runs code named in a data file).

    Returns
    -------
    DesignProblem
        The split, the box (without the reference ranges of a tracking design), the spec, the factorization and
        the equilibrium as saved.

    Raises
    ------
    DesignFileError
        When the design used a user factorization and none is given, a number of the spec, the outputs or the box
        is not a JSON number, or the equilibrium is not a mapping of joint names to texts.
    """
    fact = d["factorization"]
    if fact not in ("auto", "paper"):
        if factorization is None:
            raise DesignFileError(f"the design used the user factorization {fact!r}; pass it "
                                  "(--factorization FILE.py:FUNC): lmict never runs code named in a data file")
        fact_arg: Any = factorization
    else:
        fact_arg = fact
    for key in ("alpha", "tau_max", "user_mu", "x0"):
        if d.get(key) is not None and not _only_numbers(d[key]):
            raise DesignFileError(f"{key} = {d[key]!r} is not a JSON number (or a list of them); write numbers")
    for o in d["outputs"]:
        if not (_only_numbers(o["C"]) and _only_numbers(o["bound"])):
            raise DesignFileError(f"an output's C or bound ({o!r}) is not made of JSON numbers; write numbers")
    for k, v in d["box"].items():
        if not (isinstance(v, list) and all(x is None or _only_numbers(x) for x in v)):
            raise DesignFileError(f"box entry {k} = {v!r} is not a pair of JSON numbers; write numbers")
    spec = DesignSpec(mode=d["mode"], alpha=d["alpha"], tau_max=d["tau_max"], mu=d.get("user_mu"),
                      x0=d["x0"], outputs=tuple(OutputSpec(tuple(tuple(r) for r in o["C"]), o["bound"])
                                                for o in d["outputs"]),
                      relaxation=d["relaxation"], objective=d["objective"], scale=bool(d.get("scale", True)),
                      torque_claim=d.get("torque_claim", "mu"))
    sp = d["split"]
    refs = set(_reference_names(d))
    box = {k: tuple(v) for k, v in d["box"].items() if k not in refs}
    eq = d["plant"].get("equilibrium") if isinstance(d.get("plant"), Mapping) else None
    if eq is not None and not (isinstance(eq, Mapping) and all(isinstance(k, str) and isinstance(v, str)
                                                               for k, v in eq.items())):
        raise DesignFileError(f"the plant's equilibrium {eq!r} must map joint names to values such as \"pi\"")
    return DesignProblem(plant, Split(tuple(sp["commanded"]), tuple(sp["actuated"])), box, spec, fact_arg,
                         factorization_ref=fact if fact_arg is factorization else "", equilibrium=eq)


def saved_equilibrium(source: str | Path) -> dict[str, str] | None:
    """The equilibrium a design file is about (``{joint: "pi", ...}``), None for q = 0: what a command that loads
    the file needs before it builds the problem (the inversion at q = 0 may not exist, e.g. an arm hanging
    sideways).  Checked like every other entry of the file; nothing in it is evaluated.

    Parameters
    ----------
    source : str or pathlib.Path
        The design file.

    Returns
    -------
    dict of str to str or None
        ``{joint: value text}``, or None when the file is about q = 0.

    Raises
    ------
    DesignFileError
        When the entry is not a non-empty mapping of joint names to texts (and as :func:`read_design_text`).
    """
    d, where = read_design_text(source)[0], str(source)
    saved = d.get("plant")
    eq = saved.get("equilibrium") if isinstance(saved, Mapping) else None
    if eq is None:
        return None
    if not (isinstance(eq, Mapping) and eq and all(isinstance(k, str) and isinstance(v, str) for k, v in eq.items())):
        raise DesignFileError(f"{where}: the plant's equilibrium {eq!r} must map joint names to values such as \"pi\"")
    return dict(eq)


def _about_saved(saved: Any, plant: Plant, where: str) -> Plant:
    """The plant about the equilibrium the file names, when the plant given is about q = 0 (the model hash is
    then checked on the shifted plant); a plant given about an equilibrium is kept as it is."""
    eq = saved.get("equilibrium") if isinstance(saved, Mapping) else None
    if eq is None or plant.equilibrium:
        return plant
    if not (isinstance(eq, Mapping) and eq and all(isinstance(k, str) and isinstance(v, str) for k, v in eq.items())):
        raise DesignFileError(f"{where}: the plant's equilibrium {eq!r} must map joint names to values such as \"pi\"")
    from ..model.equilibrium import about

    try:
        return about(plant, dict(eq))
    except LmictError as err:
        raise DesignFileError(f"{where}: the design is about the equilibrium {dict(eq)}, which the plant given does "
                              f"not have: {err}") from None


def _reference_names(d: Mapping[str, Any]) -> list[str]:
    """The reference symbols of a tracking design file ([] for a stabilizing one)."""
    t = d.get("tracking")
    if t is None:
        return []
    names = t.get("reference_names") if isinstance(t, Mapping) else None
    if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
        raise DesignFileError("the tracking section must list the reference names (strings)")
    return names


def _polytope(d: Mapping[str, Any], problem: DesignProblem, where: str) -> Polytope:
    """The polytope the saved design was made on: of the problem, or of its tracking error system over the
    error box times the saved reference class."""
    from ..design.stages import polytope_of

    refs = _reference_names(d)
    if not refs:
        return polytope_of(problem)
    from ..tracking.design import TrackingProblem, reference_names

    own = list(reference_names(problem.plant, problem.split.rows(problem.plant)[1]))
    if refs != own:
        raise DesignFileError(f"{where}: the reference symbols {refs} are not this plant's {own}")
    tp = TrackingProblem(problem, {k: tuple(v) for k, v in d["box"].items() if k in refs})
    return polytope_of(tp, tp.inversion)


def _with_saved_bounds(d: Mapping[str, Any], poly: Polytope, where: str) -> Polytope:
    """The polytope on the saved bounds of the nonlinearities, which the law (and the C) then use: the file's
    numbers, so that rendering reads nothing a machine recomputes.  Each saved interval must contain the
    fresh rigorous enclosure (so it is rigorous too) and be within :data:`BOUND_REL_TOL` of it."""
    from dataclasses import replace

    from ..sector.polytope import build_polytope

    saved = d["nonlinearities"]
    fresh = poly.bounds.z
    if not isinstance(saved, list) or len(saved) != len(fresh):
        raise DesignFileError(f"{where}: {len(saved) if isinstance(saved, list) else '?'} saved nonlinearities "
                              f"but the plant's sector model has {len(fresh)}; re-run the design")
    new = []
    for s_, b in zip(saved, fresh, strict=True):
        if not isinstance(s_, Mapping):
            raise DesignFileError(f"{where}: a nonlinearity entry is not an object")
        lo, hi = (_matrix(s_.get(k), (), f"{where}: {b.name}.{k}") for k in ("lower", "upper"))
        lo, hi = float(lo), float(hi)
        tol = BOUND_REL_TOL * max(1.0, abs(b.lower), abs(b.upper))
        if not (lo <= b.lower and hi >= b.upper and b.lower - lo <= tol and hi - b.upper <= tol):
            raise DesignFileError(f"{where}: the saved bounds [{lo!r}, {hi!r}] of {b.name} are not the plant's "
                                  f"enclosure [{b.lower!r}, {b.upper!r}]; the plant changed. Re-run the design.")
        new.append(replace(b, lower=lo, upper=hi))
    if all(b.lower == n.lower and b.upper == n.upper for b, n in zip(fresh, new, strict=True)):
        return poly
    return build_polytope(poly.sector, replace(poly.bounds, z=tuple(new)))


def _check_vertices(d: Mapping[str, Any], poly: Polytope, where: str) -> None:
    """The saved state order and vertices must be the plant's (else the model changed since)."""
    n2, m, r = poly.A[0].shape[0], poly.B[0].shape[1], poly.r
    own = list(poly.sector.inversion.state_names)
    if list(d["state_order"]) != own:
        raise DesignFileError(f"{where}: state order {d['state_order']} differs from the plant's {own}")
    saved = d["vertices"]
    if not isinstance(saved, list) or len(saved) != r:
        raise DesignFileError(f"{where}: {len(saved) if isinstance(saved, list) else '?'} saved vertices but "
                              f"the plant's polytope has {r}")
    for i, (A, B) in enumerate(zip(poly.A, poly.B, strict=True)):
        As = _matrix(saved[i]["A"], (n2, n2), f"{where}: vertex A_{i + 1}")
        Bs = _matrix(saved[i]["B"], (n2, m), f"{where}: vertex B_{i + 1}")
        if not (np.allclose(A, As, rtol=1e-9, atol=1e-12) and np.allclose(B, Bs, rtol=1e-9, atol=1e-12)):
            raise DesignFileError(f"{where}: vertex {i + 1} differs from the plant's polytope; the plant or its "
                                  "parameters changed since the design was saved. Re-run the design.")


def _solution(d: Mapping[str, Any], poly: Polytope, spec: DesignSpec, where: str):
    """X, the gains F_j and mu of a saved design, checked for shape, finiteness and the certified mu."""
    from ..design.certificate import formulation_of

    f = formulation_of(poly, spec)
    saved_f = d.get("formulation") or {}
    if (list(saved_f.get("gain_premises", f.premises)) != list(f.premises)
            or saved_f.get("relaxation", f.kind) != f.kind):
        raise DesignFileError(f"{where}: the saved formulation {saved_f} is not the one the plant's problem gives "
                              f"({f.describe()}); re-run the design")
    n2, m, r = poly.A[0].shape[0], poly.B[0].shape[1], f.r_gains
    X = _matrix(d["X"], (n2, n2), f"{where}: X")
    if not isinstance(d["F"], list) or len(d["F"]) != r:
        raise DesignFileError(f"{where}: {len(d['F']) if isinstance(d['F'], list) else '?'} gains F for "
                              f"{r} gains of the formulation")
    F = [_matrix(f, (m, n2), f"{where}: F_{j + 1}") for j, f in enumerate(d["F"])]
    if not np.all(np.linalg.eigvalsh(0.5 * (X + X.T)) > 0):
        raise DesignFileError(f"{where}: X is not positive definite")
    mu = None if d["mu"] is None else tuple(float(v) for v in _matrix(d["mu"], (m,), f"{where}: mu"))
    if mu is not None and not all(v > 0 for v in mu):
        raise DesignFileError(f"{where}: saved mu {mu} must be positive")
    tb = None
    if saved_part(d) is not None:
        if not (spec.mode == "certified" and spec.tau_max is not None and mu is not None):
            raise DesignFileError(f"{where}: a torque box is saved, but the design has no certified mu from tau_max")
        tb = torque_box_from_dict(saved_part(d), poly, where)
        mu_fits(mu, tb, spec, where)
        if not tb.holds(0.5 * (X + X.T)):
            raise DesignFileError(f"{where}: the ellipsoid of the saved X is not inside the saved torque box "
                                  f"({tb.describe()}; exact check X_kk <= b_k^2): |tau| <= tau_max is not proved "
                                  "where the state stays. Re-run the design")
    elif spec.mode == "certified" and spec.tau_max is not None and mu is not None:
        from ..design.certificate import certified_mu

        mu_c, _ = certified_mu(poly, spec.tau_max)
        if any(a > b for a, b in zip(mu, mu_c, strict=True)):
            raise DesignFileError(f"{where}: saved mu {mu} exceeds the certified bound {mu_c}")
    return X, F, mu, tb


def load_design(source: str | Path | Mapping[str, Any], plant: Plant | DesignProblem,
                factorization: Callable | None = None, kind: str | None = None) -> Design:
    """Rebuild a :class:`Design` from its JSON (path, text or dict) for ``plant``; re-derives and re-certifies.

    A tracking design (the file has a ``tracking`` section) is rebuilt on the tracking polytope of the
    saved error box and reference class; wrap it in :class:`~lmict.symbolic.tracking.design.TrackingController`.
    ``kind`` (``"stabilizing"`` or ``"tracking"``) refuses the other kind before any work is done.

    Parameters
    ----------
    source : str or pathlib.Path or mapping
        The design file's path, or its parsed JSON object.
    plant : Plant or DesignProblem
        The plant the design is for (a problem stands for its plant); the file's model hash must match it.
    factorization : callable or None
        The user factorization the design used, if it used one (lmict never runs code named in a data file).
    kind : {"stabilizing", "tracking"} or None
        The kind expected; None accepts either.

    Returns
    -------
    Design
        The design, every claim re-certified from the plant (the robust, sampled-data and rounding claims
        re-proved when saved).

    Raises
    ------
    DesignFileError
        The file is malformed, or the plant's polytope no longer matches the saved vertices.
    """
    if kind not in (None, "stabilizing", "tracking"):
        raise DesignFileError(f"load_design: kind must be None, 'stabilizing' or 'tracking', not {kind!r}")
    if isinstance(source, Mapping):
        d, where = dict(source), "design dict"
    else:
        d, _ = read_design_text(source)
        where = str(source)
    if isinstance(plant, DesignProblem):
        plant = plant.plant
    if not isinstance(plant, Plant):
        raise DesignFileError(f"load_design needs the plant (a Plant), got {type(plant).__name__}")
    try:
        if d.get("format") != FORMAT:
            raise DesignFileError(f"{where}: format {d.get('format')!r} is not {FORMAT!r}; re-run the design")
        plant = _about_saved(d["plant"], plant, where)
        _check_model(d, plant, source, where)
        refs = _reference_names(d)
        if kind == "stabilizing" and refs:
            raise DesignFileError(f"{where} is a tracking design (its law reads a reference): use lmict track "
                                  "--design, or load_tracking_controller")
        if kind == "tracking" and not refs:
            raise DesignFileError(f"{where} is a stabilizing design, not a tracking one: use lmict "
                                  "simulate/generate --design, or load_controller")
        if refs and "sampled" in d:
            raise DesignFileError(f"{where}: a tracking design has no sampled-data claim; remove 'sampled'")
        if refs:                  # before the problem is built from the box, which holds these names
            from ..tracking.design import reference_names

            commanded = [plant.names.index(c) for c in d["split"]["commanded"] if c in plant.names]
            own = list(reference_names(plant, commanded))
            if refs != own:
                raise DesignFileError(f"{where}: the reference symbols {refs} are not this plant's {own}")
        problem = problem_from_dict(d, plant, factorization)
        poly = _with_saved_bounds(d, _polytope(d, problem, where), where)
        _check_vertices(d, poly, where)
        X, F, mu, tbox = _solution(d, poly, problem.spec, where)
        P = check_lyapunov_matrix(_matrix(d["P"], X.shape, f"{where}: P"), 0.5 * (X + X.T))
        text = d.get("mu_derivation", "")
        mu_text = text if isinstance(text, str) else ""
    except DesignFileError as err:
        if str(err).startswith(where):
            raise
        raise DesignFileError(f"{where}: {err}") from None
    except LmictError as err:
        raise DesignFileError(f"{where}: {type(err).__name__}: {err}") from None
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as err:
        raise DesignFileError(f"{where}: malformed design file ({type(err).__name__}: {err})") from None
    if "uncertain" in d:        # a robust design: re-proved for the saved intervals (lmict.symbolic.robust.synthesis)
        from ..robust.saved import load_robust

        if tbox is not None:
            raise DesignFileError(f"{where}: a robust design has no torque box; re-run the design")
        design = load_robust(d["uncertain"], poly, problem.spec, X, F, mu, mu_text[:2000], P, where)
    else:
        design = assemble(poly, problem.spec, X, F, mu, mu_text[:2000], P=P, torque_box=tbox,
                          rounding=tracking_rounding if refs else None)
    design = _recheck_rounding(d, design, where)
    if "sampled" in d:
        design = _recheck_sampled(d["sampled"], design, where)
    return design


def _check_model(d: Mapping[str, Any], plant: Plant, source: Any, where: str) -> None:
    """The file's model hash against the plant's; else a DesignFileError naming what differs (coordinates,
    parameters, the equilibrium) and how to load the file with its own plant."""
    saved_model = d["plant"].get("model_sha256")
    if saved_model != hashlib.sha256(plant.fingerprint().encode()).hexdigest():
        sp = d["plant"] if isinstance(d["plant"], Mapping) else {}
        differ = ([f"coordinates {sp.get('coordinates')} in the file, {list(plant.names)} here"]
                  if list(sp.get("coordinates") or []) != list(plant.names) else
                  [f"{k} = {v!r} in the file, {plant.params.get(k)!r} here" for k, v in
                   dict(sp.get("params") or {}).items() if plant.params.get(k) != v][:3])
        eq = sp.get("equilibrium") if isinstance(sp.get("equilibrium"), Mapping) else {}
        here = {nm: t for nm, t, v in zip(plant.names, plant.equilibrium_text, plant.equilibrium, strict=True)
                if v != 0} if plant.equilibrium else {}
        if eq != here:
            differ.append("the design is about the equilibrium " + (" ".join(
                f"--equilibrium {k}={v}" for k, v in eq.items()) or "q = 0") + ", the plant here about "
                + (" ".join(f"--equilibrium {k}={v}" for k, v in here.items()) or "q = 0"))
        raise DesignFileError(
            f"{where}: the design was made for another model than {plant.name!r}: for plant "
            f"{sp.get('name')!r} (PLANT {sp.get('ref')!r}); its model hash differs ("
            + ("; ".join(differ) if differ else "names, parameters, M or N changed") + "). Load it with "
            f"that plant (e.g. lmict simulate {sp.get('ref')} --design "
            f"{'FILE' if isinstance(source, Mapping) else where}), or re-run the design for "
            f"{plant.name!r} (lmict design PLANT --json FILE).")


def _recheck_sampled(saved: Any, design: Design, where: str) -> Design:
    """A saved sampled-data claim is recomputed, never trusted: it must agree with the file's own claim."""
    from dataclasses import replace

    from ..sampled.emulation import certify_sampled

    if not isinstance(saved, Mapping):
        raise DesignFileError(f"{where}: 'sampled' must be an object")
    if saved.get("method") == "lk-design":      # gains designed for the period (issue 25): re-proved there
        from ..sampled.period import recheck_saved

        return recheck_saved(saved, design, where)
    h = saved.get("sample_period")
    if h is not None and not (isinstance(h, (int, float)) and not isinstance(h, bool) and math.isfinite(h)
                              and 0 < h <= 10):
        raise DesignFileError(f"{where}: sampled.sample_period {h!r} is not a period in (0, 10] s")
    try:
        cert = certify_sampled(Controller(design), None if h is None else float(h))
    except (LmictError, ValueError, TypeError) as err:
        raise DesignFileError(f"{where}: the sampled-data claim cannot be re-checked: {type(err).__name__}: "
                              f"{err}") from None
    hs, gs = saved.get("h_star"), saved.get("gamma")
    # the saved numbers are what the C quotes; each is re-proved here (the bisection that found h* may end a
    # bracket apart on another machine, so h* itself is checked, not compared)
    ok = (saved.get("certified") is cert.certified and _is_real(hs) and 0 <= hs <= 10
          and abs(hs - cert.h_star) <= 1e-2 * cert.h_star and (hs == 0 or cert.bounds.certifies(float(hs))))
    if ok and h is not None:
        ok = _is_real(gs) and cert.gamma is not None and cert.gamma <= gs <= cert.gamma * (1 + 1e-6)
    if not ok:
        raise DesignFileError(f"{where}: the sampled-data claim (h* = {hs!r}, gamma = {gs!r}, certified = "
                              f"{saved.get('certified')!r}) is not what the re-check proves (h* = {cert.h_star!r}, "
                              f"gamma = {cert.gamma!r}, certified = {cert.certified}); the file was edited or the "
                              "plant changed. Re-run the design.")
    return replace(design, sampled=replace(cert, h_star=float(hs), gamma=None if h is None else float(gs)))


def _recheck_rounding(d: Mapping[str, Any], design: Design, where: str) -> Design:
    """The saved rounding claim of the law (``certificate.rounding``), kept when the fresh analysis proves it
    (:func:`~lmict.symbolic.machine.floating.recheck_claim`): its numbers are what the C quotes."""
    from dataclasses import replace

    from ..machine.floating import recheck_claim

    cert = d.get("certificate")
    saved = cert.get("rounding") if isinstance(cert, Mapping) else None
    fresh = design.certificate.rounding
    if saved is None or fresh is None:
        return design
    notes = tuple(n for n in design.certificate.notes if "floating-point evaluation" not in n)
    try:
        claim = recheck_claim(saved, fresh, design, where)
    except DesignFileError as err:   # never trusted: the proved fresh claim stands, and the file is reported
        log.warning("%s", err)
        claim = fresh
        notes = (*notes, f"the saved floating-point claim is not proved by the re-check ({err}); the re-check's "
                 "bound is used")
    if not claim.ok:
        notes = (*notes, f"the floating-point evaluation of the law is NOT within its budget: {claim.reason}")
    return replace(design, certificate=replace(design.certificate, rounding=claim, notes=notes))


def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def load_controller(source: str | Path | Mapping[str, Any], plant: Plant | DesignProblem,
                    factorization: Callable | None = None) -> Controller:
    """The stabilizing :class:`Controller` of a saved design (a tracking design is refused: it needs the
    reference, see :func:`load_tracking_controller`).

    Parameters
    ----------
    source : str or pathlib.Path or mapping
        The design file's path, or its parsed JSON object.
    plant : Plant or DesignProblem
        The plant the design is for (a problem stands for its plant); the file's model hash must match it.
    factorization : callable or None
        The user factorization the design used, if it used one (lmict never runs code named in a data file).

    Returns
    -------
    Controller
        The controller of :func:`load_design` (a DesignFileError for a tracking design).
    """
    return Controller(load_design(source, plant, factorization, kind="stabilizing"))


def load_tracking_controller(source: str | Path | Mapping[str, Any], plant: Plant | DesignProblem,
                             factorization: Callable | None = None):
    """The :class:`~lmict.symbolic.tracking.design.TrackingController` of a saved tracking design (re-derived on the
    saved error box and reference class, and re-certified); a stabilizing design is refused.

    Parameters
    ----------
    source : str or pathlib.Path or mapping
        The design file's path, or its parsed JSON object.
    plant : Plant or DesignProblem
        The plant the design is for (a problem stands for its plant); the file's model hash must match it.
    factorization : callable or None
        The user factorization the design used, if it used one (lmict never runs code named in a data file).

    Returns
    -------
    TrackingController
        The controller of :func:`load_design` (a DesignFileError for a stabilizing design).
    """
    from ..tracking.design import TrackingController

    return TrackingController(load_design(source, plant, factorization, kind="tracking"))
