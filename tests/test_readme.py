"""The README's Python examples run as written."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _block(after: str, lang: str = "python") -> str:
    m = re.search(re.escape(after) + r".*?```" + lang + r"\n(.*?)```", README.read_text(), re.S)
    assert m, f"no {lang} block after {after!r} in README.md"
    return m.group(1)


def test_pipeline_example_runs_and_certifies(tmp_path, capsys):
    script = tmp_path / "pipeline.py"
    script.write_text(_block("## The pipeline"))
    ns = runpy.run_path(str(script))
    assert ns["design"].certificate.certified
    assert "CERTIFIED: True" in capsys.readouterr().out


def test_new_plant_example_builds_a_certified_design(tmp_path):
    from lmict import controller_for, resolve

    f = tmp_path / "myarm.py"
    f.write_text(_block("## A new plant, worked example"))
    problem = resolve(f"{f}:problem")
    assert problem.plant.name == "myarm" and problem.plant.m == 1
    assert problem.plant.units.of("de_el") == "rad/s" and problem.plant.units.force("el") == "N·m"
    assert controller_for(problem).design.certificate.certified


def test_user_factorization_example_certifies_from_the_cli(tmp_path, capsys):
    """The README's Table-2 factorization, passed as --factorization FILE.py:FUNC, certifies; the same file
    with the damping term dropped, or with z1 squared, is refused by name (exit 2, one line)."""
    import json

    from lmict.cli import main

    src = _block("## Your own factorization, worked example")
    f = tmp_path / "table2.py"
    f.write_text(src)
    out = tmp_path / "d.json"
    assert main(["design", "cartpole", "--factorization", f"{f}:table2", "--json", str(out)]) == 0
    saved = json.loads(out.read_text())
    assert saved["certificate"]["certified"] is True
    assert saved["factorization"].endswith("table2.py:table2")
    for name, edit, pattern in [
        ("nodamping", ("    A[3, 2] = -d / (mp * l) * z[0]\n", ""), "FactorizationError: .*A\\[3,2\\]"),
        ("squared", ("A[3, 0] = g * z[0] * z[1]", "A[3, 0] = g * z[0] ** 2 * z[1]"),
         "FactorizationError: .*not affine in z_0|FactorizationError: .*not affine"),
    ]:
        bad = tmp_path / f"{name}.py"
        assert edit[0] in src
        bad.write_text(src.replace(*edit))
        capsys.readouterr()
        assert main(["design", "cartpole", "--factorization", f"{bad}:table2"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and re.search(pattern, err), err


def test_analysis_example_runs_and_certifies(tmp_path, capsys):
    """The README's p = 12 analysis example, run on a chain of 2 (p = 4) to keep the test short: the same
    text with the chain length changed (the benchmark runs k = 6)."""
    text = _block("## Checking gains found elsewhere")
    assert text.count("chain_problem(6)") == 1 and text.count("range(6)") == 1
    script = tmp_path / "analysis.py"
    script.write_text(text.replace("chain_problem(6)", "chain_problem(2)").replace("range(6)", "range(2)"))
    ns = runpy.run_path(str(script))
    assert ns["poly"].r == 16
    assert capsys.readouterr().out.strip().endswith("True")


def test_tracking_example_runs(tmp_path, capsys):
    script = tmp_path / "track.py"
    script.write_text(_block("The law takes the reference with the state"))
    ns = runpy.run_path(str(script))
    assert ns["ctrl"].design.certificate.certified and int(ns["out"]["status"][0]) == 0
    assert abs(float(ns["out"]["tau"][0, 0])) < 20.0


def test_the_urdf_example_runs_as_written(tmp_path):
    """The README's URDF commands, run as written (outputs under a temporary directory): design CERTIFIED
    about the shoulder at pi, generate writes the C that takes the robot's state, verify closes the loop with
    that compiled C without a violation."""
    import json
    import shlex
    import subprocess
    import sys

    root = README.parent
    lines = [ln for ln in _block("## A robot description, worked example", "sh").splitlines() if ln.strip()]
    assert [ln.split()[:2] for ln in lines] == [["lmict", "design"], ["lmict", "generate"], ["lmict", "verify"]]
    outs = []
    for ln in lines:
        args = [a if not a.startswith("acrobot") else str(tmp_path / a) for a in shlex.split(ln)[1:]]
        if args[0] == "verify":
            args[args.index("-n") + 1] = "20"
        r = subprocess.run([sys.executable, "-m", "lmict", *args], capture_output=True, text=True, timeout=300,
                           cwd=root)
        assert r.returncode == 0, (ln, r.stderr)
        outs.append(r.stdout)
    assert outs[0].startswith("Verdict for 'Acrobot': CERTIFIED") and "holding torque tau* = 0" in outs[0]
    d = json.loads((tmp_path / "acrobot.json").read_text())
    assert d["plant"]["equilibrium"] == {"shoulder": "pi"} and d["certificate"]["certified"] is True
    assert d["plant"]["params"]["b_shoulder"] == d["plant"]["params"]["b_elbow"] == 0.1
    header = (tmp_path / "acrobot_c" / "Acrobot.h").read_text()
    assert "AS THE ROBOT" in header and "equilibrium x*[0] = pi" in header
    quoted = re.search(r"\|τ − τ_exact\| ≤ ([0-9.e+-]+) N·m\. The box bits", README.read_text())
    assert quoted and d["certificate"]["rounding"]["tau"][0] <= float(quoted.group(1))
    assert "compiled C controller" in outs[2] and "violations: 0" in outs[2]
