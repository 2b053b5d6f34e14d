"""Figures: the user's symbols and units, every mark explained, nothing clipped or overlapping, three formats."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from lmict.symbolic import PAPER, controller_for, plants
from lmict.symbolic.base.units import UnitTable
from lmict.symbolic.evaluate import figures, plotting, simulation
from lmict.symbolic.evaluate.region import region_figure, stabilized_region
from lmict.symbolic.library.paper import MotorModel
from lmict.symbolic.text import names as notation


# ------------------------------------------------------------------------------------------ notation
@pytest.mark.parametrize("name,tex", [
    ("theta", r"$\theta$"), ("alpha", r"$\alpha$"), ("phi", r"$\varphi$"), ("x", "$x$"),
    ("theta1", r"$\theta_{1}$"), ("q_tip", r"$q_{\mathrm{tip}}$"), ("beam", r"$\mathrm{beam}$"),
    ("dtheta", r"$\dot{\theta}$"), ("dtheta1", r"$\dot{\theta}_{1}$"), ("e_theta", r"$\bar{e}_{\theta}$"),
    ("de_x", r"$\dot{\bar{e}}_{x}$"),
])
def test_names_become_mathtext(name, tex):
    coords = ["theta", "alpha", "phi", "x", "theta1", "q_tip", "beam"]
    assert notation.tex(name, coords) == tex


def test_mathtext_of_every_name_parses_and_plain_text_uses_greek_letters():
    from matplotlib.mathtext import MathTextParser

    parser = MathTextParser("path")
    coords = ["theta", "Phi", "q2", "r", "beam_angle", "x_tip2"]
    for nm in [*coords, *(f"d{c}" for c in coords), *(f"e_{c}" for c in coords), *(f"de_{c}" for c in coords)]:
        parser.parse(notation.tex(nm, coords))
    assert notation.plain("dtheta", coords) == "θ\u0307" and notation.plain("e_Phi", coords) == "ē_Φ"
    assert notation.html_symbol("e_theta", coords) == "<i>ē</i><sub><i>θ</i></sub>"


def test_axis_labels_carry_the_units():
    u = UnitTable.for_plant(["theta", "s"], {"theta": "rad", "s": "m"})
    assert notation.axis_label("dtheta", u, ["theta", "s"]) == r"$\dot{\theta}$ [rad/s]"
    assert notation.axis_label("e_s", u, ["theta", "s"]) == r"$\bar{e}_{s}$ [m]"
    assert notation.axis_label("theta", UnitTable.for_plant(["theta", "s"], None), ["theta", "s"]) == r"$\theta$"


# ------------------------------------------------------------------------------------------ layout
def _inside(bb, outer, tol=1.0) -> bool:
    return bb.x0 >= outer.x0 - tol and bb.y0 >= outer.y0 - tol and bb.x1 <= outer.x1 + tol and bb.y1 <= outer.y1 + tol


def _visible_tick_labels(ax, axis, r):
    ab = ax.get_window_extent(r)
    out = []
    for t in axis.get_ticklabels():
        if not (t.get_visible() and t.get_text()):
            continue
        bb = t.get_window_extent(r)
        c = (bb.x0 + bb.x1) / 2 if axis is ax.xaxis else (bb.y0 + bb.y1) / 2
        lo, hi = (ab.x0, ab.x1) if axis is ax.xaxis else (ab.y0, ab.y1)
        if lo - 1 <= c <= hi + 1:
            out.append(bb)
    return out


def assert_clean_layout(fig) -> None:
    """Every text inside the figure, no two tick labels of an axis overlapping, legends off the axes."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    fb = fig.bbox
    for ax in fig.axes:
        texts = [ax.title, ax.xaxis.label, ax.yaxis.label, ax.xaxis.get_offset_text(), ax.yaxis.get_offset_text()]
        for t in texts:
            if t.get_visible() and t.get_text():
                assert _inside(t.get_window_extent(r), fb), f"clipped: {t.get_text()!r}"
        assert ax.get_title() and ax.get_xlabel() and ax.get_ylabel()
        for axis in (ax.xaxis, ax.yaxis):
            boxes = _visible_tick_labels(ax, axis, r)
            assert len(boxes) >= 2
            for a, b in itertools.combinations(boxes, 2):
                assert not a.overlaps(b), f"tick labels overlap on {ax.get_title()!r}"
            for bb in boxes:
                assert _inside(bb, fb)
        for lg in fig.legends:
            lb = lg.get_window_extent(r)
            assert _inside(lb, fb), "legend clipped"
            assert not lb.overlaps(ax.get_window_extent(r)), f"legend on the data of {ax.get_title()!r}"
    assert fig.legends and all(t.get_text() for lg in fig.legends for t in lg.get_texts())
    assert not any(ax.get_legend() for ax in fig.axes)     # no legend inside the axes


@pytest.fixture(scope="module")
def paper_run(cartpole_certified):
    return simulation.run_scenario(cartpole_certified, PAPER.scenario())


def _built(traj, ctrl, **kw):
    built = figures.build_figures(traj, ctrl, **kw)
    return built


