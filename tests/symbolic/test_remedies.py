"""Issue 28: every refusal says what to do, with the numbers lmict finds (exit code, one line, the remedy)."""

from __future__ import annotations

import re
import textwrap

import numpy as np
import pytest

from lmict.cli import main
from lmict.symbolic.errors import InfeasibleDesignError
from lmict.symbolic.library import plants
from lmict.symbolic.pipeline import solve


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_a_bare_plant_without_a_box_names_box_and_the_unbounded_coordinates(tmp_path, capsys):
    f = tmp_path / "bare.py"
    f.write_text(textwrap.dedent('''
        import casadi as ca
        from lmict import Plant

        def plant():
            q = ca.SX.sym("q", 2); dq = ca.SX.sym("dq", 2)
            m, l, M, g = 0.1, 0.5, 1.0, 9.81
            T = 0.5 * (M + m) * dq[1]**2 + m * l * ca.cos(q[0]) * dq[1] * dq[0] + 0.5 * m * l**2 * dq[0]**2
            V = m * g * l * ca.cos(q[0])
            return Plant.from_lagrangian(q, dq, T, V, actuated=[1], names=["phi", "s"], name="bare")
    '''))
    assert main(["design", f"{f}:plant"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "UnboundedNonlinearityError" in line and "has no finite bound" not in line
    assert "leaves e_phi, de_phi unbounded (no box entry)" in line and "e_phi (in z1" in line
    assert "de_phi (in the offset of (9))" in line and "--box e_phi:HALF --box de_phi:HALF" in line
    assert "DesignProblem(plant, split, box={'e_phi': HALF, 'de_phi': HALF, ...})" in line
    # with the box it names, the design goes through
    assert main(["design", f"{f}:plant", "--box", "e_phi:0.15", "--box", "e_s:0.5", "--box", "de_phi:3",
                 "--box", "de_s:3"]) in (0, 3)


def test_an_infeasible_alpha_offers_the_largest_certified_one(capsys):
    assert main(["design", "cartpole", "--alpha", "5"]) == 2
    line = _one_line(capsys.readouterr().err)
    m = re.search(r"alpha = 5 is infeasible; the largest certified alpha found is ([0-9.]+) \(bisection on the "
                  r"certificate, (\d) solves, [0-9.]+ s; alpha = ([0-9.]+) failed\): design with --alpha \1 "
                  r"\(DesignSpec\(alpha=\1\)\)", line)
    assert m, line
    best, solves, failed = float(m[1]), int(m[2]), float(m[3])
    assert 0 < best < failed < 5 and 1 <= solves <= 8
    problem = plants.problem("cartpole")
    assert solve(problem.replace(spec={"alpha": best})).certificate.certified
    try:
        above = solve(problem.replace(spec={"alpha": failed})).certificate.certified
    except InfeasibleDesignError:
        above = False
    assert not above


def test_a_too_large_box_never_suggests_the_relaxation_in_use(capsys):
    assert main(["design", "cartpole", "--box", "e_theta:1.55", "--tau-max", "1e6", "--x0", "none"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "under the tuan relaxation (the least conservative)" in line and "--relaxation" not in line
    # the widest nonlinearity, its range and the coordinate to shrink
    m = re.search(r"The widest nonlinearity is (z\d) = .*, in \[([0-9.]+), ([0-9.]+)\] over e_theta in "
                  r"\[-1\.55, 1\.55\]: shrink that coordinate \(--box e_theta:HALF", line)
    assert m, line
    assert float(m[3]) > 40   # 1/cos(1.55) = 48.09


def test_the_stability_diagnosis_suggests_only_less_conservative_relaxations():
    from lmict.symbolic.design.certificate import half_widths_for
    from lmict.symbolic.design.formulation import Formulation
    from lmict.symbolic.design.remedies import diagnose
    from lmict.symbolic.design.solve import input_bound
    from lmict.symbolic.pipeline import polytope_of

    problem = plants.problem("cartpole").replace(box={**plants.problem("cartpole").box, "e_theta": (-1.55, 1.55)},
                                                 spec={"tau_max": (1e6,), "x0": None})
    poly = polytope_of(problem)
    mu, _ = input_bound(poly, problem.spec)
    hw = half_widths_for(poly, problem.spec)
    for kind, offered in (("wang", ["tuan"]), ("input", ["tuan", "wang"])):
        p = poly.sector.p
        prem = tuple(range(p)) if kind == "wang" else (1,)
        msg = diagnose(poly, problem.spec, mu, hw, "infeasible", Formulation(kind, prem, p))
        # what is claimed of the stability LMIs alone is what the solver said of them: infeasible only with the
        # solver's certificate of infeasibility, else named as a failure that proves nothing
        from lmict.symbolic.design.lmis import RELAXABLE
        from lmict.symbolic.design.result import SolveStatus
        from lmict.symbolic.design.solve import solve_lmis

        alone = solve_lmis(poly, problem.spec, mu, hw, off=frozenset(RELAXABLE), formulation=Formulation(kind, prem, p))
        if alone.status == SolveStatus.INFEASIBLE:
            assert f"Even the stability LMIs (12) alone are infeasible under the {kind} relaxation" in msg
        else:
            assert alone.status == SolveStatus.SOLVER_ERROR
            assert (f"Even the stability LMIs (12) alone have no solution the solver could find either (status "
                    f"{alone.solver_status!r}: not a proof of infeasibility) under the {kind} relaxation") in msg
        assert f"--relaxation {kind}" not in msg
        for k in offered:
            assert f"--relaxation {k}" in msg


def test_a_design_file_for_another_plant_says_which_plant(tmp_path, capsys):
    d = tmp_path / "cp.json"
    assert main(["design", "cartpole", "--json", str(d)]) == 0
    capsys.readouterr()
    assert main(["simulate", "furuta", "--design", str(d), "--t-final", "0.1"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "made for another model than 'furuta': for plant 'cartpole' (PLANT 'cartpole')" in line
    assert "coordinates ['theta', 'x'] in the file, ['phi', 'alpha'] here" in line
    assert f"lmict simulate cartpole --design {d}" in line


@pytest.mark.parametrize("argv", [["--x0", "-0.01,0,0,0"], ["--x0", "-1e-2,0,0,0"], ["--x0", "-.01,0,-0,0"],
                                  ["--x0-plant", "0.01,0,0,0"], ["--x0-plant", "-0.01,0,0,0"]])
def test_negative_vector_values_are_values(argv, capsys):
    assert main(["simulate", "cartpole", *argv, "--t-final", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "e_theta = -0.01 rad" in out if argv[0] == "--x0" else "theta = " in out


def test_a_negative_box_bound_and_an_unknown_dash_option(capsys):
    assert main(["sector", "cartpole", "--box", "e_x:-0.4:0.4"]) == 0
    capsys.readouterr()
    assert main(["simulate", "cartpole", "--x0", "-x"]) == 2
    assert "expected one argument" in _one_line(capsys.readouterr().err)


def test_a_run_that_leaves_the_box_exits_5_with_a_start_inside(tmp_path, capsys):
    from lmict.symbolic import controller_for
    from lmict.symbolic.files.savefile import save_design

    d = save_design(controller_for(plants.problem("cartpole")).design, tmp_path / "d.json")
    sim = tmp_path / "sim.json"
    assert main(["simulate", "cartpole", "--design", str(d), "--x0-plant=0.5,0,0,0", "--t-final", "0.2",
                 "--json", str(sim)]) == 5
    assert sim.stat().st_size > 100                     # the files are written first
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith("lmict: the run left the box where the sector model holds at t = 0 s (e_theta = -0.5 "
                           "outside [-0.2, 0.2]") and last.endswith("exit code 5")
    m = re.search(r"--x0 (\S+); exit code 5$", last)
    assert m, last
    x0 = np.array([float(v) for v in m[1].split(",")])
    P = controller_for(plants.problem("cartpole")).design.P
    assert 0.7 < float(x0 @ P @ x0) < 0.9                  # 90 % of the way to the boundary: V = 0.81 up to rounding
    assert main(["simulate", "cartpole", "--design", str(d), "--x0", m[1], "--t-final", "1"]) == 0
    assert "warning" not in capsys.readouterr().err
    assert main(["simulate", "--help"]) == 0
    assert "Exits 5 when the run leaves the box" in " ".join(capsys.readouterr().out.split())


def _options(text: str) -> list[str]:
    """``--alpha 1.89 --tau-max 9.49 --x0 -0.09,0.2,0,0`` as argv (a value with a leading minus is a value)."""
    return text.split()


def test_no_single_group_to_blame_offers_a_joint_relaxation_that_certifies(capsys):
    """Only dropping several groups makes the LMIs feasible: alpha, tau_max, x0 and the output bound relaxed
    together by the factor found on the certificate; the offered options certify, the failing ones do not."""
    asked = ["--alpha", "3", "--tau-max", "6", "--x0", "-0.15,0.3,0,0"]
    assert main(["design", "cartpole", *asked]) == 2
    line = _one_line(capsys.readouterr().err)
    m = re.search(r"No single group is to blame; only dropping all of (.+?) gives a solution\. Relaxing (.+?) "
                  r"together certifies: design with (.+?), the other options as they are \(DesignSpec\((.+?)\)\); "
                  r"found by bisection on the certificate, (\d) designs, [0-9.]+ s; (.+?) failed\.$", line)
    assert m, line
    assert "decay rate" in m[2] and "input (13)" in m[2] and "ellipsoid in box" not in m[2]
    offered, failed = _options(m[3]), _options(m[6])
    assert 1 <= int(m[5]) <= 8
    vals = dict(zip(offered[::2], offered[1::2], strict=True))
    bad = dict(zip(failed[::2], failed[1::2], strict=True))
    assert set(vals) == set(bad) == {"--alpha", "--tau-max", "--x0", "--output"}
    # relaxed in the direction of each group: less decay, more torque, a start nearer 0, a looser output bound
    assert float(bad["--alpha"]) > float(vals["--alpha"]) and float(vals["--alpha"]) < 3
    assert float(bad["--tau-max"]) < float(vals["--tau-max"]) and float(vals["--tau-max"]) > 6
    x0 = [float(v) for v in vals["--x0"].split(",")]
    assert x0[0] < 0 < x0[1] and abs(x0[1]) < 0.3
    assert m[4].startswith(f"alpha={vals['--alpha']}, tau_max=({vals['--tau-max']},), x0=(")
    assert main(["-q", "design", "cartpole", *offered]) == 0
    assert capsys.readouterr().out.startswith("Verdict for 'cartpole': CERTIFIED")
    assert main(["-q", "design", "cartpole", *failed]) != 0
    capsys.readouterr()


def test_a_too_large_box_offers_a_smaller_box_that_certifies(capsys):
    """Even (12) alone is infeasible: the half-width of the coordinate the widest nonlinearity depends on,
    bisected on the certificate (at most 8 designs); the offered --box certifies, the failing one does not,
    and neither is the box in use."""
    rest = ["--tau-max", "1e6", "--x0", "none"]
    assert main(["design", "cartpole", "--box", "e_theta:1.55", *rest]) == 2
    line = _one_line(capsys.readouterr().err)
    m = re.search(r"A smaller box certifies: design with --box e_theta:([0-9.]+), the other options as they are "
                  r"\(DesignProblem\(box=\{'e_theta': "
                  r"\1, \.\.\.\}\)\); found by bisection on the certificate, (\d) designs, [0-9.]+ s; "
                  r"--box e_theta:([0-9.]+) failed\.$", line)
    assert m, line
    half, solves, failed = float(m[1]), int(m[2]), float(m[3])
    assert 0 < half < failed < 1.55 and 1 <= solves <= 8
    assert main(["-q", "design", "cartpole", "--box", f"e_theta:{m[1]}", *rest]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Verdict for 'cartpole': CERTIFIED") and "e_theta [rad]" in out
    assert re.search(rf"e_theta \[rad\] .* \[-{re.escape(m[1])}, {re.escape(m[1])}\]", out), out
    assert main(["-q", "design", "cartpole", "--box", f"e_theta:{m[3]}", *rest]) == 2
    capsys.readouterr()


def test_the_remedy_searches_are_bounded():
    """At most ``steps`` designs and none started after ``seconds``; the offered s is one that was tried."""
    from lmict.symbolic.design.remedies import bisect

    tried = []

    def cand(s):
        tried.append(s)
        return s

    r = bisect(cand, lambda s: s < 0.3, steps=8, seconds=60)
    assert r.solves == len(tried) == 8 and r.s in tried and r.s < 0.3 <= r.failed_s and r.failed_s - r.s < 0.01
    assert bisect(cand, lambda s: True, steps=8, seconds=0.0).solves == 0
    none = bisect(lambda s: s, lambda s: False, steps=3)
    assert none.s is None and none.found is None and none.failed_s == 0.125 and none.solves == 3
