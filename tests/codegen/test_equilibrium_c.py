"""The C of a design about an equilibrium takes the state as the robot reports it (issue 24).

The acrobot URDF (Drake's numbers, joint damping 0.1, q = 0 hanging) designed about the shoulder at pi: the
generated C computes x - x* itself.  Checked against what shares nothing with it: the exact law (the law's
instruction list on the deviations, in 60-digit arithmetic with the real pi), exact comparisons with the box
in mpmath, and the robot's own dynamics in URDF coordinates from pinocchio (an independent rigid-body
library, with the damping it parses).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from lmict import DesignProblem, DesignSpec, Split
from lmict.codegen.states import box_states
from lmict.symbolic.machine.program import build_program
from lmict.symbolic.model.plant import Plant
from lmict.symbolic.pipeline import controller_for

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from replay import mp_replay  # noqa: E402

URDF = Path(__file__).resolve().parents[1] / "data" / "urdf" / "acrobot.urdf"
BOX = {"e_shoulder": 0.2, "e_elbow": 0.3, "de_shoulder": 5, "de_elbow": 10}
pytestmark = [pytest.mark.needs_cc, pytest.mark.xdist_group("equilibrium_c")]


@pytest.fixture(scope="module")
def ctrl():      # conftest's ``lib`` compiles this module's controller
    plant = Plant.from_urdf(str(URDF), actuated=["elbow"])
    return controller_for(DesignProblem(plant, Split(("elbow",)), BOX, DesignSpec(alpha=0.5, tau_max=(50.0,)),
                                        equilibrium={"shoulder": "pi"}))


def _exact(ctrl, xr: np.ndarray) -> tuple[float, float, list[bool]]:
    """tau and V of the exact law at the robot's state (60 digits, x - pi with the real pi), and the exact
    box test of ebar = Pi (x* - x)."""
    import mpmath as mp

    mp.mp.dps = 60
    ex = ctrl.expressions
    prog = build_program(ca.Function("law", [ex["x"]], [ex["tau"], ex["V"], ex["w"]]), ("tau", "V", "w"))
    star = [mp.pi, mp.mpf(0), mp.mpf(0), mp.mpf(0)]
    xt = [mp.mpf(float(v)) - s for v, s in zip(xr, star, strict=True)]
    out = mp_replay(prog, xt)
    inv, box = ctrl.inversion, ctrl.sector.box
    e = [-xt[p] for p in inv.perm]
    inside = [mp.mpf(float(box.lo[k])) <= e[k] <= mp.mpf(float(box.hi[k])) for k in range(len(e))]
    return float(out["tau"][0]), float(out["V"][0]), inside


def test_the_c_takes_the_robot_state_within_the_proved_rounding(ctrl, lib):
    claim = ctrl.design.certificate.rounding
    assert claim.ok and ctrl.design.certificate.certified
    X = box_states(ctrl, 150, seed=11)             # robot states: x* - Pi' ebar, ebar in the box
    assert np.all(np.abs(X[:, 0] - math.pi) <= 0.2 + 1e-15)
    tau, status = lib.control_batch(X)
    for x, t, st in zip(X, np.asarray(tau).ravel(), status, strict=True):
        te, Ve, inside = _exact(ctrl, x)
        assert abs(t - te) <= claim.tau[0], (x, t, te)
        assert all(inside)
        if Ve < 1 - claim.V:
            assert int(st) == 0
        elif Ve > 1 + claim.V:
            assert int(st) == 1 << ctrl.ellipsoid_bit


def test_the_box_bits_are_the_exact_comparisons_with_pi(ctrl, lib):
    """Around x = pi - 0.2 and pi + 0.2 (the shoulder's box faces, which no double is): each double's status
    bit is the exact comparison of pi - x with the face."""
    import mpmath as mp

    mp.mp.dps = 60
    k = list(ctrl.inversion.state_names).index("e_shoulder")
    below, above = 1 << (2 * k), 1 << (2 * k + 1)
    for face in (math.pi - 0.2, math.pi + 0.2):
        x0 = face
        xs = [x0]
        for _ in range(3):
            xs = [math.nextafter(xs[0], -math.inf), *xs, math.nextafter(xs[-1], math.inf)]
        X = np.array([[x, 0.0, 0.0, 0.0] for x in xs])
        _, status = lib.control_batch(X)
        for x, st in zip(xs, status, strict=True):
            e = mp.pi - mp.mpf(x)
            assert bool(int(st) & below) == bool(e < mp.mpf(-0.2)), x
            assert bool(int(st) & above) == bool(e > mp.mpf(0.2)), x
        assert len({bool(int(s) & (below | above)) for s in status}) == 2     # both sides met


class _Pinocchio:
    """The robot's own dynamics in URDF coordinates: M from CRBA, N from RNEA plus the parsed damping."""

    def __init__(self) -> None:
        self.pin = pytest.importorskip("pinocchio", reason="pinocchio (pip 'pin', a dev dependency) is missing")
        self.model = self.pin.buildModelFromUrdf(str(URDF))
        self.data = self.model.createData()
        self.joints = [self.model.joints[self.model.getJointId(nm)] for nm in ("shoulder", "elbow")]

    def qdd(self, q, dq, tau_elbow: float) -> np.ndarray:
        qp, vp = self.pin.neutral(self.model), np.zeros(self.model.nv)
        for j, qi, vi in zip(self.joints, q, dq, strict=True):
            if j.nq == 2:
                qp[j.idx_q:j.idx_q + 2] = (math.cos(qi), math.sin(qi))
            else:
                qp[j.idx_q] = qi
            vp[j.idx_v] = vi
        M = self.pin.crba(self.model, self.data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        N = self.pin.rnea(self.model, self.data, qp, vp, np.zeros(self.model.nv)) + self.model.damping * vp
        iv = [j.idx_v for j in self.joints]
        rhs = np.array([0.0, tau_elbow]) - N[iv]
        return np.linalg.solve(M[np.ix_(iv, iv)], rhs)


def test_every_claim_holds_on_the_robots_own_dynamics(ctrl, lib):
    """Pointwise on the certified ellipsoid: status 0, |tau| <= tau_max and dV/dt <= -2 alpha V with the
    robot's dynamics; then a run from the boundary (adaptive ODE, the compiled C in the loop)."""
    from scipy.integrate import solve_ivp

    robot = _Pinocchio()
    d = ctrl.design
    P, alpha = np.asarray(d.P), d.spec.alpha
    Pi = ctrl.inversion.Pi
    star = np.array([math.pi, 0.0, 0.0, 0.0])
    rng = np.random.default_rng(5)
    worst = -np.inf
    for _ in range(200):
        v = rng.normal(size=4)
        ebar = v / math.sqrt(v @ P @ v) * 0.999
        x = star - Pi.T @ ebar
        tau, status = lib.control(x)
        assert int(status) == 0 and abs(float(tau[0])) <= 50.0
        xdot = np.concatenate([x[2:], robot.qdd(x[:2], x[2:], float(tau[0]))])
        edot = -Pi @ xdot
        V = ebar @ P @ ebar
        worst = max(worst, (2 * ebar @ P @ edot + 2 * alpha * V) / (1 + abs(2 * ebar @ P @ edot)))
    assert worst <= 1e-9

    def rhs(_t, x):
        tau, _ = lib.control(x)
        return np.concatenate([x[2:], robot.qdd(x[:2], x[2:], float(tau[0]))])

    v = np.array([0.0, 1.0, 0.0, 0.0])
    x0 = star - Pi.T @ (v / math.sqrt(v @ P @ v) * 0.99)
    sol = solve_ivp(rhs, (0, 4), x0, rtol=1e-10, atol=1e-12, dense_output=True, method="LSODA")
    assert sol.success
    ts = np.linspace(0, 4, 200)
    E = np.array([Pi @ (star - sol.sol(t)) for t in ts])
    Vs = np.einsum("ki,ij,kj->k", E, P, E)
    assert np.all(Vs <= Vs[0] * np.exp(-2 * alpha * ts) * (1 + 1e-6) + 1e-12)
    taus = [abs(float(lib.control(sol.sol(t))[0][0])) for t in ts]
    assert max(taus) <= 50.0 and abs(sol.y[0, -1] - math.pi) < 0.2 * math.exp(-alpha * 4) + 1e-9
