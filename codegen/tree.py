"""The committed ``generated/<plant>/`` tree: design JSON + C files, regenerable byte for byte.

The C is generated from the *saved* design (reloaded and re-verified), never from a fresh solve, so
regenerating from the committed ``design.json`` reproduces every byte on any machine with the same
CasADi and lmict versions, whatever the LMI solver would return there.
"""

from __future__ import annotations

from pathlib import Path

from ..symbolic.controller import Controller
from ..symbolic.designfile import (
    canonical_json,
    design_hash_of_text,
    design_to_dict,
    load_controller,
    parse_design_text,
)
from ..symbolic.output import OutputDir
from ..symbolic.plant import Plant
from .sources import make_spec, render, write_tree


def generate_tree(ctrl: Controller, out_dir: str | Path, plant_ref: str | None = None,
                  precision: str = "double", factorization=None) -> list[Path]:
    """Write ``design.json`` then the C files rendered from that very JSON; return the paths."""
    text = canonical_json(design_to_dict(ctrl.design, plant_ref))
    return regenerate(text, out_dir, ctrl.plant, precision, factorization)


def regenerate(design_json: str, out_dir: str | Path, plant: Plant, precision: str = "double",
               factorization=None) -> list[Path]:
    """Render the tree for a saved design text (the check that ``generated/`` is up to date)."""
    out = out_dir if isinstance(out_dir, OutputDir) else OutputDir(out_dir)
    ctrl = load_controller(parse_design_text(design_json), plant, factorization)
    files = {"design.json": design_json,
             **render(make_spec(ctrl, precision, sha256=design_hash_of_text(design_json)))}
    return write_tree(files, out)
