"""Tracking (issue 15): the reference machinery and the certified tracking design of the cart-pole."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lmict.symbolic.errors import BoxError, FactorizationError, InfeasibleReferenceError, ProblemSizeError
from lmict.symbolic.library import plants
from lmict.symbolic.library.tracking import SUGGESTED_TRACKING
from lmict.symbolic.pipeline import design_tracking
from lmict.symbolic.sector.inversion import partial_inversion
from lmict.symbolic.tracking.design import TrackingController, TrackingProblem
from lmict.symbolic.tracking.reference import Reference, check_reference, plan_move
from lmict.symbolic.tracking.simulation import claims_at, ellipsoid_starts, simulate_tracking

#: the cart-pole's reference class: pole angle, its rate and acceleration, the cart's speed (friction)
RANGES = {"qd_theta": 0.1, "dqd_theta": 0.5, "ddqd_theta": 2.0, "dqd_x": 0.5}


@pytest.fixture(scope="module")
def cartpole():
    tp = TrackingProblem(plants.problem("cartpole"), RANGES)
    d = design_tracking(tp)
    return tp, d, TrackingController(d)


@pytest.fixture(scope="module")
def move(cartpole):
    """The README's move: the cart 0.3 m in 2 s and back, then 1 s at rest."""
    tp, *_ = cartpole
    inv = tp.inversion
    there = plan_move(inv, [0, 0, 0, 0], [0, 0.3, 0, 0], 2.0, ranges=tp.ranges, tau_max=[10.0])
    back = plan_move(inv, [0, 0.3, 0, 0], [0, 0, 0, 0], 2.0, ranges=tp.ranges, tau_max=[10.0])
    return there.then(back).hold(1.0)


def test_zero_reference_gives_the_stabilization_error_system(cartpole):
    """With rho = 0 the tracking error dynamics and torque are (9)-(10) of stabilization."""
    tp, d, _ = cartpole
    inv_t, inv_s = tp.inversion, partial_inversion(tp.problem.plant, tp.problem.split)
    rng = np.random.default_rng(0)
    E = tp.box().sample(rng, 500)[:, :4]
    U = rng.uniform(-5, 5, (500, 1))
    W = np.hstack([E, np.zeros((500, inv_t.ref.numel()))])
    ft = np.array(inv_t.functions["ebar_dot"].map(500)(W.T, U.T), dtype=float)
    fs = np.array(inv_s.functions["ebar_dot"].map(500)(E.T, U.T), dtype=float)
    assert np.max(np.abs(ft - fs)) <= 1e-12 * (1 + np.abs(fs).max())
    X = inv_s.x_of_e(E)
    tt = np.array(inv_t.functions["tau"].map(500)(X.T, U.T, np.zeros((inv_t.ref.numel(), 500))), dtype=float)
    ts = np.array(inv_s.functions["tau"].map(500)(X.T, U.T), dtype=float)
    assert np.max(np.abs(tt - ts)) <= 1e-12 * (1 + np.abs(ts).max())


def test_the_tracking_design_is_certified_and_its_claims_hold_on_the_true_plant(cartpole):
    """Independent of the certificate: at 20,000 states of the ellipsoid (half on its surface) times
    references of the class, the true error dynamics give dV/dt <= -2 alpha V and |tau| <= tau_max."""
    tp, d, ctrl = cartpole
    cert = d.certificate
    assert cert.certified and cert.ellipsoid_in_box and cert.input_limit_guaranteed
    rng = np.random.default_rng(1)
    E = ellipsoid_starts(d.P, 20_000, rng)
    box = tp.box()
    lo, hi = box.lo[4:], box.hi[4:]
    Rho = rng.uniform(np.where(np.isfinite(lo), lo, -1.0), np.where(np.isfinite(hi), hi, 1.0), (20_000, lo.size))
    Rho[:2000] = np.where(rng.random((2000, lo.size)) < 0.5, np.where(np.isfinite(lo), lo, 0), np.where(
        np.isfinite(hi), hi, 0))                                   # corners of the class too
    got = claims_at(ctrl, E, Rho)
    assert got["max_dV_plus_2alphaV"] <= 1e-12
    assert got["max_abs_tau"] <= 20.0 and got["max_status"] == 0


