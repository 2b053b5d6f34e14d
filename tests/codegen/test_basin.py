"""The true basin beside the certified slice (issue 27, codegen/basin.py): the grid runs of the compiled
kernel against an independent integration (scipy's adaptive RK45 of the true plant with the law evaluated
by CasADi), no certified point outside the kept set, the figure and ``lmict verify --basin``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lmict.codegen.basin import basin_figure, estimate_basin, plane_of
from lmict.symbolic import Controller, plants
from lmict.symbolic.errors import MonteCarloError
from lmict.symbolic.pipeline import solve


@pytest.fixture(scope="module")
def ctrl():
    return Controller(solve(plants.problem("cartpole")))


@pytest.fixture(scope="module")
def basin(ctrl):
    return estimate_basin(ctrl, "e_theta,de_theta", grid=7, extent=2.0, t_final=4.0, tol=1e-2)


def test_certified_points_are_kept_and_the_fraction_counts_them(basin):
    assert basin.contradictions == 0
    assert basin.certified.any() and basin.kept.any() and not basin.kept.all()
    assert basin.fraction == pytest.approx(np.sum(basin.kept & basin.certified) / np.sum(basin.kept))
    assert 0 < basin.fraction <= 1 and "of the simulated basin is certified" in str(basin)


def test_kept_points_agree_with_an_independent_integration(ctrl, basin):
    """A kept start and a rejected one (beyond the box), integrated by scipy (RK45, rtol 1e-9) with the law
    from CasADi: the same verdict (converged within tol with |tau| <= tau_max)."""
    A, B = np.meshgrid(basin.a, basin.b, indexing="ij")
    kept = np.argwhere(basin.kept)
    lost = np.argwhere(~basin.kept & (np.abs(A) > 0.2))
    tmax = ctrl.design.spec.tau_max[0]
    f, law = ctrl.dynamics, ctrl.tau_function
    for idx, want in ((kept[len(kept) // 2], True), (lost[0], False)):
        e0 = np.zeros(ctrl.nx)
        e0[list(basin.plane)] = A[tuple(idx)], B[tuple(idx)]
        x0 = ctrl.inversion.x_of_e(e0[None])[0]
        taus = []

        def rhs(_t, x, taus=taus):
            tau = law(x)
            taus.append(float(np.max(np.abs(np.array(tau, float)))))
            return np.array(f(x, tau), float).ravel()

        sol = solve_ivp(rhs, (0.0, basin.t_final), x0, rtol=1e-9, atol=1e-12)
        fin = np.max(np.abs(ctrl.inversion.e_of_x(sol.y[:, -1][None])))
        got = bool(sol.success and fin <= basin.tol and max(taus) <= tmax)
        assert got == want, (idx, fin, max(taus))


def test_bad_planes_are_refused_by_name(ctrl):
    with pytest.raises(MonteCarloError, match="two different error-state coordinates"):
        plane_of(ctrl, "e_theta,e_theta")
    with pytest.raises(MonteCarloError, match="two different error-state coordinates"):
        plane_of(ctrl, "e_theta")
    with pytest.raises(MonteCarloError, match="grid"):
        estimate_basin(ctrl, (0, 2), grid=1)


def test_figure_draws_the_fraction(ctrl, basin):
    from lmict.symbolic.evaluate.plotting import close

    built = basin_figure(basin, ctrl)
    try:
        assert f"{basin.fraction:.1%}" in built.caption and built.stem == "basin_e_theta_de_theta"
    finally:
        close(built)


def test_verify_basin_prints_draws_and_saves(tmp_path, capsys):
    from lmict.cli import main

    out = tmp_path / "mc.json"
    assert main(["verify", "cartpole", "-n", "8", "--t-final", "1", "--basin", "e_theta,de_theta", "--grid", "4",
                 "--plot", str(tmp_path / "plots"), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "of the simulated basin is certified" in text
    assert (tmp_path / "plots" / "basin_e_theta_de_theta.png").is_file()
    saved = json.loads(out.read_text())["basins"][0]
    assert saved["plane"] == ["e_theta", "de_theta"] and saved["grid"] == [4, 4] and saved["contradictions"] == 0


def test_slow_convergence_is_not_a_contradiction(ctrl):
    """Over 0.5 s only the origin reaches |e| <= 1e-6: certified starts are not kept, yet none breaks a claim
    (the certificate proves the decay rate, not convergence within the horizon)."""
    short = estimate_basin(ctrl, (0, 2), grid=5, extent=0.1, t_final=0.5, tol=1e-6)
    assert short.kept.sum() <= 1 < short.certified.sum() and short.contradictions == 0
