"""Lagrangian identities of every library plant and the named errors of ``Plant``.

The identities are checked with numbers only: derivatives of M by central finite differences of
``plant.M``, the energy balance along a ``solve_ivp`` trajectory.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lmict.symbolic import Split, partial_inversion, plants
from lmict.symbolic.errors import (
    CouplingSingularError,
    EquilibriumError,
    InertiaError,
    KineticEnergyError,
    PlantDefinitionError,
    SplitError,
)
from lmict.symbolic.model.plant import Plant

NAMES = sorted(plants.LIBRARY)


@pytest.fixture(scope="module", params=NAMES)
def plant(request) -> Plant:
    return plants.get(request.param)


def _dM(plant: Plant, q: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """dM[i] = dM/dq_i by central differences (4th order)."""
    n = plant.n
    out = np.empty((n, n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        out[i] = (-plant.M(q + 2 * e) + 8 * plant.M(q + e)
                  - 8 * plant.M(q - e) + plant.M(q - 2 * e)) / (12 * h)
    return out


def _christoffel_matrix(dM: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C_kj = sum_i Gamma_kij dq_i, Gamma_kij = (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) / 2."""
    gam = 0.5 * (np.einsum("ikj->kij", dM) + np.einsum("jki->kij", dM) - np.einsum("kij->kij", dM))
    return np.einsum("kij,i->kj", gam, dq)


def _rayleigh(plant: Plant) -> ca.Function:
    return plant.dissipation_function


# ---------------------------------------------------------------------- identities
def test_M_symmetric_positive_definite(plant: Plant) -> None:
    rng = np.random.default_rng(1)
    for q in rng.uniform(-np.pi, np.pi, (64, plant.n)):
        M = plant.M(q)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-15 * np.abs(M).max())
        assert np.linalg.eigvalsh(M)[0] > 0


def test_Mdot_minus_2C_is_skew_and_C_dq_is_the_coriolis_part_of_N(plant: Plant) -> None:
    rng = np.random.default_rng(2)
    Dfun = _rayleigh(plant)
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, plant.n)
        dq = rng.uniform(-4, 4, plant.n)
        dM = _dM(plant, q)
        C = _christoffel_matrix(dM, dq)
        Mdot = np.einsum("ikj,i->kj", dM, dq)
        S = Mdot - 2 * C
        scale = max(1.0, np.abs(Mdot).max())
        np.testing.assert_allclose(S, -S.T, rtol=0, atol=1e-8 * scale)
        # N(q, dq) = C dq + dV/dq + dD/ddq, with N(q, 0) = dV/dq; dD/ddq by central differences
        # (exact for a quadratic D)
        dD = np.array([(float(Dfun(q, dq + e)) - float(Dfun(q, dq - e))) / 2e-3
                       for e in 1e-3 * np.eye(plant.n)])
        N = plant.N(q, dq)
        np.testing.assert_allclose(N, C @ dq + plant.N(q, np.zeros(plant.n)) + dD, rtol=1e-7,
                                   atol=1e-8 * max(1.0, np.abs(N).max()))


def test_energy_balance_along_a_trajectory(plant: Plant) -> None:
    """E(t) - E(0) = int_0^t (tau . dq_a - 2 D) dt with a smooth test torque."""
    n, a = plant.n, list(plant.actuated)
    Dfun = _rayleigh(plant)
    amp = 0.2 * np.diag(plant.M(np.zeros(n)))[a]

    def tau(t: float) -> np.ndarray:
        return amp * np.sin(3.0 * t + np.arange(len(a)))

    def rhs(t, z):
        q, dq = z[:n], z[n:2 * n]
        tq = tau(t)
        ddq = plant.forward_dynamics(q, dq, tq)
        power = tq @ dq[a] - 2.0 * float(Dfun(q, dq))
        return np.concatenate([dq, ddq, [power, abs(power)]])

    rng = np.random.default_rng(3)
    z0 = np.concatenate([rng.uniform(-0.05, 0.05, n), rng.uniform(-0.3, 0.3, n), [0.0, 0.0]])
    sol = solve_ivp(rhs, (0.0, 0.6), z0, method="DOP853", rtol=1e-10, atol=1e-12, dense_output=False,
                    t_eval=np.linspace(0, 0.6, 7))
    assert sol.success
    E = np.array([plant.energy(z[:n], z[n:2 * n]) for z in sol.y.T])
    W = sol.y[2 * n]
    # relative to the energy that actually flows (not to the arbitrary offset of V)
    scale = sol.y[2 * n + 1, -1] + np.abs(E - E[0]).max()
    assert sol.y[2 * n + 1, -1] > 1e-5 * abs(E[0])  # the balance is not trivially 0 = 0
    np.testing.assert_allclose(E - E[0], W, rtol=0, atol=1e-7 * scale)


