"""Compiled C vs the Python reference and vs its numpy replay, status codes, batch, single precision, linking."""

from __future__ import annotations

import numpy as np
import pytest

from lmict import codegen
from lmict.codegen.states import box_states
from lmict.symbolic import controller_for, plants
from lmict.symbolic.errors import CodegenError
from lmict.symbolic.machine.floating import law_program
from lmict.symbolic.machine.program import single_program
from lmict.symbolic.machine.rounding import single_precision_bound

pytestmark = pytest.mark.needs_cc

#: the documented agreement of the double law with the Python reference (its sin/cos are libm's)
PYTHON_RTOL = 1e-12


def _edge_states(ctrl, rng) -> np.ndarray:
    """ebar on the box faces, just inside/outside them, with exact zeros and 1e-9 in each coordinate
    (the removable singularities sit at ebar_k = 0), mapped to x = -Pi^T ebar."""
    box = ctrl.sector.box
    lo, hi = box.lo, box.hi
    nx = ctrl.nx
    rows = []
    for k in range(nx):
        for v in (lo[k], hi[k], lo[k] * (1 - 1e-12), hi[k] * (1 - 1e-12), lo[k] * (1 + 1e-9),
                  hi[k] * (1 + 1e-9),
                  lo[k] * 1.5, hi[k] * 1.5, 0.0, 1e-9, -1e-9, 1e-4, -1e-4, 1e-4 * (1 - 1e-12), 5e-5):
            E = rng.uniform(lo, hi, size=(50, nx))
            E[:, k] = v
            rows.append(E)
    E = np.vstack(rows)
    # all corners of the box and the origin, and the singular coordinate tiny with the rest random
    corners = np.array(np.meshgrid(*[[lo[k], hi[k]] for k in range(nx)])).reshape(nx, -1).T
    tiny = rng.uniform(lo, hi, size=(2000, nx))
    tiny[:, 0] = rng.choice([0.0, 1e-9, -1e-9, 1e-12, -0.0, 1e-300], size=2000)
    E = np.vstack([E, corners, np.zeros((1, nx)), tiny])
    return ctrl.inversion.x_of_e(E)


def _assert_matches(lib, ctrl, X):
    """C vs Python to the documented tolerance, statuses equal, and C = its numpy replay bit for bit."""
    T, S = lib.control_batch(X)
    ref = ctrl.evaluate(X)
    err = np.abs(T - ref["tau"]) / np.maximum(1.0, np.abs(ref["tau"]))
    assert err.max() <= PYTHON_RTOL, err.max()
    np.testing.assert_array_equal(S, ref["status"])
    replay = law_program(ctrl).evaluate(X, "double")["tau"]
    assert np.array_equal(T.view(np.uint64), replay.view(np.uint64))
    return S


def test_random_states_in_box_match_reference(lib, ctrl):
    X = box_states(ctrl, 100_000, seed=11)
    S = _assert_matches(lib, ctrl, X)
    assert (S == 0).any() and (S > 0).any()  # both inside and outside the ellipsoid are exercised
    assert lib.sha256 == codegen.make_spec(ctrl).sha256


def test_edges_outside_and_singular_coordinates(lib, ctrl):
    X = _edge_states(ctrl, np.random.default_rng(5))
    S = _assert_matches(lib, ctrl, X)
    E = ctrl.inversion.e_of_x(X)
    box = ctrl.sector.box
    for k in range(ctrl.nx):  # the status bits of a face are set exactly when the coordinate leaves it
        np.testing.assert_array_equal((S >> (2 * k)) & 1, E[:, k] < box.lo[k])
        np.testing.assert_array_equal((S >> (2 * k + 1)) & 1, E[:, k] > box.hi[k])
    V = ctrl.evaluate(X)["V"]
    np.testing.assert_array_equal((S >> ctrl.ellipsoid_bit) & 1, V > 1.0)
    tiny = np.abs(E[:, 0]) < 1e-8
    assert tiny.sum() > 1000 and np.all(np.isfinite(lib.control_batch(X[tiny])[0]))


