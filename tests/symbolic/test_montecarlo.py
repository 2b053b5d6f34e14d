"""Monte-Carlo check of the certificate: certified design has no violation, paper design is reported."""

from __future__ import annotations

import numpy as np
import pytest

from lmict.symbolic import controller_for, plants
from lmict.symbolic.base.output import OutputDir
from lmict.symbolic.evaluate import montecarlo as mc
from lmict.symbolic.evaluate import region


@pytest.fixture(scope="module")
def ctrl():
    return controller_for(plants.problem("cartpole"))


@pytest.fixture(scope="module")
def paper_ctrl():
    return controller_for(plants.problem("cartpole", "paper"))


def test_sample_ellipsoid_inside_and_on_boundary(ctrl):
    P = ctrl.design.P
    E, on = mc.sample_ellipsoid(P, 500, np.random.default_rng(0), boundary_fraction=0.4)
    V = np.einsum("ki,ij,kj->k", E, P, E)
    assert on.sum() == 200
    np.testing.assert_allclose(V[on], 1 - 1e-9, rtol=1e-12)
    assert np.all(V[~on] < 1.0)
    # uniform in the ellipsoid: the level V = r^2 with r^4 ~ U, so P(V <= 1/4) = (1/2)^4
    assert abs(np.mean(V[~on] <= 0.25) - 1 / 16) < 0.05
    with pytest.raises(ValueError):
        mc.sample_ellipsoid(P, 10, np.random.default_rng(0), boundary_fraction=1.5)


def test_certified_design_has_no_violation(ctrl):
    rep = mc.monte_carlo(ctrl, n=240, t_final=4.0, seed=1)
    assert rep.certified
    assert rep.n == 240 and rep.n_boundary == 120
    assert rep.n_violations == 0, str(rep)
    assert all(v == 240 for v in rep.counts.values())
    assert rep.worst["max_tau"] <= 20.0
    assert rep.worst["max_output"] <= 1.0
    assert rep.worst["decay_ratio"] <= 1.0 + 1e-6 and rep.worst["monotone_ratio"] <= 1.0 + 1e-6
    assert rep.worst["status_steps"] == 0
    d = rep.to_dict()
    assert d["n_violations"] == 0 and d["violations"] == []
    assert "violations: 0" in str(rep)


def test_paper_design_violations_are_reported_consistently(paper_ctrl):
    rep = mc.monte_carlo(paper_ctrl, n=200, t_final=3.0, seed=2)
    assert not rep.certified
    d = rep.to_dict()
    assert d["n_violations"] == len(rep.violations) == len(d["violations"])
    # every trajectory failing a check is listed, with that check named, and no other is listed
    failing = {k: rep.n - c for k, c in rep.counts.items()}
    listed = {v.index for v in rep.violations}
    assert len(listed) == rep.n_violations
    assert max(failing.values()) <= rep.n_violations <= sum(failing.values())
    tau_listed = [v for v in rep.violations if "|tau| > tau_max" in v.kinds]
    assert len(tau_listed) == failing["tau"]
    assert all(v.max_tau > 20.0 for v in tau_listed)
    status_listed = [v for v in rep.violations if "status != 0" in v.kinds]
    assert len(status_listed) == failing["status"]
    assert all(v.status_steps > 0 for v in status_listed)
    P = paper_ctrl.design.P
    for v in rep.violations:
        e0 = np.asarray(v.e0)
        assert e0 @ P @ e0 <= 1.0 + 1e-9
        assert e0 @ P @ e0 == pytest.approx(v.V0, rel=1e-9)
    # the paper's problem is not certified and the check does find it out: its ellipsoid leaves the box
    # where the polytope holds and |u| <= 21.6 allows more than 20 N (README: 672 of 1000 at 5 s)
    assert rep.n_violations > 0 and failing["tau"] > 0 and failing["status"] > 0
    assert f"violations: {rep.n_violations}" in str(rep)


def test_numpy_batched_law_agrees_with_casadi_law(ctrl):
    """The pluggable batched law path (e.g. generated C) gives the same result as the mapped CasADi law."""
    def law(X):
        return ctrl.evaluate(X)["tau"]

    a = mc.monte_carlo(ctrl, n=20, t_final=1.0, seed=4)
    b = mc.monte_carlo(ctrl, n=20, t_final=1.0, seed=4, law=law)
    assert a.worst["max_tau"] == pytest.approx(b.worst["max_tau"], rel=1e-9)
    assert a.worst["final_norm"] == pytest.approx(b.worst["final_norm"], rel=1e-6, abs=1e-12)


def test_stabilized_region_contains_the_certified_ellipsoid(ctrl, tmp_path):
    reg = region.stabilized_region(ctrl, grid=9, plane=(0, 1), t_final=4.0)
    assert reg.converged.shape == (9, 9)
    assert np.all(reg.converged[reg.in_ellipsoid])
    assert reg.in_ellipsoid.any()
    p = region.plot_region(reg, ctrl, OutputDir(tmp_path))
    assert p.stat().st_size > 5000
    with pytest.raises(ValueError):
        region.stabilized_region(ctrl, grid=3, plane=(1, 1))