def test_paper_run_figures_are_clean_and_explain_every_mark(cartpole_certified, paper_run):
    built = _built(paper_run, cartpole_certified)
    try:
        for b in built:
            assert_clean_layout(b.fig)
            legend = " ".join(t.get_text() for lg in b.fig.legends for t in lg.get_texts())
            ax = b.fig.axes[0]
            dotted = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
            dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
            if b.stem.startswith(("state_", "input_", "lyapunov")):
                assert "disturbance switched on / off (t = 8, 8.3 s)" in legend and "disturbance" in b.caption
                assert len([ln for ln in dotted if ln.get_color() == "0.45"]) == 2
            if dashed:
                assert "Dashed" in b.caption
            # every drawn line with a style has a legend entry naming it
            labelled = {ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith("_")}
            assert labelled <= set(t.get_text() for lg in b.fig.legends for t in lg.get_texts())
    finally:
        for b in built:
            plotting.close(b)


def test_figures_use_the_plants_symbols_units_and_no_paper_wording(paper_run, cartpole_certified):
    by = {b.stem: b for b in _built(paper_run, cartpole_certified)}
    try:
        ax = by["state_dtheta"].fig.axes[0]
        assert ax.get_ylabel() == r"$\dot{\theta}$ [rad/s]" and ax.get_xlabel() == "t [s]"
        assert by["input_voltage"].fig.axes[0].get_ylabel() == "$v$ [V]"
        assert by["lyapunov"].fig.axes[0].get_ylabel() == r"$V = \bar{e}^TP\bar{e}$"
        ell = by["ellipsoid_e_theta_de_theta"].fig.axes[0]
        assert ell.get_xlabel() == r"$\bar{e}_{\theta}$ [rad]"
        assert ell.get_ylabel() == r"$\dot{\bar{e}}_{\theta}$ [rad/s]"
        for b in by.values():
            words = b.fig.axes[0].get_title() + b.caption
            assert "pole" not in words and "cart" not in words and "Fig." not in words
    finally:
        for b in by.values():
            plotting.close(b)
    paper = _built(paper_run, cartpole_certified, captions=PAPER.figure_captions)
    try:
        assert paper[0].stem == "fig2_pole_angle" and paper[0].fig.axes[0].get_title().startswith("Fig. 2: pole angle")
    finally:
        for b in paper:
            plotting.close(b)


def test_a_torque_plant_gets_force_units_per_actuator():
    ctrl = controller_for(plants.problem("furuta"))
    traj = simulation.run_scenario(ctrl, simulation.default_scenario(ctrl, t_final=2.0))
    by = {b.stem: b for b in _built(traj, ctrl)}
    try:
        ax = by["input_torque"].fig.axes[0]
        assert ax.get_ylabel() == r"$\tau$ [N·m]"
        assert any(r"$\tau_{\varphi}$" in t.get_text() for lg in by["input_torque"].fig.legends for t in lg.get_texts())
        assert by["state_alpha"].fig.axes[0].get_ylabel() == r"$\alpha$ [rad]"
        assert "ellipsoid_e_alpha_e_phi" in by
        for b in by.values():
            assert_clean_layout(b.fig)
    finally:
        for b in by.values():
            plotting.close(b)


def test_tiny_boxes_keep_ticks_apart():
    pr = plants.problem("cartpole")
    tiny = pr.replace(box={"e_theta": (-1e-3, 1e-3), "e_x": (-2e-3, 2e-3), "de_theta": (-0.01, 0.01),
                           "de_x": (-0.02, 0.02)}, spec={"x0": None, "outputs": ()})
    ctrl = controller_for(tiny)
    traj = simulation.run_scenario(ctrl, simulation.default_scenario(ctrl, t_final=2.0))
    built = _built(traj, ctrl)
    try:
        for b in built:
            assert_clean_layout(b.fig)
    finally:
        for b in built:
            plotting.close(b)


def test_an_uncertified_design_never_calls_its_ellipsoid_certified(cartpole_paper):
    traj = simulation.run_scenario(cartpole_paper, PAPER.scenario(), t_final=2.0)
    by = {b.stem: b for b in _built(traj, cartpole_paper)}
    try:
        for stem in ("lyapunov", "ellipsoid_e_theta_e_x"):
            legend = " ".join(t.get_text() for lg in by[stem].fig.legends for t in lg.get_texts())
            assert "NOT certified" in legend and "(certified)" not in legend
    finally:
        for b in by.values():
            plotting.close(b)


@pytest.mark.parametrize("opts,why", [({"sample_rate": 200.0}, "this run is sampled"),
                                      ({"actuator": "motor", "motor": MotorModel()}, "through the motor"),
                                      ({"e0": (-0.3, 0.3, 0.0, 0.0)}, "the start lies outside")])