def test_status_codes_outside_and_nonfinite(lib, ctrl):
    box = ctrl.sector.box
    e = np.zeros(ctrl.nx)
    assert lib.control(ctrl.inversion.x_of_e(e))[1] == 0
    for k in range(ctrl.nx):
        for bit, v in ((2 * k, box.lo[k] * 1.01), (2 * k + 1, box.hi[k] * 1.01)):
            e = np.zeros(ctrl.nx)
            e[k] = v
            tau, st = lib.control(ctrl.inversion.x_of_e(e))
            assert st & (1 << bit) and st > 0
            assert st & ~((1 << bit) | (1 << ctrl.ellipsoid_bit)) == 0
            ref = ctrl.evaluate(ctrl.inversion.x_of_e(e))["tau"]
            assert np.all(np.abs(tau - ref) <= PYTHON_RTOL * np.maximum(1, np.abs(ref)))
    x0 = box_states(ctrl, 1, seed=3)[0]
    for k in range(ctrl.nx):
        for bad in (np.nan, np.inf, -np.inf):
            x = x0.copy()
            x[k] = bad
            tau, st = lib.control(x)
            assert st == -1 and np.all(tau == 0.0)
    X = np.tile(x0, (6, 1))
    X[1, 0], X[3, 2], X[5, 3] = np.nan, np.inf, -np.inf
    T, S = lib.control_batch(X)
    np.testing.assert_array_equal(S, [ctrl.evaluate(x0)["status"], -1] * 3)
    assert np.all(T[[1, 3, 5]] == 0) and np.all(T[[0, 2, 4]] == T[0])
    np.testing.assert_array_equal(S, ctrl.evaluate(X)["status"])


def test_finite_but_huge_states_never_give_a_nonfinite_tau(lib, ctrl):
    """Issue 10.3: a finite x whose V or tau overflows gets status -2 and tau = 0, in C and in Python."""
    X = np.array([[-0.1, -1e308, 0, 0], [1e308, 0, 0, 0], [0, 0, 1e200, 0], [0, 0, 0, -1e160], [0, 1e155, 0, 0]])
    T, S = lib.control_batch(X)
    ref = ctrl.evaluate(X)
    assert np.all(S == -2) and np.all(T == 0)
    np.testing.assert_array_equal(S, ref["status"])
    assert np.all(ref["tau"] == 0)
    rng = np.random.default_rng()
    big = rng.choice([-1, 1], (20_000, 4)) * 10.0 ** rng.uniform(-320, 308, (20_000, 4))
    T, S = lib.control_batch(big)
    ok = S >= 0
    assert np.all(np.isfinite(T[ok])) and np.all(T[~ok] == 0) and not np.any(S == -1)
    ref = ctrl.evaluate(big)
    assert np.all(np.isfinite(ref["tau"])) and np.all(ref["tau"][ref["status"] < 0] == 0)


def test_batch_equals_single_calls(lib, ctrl):
    X = np.vstack([box_states(ctrl, 1500, seed=21), _edge_states(ctrl, np.random.default_rng(2))[::7]])
    T, S = lib.control_batch(X)
    for i in range(len(X)):
        t, s = lib.control(X[i])
        assert s == S[i]
        assert np.array_equal(t, T[i])
    with pytest.raises(ValueError):
        lib.control(np.zeros(ctrl.nx + 1))
    with pytest.raises(ValueError):
        lib.control_batch(np.zeros((3, ctrl.nx - 1)))
    T0, S0 = lib.control_batch(np.zeros((0, ctrl.nx)))
    assert T0.shape == (0, ctrl.nu) and S0.shape == (0,)


def test_single_precision_within_its_proved_bound(ctrl, tmp_path):
    """The single law: bit for bit its float32 replay; |tau_f - tau_d| within the proved bound at states drawn
    afresh each run; the box bits of the status exactly those of the double law; the ellipsoid bit differs only
    where |V_d - 1| is within the proved bound of V."""
    codegen.generate(ctrl, tmp_path / "src", precision="single")
    lib = codegen.load(codegen.build_shared(tmp_path / "src", tmp_path / "build"))
    assert lib.dtype == np.float32
    prog = law_program(ctrl)
    bound = single_precision_bound(prog, ctrl)
    rng = np.random.default_rng()
    X32 = np.vstack([box_states(ctrl, 50_000, seed=int(rng.integers(2**31))),
                     _edge_states(ctrl, rng)]).astype(np.float32)
    inside = ctrl.sector.box.contains(ctrl.inversion.e_of_x(X32.astype(float)))
    T, S = lib.control_batch(X32)
    assert np.array_equal(T.view(np.uint32), single_program(prog).evaluate(X32, "single")["tau"].view(np.uint32))
    double = prog.evaluate(X32.astype(float), "double")  # the double law (= the compiled double C)
    Td, Vd = double["tau"], double["V"][:, 0]
    Sd = ctrl.evaluate(X32.astype(float))["status"]
    diff = np.abs(T.astype(float) - Td)[inside]
    assert np.all(diff <= np.array(bound["tau"])), (diff.max(axis=0), bound)
    assert diff.max() > 1e-9  # it really is single precision
    box_bits = (1 << (2 * ctrl.nx)) - 1
    np.testing.assert_array_equal(S & box_bits, Sd & box_bits)  # exact status logic
    ell = ((S >> ctrl.ellipsoid_bit) & 1) != ((Sd >> ctrl.ellipsoid_bit) & 1)
    assert np.all(np.abs(Vd[ell] - 1) <= bound["V"])
    t, s = lib.control(np.array([np.nan, 0, 0, 0]))
    assert s == -1 and t[0] == 0
    with np.errstate(over="ignore"):  # 1e39 is beyond the float range: not finite in float
        assert lib.control(np.array([1e39, 0, 0, 0]))[1] == -1


