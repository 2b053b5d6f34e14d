"""Stage 5 simulation: the true plant in closed loop, the paper scenario, sampled data, motor, LQR."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmict.symbolic import PAPER, controller_for, plants
from lmict.symbolic.evaluate import baseline, figures, simulation
from lmict.symbolic.library.paper import MotorModel, motor_static_gain


@pytest.fixture(scope="module")
def ctrl():
    return controller_for(plants.problem("cartpole"))


def paper_scenario(ctrl, **kw):
    return simulation.run_scenario(ctrl, PAPER.scenario(), **kw)


@pytest.fixture(scope="module")
def scenario(ctrl):
    return paper_scenario(ctrl)


def test_dynamics_residual_along_trajectory(ctrl, scenario):
    """M(q) q'' + N(q, q') - E tau_applied ~ 0 with q'' from finite differences of the solver's dq."""
    t, r = simulation.dynamics_residual(ctrl.plant, scenario)
    assert t.size > 10000
    assert np.max(r) < 1e-6
    # the residual helper does detect a wrong model: inflate the pole mass
    wrong = ctrl.plant.with_params(m_p=0.25)
    _, r_wrong = simulation.dynamics_residual(wrong, scenario)
    assert np.max(r_wrong) > 1e-3


def test_paper_scenario_certified_design(ctrl, scenario):
    tr = scenario
    assert tr.x.shape == (15001, 4) and tr.v is not None
    x_at = {T: np.max(np.abs(tr.x[np.searchsorted(tr.t, T) - 1])) for T in (8.0, 15.0)}
    assert x_at[8.0] < 1e-3 and x_at[15.0] < 1e-3
    assert np.max(np.abs(tr.tau)) <= 20.0
    assert np.max(np.abs(tr.tau_applied[tr.t < 8.0])) <= 20.0
    assert np.max(np.abs(tr.x[:, 1])) <= 0.4
    # the interface: v = -tau/9.6 (no saturation active here), w added after the limiter
    np.testing.assert_allclose(tr.v[:, 0], -tr.tau[:, 0] / 9.6, rtol=1e-12, atol=1e-14)
    during = (tr.t >= 8.0) & (tr.t < 8.3)
    np.testing.assert_allclose(tr.tau_applied[during, 0], -9.6 * (tr.v[during, 0] + 5 / 6), rtol=1e-12)
    # without the disturbance the certified decay holds: V(t) <= V(0) e^{-2 alpha t}
    pre = tr.t < 8.0
    assert tr.V[0] <= 1.0
    assert np.all(tr.V[pre] <= tr.V[0] * np.exp(-2 * tr.t[pre]) * (1 + 1e-6) + 1e-14)
    d = tr.to_dict()
    assert len(d["t"]) == 15001 and len(d["x"][0]) == 4 and len(d["tau"][0]) == 1 and "v" in d


def test_sampled_data_matches_continuous(ctrl, scenario):
    ts = paper_scenario(ctrl, sample_rate=1000.0)
    assert ts.t.shape == scenario.t.shape
    np.testing.assert_allclose(ts.t, scenario.t, atol=1e-12)
    dq_scale = np.max(np.abs(scenario.x[:, 2:]))
    assert np.max(np.abs(ts.x[:, :2] - scenario.x[:, :2])) < 2e-3
    assert np.max(np.abs(ts.x[:, 2:] - scenario.x[:, 2:])) < 0.02 * dq_scale
    assert np.max(np.abs(ts.x[-1])) < 1e-3


def test_pluggable_law_and_saturation(ctrl):
    x0 = ctrl.inversion.x_of_e(np.array([-0.1, 0.1, 0.0, 0.0]))
    calls = []

    def law(x):
        calls.append(1)
        return 3.0 * ctrl.evaluate(x)["tau"]   # too aggressive: saturates

    tr = simulation.simulate(ctrl, x0, 0.2, law=law, actuator="ideal")
    assert calls
    np.testing.assert_allclose(tr.tau, 3.0 * ctrl.evaluate(tr.x)["tau"], rtol=1e-12)
    assert np.max(np.abs(tr.tau)) > 20.0
    assert np.max(np.abs(tr.tau_applied)) <= 20.0 + 1e-12
    with pytest.raises(simulation.SimulationError):
        simulation.simulate(ctrl, x0, 1.0, actuator="hydraulic")
    with pytest.raises(simulation.SimulationError, match="x0 must be 4"):
        simulation.simulate(ctrl, x0[:3], 1.0)


def test_motor_static_gain():
    g = motor_static_gain()
    assert math.isfinite(g.free_running) and math.isfinite(g.stall)
    # documented: free-running -600 Kt 9.6 / (R + Kb Kt / d_m), stalled -600 Kt 9.6 / R = 12 x (-9.6)
    assert g.free_running == pytest.approx(-30 * 9.6 / (2.5 + 0.05 * 0.05 / 1e-6), rel=1e-12)
    assert g.stall == pytest.approx(-115.2, rel=1e-12)
    assert g.stall / g.interface == pytest.approx(12.0)
    assert abs(g.free_running) < 9.6 < abs(g.stall)
    assert "N/V" in str(g)


def test_motor_actuator_runs(ctrl):
    x0 = ctrl.inversion.x_of_e(np.array([-0.01, 0.0, 0.0, 0.0]))
    tr = simulation.simulate(ctrl, x0, 0.05, actuator="motor", motor=MotorModel(), sample_rate=10000.0, substeps=2)
    assert tr.motor is not None and tr.motor.shape == (tr.t.size, 2)
    np.testing.assert_allclose(tr.tau_applied[:, 0], 30.0 * tr.motor[:, 1], rtol=1e-12)
    cart = MotorModel(coupling="cart", speed_ratio=10.0)
    tc = simulation.simulate(ctrl, x0, 0.02, actuator="motor", motor=cart, sample_rate=10000.0, substeps=2)
    assert tc.motor.shape == (tc.t.size, 1) and np.all(np.isfinite(tc.x))


def test_the_motor_actuator_needs_its_model_as_data(ctrl):
    """The simulation holds no motor of its own: the motor actuator without one is refused by name."""
    x0 = ctrl.inversion.x_of_e(np.array([-0.01, 0.0, 0.0, 0.0]))
    with pytest.raises(simulation.SimulationError, match="motor=.*MotorModel"):
        simulation.simulate(ctrl, x0, 0.01, actuator="motor", sample_rate=10000.0, substeps=2)


def test_lqr_baseline_stabilizes_paper_scenario(ctrl, scenario):
    b = baseline.lqr(ctrl, scenario=PAPER.scenario())
    assert np.all(b.closed_loop_poles.real < 0)
    tr = paper_scenario(ctrl, law=b.law)
    assert np.max(np.abs(tr.x[-1])) < 1e-3
    assert np.max(np.abs(tr.x[:, 0])) < 0.2
    m_pdc = baseline.scenario_metrics(scenario, ctrl)
    m_lqr = baseline.scenario_metrics(tr, ctrl)
    assert m_lqr["peak_tau"] == pytest.approx(m_pdc["peak_tau"], rel=0.05)   # R chosen to match
    assert math.isfinite(m_lqr["settling_time_s"]) and math.isfinite(m_lqr["recovery_time_s"])
    table = baseline.format_comparison({"rows": {"PDC": m_pdc, "LQR": m_lqr}, "lqr": {"R": b.R.tolist()},
                                        "n_region": 0, "region_t": 0.0, "region_scale": 0.0,
                                        "scenario": "paper"})
    assert "PDC" in table and "LQR" in table and "t = 8.3 s" in table


def test_paper_figures(ctrl, scenario, tmp_path):
    """The paper's numbering only when asked for with the paper's captions; by coordinate otherwise."""
    paths = figures.paper_figures(scenario, ctrl, tmp_path / "paper", captions=PAPER.figure_captions)
    names = {p.name for p in paths}
    for nm in ("fig2_pole_angle.png", "fig3_cart_position.png", "fig4_pole_angular_velocity.png",
               "fig5_cart_speed.png", "fig6_voltage.png", "lyapunov.png"):
        assert nm in names
    assert sum(nm.startswith("ellipsoid_") for nm in names) == 2
    assert all(p.stat().st_size > 5000 for p in paths)
    assert [p.name for p in paths] == figures.figure_names(ctrl, voltage=True, captions=PAPER.figure_captions)
    generic = [p.name for p in figures.paper_figures(scenario, ctrl, tmp_path / "generic", fmt="svg")]
    assert generic == ["state_theta.svg", "state_x.svg", "state_dtheta.svg", "state_dx.svg", "input_voltage.svg",
                       "lyapunov.svg", "ellipsoid_e_theta_e_x.svg", "ellipsoid_e_theta_de_theta.svg"]
    assert not any("pole" in n or "cart" in n or n.startswith("fig") for n in generic)


def test_ellipse_projection_is_the_shadow():
    """Every point of the ellipsoid projects inside the ellipse, and the ellipse's extremes are reached."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((4, 4))
    P = A @ A.T + 0.5 * np.eye(4)
    ex, ey = figures.ellipse_points(P, (0, 2))
    S = np.linalg.inv(P)[np.ix_([0, 2], [0, 2])]
    np.testing.assert_allclose(np.max(ex), math.sqrt(S[0, 0]), rtol=1e-4)
    from lmict.symbolic.evaluate.montecarlo import sample_ellipsoid
    E, _ = sample_ellipsoid(P, 2000, rng, boundary_fraction=1.0)
    Y = E[:, [0, 2]]
    assert np.all(np.einsum("ki,ij,kj->k", Y, np.linalg.inv(S), Y) <= 1.0 + 1e-9)


def test_a_run_that_ends_before_the_disturbance_has_no_disturbance_edges(ctrl):
    """The paper's pulse starts at 8 s: a 3 s run has no edges to draw and no recovery time, and compares."""
    tr = paper_scenario(ctrl, t_final=3.0)
    assert tr.breakpoints == ()
    m = baseline.scenario_metrics(tr, ctrl)
    assert math.isnan(m["recovery_time_s"]) and m["disturbance_end"] is None
    assert math.isfinite(m["settling_time_s"])
