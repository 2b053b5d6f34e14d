"""The generated folder: design JSON + C, header, ctypes wrapper, Makefile, README, regenerable byte for byte.

The C is generated from the *saved* design (reloaded and re-verified), never from a fresh solve, so
regenerating from the committed ``design.json`` reproduces every byte on any machine with the same
CasADi and lmict versions, whatever the LMI solver would return there.  With an embedded benchmark
(``embedded.json``, :mod:`lmict.codegen.embedded`) of that very code, the header quotes its worst case.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from ..symbolic.controller import Controller
from ..symbolic.designfile import (
    canonical_json,
    design_hash_of_text,
    design_to_dict,
    load_controller,
    parse_design_text,
)
from ..symbolic.errors import CodegenError
from ..symbolic.output import OutputDir
from ..symbolic.plant import Plant
from .sources import make_spec, render, write_tree

log = logging.getLogger(__name__)

EMBEDDED_FILE = "embedded.json"


def design_text(ctrl: Controller, plant_ref: str | None = None, factorization_ref: str | None = None) -> str:
    """The canonical design JSON that ``generate`` writes and whose sha256 the C quotes (``verify --c``
    prints the same hash); it carries the sampled-data certificate (h*) of a certified design."""
    return canonical_json(design_to_dict(with_sample_period(ctrl).design, plant_ref, factorization_ref))


def with_sample_period(ctrl: Controller) -> Controller:
    """The controller with its largest certified sample period h* (the sampled-data certificate of
    :mod:`lmict.symbolic.sampled`), computed when the design is certified and not yet carrying one."""
    from dataclasses import replace

    from ..symbolic.errors import LmictError
    from ..symbolic.sampled import certify_sampled

    d = ctrl.design
    if d.sampled is not None or not d.certificate.certified or not d.spec.alpha > 0:
        return ctrl
    try:
        return Controller(replace(d, sampled=certify_sampled(ctrl)))
    except LmictError as err:
        log.warning("no sampled-data certificate for %r: %s", ctrl.plant.name, err)
        return ctrl


def generate_tree(ctrl: Controller, out_dir: str | Path, plant_ref: str | None = None,
                  precision: str = "double", factorization=None, *, factorization_ref: str | None = None,
                  embedded: bool = False) -> list[Path]:
    """Write ``design.json`` then the files rendered from that very JSON; return the paths.

    ``embedded=True`` first runs the embedded benchmark of the code (both Cortex-M targets, this
    precision), writes it to ``embedded.json`` and quotes its worst case in the header.
    """
    out = out_dir if isinstance(out_dir, OutputDir) else OutputDir(out_dir)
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


def regenerate(design_json: str, out_dir: str | Path, plant: Plant, precision: str = "double",
               factorization=None, embedded_json: str | None = None) -> list[Path]:
    """Render the tree for a saved design text (and its embedded benchmark, if any): the check that
    ``generated/`` is up to date."""
    from .embedded import header_timing

    out = out_dir if isinstance(out_dir, OutputDir) else OutputDir(out_dir)
    ctrl = load_controller(parse_design_text(design_json), plant, factorization)
    sha = design_hash_of_text(design_json)
    timing = None
    files = {"design.json": design_json}
    if embedded_json is not None:
        try:
            res = json.loads(embedded_json)
            timing = header_timing(res, precision)
        except (ValueError, KeyError, TypeError) as exc:
            raise CodegenError(f"{EMBEDDED_FILE} is not an lmict embedded benchmark ({exc})") from None
        files[EMBEDDED_FILE] = embedded_json
    spec = make_spec(ctrl, precision, sha256=sha, timing=timing)
    rendered = render(spec)
    if timing is not None and timing.get("c_sha256") is not None and f"{spec.name}.c" in rendered:
        import hashlib

        if hashlib.sha256(rendered[f"{spec.name}.c"].encode()).hexdigest() != timing["c_sha256"]:
            raise CodegenError(f"{EMBEDDED_FILE} measured other code than {spec.name}.c (source hash differs); "
                               "re-run the embedded benchmark (lmict generate --embedded)")
    files.update(rendered)
    return write_tree(files, out)
