"""A robot description on the command line (issue 24): the refusals name what to give.

The issue's design, generate and verify --c commands run as the README writes them (tests/test_readme.py);
the C they write is checked in tests/codegen/test_equilibrium_c.py.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "tests" / "data" / "urdf" / "acrobot.urdf"


def _lmict(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lmict", *args], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)


@pytest.mark.parametrize("args, says", [
    ((), "--actuated JOINT"),
    (("--actuated", "wrist"), "wrist"),
    (("--actuated", "elbow", "--gravity", "0,0,nan"), "--gravity"),
    (("--actuated", "elbow", "--equilibrium", "shoulder=pi/2"), "not an equilibrium"),
])
def test_urdf_refusals_say_what_to_give(args, says):
    r = _lmict("model", str(URDF), *args)
    assert r.returncode != 0 and says in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_a_start_given_as_the_robot_reports_it():
    """About an equilibrium, --x0-plant is the robot's state (shoulder near pi), printed as such."""
    r = _lmict("simulate", str(URDF), "--actuated", "elbow", "--equilibrium", "shoulder=pi", "--box", "e_shoulder:0.2",
               "--box", "e_elbow:0.3", "--box", "de_shoulder:5", "--box", "de_elbow:10", "--alpha", "0.5",
               "--tau-max", "50", "--x0-plant", "3.14,0.0005,0,0", "--t-final", "1")
    assert r.returncode == 0, r.stderr
    start = next(ln for ln in r.stdout.splitlines() if ln.startswith("start"))
    assert "e_shoulder = 0.00159265 rad" in start and "robot state x(0) = [shoulder = 3.14 rad" in start


def test_gravity_of_a_plant_that_is_no_urdf_is_refused_not_ignored(capsys):
    """--gravity reaches only a robot description; for a library plant it used to be dropped silently (the
    design file was byte-identical to Earth's)."""
    from lmict.cli import main
    from lmict.symbolic.errors import PlantDefinitionError
    from lmict.symbolic.pipeline import resolve

    assert main(["design", "cartpole", "--gravity", "0,0,-1.62"]) == 2
    assert "--gravity applies to a robot.urdf PLANT only; 'cartpole'" in capsys.readouterr().err
    with pytest.raises(PlantDefinitionError, match="robot.urdf PLANT only; 'Plant'"):
        resolve(resolve("cartpole").plant, gravity=(0.0, 0.0, -1.62))


def test_a_design_about_an_equilibrium_loads_without_repeating_it_where_q0_is_none(tmp_path, capsys):
    """Gravity along +x: the acrobot hangs at shoulder = -pi/2 and q = 0 is no equilibrium, so the inversion at
    q = 0 does not exist; verify/generate with --design take the file's equilibrium before building anything
    (they used to fail with 'q = 0 is not an exact equilibrium' unless --equilibrium was repeated)."""
    from lmict.cli import main

    d = tmp_path / "side.json"
    robot = [str(URDF), "--actuated", "elbow", "--gravity", "9.81,0,0"]
    box = ["--box", "e_shoulder:0.2", "--box", "e_elbow:0.3", "--box", "de_shoulder:5", "--box", "de_elbow:10",
           "--alpha", "0.5", "--tau-max", "50"]
    assert main(["-q", "design", *robot, "--equilibrium", "shoulder=-pi/2", *box, "--json", str(d)]) == 0
    assert "CERTIFIED" in capsys.readouterr().out
    assert main(["-q", "verify", *robot, "--design", str(d), "-n", "5", "--t-final", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "violations: 0" in out and "5/5" in out
    # the plant given is checked against the file as always: another gravity is another model
    assert main(["-q", "verify", str(URDF), "--actuated", "elbow", "--gravity", "-9.81,0,0", "--design", str(d),
                 "-n", "2", "--t-final", "0.1"]) == 2
    assert "another model" in capsys.readouterr().err
