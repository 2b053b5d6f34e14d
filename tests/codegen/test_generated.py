"""The committed generated/ tree is exactly what the current code makes of the committed design."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lmict.codegen.tree import regenerate
from lmict.symbolic import plants
from lmict.symbolic.designfile import load_design

GENERATED = Path(__file__).resolve().parents[2] / "generated" / "cartpole"


def test_generated_tree_is_up_to_date(tmp_path):
    committed = {p.name: p.read_bytes() for p in GENERATED.iterdir() if p.is_file()}
    assert {"design.json", "cartpole.c", "cartpole.h", "README.md"} <= set(committed)
    paths = regenerate(committed["design.json"].decode(), tmp_path / "out", plants.cartpole())
    fresh = {p.name: p.read_bytes() for p in paths}
    for name, text in fresh.items():
        assert committed.get(name) == text, f"generated/cartpole/{name} is stale: run `make generate`"


def test_committed_design_is_certified_and_matches_a_fresh_solve(cartpole_certified):
    d = load_design(GENERATED / "design.json", plants.cartpole())
    assert d.certificate.certified
    # the committed design is the one the pipeline produces today (up to solver round-off)
    assert np.allclose(d.P, cartpole_certified.design.P, rtol=1e-5)
    saved = json.loads((GENERATED / "design.json").read_text())
    assert saved["mode"] == "certified" and saved["certificate"]["certified"] is True


@pytest.mark.parametrize("name", ["cartpole.c", "cartpole.h"])
def test_generated_c_has_no_dates_and_quotes_the_design_hash(name):
    import hashlib

    text = (GENERATED / name).read_text()
    sha = hashlib.sha256((GENERATED / "design.json").read_bytes()).hexdigest()
    assert sha in text
    import re

    assert not re.search(r"\b(19|20)\d\d-\d\d-\d\d\b|\b\d\d:\d\d:\d\d\b|[Dd]ate:|Generated on", text)
