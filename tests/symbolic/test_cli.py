"""The lmict command line, run in-process."""

from __future__ import annotations

import json
import textwrap

import pytest

from lmict.cli import main


def test_plants_lists_the_library(capsys):
    assert main(["plants"]) == 0
    out = capsys.readouterr().out
    for name in ("cartpole", "acrobot", "pendubot", "furuta", "double_cartpole", "reaction_wheel"):
        assert name in out


def test_model_prints_blocks(capsys):
    assert main(["model", "cartpole"]) == 0
    out = capsys.readouterr().out
    for token in ("M11", "M22", "N1", "N2", "(9)", "(10)", "non-collocated"):
        assert token in out


def test_sector_json(tmp_path, capsys):
    path = tmp_path / "s.json"
    assert main(["sector", "cartpole", "--factorization", "paper", "--json", str(path)]) == 0
    d = json.loads(path.read_text())
    assert [z["name"] for z in d["nonlinearities"]] == ["z1", "z2"]
    assert len(d["vertices"]) == 4 and d["state_order"] == ["e_theta", "e_x", "de_theta", "de_x"]
    for z in d["nonlinearities"]:
        assert z["lower"] <= z["inner_lower"] <= z["inner_upper"] <= z["upper"]
    assert set(d["input_map"]) == {"gain", "offset"}


def test_design_certified_and_paper(tmp_path, capsys):
    path = tmp_path / "d.json"
    assert main(["design", "cartpole", "--json", str(path)]) == 0
    d = json.loads(path.read_text())
    assert d["certificate"]["certified"] is True
    out = capsys.readouterr().out
    assert out.startswith("Verdict for 'cartpole': CERTIFIED (")
    # paper mode: the paper's problem and bounds, not a certificate: said on stdout and stderr, exit 3, file written
    assert main(["design", "cartpole", "--mode", "paper", "--json", str(tmp_path / "p.json")]) == 3
    cap = capsys.readouterr()
    assert cap.out.startswith("Verdict for 'cartpole': NOT CERTIFIED (paper mode: the paper's LMI problem and "
                              "bounds, not a certificate; nothing below is guaranteed)")
    assert "certified up to its slice" not in cap.out and "no start in it is guaranteed" in cap.out
    assert cap.err.strip() == ("lmict: paper mode: the paper's LMI problem and bounds, not a certificate: the design "
                               "is NOT certified (exit 3, as for any uncertified design; --mode certified derives mu "
                               "from tau_max and keeps the ellipsoid in the box)")
    p = json.loads((tmp_path / "p.json").read_text())
    assert p["certificate"]["ellipsoid_in_box"] is False and p["certificate"]["input_limit_guaranteed"] is False
    assert p["mu"] == [21.6009] and p["certificate"]["certified"] is False
    assert main(["design", "--help"]) == 0
    assert "exits 3 when the design is not certified, in every mode" in " ".join(capsys.readouterr().out.split())
    assert main(["--help"]) == 0
    assert "3 design not certified (in every mode: --mode paper is the paper's problem, not a certificate)" in " ".join(
        capsys.readouterr().out.split())


def test_paper_block_names_are_accepted(tmp_path):
    path = tmp_path / "d.json"
    assert main(["design", "cartpole", "--output", "e2:0.35", "--box", "de1:8", "--json", str(path)]) == 0
    d = json.loads(path.read_text())
    assert d["outputs"][0]["C"] == [[0.0, 1.0, 0.0, 0.0]] and d["outputs"][0]["bound"] == 0.35
    assert d["box"]["de_theta"] == [-8.0, 8.0]


def test_design_options(tmp_path):
    path = tmp_path / "d.json"
    assert main(["design", "cartpole", "--alpha", "0.5", "--tau-max", "25", "--output", "e_x:0.3",
                 "--x0=-0.05,0.05,0,0", "--objective", "logdet", "--json", str(path)]) == 0
    d = json.loads(path.read_text())
    assert d["alpha"] == 0.5 and d["tau_max"] == [25.0] and d["outputs"][0]["bound"] == 0.3
    assert d["x0"] == [-0.05, 0.05, 0, 0] and d["objective"] == "logdet"