def test_planned_move_is_feasible_in_the_class_and_tracked(cartpole, move):
    tp, d, ctrl = cartpole
    chk = check_reference(tp.inversion, move, tp.ranges)
    assert chk.feasibility <= 1e-12 and chk.consistency <= 1e-7
    assert abs(move.q[2000, 1] - 0.3) <= 1e-9 and abs(move.q[-1, 1]) <= 1e-9       # there, and back
    rng = np.random.default_rng(2)
    run = simulate_tracking(ctrl, [move], ellipsoid_starts(d.P, 24, rng))
    assert run.n_violations == 0, run.worst
    assert run.worst["max_V_over_bound"] <= 1.0 + 1e-6


def test_an_infeasible_reference_is_refused_with_where_and_how_much(cartpole, move):
    tp, *_ = cartpole
    ddq = move.ddq.copy()
    ddq[1500, 1] += 0.05                                  # the cart's acceleration no longer the pole's row
    bad = Reference(move.t, move.q, move.dq, ddq)
    with pytest.raises(InfeasibleReferenceError, match=r"unactuated row 'theta'.*t = 1\.5 s"):
        check_reference(tp.inversion, bad)


@pytest.mark.parametrize(("t", "phrase"), [(["0", "0.1"], "<U3 entries"), ([False, True], "bool entries"),
                                           ([0, None], "object entries")], ids=["str", "bool", "None"])
def test_reference_samples_that_are_not_numbers_are_refused_not_converted(t, phrase):
    z = np.zeros((2, 2))
    with pytest.raises(InfeasibleReferenceError, match=f"reference t holds {phrase}"):
        Reference(t, z, z, z)
    with pytest.raises(InfeasibleReferenceError, match="reference dq holds bool"):
        Reference([0.0, 0.1], z, z.astype(bool), z)


def test_inconsistent_or_out_of_class_references_are_refused(cartpole, move):
    tp, *_ = cartpole
    dq = move.dq.copy()
    dq[700:, 1] += 1e-3                                   # velocity samples not the derivative of q
    with pytest.raises(InfeasibleReferenceError, match="not one trajectory"):
        check_reference(tp.inversion, Reference(move.t, move.q, dq, move.ddq), feasibility_tol=np.inf)
    with pytest.raises(InfeasibleReferenceError, match="leaves its class: qd_theta"):
        check_reference(tp.inversion, move, {**tp.ranges, "qd_theta": (-0.01, 0.01)})
    with pytest.raises(InfeasibleReferenceError, match="NaN or infinite"):
        Reference(move.t, np.where(move.q == move.q[5, 0], np.nan, move.q), move.dq, move.ddq)
    with pytest.raises(BoxError, match="not reference symbols"):
        TrackingProblem(plants.problem("cartpole"), {"qd_bogus": 1.0})


def test_an_impossible_move_is_a_named_error(cartpole):
    tp, *_ = cartpole
    with pytest.raises(InfeasibleReferenceError, match="no feasible move"):
        plan_move(tp.inversion, [0, 0, 0, 0], [0, 0.3, 0, 0], 0.2, ranges=tp.ranges, tau_max=[10.0], intervals=10)


def test_the_law_flags_a_reference_outside_its_class_and_nonfinite_input(cartpole):
    tp, d, ctrl = cartpole
    rho = np.zeros(ctrl.nref)
    assert ctrl.evaluate(np.zeros(4), rho)["status"] == 0
    rho_out = rho.copy()
    rho_out[tp.inversion.ref_names.index("ddqd_theta")] = 3.0
    assert ctrl.evaluate(np.zeros(4), rho_out)["status"] & (1 << 9)
    out = ctrl.evaluate(np.array([np.nan, 0, 0, 0]), rho)
    assert out["status"] == -1 and np.all(out["tau"] == 0)
    out = ctrl.evaluate(np.zeros(4), np.full(ctrl.nref, 1e308))
    assert out["status"] < 0 and np.all(out["tau"] == 0)


def test_the_feed_forward_is_in_the_certified_torque_bound(cartpole):
    """The class's acceleration enters mu: the certified mu of tracking is below stabilization's."""
    tp, d, _ = cartpole
    from lmict.symbolic.pipeline import solve

    reg = solve(tp.problem)
    assert d.mu[0] < reg.mu[0]
    wider = design_tracking(replace(tp, ranges={**RANGES, "ddqd_theta": 4.0}))
    assert wider.mu[0] < d.mu[0]


