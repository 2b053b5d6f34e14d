"""Stage 4: the LMI design, its verification and its certificate, checked by independent means."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from lmict.symbolic import controller_for, plants
from lmict.symbolic.design.certificate import certified_mu, verify
from lmict.symbolic.design.lmis import ConstraintGroup
from lmict.symbolic.design.synthesis import synthesize
from lmict.symbolic.errors import DesignFileError, InfeasibleDesignError
from lmict.symbolic.files.designfile import load_controller, load_design
from lmict.symbolic.files.savefile import design_to_dict
from lmict.symbolic.library.paper import PAPER
from lmict.symbolic.pipeline import polytope_of
from lmict.symbolic.problem.spec import DesignSpec, OutputSpec

PAPER_MU = PAPER.mu
CARTPOLE = plants.problem("cartpole")
G = ConstraintGroup


def test_paper_mode_is_feasible_verified_and_flags_the_papers_gaps(cartpole_paper):
    c = cartpole_paper.design.certificate
    assert c.verified and c.lmi_max_eig < 0
    assert not c.ellipsoid_in_box
    assert not c.input_limit_guaranteed
    assert not c.certified
    assert any("NOT guaranteed" in n for n in c.notes)
    # the ellipsoid really leaves |e1| <= 0.2: sqrt(X_11) is its extent along e1
    assert np.sqrt(cartpole_paper.design.X[0, 0]) > 0.2


def test_papers_printed_P_and_F_satisfy_the_paper_mode_lmis(paper_values, cartpole_paper):
    P = np.array(paper_values["P_printed"])
    F = [np.array([f]) for f in paper_values["F_printed"]]
    poly = cartpole_paper.polytope
    spec = cartpole_paper.design.spec
    checks = verify(poly, spec, np.linalg.inv(P), F, (PAPER_MU,), [])
    assert all(ch.ok for ch in checks), [ch for ch in checks if not ch.ok]
    groups = {ch.group for ch in checks}
    assert {G.STABILITY, G.INPUT, G.INITIAL, G.OUTPUT} <= groups
    assert sum(ch.group == G.STABILITY for ch in checks) == 16      # Tuan, all i, j


def test_certified_mode_holds_every_claim(cartpole_certified):
    d = cartpole_certified.design
    c = d.certificate
    assert c.verified and c.ellipsoid_in_box and c.input_limit_guaranteed and c.certified
    assert c.x0_level is not None and c.x0_level < 1
    assert all(ch.ok for ch in c.checks)
    # eigenvalue re-check done here independently, every Tuan pair (12) with the decay rate
    X, alpha = d.X, d.spec.alpha
    r = d.polytope.r
    M = [F @ X for F in d.F]

    def gam(i, j):
        G = d.polytope.A[i] @ X + d.polytope.B[i] @ M[j]
        return G + G.T + 2 * alpha * X

    worst = max(np.linalg.eigvalsh(2 / (r - 1) * gam(i, i) + gam(i, j) + gam(j, i)).max()
                for i in range(r) for j in range(r))
    assert worst < 0
    assert np.linalg.eigvalsh(d.P).min() > 0


def test_certified_mu_implies_the_torque_limit(cartpole_certified):
    """|u| <= mu gives |tau| <= 20 N at 2e5 random box states, extremes of u included."""
    d = cartpole_certified.design
    mu = d.mu[0]
    # independently: mu can be at most (20 - max sampled |offset|) / max sampled |gain| (rigorous bounds are wider)
    inv0 = d.polytope.sector.inversion
    E0 = d.polytope.sector.box.sample(np.random.default_rng(7), 100_000)
    X0 = inv0.x_of_e(E0)
    G0 = np.abs(np.array(inv0.functions["gain"].map(len(E0))(X0.T), dtype=float)).max()
    O0 = np.abs(np.array(inv0.functions["offset"].map(len(E0))(X0.T), dtype=float)).max()
    assert 0.99 * (20 - O0) / G0 <= mu <= (20 - O0) / G0
    inv = d.polytope.sector.inversion
    rng = np.random.default_rng(0)
    E = d.polytope.sector.box.sample(rng, 200_000)
    X = inv.x_of_e(E)
    U = np.where(rng.random(E.shape[0]) < 0.5, -mu, mu)[None, :]
    T = np.array(inv.functions["tau"].map(E.shape[0])(X.T, U), dtype=float).ravel()
    assert np.abs(T).max() <= 20.0
    # the paper's mu does not: some box state needs more than 20 N for |u| = 21.6009
    Tp = np.array(inv.functions["tau"].map(E.shape[0])(X.T, U / mu * PAPER_MU), dtype=float).ravel()
    assert np.abs(Tp).max() > 20.0


def test_ellipsoid_lies_in_the_box(cartpole_certified):
    d = cartpole_certified.design
    box = d.polytope.sector.box
    rng = np.random.default_rng(1)
    # boundary points of {e' P e = 1}: e = L^-T v / |v| with P = L L'
    L = np.linalg.cholesky(d.P)
    V = rng.standard_normal((50_000, 4))
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    E = np.linalg.solve(L.T, V.T).T
    assert np.allclose(np.einsum("ki,ij,kj->k", E, d.P, E), 1.0)
    assert box.contains(E).all()


def test_verification_catches_a_wrong_solution(cartpole_certified):
    d = cartpole_certified.design
    bad_F = [F * 0.2 for F in d.F]
    checks = verify(d.polytope, d.spec, d.X, bad_F, d.mu, d.polytope.sector.box.half_widths())
    assert not all(ch.ok for ch in checks)
    assert any(not ch.ok for ch in checks if ch.group == G.STABILITY)
    # a larger ellipsoid (X scaled up) keeps (12) but leaves the box: exactly the box group must fail
    checks = verify(d.polytope, d.spec, 4.0 * d.X, d.F, d.mu, d.polytope.sector.box.half_widths())
    failed = {ch.group for ch in checks if not ch.ok}
    assert G.IN_BOX in failed and G.STABILITY not in failed
    # a symmetric perturbation along the slowest closed-loop direction breaks the stability LMIs
    w, V = np.linalg.eigh(d.X)
    bad = d.X - 0.999 * w[0] * np.outer(V[:, 0], V[:, 0]) + 5.0 * w[-1] * np.outer(V[:, 1], V[:, 1])
    checks = verify(d.polytope, d.spec, bad, d.F, d.mu, d.polytope.sector.box.half_widths())
    assert not all(ch.ok for ch in checks)


def test_infeasible_design_names_the_group():
    poly = polytope_of(CARTPOLE)
    spec = replace(CARTPOLE.spec, alpha=25.0)
    with pytest.raises(InfeasibleDesignError, match="decay rate"):
        synthesize(poly, spec)


def test_tau_max_below_offset_is_a_clear_error():
    poly = polytope_of(CARTPOLE)
    with pytest.raises(InfeasibleDesignError, match="cannot even cover the offset"):
        certified_mu(poly, (3.0,))


@pytest.mark.parametrize("relaxation,objective", [("wang", "feasibility"), ("tuan", "logdet"),
                                                  ("tuan", "trace"), ("tuan", "gains")])
def test_relaxations_and_objectives(relaxation, objective):
    poly = polytope_of(CARTPOLE)
    spec = replace(CARTPOLE.spec, relaxation=relaxation, objective=objective)
    d = synthesize(poly, spec)
    assert d.certificate.certified
    if relaxation == "wang":
        assert sum(ch.group == G.STABILITY for ch in d.certificate.checks) == 4 + 6


def test_logdet_gives_a_larger_certified_region():
    poly = polytope_of(CARTPOLE)
    base = CARTPOLE.spec
    d0 = synthesize(poly, base)
    d1 = synthesize(poly, replace(base, objective="logdet"))
    assert np.linalg.slogdet(d1.X)[1] > np.linalg.slogdet(d0.X)[1]


def test_lyapunov_decrease_on_the_true_error_dynamics(cartpole_certified):
    """Inside the certified ellipsoid, d/dt (e'Pe) <= -2 alpha e'Pe for the TRUE system (10) with the PDC u."""
    ctrl = cartpole_certified
    d = ctrl.design
    inv = ctrl.inversion
    rng = np.random.default_rng(3)
    L = np.linalg.cholesky(d.P)
    V = rng.standard_normal((20_000, 4))
    V *= (rng.random((20_000, 1)) ** 0.25) / np.linalg.norm(V, axis=1, keepdims=True)
    E = np.linalg.solve(L.T, V.T).T
    X = inv.x_of_e(E)
    U = ctrl.evaluate(X)["u"]
    Ed = np.array(inv.functions["ebar_dot"].map(E.shape[0])(E.T, U.T), dtype=float).T
    Vv = np.einsum("ki,ij,kj->k", E, d.P, E)
    Vdot = 2 * np.einsum("ki,ij,kj->k", E, d.P, Ed)
    assert (Vdot <= -2 * d.spec.alpha * Vv + 1e-12).all()


def test_design_json_round_trip(tmp_path, cartpole_certified):
    from lmict.symbolic.files.savefile import save_design

    path = save_design(cartpole_certified.design, tmp_path / "d.json")
    c2 = load_controller(path, plants.cartpole())
    assert np.array_equal(c2.design.P, cartpole_certified.design.P)
    assert all(np.array_equal(a, b) for a, b in zip(c2.design.F, cartpole_certified.design.F, strict=True))
    assert c2.design.certificate.certified
    x = np.random.default_rng(0).uniform(-0.1, 0.1, (50, 4))
    assert np.array_equal(c2.evaluate(x)["tau"], cartpole_certified.evaluate(x)["tau"])
    d = json.loads(path.read_text())
    for key in ("mode", "alpha", "mu", "tau_max", "P", "F", "x0", "outputs", "certificate", "nonlinearities",
                "vertices", "state_order", "input_map"):
        assert key in d
    for key in ("verified", "lmi_max_eig", "ellipsoid_in_box", "input_limit_guaranteed", "x0_level"):
        assert key in d["certificate"]


def test_tampered_design_file_is_refused(tmp_path, cartpole_certified):
    d = design_to_dict(cartpole_certified.design)
    d["vertices"][0]["A"][3][0] += 0.5
    with pytest.raises(DesignFileError, match="vertex 1 differs"):
        load_design(d, plants.cartpole())
    d = design_to_dict(cartpole_certified.design)
    d["mu"] = [30.0]
    with pytest.raises(DesignFileError, match="exceeds the certified"):
        load_design(d, plants.cartpole())
    with pytest.raises(DesignFileError, match="another model"):
        load_design({"format": "lmict-design/2", "plant": {"ref": "cartpole"}}, plants.cartpole())
    d = design_to_dict(cartpole_certified.design)
    del d["split"]
    with pytest.raises(DesignFileError, match="malformed"):
        load_design(d, plants.cartpole())
    with pytest.raises(DesignFileError, match="another model"):
        load_design(design_to_dict(cartpole_certified.design), plants.cartpole().with_params(m_p=0.25))
    bad = tmp_path / "x.json"
    bad.write_text("{not json")
    with pytest.raises(DesignFileError, match="not a valid design file"):
        load_design(bad, plants.cartpole())
    # a tampered gain fails verification and is reported as NOT certified
    d = design_to_dict(cartpole_certified.design)
    d["F"][0] = [[0.0, 0.0, 0.0, 0.0]]
    assert not load_design(d, plants.cartpole()).certificate.certified


def test_controller_law_matches_its_definition(cartpole_certified):
    ctrl = cartpole_certified
    inv = ctrl.inversion
    rng = np.random.default_rng(9)
    E = ctrl.sector.box.sample(rng, 500)
    X = inv.x_of_e(E)
    out = ctrl.evaluate(X)
    H = ctrl.polytope.memberships(E)
    U = np.einsum("kr,rij,kj->ki", H, np.stack(ctrl.design.F), E)
    assert np.allclose(out["u"], U, rtol=1e-13, atol=1e-12)
    T = np.array(inv.functions["tau"].map(500)(X.T, U.T), dtype=float).T
    assert np.allclose(out["tau"], T, rtol=1e-13, atol=1e-12)
    # status: 0 inside the certified ellipsoid, bits outside
    in_box, in_ell = ctrl.inside(X)
    assert ((out["status"] == 0) == (in_box & in_ell)).all()
    x_out = inv.x_of_e(np.array([0.3, 0, 0, 0]))            # e_theta above the box: bit 1
    st = ctrl.evaluate(x_out)["status"]
    assert st & 0b10 and st & (1 << ctrl.ellipsoid_bit)
    nan = ctrl.evaluate(np.array([np.nan, 0, 0, 0]))
    assert nan["status"] == -1 and nan["tau"][0] == 0.0


def test_spec_validation():
    from lmict.symbolic.errors import DesignSpecError

    for bad in (dict(mu=-100.0), dict(mu=0.0), dict(mu=float("nan")), dict(x0=(float("nan"), 0, 0, 0)),
                dict(tau_max=()), dict(alpha=float("inf")), dict(alpha=1e308), dict(tau_max=(1e308,)),
                dict(x0="0,0,0,0"), dict(margin=0.0)):
        with pytest.raises(DesignSpecError):
            DesignSpec(**bad)
    for C, bound in ((((0, 1, 0, 0),), float("inf")), (((0, 0, 0, 0),), 1.0), (((0, 1), (1, 0, 0)), 1.0),
                     ((), 1.0), ("abc", 1.0), (((0, float("nan")),), 1.0)):
        with pytest.raises(DesignSpecError):
            OutputSpec(C, bound)
    with pytest.raises(DesignSpecError, match="1 or one per actuator"):
        DesignSpec(tau_max=(20.0, 20.0)).tau_limits(1)
    with pytest.raises(ValueError, match="mode"):
        DesignSpec(mode="fast")
    with pytest.raises(ValueError, match="alpha"):
        DesignSpec(alpha=-1)
    with pytest.raises(ValueError, match="tau_max"):
        DesignSpec(tau_max=(0.0,))
    with pytest.raises(ValueError, match="output bound"):
        OutputSpec(((0, 1, 0, 0),), -1.0)


def test_asymmetric_box_confines_the_ellipsoid_to_the_nearer_face():
    """A bound -0.3 <= e_x <= 0.05 confines the (symmetric) certified ellipsoid to |e_x| <= 0.05."""
    pr = CARTPOLE.replace(box={**CARTPOLE.box, "e_x": (-0.3, 0.05)}, spec={"outputs": (), "x0": None})
    d = synthesize(polytope_of(pr), pr.spec)
    assert d.certificate.certified
    assert np.sqrt(d.X[1, 1]) <= 0.05


def test_negative_mu_in_a_design_file_is_refused(cartpole_certified):
    d = design_to_dict(cartpole_certified.design)
    d["mu"] = [-100.0]
    with pytest.raises(DesignFileError, match="positive"):
        load_design(d, plants.cartpole())


@pytest.mark.parametrize("name", ["acrobot", "pendubot", "furuta", "reaction_wheel"])
def test_library_designs_hold_their_claims_on_the_true_system(name, claims_hold):
    """Each library plant's default design is certified, and the claims hold at sampled states of the
    ellipsoid on the TRUE error dynamics (10): V decays at 2 alpha, |tau| <= tau_max, ellipsoid in the box."""
    ctrl = controller_for(plants.problem(name))
    assert ctrl.design.certificate.certified, ctrl.design.certificate.notes
    claims_hold(ctrl, k=5000, seed=4)
