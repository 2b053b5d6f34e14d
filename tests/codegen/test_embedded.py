"""The embedded benchmark on QEMU's Cortex-M boards (skipped, with the reason, without the ARM tools).

Instruction counts are deterministic properties of the code and the toolchain, not timings: the tests
check that every status and tau equals the host build, that the generated law runs the same number of
instructions for every state, and that the measurement reaches the header."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lmict.codegen import embedded
from lmict.codegen.states import embedded_states
from lmict.codegen.tree import EMBEDDED_FILE, generate_tree

pytestmark = [pytest.mark.needs_cc, pytest.mark.skipif(
    bool(embedded.missing_tools()), reason="embedded benchmark needs " + ", ".join(embedded.missing_tools()))]


@pytest.fixture(scope="module")
def result(ctrl):
    return embedded.run_embedded(ctrl, ("cortex-m4f", "cortex-m7"), reference=True)


def test_states_cover_box_edges_and_nonfinite(ctrl):
    X, labels = embedded_states(ctrl, 1000)
    assert labels.count("box") == 1000 and len(X) == len(labels)
    assert {"edge", "outside", "nonfinite"} <= set(labels)
    nf = np.array([lab == "nonfinite" for lab in labels])
    # exactly one non-finite entry per non-finite state (no NaN spread to the other slots)
    assert np.all(np.sum(~np.isfinite(X[nf]), axis=1) == 1) and np.all(np.isfinite(X[~nf]))


def test_every_result_equals_the_host_and_the_generated_law_is_deterministic(result):
    assert result["states"]["box"] == 1000
    for e in result["targets"]:
        g, r = e["generated"], e["reference"]
        assert g["host_match"] == "bit-identical"
        assert g["box"]["n"] >= 1000 and g["box"]["distinct"] == 1 and g["all"]["distinct"] == 1, e["target"]
        assert g["box"]["max"] == g["outside"]["max"]  # the same instructions outside the box and for NaN
        assert g["code"]["libm"] == 0 and g["code"]["libgcc"] == 0 and g["code"]["law"] > 500
        assert 0 < g["stack_bytes"] < 1024
        assert r is not None and r["code"]["libm"] > 0  # the hand-written law calls libm's sin and cos
        assert e["ratio_max_box"] == g["box"]["max"] / r["box"]["max"]
    assert {e["target"]: e["precision"] for e in result["targets"]} == {"cortex-m4f": "single", "cortex-m7": "double"}
    table = embedded.format_embedded(result)
    assert "cortex-m7" in table and "bit-identical" in table


def test_header_quotes_the_worst_case_of_its_own_code(ctrl, tmp_path):
    paths = generate_tree(ctrl, tmp_path / "g", "cartpole", embedded=True)
    names = {p.name for p in paths}
    assert EMBEDDED_FILE in names
    res = json.loads((tmp_path / "g" / EMBEDDED_FILE).read_text())
    h = (tmp_path / "g" / "cartpole.h").read_text()
    for e in res["targets"]:
        g = e["generated"]
        assert f"{e['target']} ({e['fpu']}):" in h and f"at most {g['box']['max']} instructions" in h
        assert f"stack {g['stack_bytes']} bytes" in h
    # quoted only for the code measured: another precision is not quoted with these numbers
    timing = embedded.header_timing(res, "single")
    assert timing["targets"] == []