# ------------------------------------------------------------------ the command line
def test_track_command_certifies_plans_checks_and_plots(tmp_path, capsys):
    import json

    from lmict.cli import main

    out = tmp_path / "t.json"
    rc = main(["track", "cartpole", "-n", "12", "--refs", "0", "--hold", "0.2", "--json", str(out),
               "--plot", str(tmp_path / "fig"), "--format", "svg", "--c-out", str(tmp_path / "c")])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "CERTIFIED: True" in text and "0 violations" in text and "unactuated rows hold to" in text
    d = json.loads(out.read_text())
    assert d["certified"] and d["monte_carlo"]["violations"] == 0 and d["monte_carlo"]["n"] == 12
    assert d["reference_check"]["feasibility"] <= 1e-12
    assert "cartpole_track(const double x[CARTPOLE_TRACK_NX]" in (tmp_path / "c" / "cartpole_track.h").read_text()
    assert (tmp_path / "c" / "cartpole_track.c").stat().st_size > 10_000
    svg = (tmp_path / "fig" / "tracking.svg").read_text()
    assert svg.startswith("<?xml") and "<path" in svg


@pytest.mark.parametrize("argv,phrase", [
    (["--move", "x=abc:2"], "must be COORD=VALUE"),
    (["--move", "bogus=1:2"], "must be COORD=VALUE"),
    (["--move", "x=0.3"], "write Q=V"),
    (["--move", "x=0.3:-1"], "write Q=V"),
    (["--range", "qd_bogus:1"], "'qd_bogus' is not a reference symbol"),
    (["--reference", "no_such.json"], "does not exist"),
    (["--move", "x=0.3:2", "--reference", "r.json"], "not both"),
])
def test_track_bad_input_is_one_clear_line(argv, phrase, capsys, tmp_path, monkeypatch):
    from lmict.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "r.json").write_text("{}")
    assert main(["track", "cartpole", "-n", "0", *argv]) == 2
    err = capsys.readouterr().err
    assert phrase in err and "Traceback" not in err, err


def test_track_refuses_a_reference_file_that_is_not_feasible(tmp_path, capsys, move):
    import json

    from lmict.cli import main

    bad = {"t": move.t.tolist(), "q": move.q.tolist(), "dq": move.dq.tolist(),
           "ddq": (move.ddq + np.array([0.0, 0.1])).tolist()}
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(bad))
    assert main(["track", "cartpole", "-n", "0", "--reference", str(f)]) == 2
    assert "InfeasibleReferenceError: the reference is not feasible" in capsys.readouterr().err
    f.write_text(json.dumps({**bad, "ddq": move.ddq.tolist(), "q": [[float("nan")] * 2] * len(move.t)}))
    assert main(["track", "cartpole", "-n", "0", "--reference", str(f)]) == 2
    assert "NaN or infinite" in capsys.readouterr().err
    for hostile in ("[" * 100_000, '{"t": "abc", "q": 1, "dq": 1, "ddq": 1}', "not json", '{"t": [0, 1]}'):
        f.write_text(hostile)
        assert main(["track", "cartpole", "-n", "0", "--reference", str(f)]) == 2
        err = capsys.readouterr().err
        assert "InfeasibleReferenceError" in err and "Traceback" not in err, err


def test_a_step_too_coarse_for_the_closed_loop_is_refused_not_reported_as_violations(cartpole, move):
    from lmict.symbolic.errors import SimulationError
    from lmict.symbolic.tracking.simulation import fastest_mode, reference_step_for

    tp, d, ctrl = cartpole
    fast = fastest_mode(ctrl)
    assert 1.0 < fast < 1e4
    assert 2 * reference_step_for(ctrl) * fast <= 0.5
    coarse = Reference(move.t[::100], move.q[::100], move.dq[::100], move.ddq[::100])      # dt = 0.1 s
    with pytest.raises(SimulationError, match="too coarse"):
        simulate_tracking(ctrl, [coarse], np.zeros((2, 4)))


@pytest.mark.parametrize("name", sorted(SUGGESTED_TRACKING))
def test_every_tracking_suggestion_names_real_symbols_and_ends_at_rest_at_the_start(name):
    """The suggestions are data: their ranges are reference symbols of the plant, their moves name its
    coordinates and come back to the origin (designs and Monte Carlo of every one: bench_tracking)."""
    s = SUGGESTED_TRACKING[name]
    tp = TrackingProblem(plants.problem(name).replace(box={**plants.problem(name).box, **s.box}), s.ranges)
    assert set(tp.ranges) <= set(tp.inversion.ref_names)
    assert all(set(goal) <= set(tp.problem.plant.names) for goal, _ in s.moves)
    assert all(v == 0.0 for v in s.moves[-1][0].values()) and s.note


