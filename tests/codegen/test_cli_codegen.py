"""The C side of the command line: generate (certified only, honest text), verify --c (the same sha256 as the
header), bench --target, plants whose names look like harness files."""

from __future__ import annotations

import json
import re
import textwrap

import numpy as np
import pytest

from lmict.cli import main
from lmict.codegen import embedded

pytestmark = pytest.mark.needs_cc

USER_PLANT = """
import casadi as ca
from lmict import DesignProblem, DesignSpec, Plant, Split


def problem():
    q = ca.SX.sym("q", 2); dq = ca.SX.sym("dq", 2)
    m, l, M, g = 0.1, 0.5, 1.0, 9.81
    T = 0.5 * (M + m) * dq[1]**2 + m * l * ca.cos(q[0]) * dq[1] * dq[0] + 0.5 * m * l**2 * dq[0]**2
    V = m * g * l * ca.cos(q[0])
    plant = Plant.from_lagrangian(q, dq, T, V, actuated=["s"], names=["phi", "s"], units={"phi": "rad", "s": "m"},
                                  name="NAME")
    return DesignProblem(plant, Split(commanded=["phi"]), box={"e_phi": 0.15, "e_s": 0.5, "de_phi": 3, "de_s": 3},
                         spec=DesignSpec(alpha=0.5, tau_max=(15.0,)))
"""


def _plant_file(tmp_path, name: str) -> str:
    path = tmp_path / f"{name}_plant.py"
    path.write_text(textwrap.dedent(USER_PLANT).replace("NAME", name))
    return f"{path}:problem"


def test_verify_c_prints_the_sha256_of_the_generated_header(tmp_path, capsys):
    assert main(["design", "cartpole", "--json", str(tmp_path / "d.json")]) == 0
    assert main(["generate", "cartpole", "--design", str(tmp_path / "d.json"), "--out", str(tmp_path / "c")]) == 0
    header = (tmp_path / "c" / "cartpole.h").read_text()
    sha = re.search(r"Design sha256: ([0-9a-f]{64})", header).group(1)
    capsys.readouterr()
    assert main(["verify", "cartpole", "--design", str(tmp_path / "d.json"), "-n", "4", "--t-final", "0.2",
                 "--c"]) == 0
    assert f"design sha256 {sha})" in capsys.readouterr().out


def test_generate_refuses_an_uncertified_design_and_then_claims_nothing(tmp_path, capsys):
    assert main(["design", "cartpole", "--json", str(tmp_path / "d.json")]) == 0
    d = json.loads((tmp_path / "d.json").read_text())
    d["X"] = (2 * np.asarray(d["X"])).tolist()
    d["P"] = (0.5 * np.asarray(d["P"])).tolist()
    d["certificate"]["certified"] = True  # tampered: lmict recomputes the certificate
    # the sampled-data claim (h*) that design writes is re-checked on loading: with X and P tampered there is no
    # continuous certificate to emulate, and the file is refused for that claim alone
    (tmp_path / "bad_h.json").write_text(json.dumps(d))
    capsys.readouterr()
    assert main(["generate", "cartpole", "--design", str(tmp_path / "bad_h.json"), "--out", str(tmp_path / "y"),
                 "--allow-uncertified"]) == 2
    assert "DesignFileError" in capsys.readouterr().err and not (tmp_path / "y" / "cartpole.c").exists()
    del d["sampled"]                      # the file without that claim: the uncertified design itself
    (tmp_path / "bad.json").write_text(json.dumps(d))
    assert main(["generate", "cartpole", "--design", str(tmp_path / "bad.json"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "UncertifiedDesignError" in err and "Traceback" not in err and not (tmp_path / "x" / "cartpole.c").exists()
    assert main(["generate", "cartpole", "--design", str(tmp_path / "bad.json"), "--out", str(tmp_path / "x"),
                 "--allow-uncertified"]) == 0
    for name in ("cartpole.h", "cartpole.c", "README.md", "cartpole.py"):
        text = (tmp_path / "x" / name).read_text()
        assert "guarantees" not in text and "(certified)" not in text and "certified region" not in text, name
    assert "NOT CERTIFIED" in (tmp_path / "x" / "cartpole.h").read_text()


@pytest.mark.parametrize("name", ["bench", "pole_reference"])
def test_plants_named_like_harness_files(tmp_path, capsys, name):
    """Issue 10: a plant named bench or *_reference generates, verifies with --c and benchmarks."""
    ref = _plant_file(tmp_path, name)
    assert main(["generate", ref, "--out", str(tmp_path / "g")]) == 0
    assert (tmp_path / "g" / f"{name}.c").is_file() and (tmp_path / "g" / f"{name}.py").is_file()
    assert main(["verify", ref, "-n", "4", "--t-final", "0.2", "--c"]) == 0
    assert main(["bench", ref, "--calls", "2000", "--json", str(tmp_path / "b.json")]) == 0
    res = json.loads((tmp_path / "b.json").read_text())
    assert res["plant"] == name and res["goals"]["c_le_1.0x_reference"] is None  # no baseline: n/a


def test_bench_target_options(tmp_path, capsys, monkeypatch):
    assert main(["bench", "cartpole", "--precision", "single"]) == 2
    assert "CommandLineError" in capsys.readouterr().err
    monkeypatch.setattr(embedded, "missing_tools", lambda cc=None: ["qemu-system-arm"])
    assert main(["bench", "cartpole", "--target", "cortex-m7"]) == 2
    err = capsys.readouterr().err
    assert "CodegenError" in err and "qemu-system-arm" in err and "apt-get" in err and "Traceback" not in err


@pytest.mark.skipif(bool(embedded.missing_tools()), reason="embedded benchmark needs the ARM tools")
def test_bench_target_json(tmp_path, capsys):
    out = tmp_path / "e.json"
    assert main(["bench", "cartpole", "--target", "cortex-m7", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "cortex-m7" in text and "reference" in text
    res = json.loads(out.read_text())
    assert res["format"] == "lmict-embedded/1" and res["targets"][0]["generated"]["box"]["distinct"] == 1
