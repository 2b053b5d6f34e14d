"""The largest certified region, ``--objective volume`` (issue 27): the box searched on the certificate.

Tested: the rigorous volume bound against 60-digit mpmath; a short search on the cart-pole (a budget of 7
designs) improves on the start box, keeps the rail bound and the limits, rejects a box where tau_max cannot
hold the offset by that error, is deterministic, and its design is certified, saved with its volume and
re-loaded; its boundary Monte Carlo on the true plant is clean; the log-det solves that used to stop with
clarabel's InsufficientProgress on acrobot boxes are solved (or blended with the feasibility point, re-checked
exactly); bad input is refused by name.  The full searches (CLI defaults) are measured in
bench/bench_volume.py, not here.
"""

from __future__ import annotations

import math
from dataclasses import replace

import mpmath as mp
import numpy as np
import pytest

from lmict.symbolic import Controller, plants
from lmict.symbolic.design import regionsearch as rs
from lmict.symbolic.design.lmis import ConstraintGroup
from lmict.symbolic.design.synthesis import synthesize
from lmict.symbolic.errors import BoxError, DesignSpecError, VerificationError
from lmict.symbolic.files.designfile import load_design
from lmict.symbolic.files.savefile import design_to_dict
from lmict.symbolic.pipeline import polytope_of
from lmict.symbolic.problem.definition import DesignProblem


def _cartpole(**spec):
    pr = plants.problem("cartpole")
    return pr.replace(spec={"alpha": 0.05, "tau_max": (20.0,), **spec})


@pytest.fixture(scope="module")
def search():
    return rs.largest_region(_cartpole(), candidates=7, steps=(1.0,))


def _mp_volume(P: np.ndarray) -> mp.mpf:
    with mp.workdps(60):
        M = mp.matrix([[mp.mpf(float(v)) for v in row] for row in P])
        d = P.shape[0]
        return mp.pi ** (mp.mpf(d) / 2) / mp.gamma(mp.mpf(d) / 2 + 1) / mp.sqrt(mp.det(M))


@pytest.mark.parametrize("d", [2, 3, 4, 6])
def test_volume_is_a_tight_lower_bound(d):
    rng = np.random.default_rng(d)
    A = rng.normal(size=(d, d))
    X = A @ A.T + 0.1 * np.eye(d)
    P = np.linalg.inv(X)
    v = rs.region_volume(P, X)
    true_inner = _mp_volume(P)
    with mp.workdps(60):
        Mx = mp.matrix([[mp.mpf(float(t)) for t in row] for row in 0.5 * (X + X.T)])
        true_region = mp.pi ** (mp.mpf(d) / 2) / mp.gamma(mp.mpf(d) / 2 + 1) * mp.sqrt(mp.det(Mx))
        assert mp.mpf(v.inner) <= true_inner <= mp.mpf(v.inner) * (1 + mp.mpf(1e-14))
        assert mp.mpf(v.region) <= true_region <= mp.mpf(v.region) * (1 + mp.mpf(1e-14))


def test_volume_refuses_a_singular_matrix():
    with pytest.raises(VerificationError, match="no ellipsoid"):
        rs.region_volume(np.zeros((4, 4)), np.eye(4))


def test_search_improves_on_the_start_and_is_certified(search):
    start = search.candidates[0]
    assert start.certified and start.box == tuple((k, *v) for k, v in _cartpole().box.items())
    d = search.design
    assert d.certificate.certified and d.spec.objective == "volume"
    assert search.volume.inner > start.volume * (1 + rs.GAIN)
    assert search.best.certified and search.best.volume == search.volume.inner     # the box is the design's
    assert dict(zip(d.polytope.sector.box.names, zip(d.polytope.sector.box.lower, d.polytope.sector.box.upper,
                                                      strict=True), strict=True)) == search.box
    # the volume reported is that of the design's own P (60 digits), and P's ellipsoid lies in the box found
    assert mp.mpf(search.volume.inner) <= _mp_volume(d.P) <= mp.mpf(search.volume.inner) * (1 + mp.mpf(1e-14))
    Pinv = np.linalg.inv(d.P)
    for k, (name, (lo, hi)) in enumerate(search.box.items()):
        assert math.sqrt(Pinv[k, k]) <= min(-lo, hi) * (1 + 1e-12), name
    assert math.sqrt(d.X[1, 1]) <= 0.4 * (1 + 1e-12)          # the rail |e_x| <= 0.4 is kept (an output bound)
    assert any("volume search" in n for n in d.notes)


