"""The generated folder: design JSON + C, header, ctypes wrapper, Makefile, README, regenerable byte for byte.

The C is generated from the *saved* design (reloaded and re-verified), never from a fresh solve, so
regenerating from the committed ``design.json`` reproduces every byte on any machine with the same
CasADi and lmict versions, whatever the LMI solver would return there.  With an embedded benchmark
(``embedded.json``, :mod:`lmict.codegen.embedded`) of that very code, the header quotes its worst case.
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..symbolic.base.output import OutputDir
from ..symbolic.design.controller import Controller
from ..symbolic.errors import CodegenError
from ..symbolic.files.designfile import load_controller, parse_design_text
from ..symbolic.files.savefile import canonical_json, design_hash_of_text, design_to_dict
from ..symbolic.model.plant import Plant
from .sources import make_spec, render, write_tree

log = logging.getLogger(__name__)

EMBEDDED_FILE = "embedded.json"


def design_text(ctrl: Controller, plant_ref: str | None = None, factorization_ref: str | None = None) -> str:
    """The canonical design JSON that ``generate`` writes and whose sha256 the C quotes (``verify --c``
    prints the same hash); it carries the sampled-data certificate (h*) of a certified design and, in its
    certificate, the proved rounding of the law.

    Parameters
    ----------
    ctrl : Controller
        The designed controller (given h* first by :func:`with_sample_period`).
    plant_ref : str, optional
        How the file names the plant (a library name or a URDF path); None means the plant's name.
    factorization_ref : str, optional
        The name of the user's factorization, recorded in the file; None records none.

    Returns
    -------
    str
        The canonical JSON (:func:`lmict.symbolic.files.savefile.canonical_json`) of the design.
    """
    return canonical_json(design_to_dict(with_sample_period(ctrl).design, plant_ref, factorization_ref))


def with_sample_period(ctrl: Controller) -> Controller:
    """The controller with its largest certified sample period h* (the sampled-data certificate of
    :mod:`lmict.symbolic.sampled.emulation`), computed when the design is certified and not yet carrying one.

    Parameters
    ----------
    ctrl : Controller
        The designed controller.

    Returns
    -------
    Controller
        ``ctrl`` itself when its design already carries a sampled-data certificate or none can be formed (an
        uncertified design, no decay rate, ...); otherwise a new controller whose design carries h*.
    """
    from dataclasses import replace

    from ..symbolic.sampled.emulation import sampled_or_reason

    if ctrl.design.sampled is not None:
        return ctrl
    cert, _ = sampled_or_reason(ctrl)
    return ctrl if cert is None else Controller(replace(ctrl.design, sampled=cert))


def saved_design_text(design_json: str, ctrl: Controller) -> str:
    """The text ``generate --design FILE`` writes: the saved file's own numbers (canonical JSON of the parsed
    file, nothing recomputed), completed where it lacks the sampled-data claim or the rounding bound.  So
    regenerating from a saved design gives the same bytes on any machine.

    Parameters
    ----------
    design_json : str
        The saved design file's text.
    ctrl : Controller
        The controller loaded from it (re-certified), which supplies h* and the rounding bound when the
        file lacks them.

    Returns
    -------
    str
        The canonical JSON of the file's numbers, completed.
    """
    d = parse_design_text(design_json)
    if "sampled" not in d and not (ctrl.design.polytope.sector.inversion.tracking):
        withh = with_sample_period(ctrl)
        if withh.design.sampled is not None:
            d["sampled"] = design_to_dict(withh.design)["sampled"]
    cert = d.get("certificate")
    if isinstance(cert, dict) and cert.get("rounding") is None and ctrl.design.certificate.rounding is not None:
        cert["rounding"] = ctrl.design.certificate.rounding.to_dict()
    return canonical_json(d)


def generate_tree(ctrl: Controller, out_dir: str | Path, plant_ref: str | None = None,
                  precision: str = "double", factorization: Callable | None = None, *,
                  factorization_ref: str | None = None, embedded: bool = False,
                  design_json: str | None = None) -> list[Path]:
    """Write ``design.json`` then the files rendered from that very JSON; return the paths.

    ``design_json`` is the text of the saved design ``ctrl`` was loaded from (``generate --design``): its
    numbers are kept (:func:`saved_design_text`) instead of a fresh dump of the re-certified design.
    ``embedded=True`` first runs the embedded benchmark of the code (both Cortex-M targets, this
    precision), writes it to ``embedded.json`` and quotes its worst case in the header.

    Parameters
    ----------
    ctrl : Controller
        The designed (or loaded) controller.
    out_dir : str or Path
        The folder to write (an :class:`~lmict.symbolic.base.output.OutputDir`: only over lmict's files).
    plant_ref : str, optional
        How the file names the plant (a library name or a URDF path); None means the plant's name.
    precision : {"double", "single"}, optional
        The floating type of the C law.
    factorization : callable, optional
        The user's factorization of the plant, as at design time
        (:func:`lmict.symbolic.files.designfile.load_controller`); None uses the plant's own.
    factorization_ref : str, optional
        The name of that factorization, recorded in ``design.json``.
    embedded : bool, optional
        Run the embedded benchmark first (needs the ARM tools and QEMU).
    design_json : str, optional
        The saved design's text when ``ctrl`` was loaded from a file; None writes a fresh dump.

    Returns
    -------
    list of Path
        The files written: ``design.json``, ``embedded.json`` when measured, then the rendered folder.
    """
    out = out_dir if isinstance(out_dir, OutputDir) else OutputDir(out_dir)
    if design_json is not None:
        text = saved_design_text(design_json, ctrl)
    else:
        ctrl = with_sample_period(ctrl)
        text = design_text(ctrl, plant_ref, factorization_ref)
    embedded_text = None
    if embedded:
        from .embedded import run_embedded, save_text

        ctrl_saved = load_controller(parse_design_text(text), ctrl.plant, factorization)
        res = run_embedded(ctrl_saved, ("cortex-m4f", "cortex-m7"), {"cortex-m4f": precision, "cortex-m7": precision},
                           sha256=design_hash_of_text(text))
        embedded_text = save_text(res)
    return regenerate(text, out, ctrl.plant, precision, factorization, embedded_text)


@dataclass(frozen=True, eq=False)
class SavedDesign:
    """A design file re-checked for rendering: its text, the parsed file, the controller rebuilt on the file's
    numbers (P, the bounds of z, the sampled-data claim, the rounding claim)."""

    text: str
    data: dict
    ctrl: Controller


def load_saved(design_json: str, plant: Plant, factorization: Callable | None = None) -> SavedDesign:
    """Every re-check of a saved design (this step may use any arithmetic: it decides, it does not render).

    Parameters
    ----------
    design_json : str
        The saved design file's text.
    plant : Plant
        The plant it was designed for.
    factorization : callable, optional
        The user's factorization of the plant, as at design time
        (:func:`lmict.symbolic.files.designfile.load_controller`); None uses the plant's own.

    Returns
    -------
    SavedDesign
        The text, the parsed file and the controller rebuilt and re-certified on the file's numbers.
    """
    d = parse_design_text(design_json)
    return SavedDesign(design_json, d, load_controller(d, plant, factorization))


def render_saved(saved: SavedDesign, precision: str = "double", embedded_json: str | None = None) -> dict[str, str]:
    """The files of a re-checked design: a function of the file's text (its numbers, and what CasADi and
    lmict's exact arithmetic make of them), no floating-point linear algebra.

    Parameters
    ----------
    saved : SavedDesign
        The re-checked design (:func:`load_saved`).
    precision : {"double", "single"}, optional
        The floating type of the C law.
    embedded_json : str, optional
        The text of an embedded benchmark of this code; its worst case is quoted in the header and the file
        kept beside it.  None quotes no timing.

    Returns
    -------
    dict of str to str
        ``design.json`` (the saved text), ``embedded.json`` when given, then the generated folder
        (:func:`lmict.codegen.sources.render`).

    Raises
    ------
    CodegenError
        When ``embedded_json`` is not an lmict embedded benchmark, or it measured other C than the one
        rendered (its source hash differs).
    """
    from .embedded import header_timing

    timing = None
    files = {"design.json": saved.text}
    if embedded_json is not None:
        try:
            res = json.loads(embedded_json)
            timing = header_timing(res, precision)
        except (ValueError, KeyError, TypeError) as exc:
            raise CodegenError(f"{EMBEDDED_FILE} is not an lmict embedded benchmark ({exc})") from None
        files[EMBEDDED_FILE] = embedded_json
    spec = make_spec(saved.ctrl, precision, sha256=design_hash_of_text(saved.text), timing=timing)
    rendered = render(spec)
    if timing is not None and timing.get("c_sha256") is not None and f"{spec.name}.c" in rendered:
        if hashlib.sha256(rendered[f"{spec.name}.c"].encode()).hexdigest() != timing["c_sha256"]:
            raise CodegenError(f"{EMBEDDED_FILE} measured other code than {spec.name}.c (source hash differs); "
                               "re-run the embedded benchmark (lmict generate --embedded)")
    files.update(rendered)
    return files


def regenerate(design_json: str, out_dir: str | Path, plant: Plant, precision: str = "double",
               factorization: Callable | None = None, embedded_json: str | None = None) -> list[Path]:
    """Render the tree for a saved design text (and its embedded benchmark, if any): the check that
    ``generated/`` is up to date.

    Parameters
    ----------
    design_json : str
        The saved design file's text (written as is).
    out_dir : str or Path
        The folder (an :class:`~lmict.symbolic.base.output.OutputDir`).
    plant : Plant
        The plant of the design.
    precision : {"double", "single"}, optional
        The floating type of the C law.
    factorization : callable, optional
        The user's factorization of the plant, as at design time
        (:func:`lmict.symbolic.files.designfile.load_controller`); None uses the plant's own.
    embedded_json : str, optional
        The text of an embedded benchmark of this code (:func:`render_saved`).

    Returns
    -------
    list of Path
        The files written, in the order of :func:`render_saved`.
    """
    out = out_dir if isinstance(out_dir, OutputDir) else OutputDir(out_dir)
    files = render_saved(load_saved(design_json, plant, factorization), precision, embedded_json)
    return write_tree(files, out)