# ------------------------------------------------------------------ the design file
def test_a_saved_tracking_design_loads_recertified_with_the_same_hash_and_law(cartpole, tmp_path):
    from lmict.symbolic.files.designfile import load_tracking_controller
    from lmict.symbolic.files.savefile import design_hash, save_design

    tp, d, ctrl = cartpole
    path = save_design(d, tmp_path / "track.json")
    loaded = load_tracking_controller(path, tp.problem.plant)
    assert loaded.design.certificate.certified and loaded.ranges == ctrl.ranges
    assert design_hash(loaded.design) == design_hash(d)        # what the C quotes is the file's sha256
    assert np.array_equal(loaded.design.P, d.P) and all(np.array_equal(a, b) for a, b in
                                                        zip(loaded.design.F, d.F, strict=True))
    rng = np.random.default_rng(4)
    E = ellipsoid_starts(d.P, 200, rng)
    R = rng.uniform(-1, 1, (200, ctrl.nref)) * np.array([0 if not np.isfinite(lo) else hi for lo, hi in ctrl.ranges])
    X = R[:, :ctrl.nx] - E @ tp.inversion.Pi
    a, b = ctrl.evaluate(X, R), loaded.evaluate(X, R)
    assert np.array_equal(a["tau"], b["tau"]) and np.array_equal(a["status"], b["status"])


def test_design_files_are_not_interchangeable_and_tampering_is_refused(cartpole, tmp_path):
    import json

    from lmict.symbolic.errors import DesignFileError
    from lmict.symbolic.files.designfile import load_controller, load_tracking_controller
    from lmict.symbolic.files.savefile import save_design
    from lmict.symbolic.pipeline import controller_for

    tp, d, _ = cartpole
    plant = tp.problem.plant
    trk = save_design(d, tmp_path / "track.json")
    stab_design = controller_for(tp.problem).design
    stab = save_design(stab_design, tmp_path / "stab.json")
    from lmict.symbolic.files.savefile import design_hash

    assert design_hash(load_controller(stab, plant).design) == design_hash(stab_design)
    with pytest.raises(DesignFileError, match="is a tracking design"):
        load_controller(trk, plant)
    with pytest.raises(DesignFileError, match="is a stabilizing design"):
        load_tracking_controller(stab, plant)
    raw = json.loads(trk.read_text())
    wider = {**raw, "box": {**raw["box"], "ddqd_theta": [-4.0, 4.0]}}     # another class: other vertices
    with pytest.raises(DesignFileError, match="differs from the plant's polytope|not the plant's enclosure"):
        load_tracking_controller(wider, plant)
    renamed = {**raw, "tracking": {"reference_names": ["qd_x", "qd_theta"]}}
    with pytest.raises(DesignFileError, match="not this plant's"):
        load_tracking_controller(renamed, plant)
    for bad in ({**raw, "tracking": {"reference_names": "qd_theta"}}, {**raw, "tracking": [1]}):
        with pytest.raises(DesignFileError, match="reference names"):
            load_tracking_controller(bad, plant)
    with pytest.raises(DesignFileError, match="no sampled-data claim"):
        load_tracking_controller({**raw, "sampled": {"sample_period": 0.001}}, plant)
    boosted = {**raw, "F": [[[10 * v for v in row] for row in F] for F in raw["F"]]}
    assert not load_tracking_controller(boosted, plant).design.certificate.certified


def test_track_command_saves_and_reloads_its_design(tmp_path, capsys):
    from lmict.cli import main

    f1, f2 = tmp_path / "d1.json", tmp_path / "d2.json"
    assert main(["track", "cartpole", "-n", "0", "--refs", "0", "--save-design", str(f1)]) == 0
    capsys.readouterr()
    assert main(["track", "cartpole", "-n", "0", "--refs", "0", "--design", str(f1),
                 "--save-design", str(f2), "--c-out", str(tmp_path / "c")]) == 0
    text = capsys.readouterr().out
    assert f"loaded from {f1}" in text and "CERTIFIED: True" in text
    assert f1.read_bytes() == f2.read_bytes()
    import hashlib

    assert hashlib.sha256(f1.read_bytes()).hexdigest() in (tmp_path / "c" / "cartpole_track.c").read_text()
    assert main(["track", "cartpole", "-n", "0", "--design", str(f1), "--range", "qd_theta:0.2"]) == 2
    assert "drop --range and --box" in capsys.readouterr().err