def test_collocated_split(plant: Plant) -> None:
    inv = partial_inversion(plant, Split.collocated(plant))
    assert inv.rows_a == inv.cols_c == plant.actuated
    assert inv.collocated
    u = [i for i in range(plant.n) if i not in plant.actuated]
    assert inv.rows_u == inv.cols_r == tuple(u)
    f = ca.Function("M22", [inv.x], [inv.M22])
    rng = np.random.default_rng(4)
    for q in rng.uniform(-np.pi, np.pi, (32, plant.n)):
        M22 = np.array(f(np.concatenate([q, np.zeros(plant.n)])))
        np.testing.assert_allclose(M22, plant.M(q)[np.ix_(u, u)], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(M22, M22.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(M22)[0] > 0


# ---------------------------------------------------------------------- bad input
def _cartpole_parts(**overrides):
    th, x = ca.SX.sym("theta"), ca.SX.sym("x")
    dth, dx = ca.SX.sym("dtheta"), ca.SX.sym("dx")
    mc, mp, l, I, g = (ca.SX.sym(s) for s in ("m_c", "m_p", "l", "I", "g"))
    params = {"m_c": 2.3, "m_p": 0.2, "l": 0.36, "I": 0.0099, "g": 9.81}
    params.update(overrides)
    T = 0.5 * (mc + mp) * dx**2 + mp * l * ca.cos(th) * dx * dth + 0.5 * (I + mp * l**2) * dth**2
    V = mp * g * l * ca.cos(th)
    syms = {"m_c": mc, "m_p": mp, "l": l, "I": I, "g": g}
    return ca.vertcat(th, x), ca.vertcat(dth, dx), T, V, params, syms


def _lag(parts=None, T=None, V=None, params=None, actuated=("x",), **over) -> Plant:
    q, dq, T0, V0, p0, _ = parts if parts is not None else _cartpole_parts(**over)
    return Plant.from_lagrangian(q, dq, T0 if T is None else T, V0 if V is None else V,
                                 actuated=actuated if actuated is None or isinstance(actuated, str)
                                 else list(actuated), params=p0 if params is None else params,
                                 names=["theta", "x"], name="cp")


NONCOLLOCATED = Split(("theta",))


def test_reference_cartpole_builds() -> None:
    p = _lag()
    assert p.n == 2 and p.m == 1
    partial_inversion(p, NONCOLLOCATED)


def test_from_equations_non_square_M() -> None:
    q, dq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    with pytest.raises(InertiaError, match="square 2 x 2"):
        Plant.from_equations(q, dq, ca.SX.ones(2, 3), ca.SX.zeros(2, 1), actuated=[1])


def test_from_equations_non_symmetric_M() -> None:
    q, dq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    M = ca.vertcat(ca.horzcat(2, 0.1 * ca.cos(q[0])), ca.horzcat(0, 2))
    with pytest.raises(InertiaError, match="symmetric"):
        Plant.from_equations(q, dq, M, ca.SX.zeros(2, 1), actuated=[1])


def test_from_equations_good_input_builds() -> None:
    q, dq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    M = ca.vertcat(ca.horzcat(2, 0.1 * ca.cos(q[0])), ca.horzcat(0.1 * ca.cos(q[0]), 2))
    p = Plant.from_equations(q, dq, M, ca.vertcat(-ca.sin(q[0]), 0), actuated=[1])
    np.testing.assert_allclose(p.M([0.3, 0.0]), [[2, 0.1 * math.cos(0.3)], [0.1 * math.cos(0.3), 2]])


def test_negative_mass_is_not_positive_definite() -> None:
    with pytest.raises(InertiaError, match=r"not positive definite at q = \[") as ei:
        _lag(m_c=-5.0)
    assert "smallest eigenvalue" in str(ei.value)


def test_kinetic_energy_with_linear_terms_gets_its_gyroscopic_terms() -> None:
    """T = 1/2 dq' M dq + b(q)' dq + c(q): N gains (J_b - J_b') dq - grad c, exactly as Euler-Lagrange says.

    A constant b changes nothing; b = (0, k sin(theta)) adds k cos(theta) dtheta to the x row and
    -k cos(theta) dx to the theta row; c = -V' acts like the potential V'.
    """
    parts = q, dq, T, V, p, syms = _cartpole_parts()
    base = _lag(parts)
    same = _lag(parts, T=T + syms["m_p"] * dq[1])
    rng = np.random.default_rng(5)
    k = 0.7
    gyro = _lag(parts, T=T + k * ca.sin(q[0]) * dq[1] + 0.3 * ca.cos(q[0]))
    for qq, dd in zip(rng.uniform(-1, 1, (8, 2)), rng.uniform(-2, 2, (8, 2)), strict=True):
        np.testing.assert_allclose(same.N(qq, dd), base.N(qq, dd), rtol=1e-13, atol=1e-13)
        want = base.N(qq, dd) + np.array([-k * math.cos(qq[0]) * dd[1], k * math.cos(qq[0]) * dd[0]]) \
            + np.array([0.3 * math.sin(qq[0]), 0.0])
        np.testing.assert_allclose(gyro.N(qq, dd), want, rtol=1e-12, atol=1e-12)


def test_kinetic_energy_cubic_in_dq() -> None:
    parts = q, dq, T, V, p, syms = _cartpole_parts()
    with pytest.raises(KineticEnergyError, match="not quadratic"):
        _lag(parts, T=T + 0.1 * dq[1] ** 3)


@pytest.mark.parametrize(
    ("actuated", "commanded", "phrase"),
    [
        (["x"], ["theta", "x"], "commanded has 2 coordinates but there are m = 1"),
        (["theta", "x"], ["theta", "x"], "underactuated design needs 1 <= m < n"),
        (["x", "x"], ["theta"], "names a coordinate twice"),
        (["x"], ["y"], "unknown coordinate name 'y'"),
    ],
)
def test_bad_split(actuated, commanded, phrase) -> None:
    full = _lag(actuated=["theta", "x"])          # a fully actuated model: any split of its rows
    with pytest.raises(SplitError, match=phrase):
        partial_inversion(full, Split(tuple(commanded), tuple(actuated)))


@pytest.mark.parametrize(("actuated", "phrase"), [
    ([], "empty"), (["x", "x"], "names a coordinate twice"), ([5], "index 5 is out of range"),
    ([1], None), ([-1], "index -1 is out of range"), ([1.0], "must be coordinate indices or names"),
    (None, "give a list"), ("x", "give a list")])
def test_bad_actuated_rows(actuated, phrase) -> None:
    if phrase is None:
        assert _lag(actuated=actuated).actuated == (1,)
        return
    with pytest.raises(SplitError, match=phrase):
        _lag(actuated=actuated)


def test_a_split_row_without_actuator_is_refused() -> None:
    with pytest.raises(SplitError, match="no actuator"):
        partial_inversion(plants.cartpole(), Split(("x",), ("theta",)))


def test_undeclared_symbol_is_named() -> None:
    parts = q, dq, T, V, p, syms = _cartpole_parts()
    k = ca.SX.sym("k_spring")
    with pytest.raises(PlantDefinitionError, match="'k_spring'.*neither a coordinate nor a declared"):
        _lag(parts, V=V + 0.5 * k * q[1] ** 2)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_parameter(bad) -> None:
    with pytest.raises(PlantDefinitionError, match="'g'.*not finite"):
        _lag(g=bad)
    with pytest.raises(PlantDefinitionError, match="not finite"):
        plants.cartpole().with_params(l=bad)


@pytest.mark.parametrize(("bad", "phrase"), [("9.81", r"'9\.81' \(str\)"), (True, r"True \(bool\)"),
                                             (np.bool_(False), r"np.False_ \(bool\)"),
                                             (1 + 0j, r"\(1\+0j\) \(complex\)"),
                                             (None, r"None \(NoneType\)"),
                                             (10**400, "an integer of 1329 bits, beyond the double range")],
                         ids=["str", "bool", "numpy-bool", "complex", "None", "huge-int"])
def test_a_parameter_that_is_not_a_real_number_is_refused_not_converted(bad, phrase) -> None:
    """float("9.81") and float(True) would succeed: a string or a boolean is refused by name instead."""
    with pytest.raises(PlantDefinitionError, match="parameter 'g' has value " + phrase):
        _lag(g=bad)
    with pytest.raises(PlantDefinitionError, match="parameter 'l' has value " + phrase):
        plants.cartpole().with_params(l=bad)
    assert plants.cartpole().with_params(l=np.float64(0.5), m_p=1).params["m_p"] == 1.0   # numpy reals, ints: fine


def test_singular_M22_at_origin() -> None:
    """Coupling m_p l sin(theta) vanishes at theta = 0: theta cannot be commanded through the cart row."""
    q, dq, T, V, p, s = _cartpole_parts()
    T = (0.5 * (s["m_c"] + s["m_p"]) * dq[1] ** 2 + s["m_p"] * s["l"] * ca.sin(q[0]) * dq[1] * dq[0]
         + 0.5 * (s["I"] + s["m_p"] * s["l"] ** 2) * dq[0] ** 2)
    plant = _lag((q, dq, T, V, p, s), T=T)
    with pytest.raises(CouplingSingularError, match="singular at the origin"):
        partial_inversion(plant, NONCOLLOCATED)
    # the collocated split of the same plant has M22 = M[theta, theta] > 0 and works
    partial_inversion(plant, Split(("x",)))


def test_origin_not_an_equilibrium() -> None:
    q, dq, T, V, p, s = _cartpole_parts()
    plant = _lag((q, dq, T, V, p, s), V=s["m_p"] * s["g"] * s["l"] * ca.sin(q[0]))
    with pytest.raises(EquilibriumError, match="not an exact equilibrium"):
        partial_inversion(plant, NONCOLLOCATED)
