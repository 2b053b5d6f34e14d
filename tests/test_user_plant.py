"""A new plant with units, given only in a user file, from model to report: its own names and units everywhere."""

from __future__ import annotations

import json
import re
import textwrap
from html import unescape

import pytest

from lmict.cli import main

PLANT = '''
import casadi as ca
from lmict import DesignProblem, DesignSpec, Plant, Split


def problem() -> DesignProblem:
    """A pendulum (angle alpha) on a linear stage (position y), driven on y."""
    q = ca.SX.sym("q", 2); dq = ca.SX.sym("dq", 2)
    m, l, M, g, c = (ca.SX.sym(s) for s in ("m", "l", "M", "g", "c"))
    T = 0.5 * (M + m) * dq[1]**2 + m * l * ca.cos(q[0]) * dq[1] * dq[0] + 0.5 * m * l**2 * dq[0]**2
    V = m * g * l * ca.cos(q[0])
    plant = Plant.from_lagrangian(
        q, dq, T, V, dissipation=0.5 * c * dq[1]**2, actuated=["y"],
        params={"m": 0.1, "l": 0.5, "M": 1.0, "g": 9.81, "c": 0.01},
        names=["alpha", "y"], units={"alpha": "rad", "y": "m"}, name="stage_pendulum")
    return DesignProblem(plant, Split(commanded=["alpha"]),
                         box={"e_alpha": 0.15, "e_y": 0.5, "de_alpha": 3, "de_y": 3},
                         spec=DesignSpec(alpha=0.5, tau_max=(15.0,)))
'''
#: words that belong to the library cart-pole or to the paper, never to this plant
FOREIGN = ("theta", "pole", "cart", "Fig. ")


@pytest.fixture(scope="module")
def user_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("user")
    f = d / "stage.py"
    f.write_text(textwrap.dedent(PLANT))
    return f


def _clean(text: str) -> None:
    for w in FOREIGN:
        assert w not in text, f"{w!r} in output for a user plant"


def test_a_user_plant_from_model_to_report(user_file, tmp_path, capsys):
    ref = f"{user_file}:problem"
    assert main(["model", ref]) == 0
    out = capsys.readouterr().out
    assert "alpha [rad], y [m]" in out and "y (force in N)" in out
    assert "ebar = ['e_alpha', 'e_y', 'de_alpha', 'de_y']" in out
    _clean(out)

    d = tmp_path / "d.json"
    assert main(["design", ref, "--json", str(d)]) == 0
    out = capsys.readouterr().out
    assert re.match(r"Verdict for '[^']+': CERTIFIED \(", out)
    assert json.loads(d.read_text())["plant"]["units"] == {"alpha": "rad", "y": "m"}
    _clean(out)

    figs = tmp_path / "figs"
    assert main(["-q", "simulate", ref, "--design", str(d), "--t-final", "3", "--plot", str(figs),
                 "--format", "svg"]) == 0
    cap = capsys.readouterr()
    num = r"-?[0-9.]+(?:e[-+]?[0-9]+)?"
    assert re.search(rf"ebar\(0\) = \[e_alpha = {num} rad, e_y = {num} m, de_alpha = {num} rad/s, de_y = {num} m/s\]",
                     cap.out)
    assert "plant state x(0) = [alpha = " in cap.out and "max|tau| = " in cap.out and " N, max|tau_applied|" in cap.out
    assert "warning" not in cap.err
    _clean(cap.out)
    names = sorted(p.name for p in figs.iterdir() if p.suffix == ".svg")
    assert names == sorted(["state_alpha.svg", "state_y.svg", "state_dalpha.svg", "state_dy.svg", "input_torque.svg",
                            "lyapunov.svg", "ellipsoid_e_alpha_e_y.svg", "ellipsoid_e_alpha_de_alpha.svg"])

    assert main(["-q", "verify", ref, "--design", str(d), "-n", "12", "--t-final", "1", "--plot", str(figs),
                 "--grid", "5"]) == 0
    out = capsys.readouterr().out
    assert "max |tau| = " in out and " N (limit 15 N)" in out and "(e_alpha, e_y) plane" in out
    assert (figs / "region_e_alpha_e_y.png").is_file()
    _clean(out)

    rep = tmp_path / "rep"
    assert main(["-q", "report", ref, "--design", str(d), "--out", str(rep), "--mc", "12", "--mc-t-final", "1",
                 "--grid", "5", "--lqr-n", "6", "--calls", "2000", "--t-final", "3"]) == 0
    assert "design CERTIFIED" in capsys.readouterr().out
    page = rep / "report.html"
    html = unescape(page.read_text(encoding="utf-8"))
    for phrase in ("lmict report: stage_pendulum", "<code>alpha</code>", "<i>α</i>", "rad/s", "yes (N)",
                   "<code>e_alpha</code>", "<code>de_y</code>", "|τ| ≤ τ_max = 15 N", "peak |τ| [N]",
                   "α(t) on the simulated run", "ellipsoid on (ē_α, ē_y)", "stabilized region on (ē_α, ē_y)",
                   "0.5 1/s", "e_alpha = "):
        assert phrase in html, phrase
    _clean(html)
    from test_report import check_in_browser, check_self_contained

    check_self_contained(page.read_text(encoding="utf-8"))
    text = check_in_browser(page, "user_plant", 9)
    assert "α" in text and "stage_pendulum" in text


def test_the_user_plants_figures_are_labelled_in_its_symbols_and_units(user_file, tmp_path):
    from lmict.symbolic import resolve
    from lmict.symbolic.evaluate import figures, plotting, simulation
    from lmict.symbolic.evaluate.region import region_figure, stabilized_region
    from lmict.symbolic.pipeline import controller_for

    problem = resolve(f"{user_file}:problem")
    ctrl = controller_for(problem)
    traj = simulation.run_scenario(ctrl, simulation.default_scenario(ctrl, t_final=2.0))
    built = figures.build_figures(traj, ctrl)
    try:
        labels = {b.stem: (b.fig.axes[0].get_xlabel(), b.fig.axes[0].get_ylabel()) for b in built}
        assert labels["state_alpha"] == ("t [s]", r"$\alpha$ [rad]")
        assert labels["state_dalpha"] == ("t [s]", r"$\dot{\alpha}$ [rad/s]")
        assert labels["state_y"] == ("t [s]", "$y$ [m]") and labels["state_dy"] == ("t [s]", r"$\dot{y}$ [m/s]")
        assert labels["input_torque"] == ("t [s]", r"$\tau$ [N]")
        assert labels["ellipsoid_e_alpha_e_y"] == (r"$\bar{e}_{\alpha}$ [rad]", r"$\bar{e}_{y}$ [m]")
        assert labels["ellipsoid_e_alpha_de_alpha"][1] == r"$\dot{\bar{e}}_{\alpha}$ [rad/s]"
        for b in built:
            legend = " ".join(t.get_text() for lg in b.fig.legends for t in lg.get_texts())
            _clean(b.fig.axes[0].get_title() + b.caption + legend)
    finally:
        for b in built:
            plotting.close(b)
    reg = region_figure(stabilized_region(ctrl, grid=3, t_final=0.5), ctrl)
    try:
        ax = reg.fig.axes[0]
        assert (ax.get_xlabel(), ax.get_ylabel()) == (r"$\bar{e}_{\alpha}$ [rad]", r"$\bar{e}_{y}$ [m]")
    finally:
        plotting.close(reg)