def test_a_box_where_the_model_is_not_valid_is_rejected_by_its_error():
    """Past |e_theta| = pi/2 the cart-pole's M22 is singular: the candidate fails by that named error."""
    pr = _cartpole().replace(spec={"objective": "volume", "torque_claim": "lmi"})
    cand, design = rs.evaluate(pr, {**pr.box, "e_theta": (-1.6, 1.6)})
    assert not cand.certified and design is None and cand.reason.startswith("CouplingSingularError")


def test_the_search_proves_the_torque_by_lmis(search):
    d = search.design
    assert d.spec.torque_claim == "lmi" and d.mu is None and d.certificate.input_limit_guaranteed
    assert any(c.group == ConstraintGroup.INPUT for c in d.certificate.checks)


def test_search_is_deterministic(search):
    again = rs.largest_region(_cartpole(), candidates=2, steps=(1.0,))
    assert again.candidates == search.candidates[:2]


def test_limits_hold_for_every_candidate():
    res = rs.largest_region(_cartpole(), {"e_theta": 0.3}, candidates=2, steps=(1.0,))
    assert all(hi <= 0.3 and lo >= -0.3 for c in res.candidates for k, lo, hi in c.box if k == "e_theta")
    assert res.box["e_theta"] == (-0.3, 0.3)


def test_design_file_reports_the_volume_and_reloads(search):
    d = search.design
    saved = design_to_dict(d, "cartpole")
    reg = saved["certified_region"]
    assert reg["inner_ellipsoid_volume_lower_bound"] == search.volume.inner
    assert len(reg["search"]["candidates"]) == len(search.candidates)
    back = load_design(saved, plants.get("cartpole"))
    assert back.certificate.certified and np.array_equal(back.P, d.P)
    assert design_to_dict(back, "cartpole")["certified_region"]["inner_ellipsoid_volume_lower_bound"] == \
        search.volume.inner


def test_boundary_monte_carlo_is_clean(search):
    from lmict.codegen.montecarlo import monte_carlo

    rep = monte_carlo(Controller(search.design), n=200, t_final=3.0, boundary_fraction=1.0)
    assert rep.n_boundary == 200 and not rep.violations, str(rep)


def test_no_box_or_a_bad_limit_is_refused_by_name():
    pr = _cartpole()
    with pytest.raises(BoxError, match="starts from a box"):
        rs.largest_region(pr.replace(box={}))
    with pytest.raises(BoxError, match="not an error coordinate"):
        DesignProblem(pr.plant, pr.split, pr.box, pr.spec, box_limits={"e_nope": 1.0})
    with pytest.raises(DesignSpecError, match="above the mu"):          # the problem's own error, not a box's
        rs.largest_region(_cartpole(mu=1e6))
    with pytest.raises(BoxError, match="no interval"):
        rs.largest_region(pr.replace(box={**pr.box, "e_theta": (0.0, 0.2)}), {"e_theta": (-0.1, 0.0)})
    # limits that nothing searches are refused, not ignored
    from lmict.symbolic.pipeline import solve

    with pytest.raises(DesignSpecError, match="with objective 'feasibility' nothing searches it"):
        solve(pr.replace(spec={"objective": "feasibility"}, box_limits={"e_theta": 0.5}))


def test_logdet_solves_where_clarabel_stopped_short():
    """The acrobot box on which clarabel's log-det solve ended with InsufficientProgress (the design then fell
    back to the feasibility point): solved now, certified, larger than the feasibility solution."""
    pr = plants.problem("acrobot").replace(
        box={"e_theta1": (-0.35, 0.35), "e_theta2": (-0.3, 0.3), "de_theta1": (-2.0, 2.0),
             "de_theta2": (-4.0, 4.0)}, spec={"alpha": 0.05, "objective": "logdet"})
    poly = polytope_of(pr)
    d = synthesize(poly, pr.spec)
    assert d.certificate.certified
    assert not any("could not be solved" in n or "fail the exact re-check" in n for n in d.notes), d.notes
    f = synthesize(poly, replace(pr.spec, objective="feasibility"))
    assert rs.region_volume(d.P, d.X).inner > rs.region_volume(f.P, f.X).inner
