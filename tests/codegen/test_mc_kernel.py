"""The compiled Monte-Carlo kernel gives the report of the reference (lmict.symbolic.evaluate.montecarlo.monte_carlo).

Same starts, same RK4, same law at every stage, same checks: counts equal and every worst value and violation
equal to 1e-9 relative (they come out bit for bit here, but the claim is the tolerance), on certified and
uncertified designs of two plants and on planted faults (tau_max lowered, a law too weak, one that
diverges, one that turns NaN), in continuous time and sampled (zero-order hold), with the design's law as CasADi
C or the generated C law in the loop.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from lmict import DesignProblem, DesignSpec, Split, codegen
from lmict.cli import main
from lmict.codegen.montecarlo import MCKernel, choose_engine, monte_carlo, monte_carlo_compiled
from lmict.symbolic import controller_for, plants
from lmict.symbolic.design.controller import Controller
from lmict.symbolic.errors import CodegenError, MonteCarloError
from lmict.symbolic.evaluate.montecarlo import monte_carlo as reference
from lmict.symbolic.model.plant import Plant

pytestmark = [pytest.mark.needs_cc, pytest.mark.xdist_group("mc_kernel")]
REL = 1e-9
URDF = Path(__file__).resolve().parents[1] / "data" / "urdf" / "acrobot.urdf"
NUMBERS = ("V0", "decay_ratio", "max_tau", "max_output", "status_steps", "final_norm")


def _close(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b or abs(a - b) <= REL * max(abs(a), abs(b))


def assert_same_report(a, b):
    """The checks of two reports agree: counts, worst values, every violation with its numbers."""
    assert (a.n, a.n_boundary, a.t_final, a.dt, a.converge_tol) == (b.n, b.n_boundary, b.t_final, b.dt, b.converge_tol)
    assert a.counts == b.counts
    assert a.worst.keys() == b.worst.keys()
    for k in a.worst:
        assert _close(a.worst[k], b.worst[k]), (k, a.worst[k], b.worst[k])
    assert [(v.index, v.kinds, v.e0) for v in a.violations] == [(v.index, v.kinds, v.e0) for v in b.violations]
    for va, vb in zip(a.violations, b.violations, strict=True):
        for f in NUMBERS:
            assert _close(getattr(va, f), getattr(vb, f)), (va.index, f, getattr(va, f), getattr(vb, f))
    assert a.rows() == b.rows()


@pytest.fixture(scope="module")
def cartpole():
    return controller_for(plants.problem("cartpole"))


@pytest.mark.parametrize(("plant", "mode", "n", "seed"), [("cartpole", "certified", 48, 1),
                                                          ("acrobot", "certified", 32, 2),
                                                          ("cartpole", "paper", 48, 3), ("acrobot", "paper", 32, 4)])
def test_the_kernel_gives_the_reference_report(plant, mode, n, seed, cartpole):
    ctrl = cartpole if (plant, mode) == ("cartpole", "certified") else controller_for(plants.problem(plant, mode))
    a = monte_carlo_compiled(ctrl, n=n, t_final=1.5, seed=seed)
    b = reference(ctrl, n=n, t_final=1.5, seed=seed)
    assert_same_report(a, b)
    assert a.engine.startswith("compiled C kernel") and b.engine == "python"
    assert (a.n_violations == 0) == (mode == "certified")   # the paper's designs break their claims
    assert f"engine: {a.engine}" in str(a).splitlines()[0]


def _faulty(ctrl: Controller, fault: str):
    """A controller and a CasADi law with a planted fault, and the violation the fault must produce."""
    x, tau = ctrl.expressions["x"], ctrl.expressions["tau"]
    if fault == "tau_max lowered":
        d = ctrl.design
        return Controller(replace(d, spec=replace(d.spec, tau_max=(8.0,)))), None, "|tau| > tau_max"
    if fault == "law halved":
        return ctrl, ca.Function("halved", [x], [0.5 * tau]), "V increased"
    if fault == "law reversed":
        return ctrl, ca.Function("reversed", [x], [-3.0 * tau]), "diverged"
    # NaN where theta < -0.05: the runs that get there diverge, their max |tau| is NaN (numpy.maximum)
    return ctrl, ca.Function("nan_below", [x], [tau + ca.sqrt(x[0] + 0.05)]), "diverged"


@pytest.mark.parametrize("h", [None, 0.01])
@pytest.mark.parametrize("fault", ["tau_max lowered", "law halved", "law reversed", "law NaN"])
def test_a_planted_violation_is_found_by_both(cartpole, fault, h):
    ctrl, law, kind = _faulty(cartpole, fault)
    if fault == "law NaN" and h is not None:
        kind = "V increased"          # held, a NaN tau is 0: the pole falls, nothing diverges
    a = monte_carlo_compiled(ctrl, n=40, t_final=1.0, seed=5, law=law, sample_period=h)
    b = reference(ctrl, n=40, t_final=1.0, seed=5, law=law, sample_period=h)
    assert_same_report(a, b)
    found = [v for v in a.violations if kind in v.kinds]
    assert found, f"{fault}: no '{kind}' in\n{a}"
    if fault == "law NaN":
        if h is None:
            assert math.isnan(a.worst["max_tau"]) and 0 < a.worst["diverged"] < a.n
        else:
            assert math.isfinite(a.worst["max_tau"]) and a.worst["diverged"] == 0
    if law is not None:
        assert law.name() in a.engine


def test_the_generated_c_law_in_the_kernel_gives_the_ctypes_report(cartpole, tmp_path):
    codegen.generate(cartpole, tmp_path / "src")
    lib = codegen.load(codegen.build_shared(tmp_path / "src", tmp_path / "build"))
    a = monte_carlo_compiled(cartpole, n=40, t_final=1.0, seed=6, law_c=tmp_path / "src")
    b = reference(cartpole, n=40, t_final=1.0, seed=6, law=lambda X: lib.control_batch(np.ascontiguousarray(X))[0])
    assert_same_report(a, b)
    assert "cartpole_control" in a.engine and a.n_violations == 0


def test_the_generated_c_of_an_equilibrium_design_takes_the_robots_state(tmp_path):
    """Designed about an equilibrium (the README's acrobot, shoulder at pi), the C takes x + x*: the kernel adds x*
    as the ctypes path does outside."""
    box = {"e_shoulder": 0.2, "e_elbow": 0.3, "de_shoulder": 5, "de_elbow": 10}
    ctrl = controller_for(DesignProblem(Plant.from_urdf(str(URDF), actuated=["elbow"]), Split(("elbow",)), box,
                                        DesignSpec(alpha=0.5, tau_max=(50.0,)), equilibrium={"shoulder": "pi"}))
    assert ctrl.plant.equilibrium
    codegen.generate(ctrl, tmp_path / "src")
    lib = codegen.load(codegen.build_shared(tmp_path / "src", tmp_path / "build"))
    eq = ctrl.plant.equilibrium
    star = np.array([*eq, *([0.0] * (ctrl.nx - len(eq)))])
    a = monte_carlo_compiled(ctrl, n=24, t_final=1.0, seed=7, law_c=tmp_path / "src")
    b = reference(ctrl, n=24, t_final=1.0, seed=7, law=lambda X: lib.control_batch(np.ascontiguousarray(X + star))[0])
    assert_same_report(a, b)
    assert a.n_violations == 0
    # without x*, the same C would see states far outside its box: the reports could not agree
    c = reference(ctrl, n=24, t_final=1.0, seed=7, law=lambda X: lib.control_batch(np.ascontiguousarray(X))[0])
    assert c.counts != a.counts


@pytest.fixture(scope="module")
def acrobot():
    return controller_for(plants.problem("acrobot"))


@pytest.mark.parametrize(("plant", "h", "certified_gamma", "c_law"),
                         [("cartpole", 1e-3, True, False), ("cartpole", 0.05, False, False),
                          ("acrobot", 0.02, False, False), ("acrobot", 0.02, False, True)])
def test_the_sampled_loop_in_the_kernel_gives_the_reference_report(plant, h, certified_gamma, c_law, request,
                                                                    tmp_path):
    """The zero-order hold: the law at the samples, tau held, V(t_k) <= gamma^2k V0 and V(t) <= V(t_k)."""
    from lmict.symbolic.sampled.emulation import certify_sampled

    ctrl = request.getfixturevalue(plant)
    gamma = None
    if certified_gamma:
        s = certify_sampled(ctrl, h)
        assert s.certified and s.gamma < 1
        gamma = s.gamma
    law, law_c = None, None
    if c_law:
        codegen.generate(ctrl, tmp_path / "src")
        lib = codegen.load(codegen.build_shared(tmp_path / "src", tmp_path / "build"))
        law_c = tmp_path / "src"
        law = lambda X: lib.control_batch(np.ascontiguousarray(X))[0]  # noqa: E731
    kw = {"n": 40, "t_final": 1.5, "seed": 10, "dt": min(1e-3, h / 2), "sample_period": h, "gamma": gamma}
    a = monte_carlo_compiled(ctrl, law_c=law_c, **kw)
    b = reference(ctrl, law=law, **kw)
    assert_same_report(a, b)
    assert a.sample_period == h and "zero-order hold" in str(a).splitlines()[0]
    # the acrobot's h* is far below 20 ms: held that long its V grows between samples
    assert (a.n_violations > 0) == (plant == "acrobot")


def test_one_thread_or_two_give_the_same_numbers(cartpole):
    k = MCKernel(cartpole)
    X0 = cartpole.inversion.x_of_e(np.random.default_rng(8).uniform(-0.05, 0.05, (300, cartpole.nx)))
    one = k.run(X0, 0.5, 1.0, threads=1)
    two = k.run(X0, 0.5, 1.0, threads=2)
    np.testing.assert_array_equal(one[0], two[0])
    np.testing.assert_array_equal(one[1], two[1])
    for name in one[2]:
        np.testing.assert_array_equal(one[2][name], two[2][name])
    assert k.threads(1) == 1 and "1 thread," in k.describe(1)


def test_the_kernel_refuses_bad_input_by_name(cartpole, tmp_path):
    k = MCKernel(cartpole)
    X0 = np.zeros((3, cartpole.nx))
    with pytest.raises(MonteCarloError, match="shape"):
        k.run(X0[:, :3], 1.0, 1.0)
    with pytest.raises(MonteCarloError, match="shape"):
        k.run(X0[:0], 1.0, 1.0)
    bad = X0.copy()
    bad[1, 2] = np.nan
    with pytest.raises(MonteCarloError, match="not finite"):
        k.run(bad, 1.0, 1.0)
    for t_final in (-1.0, math.inf, math.nan):
        with pytest.raises(MonteCarloError, match="t_final"):
            k.run(X0, t_final, 1.0)
    with pytest.raises(MonteCarloError, match="alpha"):
        k.run(X0, 1.0, math.nan)
    for threads in (0, -2, 1.5, True, 2**40):
        with pytest.raises(MonteCarloError, match="threads"):
            k.run(X0, 1.0, 1.0, threads=threads)
    for t_final in (1e300, 2**31 * k.dt * 1.01):           # more steps than the kernel's C long counts
        with pytest.raises(MonteCarloError, match="at most"):
            k.run(X0, t_final, 1.0)
    with pytest.raises(MonteCarloError, match="numpy law"):
        MCKernel(cartpole, law=lambda X: X[:, :1])
    with pytest.raises(MonteCarloError, match="dt"):
        MCKernel(cartpole, dt=0.0)
    for hold in (-1, 2.0):
        with pytest.raises(MonteCarloError, match="hold"):
            MCKernel(cartpole, hold=hold)
    x = cartpole.expressions["x"]
    with pytest.raises(MonteCarloError, match="must map x"):
        MCKernel(cartpole, law=ca.Function("two", [x], [ca.vertcat(x[0], x[1])]))
    with pytest.raises(MonteCarloError, match="another controller"):
        monte_carlo_compiled(controller_for(plants.problem("cartpole", "paper")), n=4, kernel=k)
    with pytest.raises(MonteCarloError, match="sample period"):
        monte_carlo_compiled(cartpole, n=4, kernel=k, sample_period=0.01)
    with pytest.raises(MonteCarloError, match="sample period"):
        monte_carlo_compiled(cartpole, n=4, sample_period=-0.01)
    with pytest.raises(MonteCarloError, match="n = 0"):
        monte_carlo_compiled(cartpole, n=0, kernel=k)
    codegen.generate(cartpole, tmp_path / "single", precision="single")
    with pytest.raises(CodegenError, match="double precision"):
        MCKernel(cartpole, law_c=tmp_path / "single")
    with pytest.raises(CodegenError, match="no C sources"):
        MCKernel(cartpole, law_c=tmp_path / "nothing")


def test_a_compiler_that_builds_nothing_loadable_is_named(cartpole, tmp_path):
    """CC=/bin/true 'succeeds' without writing a library: the load fails by name, not with ctypes' OSError."""
    fake = tmp_path / "cc"
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    with pytest.raises(CodegenError, match="cannot be loaded"):
        MCKernel(cartpole, cc=str(fake))


def test_the_engine_is_chosen_by_what_it_can_run(cartpole, monkeypatch):
    assert choose_engine("auto") == "compiled" and choose_engine("python") == "python"
    assert choose_engine("auto", law=lambda X: X[:, :1]) == "python"
    with pytest.raises(MonteCarloError, match="numpy law"):
        choose_engine("compiled", law=lambda X: X[:, :1])
    with pytest.raises(MonteCarloError, match="engine 'fast'"):
        choose_engine("fast")
    a = monte_carlo(cartpole, n=6, t_final=0.2, seed=9, law=lambda X: cartpole.tau(X))
    assert a.engine == "python"
    monkeypatch.setenv("CC", "no-such-compiler-lmict")
    assert choose_engine("auto") == "python"
    with pytest.raises(MonteCarloError, match="no C compiler"):
        choose_engine("compiled")
    assert monte_carlo(cartpole, n=6, t_final=0.2, seed=9).engine == "python"


def test_verify_says_which_engine_and_both_give_one_report(tmp_path, capsys):
    out = {}
    for engine in ("auto", "python"):
        path = tmp_path / f"{engine}.json"
        args = ["verify", "cartpole", "-n", "24", "--t-final", "0.5", "--engine", engine, "--json", str(path)]
        assert main(args) == 0
        out[engine] = (capsys.readouterr().out, json.loads(path.read_text()))
    assert "engine: compiled C kernel" in out["auto"][0] and "engine: python" in out["python"][0]
    a, b = (out[e][1] for e in ("auto", "python"))
    assert a["engine"] != b["engine"]
    for d in (a, b):
        del d["engine"], d["wall_time_s"]
    assert a == b
    sampled = {}
    for engine in ("compiled", "python"):
        path = tmp_path / f"h_{engine}.json"
        args = ["verify", "cartpole", "-n", "16", "--t-final", "0.5", "--sample-period", "0.004", "--engine", engine,
                "--json", str(path)]
        assert main(args) == 0
        assert f"engine: {'compiled C kernel' if engine == 'compiled' else 'python'}" in capsys.readouterr().out
        sampled[engine] = {k: v for k, v in json.loads(path.read_text()).items() if k not in ("engine", "wall_time_s")}
    assert sampled["compiled"] == sampled["python"] and sampled["python"]["sample_period"] == 0.004


def test_verify_c_runs_the_generated_c_in_the_kernel(capsys):
    assert main(["verify", "cartpole", "-n", "16", "--t-final", "0.5", "--c"]) == 0
    out = capsys.readouterr().out
    assert "compiled C controller" in out and "law: the generated C law cartpole_control" in out
