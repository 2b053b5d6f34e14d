"""|tau| <= tau_max proved by LMIs that keep the correlation of u and the offset (issue 27,
symbolic/design/torquelmi.py).

Tested on the cart-pole over |e_theta| <= 0.5 (where the box-wide mu pays for holding gravity): the
enclosures of d offset / d e contain the Jacobian at sampled states of the box; the design is certified and
its ellipsoid larger than the mu claim's on the same box; the law's torque at 20,000 states in and on the
ellipsoid is within tau_max (the claim checked from outside); gains that break the claim are refused by the
exact re-check; the design file keeps the claim, re-proves it on loading, and without it the file's design
is NOT certified; bad specs are refused by name.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from lmict.symbolic import Controller, plants
from lmict.symbolic.design import torquelmi
from lmict.symbolic.design.certificate import certify
from lmict.symbolic.design.lmis import ConstraintGroup
from lmict.symbolic.design.regionsearch import region_volume
from lmict.symbolic.design.synthesis import synthesize
from lmict.symbolic.errors import DesignSpecError
from lmict.symbolic.evaluate.montecarlo import sample_ellipsoid
from lmict.symbolic.files.designfile import load_design
from lmict.symbolic.files.savefile import design_to_dict
from lmict.symbolic.pipeline import polytope_of
from lmict.symbolic.problem.spec import DesignSpec


@pytest.fixture(scope="module")
def problem():
    pr = plants.problem("cartpole")
    return pr.replace(box={**pr.box, "e_theta": (-0.5, 0.5)},
                      spec={"alpha": 0.05, "tau_max": (20.0,), "objective": "logdet", "torque_claim": "lmi"})


@pytest.fixture(scope="module")
def poly(problem):
    return polytope_of(problem)


@pytest.fixture(scope="module")
def design(problem, poly):
    return synthesize(poly, problem.spec)


def test_jacobian_enclosures_hold_at_sampled_states(poly):
    tl = torquelmi.enclose(poly)
    inv, box = poly.sector.inversion, poly.sector.box
    e = inv.variables
    J = ca.Function("J", [e], [ca.jacobian(inv.to_e(inv.offset), e)])
    rng = np.random.default_rng(1)
    E = rng.uniform(box.lower, box.upper, size=(2000, len(box.names)))
    vals = np.array([np.array(J(x), float) for x in E])            # (k, m, n2)
    assert np.all(vals >= tl.jac_lower - 1e-12) and np.all(vals <= tl.jac_upper + 1e-12)
    assert np.all(tl.zero_lower <= 0) and np.all(tl.zero_upper >= 0)          # o(0) = 0 about the upright


def test_certified_and_larger_than_the_mu_claim(problem, poly, design):
    c = design.certificate
    assert c.certified and c.input_limit_guaranteed and design.mu is None
    assert sum(ch.group == ConstraintGroup.INPUT for ch in c.checks) == 8 * 4      # 2^3 vertices x 4 gains
    mu_design = synthesize(poly, DesignSpec(**{**problem.spec.__dict__, "torque_claim": "mu"}))
    assert mu_design.certificate.certified
    assert region_volume(design.P, design.X).inner > 1.5 * region_volume(mu_design.P, mu_design.X).inner


def test_the_law_keeps_tau_max_on_the_ellipsoid(design):
    ctrl = Controller(design)
    E, _ = sample_ellipsoid(np.asarray(design.P, float), 20000, np.random.default_rng(0), boundary_fraction=0.5)
    tau = ctrl.evaluate(ctrl.inversion.x_of_e(E))["tau"]
    assert np.max(np.abs(tau)) <= 20.0


def test_gains_that_break_the_claim_are_refused(poly, design):
    c = certify(poly, design.spec, design.X, [3.0 * F for F in design.F], None)
    assert not c.input_limit_guaranteed and not c.certified
    assert any(not ch.ok for ch in c.checks if ch.group == ConstraintGroup.INPUT)


def test_design_file_keeps_and_reproves_the_claim(design):
    saved = design_to_dict(design, "cartpole")
    assert saved["torque_claim"] == "lmi" and saved["mu"] is None
    back = load_design(saved, plants.get("cartpole"))
    assert back.certificate.certified and back.spec.torque_claim == "lmi"
    dropped = {k: v for k, v in saved.items() if k != "torque_claim"}
    assert not load_design(dropped, plants.get("cartpole")).certificate.input_limit_guaranteed


def test_bad_specs_are_refused_by_name():
    with pytest.raises(DesignSpecError, match="torque_claim"):
        DesignSpec(torque_claim="box")
    with pytest.raises(DesignSpecError, match="needs certified mode and tau_max"):
        DesignSpec(torque_claim="lmi")
    with pytest.raises(DesignSpecError, match="needs certified mode and tau_max"):
        DesignSpec(torque_claim="lmi", tau_max=(20.0,), mu=3.0)
