"""Every hostile command line of issue 10 ends in exit code 2 and one line naming the error, before any
long work, and never in a traceback."""

from __future__ import annotations

import os
import textwrap

import pytest

from lmict.cli import main

CASES = [
    (["design", "cartpole", "--json", "{tmp}/afile"], "OutputPathError", "was not written by lmict"),
    (["design", "cartpole", "--json", "/dev/null"], "OutputPathError", "does not write here"),
    (["design", "cartpole", "--json", "/proc/lmict.json"], "OutputPathError", "does not write here"),
    (["design", "cartpole", "--json", "{tmp}"], "OutputPathError", "is a folder"),
    (["design", "cartpole", "--json", "{tmp}/nofolder/d.json"], "OutputPathError", "does not exist"),
    (["design", "cartpole", "--json", "{tmp}/link.json"], "OutputPathError", "symbolic link"),
    (["generate", "cartpole", "--out", "{tmp}/afile"], "OutputPathError", "is not a folder"),
    (["generate", "cartpole", "--out", "/proc/lmict"], "OutputPathError", "does not write here"),
    (["verify", "cartpole", "--json", "{tmp}/nofolder/mc.json"], "OutputPathError", "does not exist"),
    (["verify", "cartpole", "--plot", "{tmp}/afile"], "OutputPathError", "is not a folder"),
    (["simulate", "cartpole", "--plot", "{tmp}/afile"], "OutputPathError", "is not a folder"),
    (["verify", "cartpole", "--grid", "0"], "CommandLineError", "--grid = 0 must be >= 2"),
    (["verify", "cartpole", "--grid", "-3"], "CommandLineError", "--grid = -3 must be >= 2"),
    (["verify", "cartpole", "--t-final", "inf"], "CommandLineError", "must be finite"),
    (["verify", "cartpole", "--t-final", "nan"], "CommandLineError", "must be finite"),
    (["verify", "cartpole", "--t-final", "0"], "CommandLineError", "must be > 0"),
    (["verify", "cartpole", "--t-final", "-1"], "CommandLineError", "must be > 0"),
    (["verify", "cartpole", "-n", "1000000000"], "CommandLineError", "must be <= 100000"),
    (["verify", "cartpole", "--seed", "-1"], "CommandLineError", "must be >= 0"),
    (["simulate", "cartpole", "--t-final", "1e9"], "CommandLineError", "must be <= 10000"),
    (["simulate", "cartpole", "--sample-rate", "1e12"], "CommandLineError", "must be <= 1e+06"),
    (["simulate", "cartpole", "--sample-rate", "1e-9"], "CommandLineError", "must be >= 1"),
    (["simulate", "cartpole", "--x0=a,b,c,d"], "CommandLineError", "comma-separated numbers"),
    (["simulate", "cartpole", "--x0-plant=1,2"], "CommandLineError", "has 2 entries"),
    (["bench", "cartpole", "--calls", "0"], "CommandLineError", "must be >= 1000"),
    (["bench", "cartpole", "--calls", "-5"], "CommandLineError", "must be >= 1000"),
    (["design", "cartpole", "--alpha", "1e308"], "CommandLineError", "must be <= 10000"),
    (["design", "cartpole", "--box", "e_theta:-0.1"], "BoxError", "half-width must be positive"),
    (["design", "cartpole", "--box", "e_theta:0.1:0.3"], "BoxError", "containing 0"),
    (["design", "cartpole", "--box", "e_theta:nan"], "BoxError", "half-width must be positive"),
    (["design", "{tmp}/threebox.py:problem"], "BoxError", "give a half-width or a pair"),
    (["design", "cartpole", "--design", "{tmp}/afile"], "CommandLineError", "unrecognized arguments"),
    (["simulate", "cartpole", "--design", "{tmp}/afile"], "DesignFileError", "not a valid design file"),
    (["simulate", "cartpole", "--design", "{tmp}/binary.json"], "DesignFileError", "UnicodeDecodeError"),
    (["simulate", "cartpole", "--design", "{tmp}/deep.json"], "DesignFileError", "not a valid design file"),
    (["simulate", "cartpole", "--design", "{tmp}/nan.json"], "DesignFileError", "non-finite"),
    (["simulate", "cartpole", "--design", "{tmp}/missing.json"], "DesignFileError", "cannot read"),
    (["simulate", "cartpole", "--design", "{tmp}/bigint.json"], "DesignFileError",
     "at line 1 column 39 has 401 digits and overflows a double"),
    (["simulate", "cartpole", "--design", "{tmp}/bigfloat.json"], "DesignFileError", "the number 1e400 at line 1"),
    (["track", "cartpole", "-n", "0", "--reference", "{tmp}/bigint-ref.json"], "InfeasibleReferenceError",
     "at line 1 column 11 overflows a double"),
    (["track", "cartpole", "-n", "0", "--reference", "{tmp}/str-ref.json"], "InfeasibleReferenceError",
     'q[1][0] is "0.1" (str), not a number'),
    (["track", "cartpole", "-n", "0", "--reference", "{tmp}/bool-ref.json"], "InfeasibleReferenceError",
     "ddq[0][1] is true (bool), not a number"),
    (["design", "cartpole", "--mu", "1e9"], "DesignSpecError",
     "mu = 1e+09 is above the mu = 12.0812 derived from tau_max = 20"),
    (["design", "{tmp}/nolimit.py:problem", "--mu", "5"], "DesignSpecError", "mu = 5 was given without tau_max"),
    (["model", "{tmp}/exits.py:plant"], "PlantDefinitionError", "raised SystemExit"),
    (["model", "{tmp}/badargs.py:plant"], "PlantDefinitionError", "must be a mapping"),
    (["model", "{tmp}/noname.py:plant"], "PlantDefinitionError", "must be an identifier"),
    (["model", "{tmp}/nolist.py:plant"], "SplitError", "give a list"),
    (["model", "{tmp}/strparam.py:plant"], "PlantDefinitionError", "parameter 'k' has value '0.2' (str)"),
    (["model", "{tmp}/boolparam.py:plant"], "PlantDefinitionError", "parameter 'k' has value True (bool)"),
    (["sector", "{tmp}/erf.py:problem"], "UnsupportedOperationError", "erf"),
    (["sector", "{tmp}/kink.py:problem"], "NonSmoothPlantError", "fabs"),
]

