"""|tau| <= tau_max proved over a torque box that holds the ellipsoid, so that damped plants certify (issue 24).

With damping 0.1 on every joint the offset of (9) alone exceeds tau_max over the suggested box of the cart-pole,
the pendubot and the reaction wheel (and of the Furuta pendulum).  The design then proves the torque claim over
a sub-box B_s whose velocity half-widths are s times the box's, with the ellipsoid inside it.  Tested here: the
cart-pole and the reaction wheel (fast; the pendubot certifies too, 3 s, measured in the commit message), the
claim checked independently on the ellipsoid (the law's torque at sampled states, a Monte Carlo of the true
plant), the enclosures over B_s against sampled values, the design file's re-check and its refusals, the
Furuta refusal and its remedy, and that a design whose box-wide bound works is unchanged.
"""

from __future__ import annotations

import json
import math
from fractions import Fraction

import numpy as np
import pytest

from lmict.symbolic import Controller, plants
from lmict.symbolic.design import torquebox
from lmict.symbolic.design.certificate import certified_mu, formulation_of, mu_bound, tau_bound_for
from lmict.symbolic.design.solve import solve_verified
from lmict.symbolic.errors import DesignFileError, InfeasibleDesignError
from lmict.symbolic.evaluate import montecarlo as mc
from lmict.symbolic.files.designfile import load_design
from lmict.symbolic.files.savefile import canonical_json, design_to_dict
from lmict.symbolic.files.verdict import verdict
from lmict.symbolic.machine.floating import TAU_RESERVE
from lmict.symbolic.pipeline import solve

DAMPED = ("cartpole", "reaction_wheel")
GENERATED = __import__("pathlib").Path(__file__).resolve().parents[2] / "generated" / "cartpole" / "design.json"


def _damped(name: str):
    pr = plants.problem(name)
    return pr.replace(plant=pr.plant.with_damping(0.1))


@pytest.fixture(scope="module")
def designs():
    return {name: solve(_damped(name)) for name in DAMPED}


def _in_ellipsoid(P: np.ndarray, k: int, rng: np.random.Generator, boundary: float = 0.5) -> np.ndarray:
    """k states with e'Pe <= 1, a fraction ``boundary`` on e'Pe = 1 (P = L L', e = L^-T v, |v| <= 1)."""
    n = P.shape[0]
    L = np.linalg.cholesky(P)
    V = rng.standard_normal((k, n))
    r = rng.random((k, 1)) ** (1 / n)
    r[: int(boundary * k)] = 1.0
    V *= r / np.linalg.norm(V, axis=1, keepdims=True)
    return np.linalg.solve(L.T, V.T).T


@pytest.mark.parametrize("name", DAMPED)
def test_the_damped_plant_certifies_over_a_torque_box_and_not_over_the_box(designs, name):
    d = designs[name]
    c, tb, box = d.certificate, d.torque_box, d.polytope.sector.box
    assert c.certified and c.input_limit_guaranteed and tb is not None
    # the box-wide bound cannot be formed: the offset alone exceeds tau_max over the box
    with pytest.raises(InfeasibleDesignError, match="cannot even cover the offset"):
        certified_mu(d.polytope, d.spec.tau_max)
    assert 0 < tb.scale < 1 and tb.within(box)
    inv = d.polytope.sector.inversion
    velocities = set(inv.state_names[inv.n:])
    for k, nm in enumerate(box.names):
        b = min(-box.lower[k], box.upper[k])
        if k in tb.scaled:
            assert nm in velocities and tb.box.upper[k] == -tb.box.lower[k] == tb.scale * b
        else:
            assert (tb.box.lower[k], tb.box.upper[k]) == (box.lower[k], box.upper[k])
        # the ellipsoid inside B_s: its extent along e_k is sqrt(X_kk), here in floats (the certificate: exact)
        assert math.sqrt(d.X[k, k]) <= min(-tb.box.lower[k], tb.box.upper[k])
    # mu from the enclosures over B_s, recomputed here: (tau_max (1 - reserve) - max|o|) / sum max|G|
    Gbar = np.maximum(np.abs(tb.gain_lower), np.abs(tb.gain_upper))
    obar = np.maximum(np.abs(tb.offset_lower), np.abs(tb.offset_upper))
    t = Fraction(d.spec.tau_max[0])
    mu = (t * (1 - Fraction(TAU_RESERVE)) - Fraction(float(obar[0]))) / sum(Fraction(float(g)) for g in Gbar[0])
    assert Fraction(d.mu[0]) <= mu and float(mu) - d.mu[0] <= 1e-12 * float(mu)
    assert tau_bound_for(d.polytope, d.mu, tb)[0] <= t
    assert "over the torque box" in d.mu_derivation and any("torque box s = " in n for n in d.notes)


