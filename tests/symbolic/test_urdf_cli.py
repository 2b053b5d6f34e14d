"""A robot description on the command line (issue 24): robot.urdf --actuated JOINT --equilibrium JOINT=VALUE.

The acrobot URDF with Drake's numbers and joint damping 0.1, hanging at q = 0, designed about the shoulder at
pi on the issue's box: CERTIFIED; the saved design reloads for the URDF and holds on the true plant in a
Monte Carlo, and generate writes the C that takes the robot's state (tests/codegen/test_equilibrium_c.py checks
that C); refusals name what to give.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "tests" / "data" / "urdf" / "acrobot.urdf"
ISSUE = ["--actuated", "elbow", "--equilibrium", "shoulder=pi", "--box", "e_shoulder:0.2", "--box", "e_elbow:0.3",
         "--box", "de_shoulder:5", "--box", "de_elbow:10", "--alpha", "0.5", "--tau-max", "50"]


def _lmict(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lmict", *args], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)


@pytest.mark.xdist_group("urdf_cli")
def test_the_issues_urdf_design_certifies_and_reloads(tmp_path):
    out = tmp_path / "d.json"
    r = _lmict("design", str(URDF), *ISSUE, "--json", str(out))
    assert r.returncode == 0, r.stderr
    assert "CERTIFIED" in r.stdout.splitlines()[0] and "about the equilibrium shoulder = pi" in r.stdout
    d = json.loads(out.read_text())
    assert d["plant"]["equilibrium"] == {"shoulder": "pi"} and d["certificate"]["certified"] is True
    assert d["plant"]["params"]["b_shoulder"] == 0.1 and d["plant"]["params"]["b_elbow"] == 0.1
    v = _lmict("verify", str(URDF), "--actuated", "elbow", "--design", str(out), "-n", "12", "--c")
    assert v.returncode == 0, v.stderr
    assert "compiled C controller" in v.stdout and "violations: 0" in v.stdout
    g = _lmict("generate", str(URDF), *ISSUE, "--design", str(out), "--out", str(tmp_path / "c"))
    assert g.returncode == 0, g.stderr
    header = (tmp_path / "c" / "Acrobot.h").read_text()
    assert "AS THE ROBOT" in header and "equilibrium x*[0] = pi" in header
    assert (tmp_path / "c" / "design.json").read_text() == out.read_text()


@pytest.mark.parametrize("args, says", [
    ((), "--actuated JOINT"),
    (("--actuated", "wrist"), "wrist"),
    (("--actuated", "elbow", "--gravity", "0,0,nan"), "--gravity"),
    (("--actuated", "elbow", "--equilibrium", "shoulder=pi/2"), "not an equilibrium"),
])
def test_urdf_refusals_say_what_to_give(args, says):
    r = _lmict("model", str(URDF), *args)
    assert r.returncode != 0 and says in r.stderr and "Traceback" not in r.stderr, r.stderr