def test_the_law_evaluates_each_angle_once(cartpole):
    """x_d - (x_d - x) is built as x: the kernel has one sin/cos pair per distinct angle (the plant's and the
    reference's), and the law still equals the error system's at random points."""
    from lmict.codegen.tracking import track_program

    tp, d, ctrl = cartpole
    ops = track_program(ctrl).count()
    assert ops["sin"] == 2 and ops["cos"] == 2, ops
    sm = d.polytope.sector
    rng = np.random.default_rng(9)
    E = ellipsoid_starts(d.P, 300, rng)
    R = rng.uniform(-1, 1, (300, ctrl.nref)) * np.array([0 if not np.isfinite(lo) else hi for lo, hi in ctrl.ranges])
    X = R[:, :ctrl.nx] - E @ tp.inversion.Pi
    z_law = np.array(__import__("casadi").Function("zl", [ctrl.expressions["x"], ctrl.expressions["ref"]],
                                                  [ctrl.expressions["z"]]).map(300)(X.T, R.T)).T
    z_model = np.array(sm.functions["z"].map(300)(np.hstack([E, R]).T)).T
    assert np.abs(z_law - z_model).max() <= 1e-12 * (1 + np.abs(z_model).max())


@pytest.mark.parametrize("name", sorted(SUGGESTED_TRACKING))
def test_every_suggested_goal_is_an_equilibrium_inside_the_class(name):
    """Each move's goal is a set-point of the plant's family of equilibria: at rest there, the unactuated rows
    of N (gravity) vanish; and it lies inside the declared ranges of q_d."""
    s = SUGGESTED_TRACKING[name]
    problem = plants.problem(name)
    tp = TrackingProblem(problem.replace(box={**problem.box, **s.box}), s.ranges)
    inv, plant = tp.inversion, problem.plant
    import casadi as ca

    N = ca.Function("N", [inv.x], [plant.numeric(plant.N_expr)])
    for goal, _ in s.moves:
        q = np.array([goal.get(c, 0.0) for c in plant.names])
        n = np.array(N(np.concatenate([q, np.zeros(plant.n)]))).ravel()
        assert np.abs(n[list(inv.rows_u)]).max() <= 1e-12, (goal, n)
        for c, v in goal.items():
            lo, hi = tp.ranges.get(f"qd_{c}", (-np.inf, np.inf))
            assert lo <= v <= hi, (c, v, lo, hi)


def test_the_acrobot_tracks_along_its_equilibria_with_a_certificate_that_holds():
    """The acrobot's suggestion (a smaller error box than stabilization's): certified, and at 5,000 states of
    the ellipsoid times the class the true dynamics give dV/dt <= -2 alpha V and |tau| <= tau_max."""
    s = SUGGESTED_TRACKING["acrobot"]
    problem = plants.problem("acrobot")
    tp = TrackingProblem(problem.replace(box={**problem.box, **s.box}), s.ranges)
    d = design_tracking(tp)
    assert d.certificate.certified and d.certificate.ellipsoid_in_box
    ctrl = TrackingController(d)
    rng = np.random.default_rng(5)
    E = ellipsoid_starts(d.P, 5000, rng)
    lo, hi = (np.array([r[k] for r in ctrl.ranges]) for k in (0, 1))
    Rho = rng.uniform(np.where(np.isfinite(lo), lo, 0.0), np.where(np.isfinite(hi), hi, 0.0), (5000, lo.size))
    got = claims_at(ctrl, E, Rho)
    assert got["max_dV_plus_2alphaV"] <= 1e-12 and got["max_status"] == 0
    assert got["max_abs_tau"] <= max(d.spec.tau_limits(1))


def test_an_equilibrium_that_does_not_exist_is_a_named_error():
    from lmict.symbolic.library.tracking import acrobot_equilibrium, arm3_paa_equilibrium

    for f, v in ((acrobot_equilibrium, 1.2), (arm3_paa_equilibrium, 1.0), (acrobot_equilibrium, float("nan"))):
        with pytest.raises(InfeasibleReferenceError, match="has no equilibrium"):
            f(v)
    g = acrobot_equilibrium(0.01)
    assert g["theta1"] == 0.01 and -0.03 < g["theta2"] < -0.02