def test_the_decay_bound_is_called_certified_only_for_runs_the_certificate_covers(cartpole_certified, opts, why):
    from dataclasses import replace

    scen = replace(simulation.default_scenario(cartpole_certified, t_final=1.0), **{k: v for k, v in opts.items()
                                                                                   if k == "e0"})
    traj = simulation.run_scenario(cartpole_certified, scen, **{k: v for k, v in opts.items() if k != "e0"})
    built = _built(traj, cartpole_certified)
    try:
        b = next(x for x in built if x.stem == "lyapunov")
        legend = " ".join(t.get_text() for lg in b.fig.legends for t in lg.get_texts())
        assert why in legend and "certified decay" not in legend
        assert_clean_layout(b.fig)
    finally:
        for x in built:
            plotting.close(x)


def test_region_plot_states_its_measure(cartpole_certified):
    reg = stabilized_region(cartpole_certified, grid=5, t_final=1.0, extent=2.0)
    b = region_figure(reg, cartpole_certified)
    try:
        assert_clean_layout(b.fig)
        title = b.fig.axes[0].get_title()
        assert "of a 5x5 grid over 2x the box converges" in title
        assert "other coordinates 0" in b.caption and "|ē(T)|∞ ≤ 0.001" in b.caption
        assert "5 x 5 grid over 2 x the box" in reg.measure()
        assert b.stem == "region_e_theta_e_x"
    finally:
        plotting.close(b)


@pytest.mark.parametrize("fmt,magic", [("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_three_formats_render_and_svg_is_reproducible(paper_run, cartpole_certified, fmt, magic):
    built = _built(paper_run, cartpole_certified)
    for other in built[:5] + built[6:]:
        plotting.close(other)
    b = built[5]
    try:
        one = plotting.render(b.fig, fmt)
        assert one.startswith(magic)
        if fmt == "svg":
            assert plotting.render(b.fig, fmt) == one and b"<dc:date>" not in one
            assert b"<text" not in one          # text drawn as paths: no fonts needed to view it
    finally:
        plotting.close(b)
    with pytest.raises(ValueError, match="use one of png, svg, pdf"):
        plotting.check_format("jpg")


def test_figure_names_are_known_before_the_run(paper_run, cartpole_certified, tmp_path):
    names = figures.figure_names(cartpole_certified, "svg", voltage=True)
    paths = figures.paper_figures(paper_run, cartpole_certified, tmp_path, fmt="svg")
    assert [p.name for p in paths] == names and len(set(names)) == len(names)
    assert np.all([p.read_bytes().startswith(b"<?xml") for p in paths])


def test_the_slice_lies_on_its_level_and_inside_the_projection():
    """The dotted slice of {e'Pe <= 1}: its points have e'Pe = 1 with the other coordinates 0, and lie inside
    the drawn projection (issue 28: a start that looks inside the projection may be far outside the set)."""
    from lmict.symbolic.evaluate.figures import ellipse_points

    rng = np.random.default_rng(5)
    A = rng.standard_normal((4, 4))
    P = A @ A.T + 0.1 * np.eye(4)
    for plane in ((0, 1), (1, 3)):
        sx, sy = ellipse_points(P, plane, slice_=True)
        Y = np.vstack([sx, sy]).T
        e = np.zeros((len(Y), 4))
        e[:, list(plane)] = Y
        assert np.allclose(np.einsum("ki,ij,kj->k", e, P, e), 1.0)
        S = np.linalg.inv(P)[np.ix_(list(plane), list(plane))]
        assert np.all(np.einsum("ki,ij,kj->k", Y, np.linalg.inv(S), Y) <= 1 + 1e-9)


def test_the_default_start_is_far_out_on_the_longest_axis():
    """Without an x0 the start is at V = 0.81 on the longest axis of the ellipsoid: in every plane it reaches the
    largest possible fraction of the projection along that direction (issue 28: a start on a coordinate axis
    looked central)."""
    from dataclasses import replace

    ctrl = controller_for(plants.problem("acrobot"))
    d = replace(ctrl.design, spec=replace(ctrl.design.spec, x0=None))
    c2 = type(ctrl)(d)
    e0 = np.asarray(simulation.default_scenario(c2).e0)
    P = np.asarray(d.P)
    assert abs(e0 @ P @ e0 - 0.81) < 1e-9
    w = np.linalg.eigvalsh(P)
    assert abs(np.linalg.norm(e0) - 0.9 / np.sqrt(w[0])) < 1e-9 * np.linalg.norm(e0)   # the longest semi-axis


def test_the_time_axis_is_sized_to_the_transient():
    ctrl = controller_for(plants.problem("cartpole"))
    traj = simulation.run_scenario(ctrl, simulation.Scenario(e0=(0.05, 0, 0, 0), t_final=12.0))
    fig, ax = plotting.new_figure((4, 3))
    ax.plot(traj.t, traj.V)
    figures.fit_time_axis(ax, traj)
    lo, hi = ax.get_xlim()
    k = int(np.flatnonzero(traj.V <= 1e-6 * traj.V[0])[0])
    assert lo == traj.t[0] and hi == pytest.approx(1.5 * traj.t[k]) and hi < 12.0
    plotting.close(plotting.Built("", fig, "", ""))
