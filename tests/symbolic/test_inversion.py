"""The partial inversion (8)-(10): permutation, blocks, and the error system against the true plant."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from lmict.symbolic import Inversion, Split, partial_inversion, plants

NAMES = sorted(plants.LIBRARY)
CASES = [(nm, kind) for nm in NAMES for kind in ("default", "collocated")]


@pytest.fixture(scope="module")
def inversions() -> dict[tuple[str, str], tuple[Inversion, dict]]:
    out = {}
    for nm in NAMES:
        pr = plants.problem(nm)
        out[(nm, "default")] = (partial_inversion(pr.plant, pr.split), pr.box)
        out[(nm, "collocated")] = (partial_inversion(pr.plant, Split.collocated(pr.plant)), pr.box)
    return out


def _states(inv: Inversion, box: dict, rng: np.random.Generator, k: int) -> np.ndarray:
    """States x = [q; dq] whose error -x lies in the suggested box."""
    p = inv.plant
    keys = [f"e_{nm}" for nm in p.names] + [f"de_{nm}" for nm in p.names]
    lo = np.array([-box[s][1] for s in keys])
    hi = np.array([-box[s][0] for s in keys])
    return rng.uniform(lo, hi, (k, 2 * p.n))


@pytest.mark.parametrize(("name", "kind"), CASES)
def test_permutation(inversions, name, kind) -> None:
    inv, box = inversions[(name, kind)]
    p, n = inv.plant, inv.n
    P = inv.Pi
    np.testing.assert_array_equal(P @ P.T, np.eye(2 * n))
    np.testing.assert_array_equal(np.sort(P.sum(axis=0)), np.ones(2 * n))
    # ebar = [e1; e2; de1; de2] with e = -q: the names follow the permutation
    c, r = list(inv.cols_c), list(inv.cols_r)
    want = [f"e_{p.names[j]}" for j in c + r] + [f"de_{p.names[j]}" for j in c + r]
    assert list(inv.state_names) == want
    assert [str(s) for s in ca.vertsplit(inv.ebar)] == want
    rng = np.random.default_rng(0)
    X = rng.normal(size=(20, 2 * n))
    E = inv.e_of_x(X)
    np.testing.assert_array_equal(E, -X @ P.T)
    for x, e in zip(X, E, strict=True):
        np.testing.assert_array_equal(e[:n], -x[c + r])
        np.testing.assert_array_equal(e[n:], -x[[n + j for j in c + r]])
        np.testing.assert_array_equal(inv.x_of_e(e), x)
        xs = np.array(ca.Function("xe", [inv.ebar], [inv.x_of_e(inv.ebar)])(e)).ravel()
        np.testing.assert_array_equal(xs, x)


@pytest.mark.parametrize(("name", "kind"), CASES)
def test_blocks_are_slices_of_M_and_N(inversions, name, kind) -> None:
    inv, box = inversions[(name, kind)]
    p, n = inv.plant, inv.n
    a = list(p.actuated)
    u = [i for i in range(n) if i not in a]
    c = list(inv.cols_c)
    r = [j for j in range(n) if j not in c]
    assert (inv.rows_a, inv.rows_u, inv.cols_c, inv.cols_r) == (tuple(a), tuple(u), tuple(c), tuple(r))
    assert inv.collocated == (kind == "collocated" or set(a) == set(c))
    f = ca.Function("b", [inv.x], [inv.M11, inv.M12, inv.M21, inv.M22, inv.N1, inv.N2])
    rng = np.random.default_rng(1)
    for x in rng.uniform(-np.pi, np.pi, (50, 2 * n)):
        M, N = p.M(x[:n]), p.N(x[:n], x[n:])
        got = [np.array(v, dtype=float) for v in f(x)]
        want = [M[np.ix_(a, c)], M[np.ix_(a, r)], M[np.ix_(u, c)], M[np.ix_(u, r)], N[a], N[u]]
        for g, w in zip(got, want, strict=True):
            np.testing.assert_allclose(g.reshape(w.shape), w, rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize(("name", "kind"), CASES)
def test_error_system_10_is_the_true_error_acceleration(inversions, name, kind) -> None:
    """Solve the plant for (dd q, tau) with dd q1 = -u imposed, independently of (9), and compare."""
    inv, box = inversions[(name, kind)]
    p, n, m = inv.plant, inv.n, inv.m
    c, r = list(inv.cols_c), list(inv.cols_r)
    B = p.input_matrix
    S = np.eye(n)[c]
    rng = np.random.default_rng(2)
    for x in _states(inv, box, rng, 50):
        uu = rng.uniform(-3, 3, m)
        q, dq = x[:n], x[n:]
        K = np.block([[p.M(q), -B], [S, np.zeros((m, m))]])
        sol = np.linalg.solve(K, np.concatenate([-p.N(q, dq), -uu]))
        ddq, tau = sol[:n], sol[n:]
        ebar = inv.e_of_x(x)
        true_dot = -np.concatenate([dq[c + r], ddq[c + r]])
        ed = inv.ebar_dot(ebar, uu)
        np.testing.assert_allclose(ed, true_dot, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(true_dot).max()))
        np.testing.assert_allclose(inv.tau(x, uu), tau, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(tau).max()))


@pytest.mark.parametrize(("name", "kind"), CASES)
def test_origin_is_an_equilibrium_of_10(inversions, name, kind) -> None:
    inv, box = inversions[(name, kind)]
    np.testing.assert_allclose(inv.ebar_dot(np.zeros(2 * inv.n), np.zeros(inv.m)), 0.0, atol=1e-14)