def test_two_plants_link_into_one_library(ctrl, tmp_path):
    paper = controller_for(plants.problem("cartpole", "paper"))
    codegen.generate(ctrl, tmp_path / "a")
    codegen.generate(paper, tmp_path / "b", name="cartpole_paper")
    srcs = [tmp_path / "a" / "cartpole.c", tmp_path / "b" / "cartpole_paper.c"]
    so = codegen.build_shared(srcs, tmp_path / "build", name="two")
    X = box_states(ctrl, 2000, seed=4)
    for name, c in (("cartpole", ctrl), ("cartpole_paper", paper)):
        lib = codegen.load(so, name=name)
        T, S = lib.control_batch(X)
        ref = c.evaluate(X)
        assert np.all(np.abs(T - ref["tau"]) <= PYTHON_RTOL * np.maximum(1, np.abs(ref["tau"])))
        np.testing.assert_array_equal(S, ref["status"])
    assert not np.allclose(codegen.load(so, "cartpole").control_batch(X)[0],
                           codegen.load(so, "cartpole_paper").control_batch(X)[0])


def test_compiler_errors_are_codegen_errors(tmp_path, ctrl):
    bad = tmp_path / "bad.c"
    bad.write_text("int f(void) { return undeclared_thing; }\n")
    with pytest.raises(CodegenError, match="undeclared_thing"):
        codegen.build_shared([bad], tmp_path / "build")
    with pytest.raises(CodegenError, match="not found"):
        codegen.build_shared([bad], tmp_path / "build", cc="no-such-compiler-lmict")
    with pytest.raises(CodegenError, match="no C sources"):
        codegen.build_shared(tmp_path / "empty_dir_missing", tmp_path / "build")
    with pytest.raises(CodegenError, match="cannot load"):
        codegen.load(bad, name="bad")


@pytest.mark.needs_cc
def test_zero_order_hold_loop_with_the_c_in_it_matches_python(lib, ctrl):
    """The sampled loop (torque held for h, RK4 between samples) closed around the compiled C follows the
    one closed around the Python law to 1e-12 (issue 13)."""
    from lmict.symbolic.evaluate.batch import integrate_batch
    from lmict.symbolic.evaluate.montecarlo import sample_ellipsoid

    E0, _ = sample_ellipsoid(ctrl.design.P, 40, np.random.default_rng(2), boundary_fraction=0.5)
    X0 = ctrl.inversion.x_of_e(E0)
    h, dt = 1e-3, 2.5e-4
    runs = []
    for law in (None, lambda X: lib.control_batch(np.ascontiguousarray(X))[0]):
        seen: list = []

        def record(i, X, T, V, S, a, seen=seen):
            seen.append(np.array(T, copy=True))

        xf, alive = integrate_batch(ctrl, X0, 1.0, dt, law=law, hold=4, observe=record)
        assert alive.all()
        runs.append((xf, np.array(seen)))
    (x_py, t_py), (x_c, t_c) = runs
    assert np.max(np.abs(x_c - x_py)) <= 1e-12 * max(1.0, np.max(np.abs(x_py)))
    assert np.max(np.abs(t_c - t_py)) <= 1e-12 * max(1.0, np.max(np.abs(t_py)))
    assert np.all(t_py[1:4] == t_py[0]) and not np.all(t_py[4] == t_py[0])      # held, then the next sample
    assert h == 4 * dt