@pytest.mark.parametrize("name", DAMPED)
def test_the_enclosures_over_the_torque_box_hold_at_sampled_states(designs, name):
    d = designs[name]
    tb, inv = d.torque_box, d.polytope.sector.inversion
    E = tb.box.sample(np.random.default_rng(3), 20_000)
    X = inv.x_of_e(E)
    G = np.array(inv.functions["gain"].map(len(E))(X.T), dtype=float).ravel()
    O = np.array(inv.functions["offset"].map(len(E))(X.T), dtype=float).ravel()
    assert tb.gain_lower[0, 0] <= G.min() and G.max() <= tb.gain_upper[0, 0]
    assert tb.offset_lower[0] <= O.min() and O.max() <= tb.offset_upper[0]
    # tight: the sampled range reaches most of the enclosure (which is not the box's)
    assert O.max() >= 0.9 * tb.offset_upper[0]
    assert tb.offset_upper[0] < 0.5 * d.polytope.bounds.offset_upper[0]


@pytest.mark.parametrize("name", DAMPED)
def test_the_law_keeps_tau_max_on_the_ellipsoid_but_not_on_the_box(designs, name):
    """Sampling is the check here (the proof is the enclosure): |tau| of the law at 20 000 states in and on
    the ellipsoid, and, to show the test can fail, at box states outside it."""
    d = designs[name]
    ctrl = Controller(d)
    inv = ctrl.inversion
    tmax = d.spec.tau_max[0]
    E = _in_ellipsoid(d.P, 20_000, np.random.default_rng(5))
    tau = ctrl.tau(inv.x_of_e(E))
    assert np.all(np.abs(tau) <= tmax), float(np.abs(tau).max())
    assert np.abs(tau).max() > 0.2 * tmax           # the limit is a real constraint here
    B = d.polytope.sector.box.sample(np.random.default_rng(6), 20_000)
    assert np.abs(ctrl.tau(inv.x_of_e(B))).max() > tmax


def test_a_monte_carlo_of_the_true_plant_keeps_every_claim(designs):
    ctrl = Controller(designs["cartpole"])
    rep = mc.monte_carlo(ctrl, n=120, t_final=2.0, seed=11, boundary_fraction=0.75)
    assert rep.certified and rep.n_violations == 0, str(rep)
    assert rep.worst["max_tau"] <= 20.0 and rep.worst["status_steps"] == 0


def test_the_verdict_says_where_tau_max_is_proved(designs):
    d = designs["cartpole"]
    text = verdict(d)
    tb = d.torque_box
    units = d.plant.units
    assert ("  |tau| <= tau_max proved over the torque box e_theta in [-0.2, 0.2] rad, e_x in [-0.4, 0.4] m, "
            f"de_theta in [-{tb.box.upper[2]:.6g}, {tb.box.upper[2]:.6g}] rad/s") in text
    assert tb.describe(units) + " (the ellipsoid lies inside it; the box's half-widths of de_theta, de_x times " \
        f"s = {tb.scale:g}" in text
    assert "(|tau| <= tau_max = 20 N proved over the torque box below)" in text
    assert "over the torque box" in str(d)


def test_the_c_header_names_the_torque_box(designs):
    from lmict.codegen.sources import make_spec, render
    from lmict.symbolic.design.controller import Controller

    d = designs["cartpole"]
    spec = make_spec(Controller(d))
    header = " ".join(ln.strip(" *") for ln in render(spec)[f"{spec.name}.h"].splitlines())
    assert f"(proved over the torque box {d.torque_box.describe(d.plant.units)}, which holds the certified ellipsoid)" \
        in header


def test_the_largest_s_is_found_and_the_next_one_fails(designs):
    d = designs["reaction_wheel"]
    poly, spec = d.polytope, d.spec
    f = formulation_of(poly, spec)
    found = torquebox.search(poly, spec, f)
    assert found.s == d.torque_box.scale and found.tried <= torquebox.STEPS      # deterministic
    assert found.failed_s > found.s and found.failed_s - found.s <= 2.0 ** -found.tried
    tb = torquebox.torque_box_at(poly, found.failed_s)
    try:
        mu, _ = torquebox.torque_mu(tb, spec)
    except InfeasibleDesignError:
        return
    assert not solve_verified(poly, spec, mu, tb.half_widths(), f).verified


# ------------------------------------------------------------------------------------- the design file
@pytest.fixture(scope="module")
def saved(designs, tmp_path_factory):
    d = designs["cartpole"]
    path = tmp_path_factory.mktemp("tb") / "damped.json"
    path.write_text(canonical_json(design_to_dict(d)))
    return d, path


def test_a_saved_torque_box_is_reproved_on_loading(saved):
    d, path = saved
    text = path.read_text()
    raw = json.loads(text)
    tbd = raw["certificate"]["torque_box"]
    assert isinstance(tbd["scale"], float) and all(isinstance(v, float) for p in tbd["box"].values() for v in p)
    loaded = load_design(path, _damped("cartpole").plant)
    c = loaded.certificate
    assert c.certified and c.input_limit_guaranteed and loaded.torque_box is not None
    assert loaded.torque_box.to_dict() == tbd and loaded.mu == d.mu
    assert np.array_equal(loaded.P, d.P)
    assert canonical_json(design_to_dict(loaded)) == text


def _tampered(path, tmp_path, edit, raw_text: str | None = None):
    d = json.loads(path.read_text())
    edit(d["certificate"]["torque_box"], d)
    out = tmp_path / "tampered.json"
    out.write_text(raw_text if raw_text is not None else json.dumps(d))
    return out


