"""Small physical terms cost small polytope width: viscous damping (issue 24).

The damping of a joint enters row 4 of (10) as :math:`-b/\\det M_{22}` beside the Coriolis term.  The
factorization reuses the Coriolis premise term by term and gives the near-constant rest a premise of its
own, so the damped acrobot has as many premises as the undamped one and certifies on the same box.
The error dynamics are checked against the acrobot written out by hand (Spong's d_ij), not the model the
factorization was built from.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmict.symbolic.errors import PlantDefinitionError, SplitError
from lmict.symbolic.library import plants
from lmict.symbolic.pipeline import sector_model, solve

B = 0.1


def _hand_acrobot_rows(q, dq, b, g):
    """M21, M22, N2 of the acrobot's unactuated row (theta1), from Spong's formulas with damping b."""
    m1 = m2 = l1 = lc2 = 1.0
    lc1, I1, I2 = 0.5, 0.083, 0.33
    th1, th2 = q
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * math.cos(th2)) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * math.cos(th2)) + I2
    h = -m2 * l1 * lc2 * math.sin(th2)
    # V = (m1 lc1 + m2 l1) g cos th1 + m2 lc2 g cos(th1 + th2): dV/dth1 below, angles from upright
    phi1 = -(m1 * lc1 + m2 * l1) * g * math.sin(th1) - m2 * lc2 * g * math.sin(th1 + th2)
    n2 = h * dq[1] ** 2 + 2 * h * dq[0] * dq[1] + phi1 + b * dq[0]
    return d12, d11, n2


@pytest.fixture(scope="module")
def damped():
    pr = plants.problem("acrobot")
    return pr.replace(plant=pr.plant.with_damping(B))


def test_damped_acrobot_has_the_undamped_premises_and_is_exact(damped):
    sm = sector_model(damped)
    assert sm.p == sector_model(plants.problem("acrobot")).p == 4
    inv = sm.inversion
    names = inv.variable_names
    rng = np.random.default_rng(7)
    E = sm.box.sample(rng, 400)
    U = rng.uniform(-20, 20, size=(400, 1))
    g = damped.plant.params["g"]
    worst = 0.0
    for e, u in zip(E, U, strict=True):
        A, Bz = sm.A_B(sm.z_values(e[None, :])[0])
        model = A @ e + Bz @ u
        # e = -q: e_theta2 commanded (row 2, its acceleration u), e_theta1 the rest (row 3)
        v = dict(zip(names, e, strict=True))
        q = (-v["e_theta1"], -v["e_theta2"])
        dq = (-v["de_theta1"], -v["de_theta2"])
        m21, m22, n2 = _hand_acrobot_rows(q, dq, B, g)
        # M21 q2dd + M22 q1dd + N2 = 0 with q2dd = -u: e1dd = -q1dd = (N2 - M21 u) / M22
        true = (n2 - m21 * u[0]) / m22
        assert model[2] == pytest.approx(u[0], abs=1e-12)
        worst = max(worst, abs(model[3] - true) / (1 + abs(true)))
    assert worst < 1e-12


def test_damped_acrobot_certifies_on_the_library_box(damped):
    assert damped.spec.alpha == 0.5 and damped.spec.tau_max == (50.0,)
    assert solve(damped).certificate.certified


def test_with_damping_adds_b_dq_to_n_as_parameters():
    pl = plants.get("acrobot")
    dp = pl.with_damping({"theta1": 0.1, "theta2": 0.2})
    q, dq = [0.3, -0.2], [1.5, -2.5]
    assert dp.N(q, dq) - pl.N(q, dq) == pytest.approx([0.1 * 1.5, 0.2 * -2.5], abs=1e-15)
    assert dp.params["b_theta1"] == 0.1 and dp.params["b_theta2"] == 0.2
    again = dp.with_params(b_theta1=0.0)
    assert again.N(q, dq) - pl.N(q, dq) == pytest.approx([0.0, 0.2 * -2.5], abs=1e-15)
    np.testing.assert_array_equal(dp.M(q), pl.M(q))


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf, {"elbow": 0.1}, "0.1", {"theta1": 1e308 * 10}])
def test_with_damping_refuses_bad_values(bad):
    with pytest.raises((PlantDefinitionError, SplitError)):
        plants.get("acrobot").with_damping(bad)


def test_with_damping_refuses_a_colliding_parameter():
    dp = plants.get("acrobot").with_damping(0.1)
    with pytest.raises(PlantDefinitionError, match="collide"):
        dp.with_damping(0.1)
