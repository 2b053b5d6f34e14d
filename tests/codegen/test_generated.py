"""The committed generated/ tree is exactly what the current code makes of the committed design (and of the
committed embedded benchmark of that code, whose worst case the header quotes)."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np

from lmict.codegen.tree import EMBEDDED_FILE, regenerate
from lmict.symbolic.files.designfile import load_design
from lmict.symbolic.library import plants

GENERATED = Path(__file__).resolve().parents[2] / "generated" / "cartpole"


def test_generated_tree_is_up_to_date(tmp_path):
    committed = {p.name: p.read_bytes() for p in GENERATED.iterdir() if p.is_file() and not p.name.startswith(".")}
    assert {"design.json", "cartpole.c", "cartpole.h", "cartpole.py", "Makefile", "README.md"} <= set(committed)
    emb = committed.get(EMBEDDED_FILE)
    paths = regenerate(committed["design.json"].decode(), tmp_path / "out", plants.cartpole(),
                       embedded_json=None if emb is None else emb.decode())
    fresh = {p.name: p.read_bytes() for p in paths}
    assert set(fresh) == set(committed), set(fresh) ^ set(committed)
    for name, text in fresh.items():
        assert committed.get(name) == text, f"generated/cartpole/{name} is stale: run `make generate`"


def test_committed_design_is_certified_and_matches_a_fresh_solve(cartpole_certified):
    d = load_design(GENERATED / "design.json", plants.cartpole())
    assert d.certificate.certified
    # the committed design is the one the pipeline produces today (up to solver round-off)
    assert np.allclose(d.P, cartpole_certified.design.P, rtol=1e-5)
    saved = json.loads((GENERATED / "design.json").read_text())
    assert saved["mode"] == "certified" and saved["certificate"]["certified"] is True


def test_generated_files_have_no_dates_and_quote_the_design_hash():
    sha = hashlib.sha256((GENERATED / "design.json").read_bytes()).hexdigest()
    for name in ("cartpole.c", "cartpole.h", "cartpole.py", "README.md"):
        text = (GENERATED / name).read_text()
        assert sha in text, name
        assert not re.search(r"\b(19|20)\d\d-\d\d-\d\d\b|\b\d\d:\d\d:\d\d\b|[Dd]ate:|Generated on", text), name


def test_header_quotes_the_embedded_benchmark_of_this_code():
    """The worst case in the header is the committed measurement of this very .c (same source hash)."""
    emb = GENERATED / EMBEDDED_FILE
    assert emb.is_file(), "generated/cartpole has no embedded benchmark: run `make generate` with the ARM tools"
    res = json.loads(emb.read_text())
    c_sha = hashlib.sha256((GENERATED / "cartpole.c").read_bytes()).hexdigest()
    h = (GENERATED / "cartpole.h").read_text()
    targets = {e["target"]: e for e in res["targets"]}
    assert set(targets) == {"cortex-m4f", "cortex-m7"}
    for name, e in targets.items():
        assert e["c_sha256"] == c_sha and e["precision"] == "double"
        g = e["generated"]
        assert g["host_match"] == "bit-identical" and g["box"]["n"] >= 1000
        assert f"{name} ({e['fpu']}):" in h
        assert f"at most {g['box']['max']} instructions over {g['box']['n']} states in the box" in h
    assert targets["cortex-m7"]["generated"]["box"]["distinct"] == 1  # deterministic on the M7


def test_header_and_readme_quote_the_certified_sample_period():
    """h* of the committed design, recomputed from it (issue 13), is the header's MAX_SAMPLE_PERIOD and the
    README's figure; loading the design re-checks the saved claim."""
    from lmict.symbolic.design.controller import Controller
    from lmict.symbolic.sampled.emulation import certify_sampled

    d = load_design(GENERATED / "design.json", plants.cartpole())
    assert d.sampled is not None and d.sampled.h_star >= 1e-3
    h_star = certify_sampled(Controller(d)).h_star
    assert h_star == d.sampled.h_star
    m = re.search(r"#define CARTPOLE_MAX_SAMPLE_PERIOD (\S+)", (GENERATED / "cartpole.h").read_text())
    assert m and float(m.group(1)) == h_star
    assert f"h* = {h_star * 1000:.6g} ms" in (GENERATED / "README.md").read_text()