@pytest.mark.parametrize("argv,phrase", [
    (["model", "no_such_plant"], "no plant 'no_such_plant'"),
    (["design", "cartpole", "--alpha", "40"], "InfeasibleDesignError"),
    (["design", "cartpole", "--x0", "1,2"], "x0 has 2 entries"),
    (["sector", "cartpole", "--box", "e_theta:2.0"], "CouplingSingularError"),
    (["sector", "cartpole", "--box", "e_theta:-inf:inf"], "BoxError: box entry 'e_theta' = (-inf, inf) is not finite"),
    (["sector", "cartpole", "--box", "bogus:1"], "is not an error-state coordinate"),
    (["design", "cartpole", "--output", "e_q:1"], "not an error-state coordinate"),
    (["model", "missing.py:plant"], "does not exist"),
    (["design", "cartpole", "--mu=-100"], "--mu = -100 must be > 0"),
    (["design", "cartpole", "--mu=0"], "--mu = 0 must be > 0"),
    (["design", "cartpole", "--x0=nan,0,0,0"], "--x0 'nan,0,0,0' has non-finite entries"),
    (["design", "cartpole", "--output", "e_x:inf"], "DesignSpecError"),
    (["design", "cartpole", "--tau-max", "20", "20"], "1 or one per actuator"),
    (["design", "cartpole", "--box", "de_theta:1e300"], "BoxError"),
    (["design", "cartpole", "--box", "e_theta:-0.1"], "the half-width must be positive"),
    # an abbreviation is refused, not taken for the option it prefixes (--out would be --output)
    (["design", "cartpole", "--out", "d.json"], "unrecognized arguments: --out d.json"),
    (["simulate", "cartpole", "--t-fin", "1"], "unrecognized arguments: --t-fin 1"),
])
def test_bad_input_is_one_clear_line(argv, phrase, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert phrase in err and "Traceback" not in err


def test_user_plant_from_a_file(tmp_path, capsys):
    f = tmp_path / "myplant.py"
    f.write_text(textwrap.dedent('''
        import casadi as ca
        from lmict import DesignProblem, Plant, Split

        def plant():
            q = ca.SX.sym("q", 2); dq = ca.SX.sym("dq", 2)
            m, l, M, g = 0.1, 0.5, 1.0, 9.81
            T = 0.5 * (M + m) * dq[1]**2 + m * l * ca.cos(q[0]) * dq[1] * dq[0] + 0.5 * m * l**2 * dq[0]**2
            V = m * g * l * ca.cos(q[0])
            p = Plant.from_lagrangian(q, dq, T, V, actuated=[1], names=["phi", "s"], name="mypole")
            return DesignProblem(p, Split(["phi"]), {"e_phi": 0.15, "e_s": 0.5, "de_phi": 3, "de_s": 3})
    '''))
    assert main(["model", f"{f}:plant"]) == 0
    assert "mypole" in capsys.readouterr().out
    assert main(["sector", f"{f}:plant"]) == 0
    assert main(["model", f"{f}:nothing"]) == 2
    assert "has no function 'nothing'" in capsys.readouterr().err


def test_simulate_and_verify_commands(tmp_path, capsys):
    from lmict.symbolic import controller_for, plants
    from lmict.symbolic.files.savefile import save_design

    d = save_design(controller_for(plants.problem("cartpole")).design, tmp_path / "d.json")
    sim = tmp_path / "sim.json"
    assert main(["simulate", "cartpole", "--design", str(d), "--json", str(sim), "--sample-rate", "1000"]) == 0
    traj = json.loads(sim.read_text())
    assert {"t", "x", "tau", "v"} <= set(traj) and len(traj["t"]) == len(traj["x"]) == len(traj["tau"])
    assert abs(traj["t"][-1] - 15.0) < 1e-9 and max(abs(x[0]) for x in traj["x"][-100:]) < 1e-3
    rep = tmp_path / "mc.json"
    assert main(["verify", "cartpole", "--design", str(d), "-n", "24", "--t-final", "2", "--json", str(rep),
                 "--plot", str(tmp_path / "fig"), "--grid", "7"]) == 0
    mc = json.loads(rep.read_text())
    assert mc["n_violations"] == 0 and mc["violations"] == [] and mc["n"] == 24
    assert (tmp_path / "fig" / "region_e_theta_e_x.png").stat().st_size > 1000


@pytest.mark.parametrize("body,phrase", [
    ("raise RuntimeError('boom')", "importing"),
    ("def plant(:\n    pass", "SyntaxError"),
    ("import no_such_module_xyz", "ModuleNotFoundError"),
    ("def plant():\n    return 1 / 0", "ZeroDivisionError"),
])
def test_broken_plant_files_are_named_errors(tmp_path, capsys, body, phrase):
    f = tmp_path / "broken.py"
    f.write_text(body + "\n")
    assert main(["model", f"{f}:plant"]) == 2
    err = capsys.readouterr().err
    assert "PlantDefinitionError" in err and phrase in err and "Traceback" not in err


def test_a_thin_box_still_works(capsys):
    assert main(["sector", "cartpole", "--box", "e_theta:1e-6"]) == 0


@pytest.mark.needs_cc
def test_verify_with_the_compiled_c_controller(tmp_path, capsys):
    rep = tmp_path / "mc.json"
    assert main(["verify", "cartpole", "-n", "16", "--t-final", "1", "--c", "--json", str(rep)]) == 0
    out = capsys.readouterr().out
    assert "compiled C controller" in out
    assert json.loads(rep.read_text())["n_violations"] == 0


# ------------------------------------------------------------------------------------------ help and conventions
def _subparsers():
    import argparse

    from lmict.cli import build_parser

    parser = build_parser()
    yield "lmict", parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def test_every_option_of_every_command_has_help():
    import argparse

    seen = 0
    for name, p in _subparsers():
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                continue
            text = (a.help or "").strip()
            assert text and text != argparse.SUPPRESS, f"{name} {a.option_strings or a.dest} has no help"
            assert len(text) >= 12, f"{name} {a.option_strings or a.dest}: help {text!r} says too little"
            seen += 1
    assert seen > 100


def test_every_command_states_the_conventions_in_its_help(capsys):
    names = [n for n, _ in _subparsers() if n != "lmict"]
    assert {"model", "sector", "design", "simulate", "verify", "generate", "bench", "demo", "report"} <= set(names)
    for name in ["--help", *[f"{n} --help" for n in names]]:
        assert main(name.split()) == 0
        out = capsys.readouterr().out
        for phrase in ("ebar = -Pi x", "commanded coordinates first", "sign flipped", "--x0-plant",
                       "plant's own coordinate order", "units"):
            assert phrase in out, f"lmict {name} does not state {phrase!r}"


def test_simulate_states_its_default_start(capsys):
    assert main(["simulate", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "90% of the way to the certified ellipsoid's boundary" in out and "--x0-plant" in out


@pytest.fixture(scope="module")
def saved_design(tmp_path_factory):
    from lmict.symbolic import controller_for, plants
    from lmict.symbolic.files.savefile import save_design

    return save_design(controller_for(plants.problem("cartpole")).design,
                       tmp_path_factory.mktemp("design") / "d.json")


def test_a_start_outside_the_certified_set_is_warned_about_in_both_coordinates(saved_design, capsys):
    assert main(["simulate", "cartpole", "--design", str(saved_design), "--x0-plant=0.15,-0.3,0,0",
                 "--t-final", "1"]) == 0
    cap = capsys.readouterr()
    assert "plant state x(0) = [theta = 0.15 rad, x = -0.3 m, dtheta = 0 rad/s, dx = 0 m/s]" in cap.out
    assert "error state ebar(0) = [e_theta = -0.15 rad, e_x = 0.3 m" in cap.out
    assert "the start lies outside the certified ellipsoid (V(0) = e'Pe =" in cap.err
    assert "the certificate says nothing about this run" in cap.err
    assert "outside the certified set (box or ellipsoid e'Pe <= 1) at" in cap.out and "first at t = 0 s" in cap.out
    assert main(["simulate", "cartpole", "--design", str(saved_design), "--x0-plant=0.5,0,0,0",
                 "--t-final", "0.2"]) == 5   # the run is outside the box: exit 5
    err = capsys.readouterr().err
    assert "outside the box where the sector model holds (e_theta = -0.5 outside [-0.2, 0.2])" in err


def test_a_start_inside_is_not_warned_about(saved_design, capsys):
    assert main(["simulate", "cartpole", "--design", str(saved_design), "--x0=-0.05,0.05,0,0", "--t-final", "1"]) == 0
    cap = capsys.readouterr()
    assert "warning" not in cap.err and "inside the certified set (box and ellipsoid) at every sample" in cap.out


def test_simulate_plot_format_and_names_by_coordinate(saved_design, tmp_path, capsys):
    figs = tmp_path / "figs"
    assert main(["simulate", "cartpole", "--design", str(saved_design), "--scenario", "default", "--t-final", "1",
                 "--plot", str(figs), "--format", "svg"]) == 0
    out = capsys.readouterr().out
    files = sorted(p.name for p in figs.iterdir() if not p.name.startswith("."))
    assert files == sorted(["state_theta.svg", "state_x.svg", "state_dtheta.svg", "state_dx.svg", "input_torque.svg",
                            "lyapunov.svg", "ellipsoid_e_theta_e_x.svg", "ellipsoid_e_theta_de_theta.svg"])
    assert f"{len(files)} figures in {figs}" in out
    # the library cart-pole's own (paper) run keeps the paper's numbering
    paper = tmp_path / "paper"
    assert main(["simulate", "cartpole", "--design", str(saved_design), "--t-final", "1", "--plot", str(paper)]) == 0
    assert (paper / "fig2_pole_angle.png").is_file() and (paper / "fig6_voltage.png").is_file()


def test_figures_are_checked_before_the_run(saved_design, tmp_path, capsys):
    figs = tmp_path / "figs"
    figs.mkdir()
    (figs / "lyapunov.png").write_text("mine")
    assert main(["simulate", "cartpole", "--design", str(saved_design), "--scenario", "default",
                 "--plot", str(figs)]) == 2
    cap = capsys.readouterr()
    assert "OutputPathError" in cap.err and "lyapunov.png exists" in cap.err and "Trajectory" not in cap.out
    assert (figs / "lyapunov.png").read_text() == "mine"


@pytest.mark.needs_cc
def test_demo_counts_the_figures_it_writes(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["-q", "demo", "--out", str(out), "--mc", "4", "--grid", "3", "--calls", "1000", "--lqr-n", "4",
                 "--format", "svg"]) == 0
    text = capsys.readouterr().out
    figs = [p for p in (out / "figures").iterdir() if p.suffix == ".svg"]
    paper = [p for p in (out / "figures_paper_mode").iterdir() if p.suffix == ".svg"]
    assert not [p for p in (out / "figures").iterdir() if not p.name.startswith(".") and p.suffix != ".svg"]
    assert f"{len(figs)} SVG figures of the certified design" in text and f"{len(paper)} of the paper-mode" in text
    assert len(figs) == len(paper) + 1 == 9          # the region plot is the certified design's only


def test_a_scenario_whose_own_actuator_is_the_motor_gets_the_papers_motor():
    """The paper's DC motor is passed whenever the run's actuator is the motor: the option's or, without
    --actuator, the scenario's own (simulate refuses the motor actuator without a motor model)."""
    import argparse

    from lmict.cli.options import run_options
    from lmict.symbolic.library.paper import MotorModel

    args = argparse.Namespace(sample_rate=None, actuator=None, no_saturation=False)
    assert run_options(args, "motor")["motor"] == MotorModel()
    assert "motor" not in run_options(args, "ideal") and "actuator" not in run_options(args, "ideal")
    args.actuator, args.no_saturation = "voltage", True
    assert run_options(args, "motor") == {"sample_rate": None, "actuator": "voltage", "saturate": False}