def _refused(path, match: str):
    with pytest.raises(DesignFileError, match=match) as err:
        load_design(path, _damped("cartpole").plant)
    assert str(path) in str(err.value)


def test_a_torque_box_edited_wider_is_refused(saved, tmp_path):
    d, path = saved
    # one half-width widened, s kept: not the box s gives
    _refused(_tampered(path, tmp_path, lambda t, _: t["box"].update(de_theta=[-3.0, 3.0])),
             r"the saved torque box gives de_theta in \[-3.0, 3.0\].*the file was edited")
    # s widened with its box and the enclosures over it: mu is then not proved
    wide = torquebox.torque_box_at(d.polytope, 0.25)

    def widen(t, _):
        t.update({k: v for k, v in wide.to_dict().items() if k != "method"})
    _refused(_tampered(path, tmp_path, widen), r"exceeds the bound .* that the saved torque box .* proves")
    # s narrowed (box and enclosures consistent): the ellipsoid leaves it
    narrow = torquebox.torque_box_at(d.polytope, 0.05)

    def narrow_it(t, _):
        t.update({k: v for k, v in narrow.to_dict().items() if k != "method"})
    _refused(_tampered(path, tmp_path, narrow_it), "the ellipsoid of the saved X is not inside the saved torque box")
    # an enclosure narrowed: not the plant's
    _refused(_tampered(path, tmp_path, lambda t, _: t["offset"].update(upper=[1.0])),
             r"torque_box.offset.upper \[1.0\] is not the plant's enclosure")


@pytest.mark.parametrize("edit,match", [
    (lambda t, _: t.update(scale="0.1875"), "torque_box.scale = '0.1875' is not a finite JSON number"),
    (lambda t, _: t.update(scale=1.5), r"torque_box.scale = 1.5 is not in \(0, 1\)"),
    (lambda t, _: t["box"].update(de_x=[None, 1.0]), r"torque_box.box\['de_x'\] = None is not a finite JSON number"),
    (lambda t, _: t["box"].update(de_x=[-1.0, True]), r"torque_box.box\['de_x'\] = True is not a finite JSON"),
    (lambda t, _: t["gain"].update(lower=[["1"]]), "is not a JSON number"),
    (lambda t, _: t.update(scaled=["e_theta"]), "the torque box scales"),
    (lambda t, _: t.pop("box"), "torque_box.box must give"),
    (lambda t, d: d["certificate"].pop("torque_box"), "cannot even cover the offset"),
])
def test_a_malformed_torque_box_is_refused_by_name(saved, tmp_path, edit, match):
    _, path = saved
    _refused(_tampered(path, tmp_path, edit), match)


def test_a_nan_in_the_torque_box_is_refused(saved, tmp_path):
    _, path = saved
    text = path.read_text()
    scale = json.loads(text)["certificate"]["torque_box"]["scale"]
    assert f'"scale": {scale!r}' in text
    _refused(_tampered(path, tmp_path, lambda t, _: None, text.replace(f'"scale": {scale!r}', '"scale": NaN')),
             "non-finite number NaN")


# ------------------------------------------------------------------------------ what is not changed
def test_a_design_whose_box_wide_bound_works_has_no_torque_box():
    d = solve(plants.problem("cartpole"))
    assert d.torque_box is None and "torque_box" not in design_to_dict(d)["certificate"]
    assert "torque box" not in verdict(d) and "torque box" not in d.mu_derivation
    saved = json.loads(GENERATED.read_text())
    assert "torque_box" not in saved["certificate"]
    assert np.array(saved["P"], float).tobytes() == d.P.tobytes()
    assert load_design(GENERATED, plants.get("cartpole")).torque_box is None
    # the same offset rule decides: the box-wide mu is the one the design uses
    assert d.mu == certified_mu(d.polytope, d.spec.tau_max)[0]
    b = d.polytope.bounds
    assert mu_bound(b.gain_lower, b.gain_upper, b.offset_lower, b.offset_upper, (20.0,)) == \
        certified_mu(d.polytope, (20.0,))


def test_the_damped_furuta_is_refused_with_a_box_that_certifies():
    """The offset is not the only obstacle: the stability LMIs alone are infeasible on the damped Furuta's
    polytope over its box (the Coriolis premise z3 with the pendulum's damping), so no torque box certifies;
    the refusal says so and offers a smaller box, which certifies (over a torque box)."""
    import re

    pr = _damped("furuta")
    with pytest.raises(InfeasibleDesignError) as err:
        solve(pr)
    msg = str(err.value)
    assert "cannot even cover the offset" in msg and "no torque box certifies either" in msg
    assert "Even the stability LMIs (12) alone are infeasible" in msg
    m = re.search(r"A smaller box certifies: design with --box e_alpha:([0-9.]+) --box de_phi:([0-9.]+)", msg)
    assert m, msg
    a, w = float(m[1]), float(m[2])
    d = solve(pr.replace(box={**pr.box, "e_alpha": (-a, a), "de_phi": (-w, w)}))
    assert d.certificate.certified and d.torque_box is not None