PLANT = textwrap.dedent('''
    import casadi as ca
    from lmict import DesignProblem, Plant, Split
    def _p(extra=0, **kw):
        q = ca.SX.sym("q", 2); dq = ca.SX.sym("dq", 2)
        T = dq[0]**2 + 0.5 * dq[1]**2 + 0.3 * ca.cos(q[0]) * dq[0] * dq[1]
        args = dict(actuated=[1], names=["a", "b"], name="p")
        args.update(kw)
        return Plant.from_lagrangian(q, dq, T, ca.cos(q[0]) + extra(q) if extra else ca.cos(q[0]), **args)
    ''')


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    d = tmp_path_factory.mktemp("adv")
    (d / "afile").write_text("not lmict's\n")
    os.symlink(d / "afile", d / "link.json")
    (d / "binary.json").write_bytes(b"\xff\xfe\x00garbage")
    (d / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (d / "nan.json").write_text('{"format": "lmict-design/2", "X": [[NaN]]}')
    (d / "bigint.json").write_text('{"format": "lmict-design/2", "alpha": 1' + "0" * 400 + "}")
    (d / "bigfloat.json").write_text('{"format": "lmict-design/2", "alpha": 1e400}')
    ref = '{{"t": [0, {t}], "q": [[0, 0], [{q}, 0]], "dq": [[0, 0], [0, 0]], "ddq": [[0, {a}], [0, 0]]}}'
    (d / "bigint-ref.json").write_text(ref.format(t="2" + "0" * 308, q=0, a=0))
    (d / "str-ref.json").write_text(ref.format(t=0.1, q='"0.1"', a=0))
    (d / "bool-ref.json").write_text(ref.format(t=0.1, q=0, a="true"))
    (d / "exits.py").write_text("import sys\ndef plant():\n    sys.exit(0)\n")
    (d / "badargs.py").write_text(PLANT + "def plant():\n    return _p(params=[1, 2])\n")
    (d / "noname.py").write_text(PLANT + "def plant():\n    return _p(name=5)\n")
    for f, v in (("strparam", '"0.2"'), ("boolparam", "True")):
        (d / f"{f}.py").write_text(PLANT + "def plant():\n    k = ca.SX.sym('k')\n    return _p(lambda q: k * q[0]**2, "
                                   f"params={{'k': {v}}})\n")
    (d / "nolimit.py").write_text(PLANT + "def problem():\n    return DesignProblem(_p(), Split(['a']), "
                                  "{'e_a': 0.2, 'e_b': 0.5, 'de_a': 1, 'de_b': 1})\n")
    (d / "nolist.py").write_text(PLANT + "def plant():\n    return _p(actuated=None)\n")
    (d / "threebox.py").write_text(PLANT + "def problem():\n    return DesignProblem(_p(), Split(['a']), "
                                   "{'e_a': (-0.1, 0, 0.1)})\n")
    (d / "erf.py").write_text(PLANT + "def problem():\n    return DesignProblem(_p(lambda q: 0.1 * ca.erf(q[0]) * "
                              "q[0]), Split(['a']), {'e_a': 0.2, 'e_b': 0.5, 'de_a': 1, 'de_b': 1})\n")
    (d / "kink.py").write_text(PLANT + "def problem():\n    return DesignProblem(_p(lambda q: 0.1 * ca.fabs(q[0]) * "
                               "q[0]), Split(['a']), {'e_a': 0.2, 'e_b': 0.5, 'de_a': 1, 'de_b': 1})\n")
    return d


@pytest.mark.parametrize(("argv", "name", "phrase"), CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_hostile_command_lines_are_one_named_line(argv, name, phrase, tmp, capsys):
    code = main([a.format(tmp=tmp) for a in argv])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("lmict: error: " + name), err
    assert phrase in lines[0] and "Traceback" not in err


def test_output_paths_are_checked_before_the_work(tmp, capsys, monkeypatch):
    """verify with an unwritable --json fails at once: the Monte Carlo never starts."""
    import lmict.symbolic.evaluate.montecarlo as mc

    def boom(*a, **k):
        raise AssertionError("the Monte Carlo ran before the output path was checked")

    monkeypatch.setattr(mc, "monte_carlo", boom)
    assert main(["verify", "cartpole", "--json", str(tmp / "nofolder" / "x.json")]) == 2


def test_ctrl_c_is_one_line(monkeypatch, capsys):
    import lmict.cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setitem(lmict.cli.HANDLERS, "plants", interrupted)
    assert main(["plants"]) == 130
    assert capsys.readouterr().err.strip() == "lmict: interrupted"


def test_generate_never_overwrites_or_follows_links(tmp_path, capsys):
    out = tmp_path / "gen"
    out.mkdir()
    (out / "README.md").write_text("mine\n")
    assert main(["generate", "cartpole", "--out", str(out)]) == 2
    assert (out / "README.md").read_text() == "mine\n"
    assert "README.md exists and was not written by lmict" in capsys.readouterr().err
    victim = tmp_path / "victim.c"
    victim.write_text("precious\n")
    out2 = tmp_path / "gen2"
    out2.mkdir()
    os.symlink(victim, out2 / "cartpole.c")
    assert main(["generate", "cartpole", "--out", str(out2), "--force"]) == 2
    assert victim.read_text() == "precious\n"
    assert "symbolic link" in capsys.readouterr().err


def test_numpy_warnings_and_native_solver_output_stay_off_the_error_line(monkeypatch, capfd, caplog):
    """Issue 22: numpy's "overflow encountered in dot" and clarabel's own "Eigval error: Eigen(1)" lines (its
    Rust core writes them to the process's stderr) went to the terminal before the one-line error; they go
    to the log now (-v shows them)."""
    import logging

    import numpy as np

    import lmict.cli
    from lmict.symbolic.design.sdp import native_output_logged
    from lmict.symbolic.errors import SolverFailedError

    def noisy(args):
        np.dot(np.array([1e308, 1e308]), np.array([1e308, 1e308]))           # RuntimeWarning: overflow
        with native_output_logged("clarabel"):
            os.write(2, b"Eigval error: Eigen(1)\n")                          # as compiled code does
            os.write(1, b"Eigval error: Eigen(1)\n")
        raise SolverFailedError("the SDP solver clarabel failed numerically")

    monkeypatch.setitem(lmict.cli.HANDLERS, "plants", noisy)
    with caplog.at_level(logging.INFO):
        assert main(["plants"]) == 2
    out, err = capfd.readouterr()
    assert err.splitlines() == ["lmict: error: SolverFailedError: the SDP solver clarabel failed numerically"], err
    assert out == ""
    logged = caplog.text
    assert "overflow encountered in dot" in logged and logged.count("clarabel: Eigval error: Eigen(1)") == 2