def test_track_command_writes_the_single_precision_c_with_its_bound(tmp_path, capsys):
    from lmict.cli import main

    f1 = tmp_path / "d1.json"
    assert main(["track", "cartpole", "-n", "0", "--refs", "0", "--save-design", str(f1)]) == 0
    capsys.readouterr()
    assert main(["track", "cartpole", "-n", "0", "--refs", "0", "--design", str(f1), "--c-out", str(tmp_path / "c"),
                 "--c-precision", "single"]) == 0
    text = capsys.readouterr().out
    assert "single precision: |tau_f - tau_d| <= " in text and "proved over the error box and the class" in text
    h = (tmp_path / "c" / "cartpole_track.h").read_text()
    assert "const float x[CARTPOLE_TRACK_NX]" in h and "Precision: single." in h and "a proof:" in h
    assert main(["track", "cartpole", "-n", "0", "--c-precision", "single"]) == 2
    assert "--c-precision applies to the C of --c-out" in capsys.readouterr().err


def test_tracking_goes_through_the_problems_factorization_and_the_size_pre_check(monkeypatch):
    """Tracking is the regulation stages on the tracking inversion: the problem's own factorization is called
    with it (the reference as parameters), and the size of the design is checked before the bounding."""
    from lmict.symbolic.design import stages

    seen = []

    def probe(inv):
        seen.append((inv.tracking, inv.ref_names))
        raise RuntimeError("probe factorization")

    tp = TrackingProblem(plants.problem("cartpole").replace(factorization=probe), RANGES)
    with pytest.raises(FactorizationError, match="probe factorization"):
        design_tracking(tp)
    assert seen == [(True, tp.inversion.ref_names)]

    def too_big(relaxation, p, premises, name=""):
        raise ProblemSizeError(f"pre-check on p = {p}")

    def never(sm):
        raise AssertionError("the bounding ran before the size pre-check")

    monkeypatch.setattr(stages, "formulation_for", too_big)
    monkeypatch.setattr(stages, "bound_sector", never)
    with pytest.raises(ProblemSizeError, match="pre-check on p = "):
        design_tracking(TrackingProblem(plants.problem("cartpole"), RANGES))


def test_lmict_exports_the_tracking_api():
    import lmict
    from lmict.symbolic.library import tracking as library_tracking
    from lmict.symbolic.tracking import design

    assert lmict.design_tracking is design_tracking
    assert lmict.TrackingController is design.TrackingController and lmict.TrackingProblem is TrackingProblem
    assert lmict.SUGGESTED_TRACKING is library_tracking.SUGGESTED_TRACKING
    assert lmict.simulate_tracking is simulate_tracking


def test_a_named_plant_factorization_is_the_regulation_ones_and_tracking_factorizes_automatically():
    """The cart-pole's "paper" factorization writes the regulation error system (10), which has no reference
    symbol: a tracking problem made from the paper's problem (``lmict track --mode paper``) factorizes
    automatically, as it always did, and says so in its files; the user's own function is passed through."""
    paper = plants.problem("cartpole", mode="paper")
    assert paper.factorization == "paper"
    tp = TrackingProblem(paper, RANGES)
    assert tp.factorization == "auto" and tp.factorization_ref == "auto"

    def mine(inv):
        raise RuntimeError("mine")

    tp = TrackingProblem(plants.problem("cartpole").replace(factorization=mine), RANGES)
    assert tp.factorization is mine and tp.factorization_ref == tp.problem.factorization_ref


def test_analysis_of_a_tracking_design_takes_the_tracking_laws_rounding(cartpole):
    """``lmict.analyze`` re-certifies a tracking design's X and gains with the tracking law's proved rounding
    (passed in: the design layer does not know the tracking law), and refuses by name without it."""
    from lmict import analyze
    from lmict.symbolic.errors import DesignSpecError
    from lmict.symbolic.tracking.design import tracking_rounding

    _, d, _ = cartpole
    again = analyze(d.polytope, d.spec, d.X, d.F, rounding=tracking_rounding)
    assert d.certificate.certified and again.certificate.certified
    assert again.certificate.rounding.ok and again.certificate.rounding.reason == d.certificate.rounding.reason
    with pytest.raises(DesignSpecError, match="tracking_rounding"):
        analyze(d.polytope, d.spec, d.X, d.F)
