"""The plant library against hand-written textbook equations of motion.

Every M(q) and N(q, dq) below is typed in from the reference as a plain numpy formula (no
CasADi, no Lagrangian), so a wrong energy in ``symbolic/library/plants.py`` or a wrong derivation in
``symbolic/model/plant.py`` shows up as a mismatch.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable

import casadi as ca
import numpy as np
import pytest

from lmict.symbolic import partial_inversion, plants
from lmict.symbolic.library import lagrangians
from lmict.symbolic.model.plant import Plant

N_POINTS = 64
RTOL = 1e-10

# Cited values (see the docstrings of symbolic/library/plants.py); the test pins them.
ARM3 = {"m_1": 1.0, "m_2": 1.0, "m_3": 1.0, "l_1": 1.0, "l_2": 1.0, "l_c1": 0.5, "l_c2": 0.5, "l_c3": 0.5,
        "I_1": 1 / 12, "I_2": 1 / 12, "I_3": 1 / 12, "g": 9.81}
CITED = {
    "arm3_paa": ARM3,
    "arm3_aap": ARM3,
    "cartpole": {"g": 9.81, "l": 0.36, "m_c": 2.3, "m_p": 0.2, "I": 0.0099, "b": 5e-5, "d": 0.005},
    "acrobot": {"m_1": 1.0, "m_2": 1.0, "l_1": 1.0, "l_c1": 0.5, "l_c2": 1.0, "I_1": 0.083, "I_2": 0.33,
                "g": 9.8},
    "pendubot": {"p_1": 0.0308, "p_2": 0.0106, "p_3": 0.0095, "p_4": 0.2086, "p_5": 0.0630, "g": 9.81},
    "furuta": {"m_1": 0.300, "m_2": 0.075, "L_1": 0.278, "l_1": 0.150, "l_2": 0.148, "J_1": 2.48e-2,
               "J_2": 3.86e-3, "b_1": 1.0e-4, "b_2": 2.8e-4, "g": 9.81},
    "double_cartpole": {"m_0": 1.5, "m_1": 0.5, "m_2": 0.75, "L_1": 0.5, "L_2": 0.75, "g": 9.8},
    "reaction_wheel": {"m_1": 0.1, "m_2": 0.2, "l_1": 0.2, "l_c1": 0.1, "I_1": 3.33e-4, "I_2": 2.5e-4,
                       "b_1": 1.0e-4, "b_2": 2.0e-5, "g": 9.81},
}


# ---------------------------------------------------------------------- hand-written models
def cartpole_MN(p, q, dq):
    """Paper eq. (14) / any textbook: q = (theta, x)."""
    th, _ = q
    dth, dx = dq
    mlc = p["m_p"] * p["l"] * np.cos(th)
    M = np.array([[p["I"] + p["m_p"] * p["l"] ** 2, mlc], [mlc, p["m_c"] + p["m_p"]]])
    N = np.array([-p["m_p"] * p["l"] * p["g"] * np.sin(th) + p["d"] * dth,
                  -p["m_p"] * p["l"] * dth**2 * np.sin(th) + p["b"] * dx])
    return M, N


def acrobot_MN(p, q, dq):
    """Spong (1995) eqs. (1)-(4), theta1 from upright: d_ij, h_i and phi_i."""
    m1, m2, l1, lc1, lc2, I1, I2, g = (p[k] for k in ("m_1", "m_2", "l_1", "l_c1", "l_c2", "I_1", "I_2", "g"))
    q1, q2 = q
    dq1, dq2 = dq
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(q2)) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * np.cos(q2)) + I2
    d22 = m2 * lc2**2 + I2
    h1 = -m2 * l1 * lc2 * np.sin(q2) * dq2**2 - 2 * m2 * l1 * lc2 * np.sin(q2) * dq2 * dq1
    h2 = m2 * l1 * lc2 * np.sin(q2) * dq1**2
    phi2 = -m2 * lc2 * g * np.sin(q1 + q2)
    phi1 = -(m1 * lc1 + m2 * l1) * g * np.sin(q1) + phi2
    return np.array([[d11, d12], [d12, d22]]), np.array([h1 + phi1, h2 + phi2])


def pendubot_MN(p, q, dq):
    """Block (1996): lumped theta_1..theta_5 (here p_1..p_5), angles from upright."""
    p1, p2, p3, p4, p5, g = (p[k] for k in ("p_1", "p_2", "p_3", "p_4", "p_5", "g"))
    q1, q2 = q
    dq1, dq2 = dq
    M = np.array([[p1 + p2 + 2 * p3 * np.cos(q2), p2 + p3 * np.cos(q2)], [p2 + p3 * np.cos(q2), p2]])
    C = p3 * np.sin(q2) * np.array([[-dq2, -dq2 - dq1], [dq1, 0.0]])
    G = np.array([-p4 * g * np.sin(q1) - p5 * g * np.sin(q1 + q2), -p5 * g * np.sin(q1 + q2)])
    return M, C @ np.asarray(dq) + G


def furuta_MN(p, q, dq):
    """Cazzolato & Prime (2011) eq. (33) with theta2 = alpha + pi (alpha from upright)."""
    m1, m2, L1, l1, l2, J1, J2, b1, b2, g = (
        p[k] for k in ("m_1", "m_2", "L_1", "l_1", "l_2", "J_1", "J_2", "b_1", "b_2", "g"))
    _, th2 = q[0], q[1] + np.pi
    dth1, dth2 = dq
    J0h = J1 + m1 * l1**2 + m2 * L1**2
    J2h = J2 + m2 * l2**2
    # the paper's rows in theta2 (theta2 = 0 hanging down)
    M = np.array([[J0h + J2h * np.sin(th2) ** 2, m2 * L1 * l2 * np.cos(th2)],
                  [m2 * L1 * l2 * np.cos(th2), J2h]])
    N = np.array([-m2 * L1 * l2 * np.sin(th2) * dth2**2 + J2h * np.sin(2 * th2) * dth1 * dth2 + b1 * dth1,
                  -0.5 * J2h * np.sin(2 * th2) * dth1**2 + b2 * dth2 + g * m2 * l2 * np.sin(th2)])
    return M, N


def double_cartpole_MN(p, q, dq):
    """Bogdanov (2004) eqs. (2)-(5): D(theta), C(theta, dtheta), G(theta) with d_1..d_6, f_1, f_2."""
    m0, m1, m2, L1, L2, g = (p[k] for k in ("m_0", "m_1", "m_2", "L_1", "L_2", "g"))
    _, t1, t2 = q
    _, dt1, dt2 = dq
    d1 = m0 + m1 + m2
    d2 = (0.5 * m1 + m2) * L1
    d3 = 0.5 * m2 * L2
    d4 = (m1 / 3 + m2) * L1**2
    d5 = 0.5 * m2 * L1 * L2
    d6 = m2 * L2**2 / 3
    f1 = (0.5 * m1 + m2) * L1 * g
    f2 = 0.5 * m2 * L2 * g
    D = np.array([[d1, d2 * np.cos(t1), d3 * np.cos(t2)],
                  [d2 * np.cos(t1), d4, d5 * np.cos(t1 - t2)],
                  [d3 * np.cos(t2), d5 * np.cos(t1 - t2), d6]])
    C = np.array([[0.0, -d2 * np.sin(t1) * dt1, -d3 * np.sin(t2) * dt2],
                  [0.0, 0.0, d5 * np.sin(t1 - t2) * dt2],
                  [0.0, -d5 * np.sin(t1 - t2) * dt1, 0.0]])
    G = np.array([0.0, -f1 * np.sin(t1), -f2 * np.sin(t2)])
    return D, C @ np.asarray(dq) + G


def reaction_wheel_MN(p, q, dq):
    """Astrom, Block & Spong (2007) ch. 2: constant inertia, gravity on the pendulum only."""
    m1, m2, l1, lc1, I1, I2, b1, b2, g = (
        p[k] for k in ("m_1", "m_2", "l_1", "l_c1", "I_1", "I_2", "b_1", "b_2", "g"))
    th = q[0]
    J = m1 * lc1**2 + m2 * l1**2 + I1 + I2
    M = np.array([[J, I2], [I2, I2]])
    N = np.array([-(m1 * lc1 + m2 * l1) * g * np.sin(th) + b1 * dq[0], b2 * dq[1]])
    return M, N


def _arm3_M_G(p, q):
    """Textbook closed form of a planar 3-link arm, relative angles from the upright (Spong, Hutchinson &
    Vidyasagar sec. 7.4, three links): M(q) and the gravity vector dV/dq."""
    m1, m2, m3, l1, l2, lc1, lc2, lc3, I1, I2, I3, g = (p[k] for k in (
        "m_1", "m_2", "m_3", "l_1", "l_2", "l_c1", "l_c2", "l_c3", "I_1", "I_2", "I_3", "g"))
    q1, q2, q3 = q
    c2, c3, c23 = np.cos(q2), np.cos(q3), np.cos(q2 + q3)
    M11 = I1 + I2 + I3 + m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + m3 * (
        l1**2 + l2**2 + lc3**2 + 2 * l1 * l2 * c2 + 2 * l1 * lc3 * c23 + 2 * l2 * lc3 * c3)
    M12 = I2 + I3 + m2 * (lc2**2 + l1 * lc2 * c2) + m3 * (l2**2 + lc3**2 + l1 * l2 * c2 + l1 * lc3 * c23
                                                         + 2 * l2 * lc3 * c3)
    M13 = I3 + m3 * (lc3**2 + l1 * lc3 * c23 + l2 * lc3 * c3)
    M22 = I2 + I3 + m2 * lc2**2 + m3 * (l2**2 + lc3**2 + 2 * l2 * lc3 * c3)
    M23 = I3 + m3 * (lc3**2 + l2 * lc3 * c3)
    M33 = I3 + m3 * lc3**2
    M = np.array([[M11, M12, M13], [M12, M22, M23], [M13, M23, M33]])
    s1, s12, s123 = np.sin(q1), np.sin(q1 + q2), np.sin(q1 + q2 + q3)
    G = -g * np.array([(m1 * lc1 + m2 * l1 + m3 * l1) * s1 + (m2 * lc2 + m3 * l2) * s12 + m3 * lc3 * s123,
                       (m2 * lc2 + m3 * l2) * s12 + m3 * lc3 * s123, m3 * lc3 * s123])
    return M, G


def arm3_MN(p, q, dq, h=1e-5):
    """The textbook M and N = C(q, dq) dq + G(q), the Christoffel symbols of the hand M by central
    differences (no CasADi, no Lagrangian)."""
    M, G = _arm3_M_G(p, q)
    dM = np.empty((3, 3, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        dM[i] = (-_arm3_M_G(p, q + 2 * e)[0] + 8 * _arm3_M_G(p, q + e)[0] - 8 * _arm3_M_G(p, q - e)[0]
                 + _arm3_M_G(p, q - 2 * e)[0]) / (12 * h)
    gam = 0.5 * (np.einsum("ikj->kij", dM) + np.einsum("jki->kij", dM) - np.einsum("kij->kij", dM))
    C = np.einsum("kij,i->kj", gam, dq)
    return M, C @ np.asarray(dq) + G


HAND: dict[str, Callable] = {
    "cartpole": cartpole_MN,
    "acrobot": acrobot_MN,
    "pendubot": pendubot_MN,
    "furuta": furuta_MN,
    "double_cartpole": double_cartpole_MN,
    "reaction_wheel": reaction_wheel_MN,
    "arm3_paa": arm3_MN,
    "arm3_aap": arm3_MN,
}

NAMES = sorted(plants.LIBRARY)


@pytest.fixture(scope="module", params=NAMES)
def plant(request) -> Plant:
    return plants.get(request.param)


def _points(n: int, k: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (k, n)), rng.uniform(-5.0, 5.0, (k, n))


def _box_state(plant: Plant, rng: np.random.Generator, k: int) -> np.ndarray:
    """k plant states x = [q; dq] with e = -x inside the suggested box."""
    box = plants.problem(plant.name).box
    inv_names = [f"e_{nm}" for nm in plant.names] + [f"de_{nm}" for nm in plant.names]
    lo = np.array([-box[s][1] for s in inv_names])
    hi = np.array([-box[s][0] for s in inv_names])
    return rng.uniform(lo, hi, (k, 2 * plant.n))


def test_every_library_plant_has_a_hand_model() -> None:
    assert set(HAND) == set(plants.LIBRARY)


def test_cited_parameter_values(plant: Plant) -> None:
    assert dict(plant.params) == CITED[plant.name]
    assert plant.source


def test_M_and_N_match_textbook(plant: Plant) -> None:
    Q, DQ = _points(plant.n, N_POINTS, seed=zlib.crc32(plant.name.encode()))
    for q, dq in zip(Q, DQ, strict=True):
        M_ref, N_ref = HAND[plant.name](plant.params, q, dq)
        tol = RTOL if plant.n < 3 else 1e-8          # the 3-link reference differentiates M numerically
        np.testing.assert_allclose(plant.M(q), M_ref, rtol=RTOL, atol=RTOL * np.abs(M_ref).max())
        np.testing.assert_allclose(plant.N(q, dq), N_ref, rtol=tol, atol=tol * np.abs(N_ref).max())


def test_upright_is_zero_and_an_equilibrium(plant: Plant) -> None:
    """q = 0 is the target: no unactuated generalized force there (gravity points along the poles)."""
    N0 = plant.N(np.zeros(plant.n), np.zeros(plant.n))
    unact = [i for i in range(plant.n) if i not in plant.actuated]
    np.testing.assert_allclose(N0[unact], 0.0, atol=1e-14)


def test_suggested_box_has_every_coordinate(plant: Plant) -> None:
    box = plants.problem(plant.name).box
    want = {f"e_{nm}" for nm in plant.names} | {f"de_{nm}" for nm in plant.names}
    assert set(box) == want
    for lo, hi in box.values():
        assert lo < 0.0 < hi


def test_the_plant_is_the_model_only(plant: Plant) -> None:
    """No design choice lives in the plant: the split and box come with a DesignProblem."""
    for attr in ("commanded", "box", "spec"):
        assert not hasattr(plant, attr)
    assert all(plant.units.of(nm) for nm in plant.names)      # library plants carry their units


def test_cartpole_blocks_are_paper_eq14() -> None:
    pr = plants.problem("cartpole")
    p = pr.plant
    inv = partial_inversion(p, pr.split)
    assert (p.names, p.actuated, inv.cols_c) == (("theta", "x"), (1,), (0,))
    g, l, mc, mp, I, b, d = (CITED["cartpole"][k] for k in ("g", "l", "m_c", "m_p", "I", "b", "d"))
    f = ca.Function("blocks", [inv.x], [inv.M11, inv.M12, inv.M21, inv.M22, inv.N1, inv.N2])
    rng = np.random.default_rng(14)
    for _ in range(N_POINTS):
        th, x, dth, dx = rng.uniform(-3, 3, 4)
        M11, M12, M21, M22, N1, N2 = (float(v) for v in f(np.array([th, x, dth, dx])))
        assert M11 == pytest.approx(mp * l * np.cos(th), rel=RTOL, abs=1e-14)
        assert M22 == pytest.approx(mp * l * np.cos(th), rel=RTOL, abs=1e-14)
        assert M12 == pytest.approx(mp + mc, rel=RTOL)
        assert M21 == pytest.approx(I + mp * l**2, rel=RTOL)
        assert N1 == pytest.approx(-mp * l * dth**2 * np.sin(th) + b * dx, rel=RTOL, abs=1e-14)
        assert N2 == pytest.approx(-mp * l * g * np.sin(th) + d * dth, rel=RTOL, abs=1e-14)


def test_cartpole_spec_matches_cartpole_function() -> None:
    """The backend-neutral spec (used by the benchmark) derives the same model as ``cartpole()``."""
    a, b = plants.cartpole(), lagrangians.SPECS["cartpole"].build()
    assert (a.names, a.actuated, dict(a.params), a.units) == (b.names, b.actuated, dict(b.params), b.units)
    Q, DQ = _points(2, 16, seed=3)
    for q, dq in zip(Q, DQ, strict=True):
        np.testing.assert_allclose(a.M(q), b.M(q), rtol=1e-14)
        np.testing.assert_allclose(a.N(q, dq), b.N(q, dq), rtol=1e-14, atol=1e-15)


def test_get_unknown_plant_names_the_library() -> None:
    from lmict.symbolic.errors import PlantDefinitionError

    with pytest.raises(PlantDefinitionError, match="no plant 'nope'.*acrobot"):
        plants.get("nope")


def test_torque_map_9_and_error_system_10(plant: Plant) -> None:
    """tau of (9) makes dd q1 = -u in the true plant, and (10) is the true dd e2."""
    inv = partial_inversion(plant, plants.problem(plant.name).split)
    n, m = plant.n, plant.m
    c, r = list(inv.cols_c), list(inv.cols_r)
    rng = np.random.default_rng(9)
    for x in _box_state(plant, rng, N_POINTS):
        u = rng.uniform(-3, 3, m)
        tau = inv.tau(x, u)
        ddq = plant.forward_dynamics(x[:n], x[n:], tau)
        np.testing.assert_allclose(ddq[c], -u, rtol=1e-9, atol=1e-9)
        ebar = inv.e_of_x(x)
        ed = inv.ebar_dot(ebar, u)
        np.testing.assert_allclose(ed[:n], ebar[n:], rtol=0, atol=1e-14)
        np.testing.assert_allclose(ed[n:n + m], u, rtol=0, atol=1e-14)
        np.testing.assert_allclose(ed[n + m:], -ddq[r], rtol=1e-9, atol=1e-9 * max(1.0, np.abs(ddq).max()))


def test_centre_of_mass_and_textbook_forms_give_the_same_sector_model():
    """The library arm writes T from centre-of-mass velocities; the same arm from the textbook closed form
    (relative angles, cos q2, cos q3, cos(q2 + q3)) gives identical M, N after the trigonometric
    normalization, hence the same sector model, nonlinearity by nonlinearity, and the same bounds."""
    from lmict.symbolic import DesignProblem, Split, polytope_of

    lib = plants.get("arm3_aap")
    q = [ca.SX.sym(f"q{k}") for k in (1, 2, 3)]
    dq = [ca.SX.sym(f"dq{k}") for k in (1, 2, 3)]
    ps = {k: ca.SX.sym(k) for k in ARM3}

    p = ps
    c2, c3, c23 = ca.cos(q[1]), ca.cos(q[2]), ca.cos(q[1] + q[2])
    M11 = p["I_1"] + p["I_2"] + p["I_3"] + p["m_1"] * p["l_c1"] ** 2 + p["m_2"] * (
        p["l_1"] ** 2 + p["l_c2"] ** 2 + 2 * p["l_1"] * p["l_c2"] * c2) + p["m_3"] * (
        p["l_1"] ** 2 + p["l_2"] ** 2 + p["l_c3"] ** 2 + 2 * p["l_1"] * p["l_2"] * c2
        + 2 * p["l_1"] * p["l_c3"] * c23 + 2 * p["l_2"] * p["l_c3"] * c3)
    M12 = p["I_2"] + p["I_3"] + p["m_2"] * (p["l_c2"] ** 2 + p["l_1"] * p["l_c2"] * c2) + p["m_3"] * (
        p["l_2"] ** 2 + p["l_c3"] ** 2 + p["l_1"] * p["l_2"] * c2 + p["l_1"] * p["l_c3"] * c23
        + 2 * p["l_2"] * p["l_c3"] * c3)
    M13 = p["I_3"] + p["m_3"] * (p["l_c3"] ** 2 + p["l_1"] * p["l_c3"] * c23 + p["l_2"] * p["l_c3"] * c3)
    M22 = p["I_2"] + p["I_3"] + p["m_2"] * p["l_c2"] ** 2 + p["m_3"] * (
        p["l_2"] ** 2 + p["l_c3"] ** 2 + 2 * p["l_2"] * p["l_c3"] * c3)
    M23 = p["I_3"] + p["m_3"] * (p["l_c3"] ** 2 + p["l_2"] * p["l_c3"] * c3)
    M33 = p["I_3"] + p["m_3"] * p["l_c3"] ** 2
    M = ca.blockcat([[M11, M12, M13], [M12, M22, M23], [M13, M23, M33]])
    dqv = ca.vertcat(*dq)
    T = 0.5 * ca.mtimes([dqv.T, M, dqv])
    a1, a2, a3 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    V = p["g"] * (p["m_1"] * p["l_c1"] * ca.cos(a1) + p["m_2"] * (p["l_1"] * ca.cos(a1) + p["l_c2"] * ca.cos(a2))
                  + p["m_3"] * (p["l_1"] * ca.cos(a1) + p["l_2"] * ca.cos(a2) + p["l_c3"] * ca.cos(a3)))
    text = Plant.from_lagrangian(ca.vertcat(*q), dqv, T, V, actuated=["q1", "q2"], params=dict(ARM3),
                                 names=["q1", "q2", "q3"], name="arm3_textbook")
    for qq in np.random.default_rng(0).uniform(-1, 1, (5, 3)):
        np.testing.assert_allclose(text.M(qq), lib.M(qq), rtol=1e-14, atol=1e-15)
    box = {f"e_q{k}": 0.1 for k in (1, 2, 3)} | {f"de_q{k}": 0.5 for k in (1, 2, 3)}
    pa = polytope_of(DesignProblem(lib, Split(("q1", "q2")), box))
    pb = polytope_of(DesignProblem(text, Split(("q1", "q2")), box))
    assert pa.sector.p == pb.sector.p == 7
    assert [z.label for z in pa.sector.z] == [z.label for z in pb.sector.z]
    for za, zb in zip(pa.bounds.z, pb.bounds.z, strict=True):
        assert abs(za.lower - zb.lower) <= 1e-6 and abs(za.upper - zb.upper) <= 1e-6
