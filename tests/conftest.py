"""Shared fixtures: the cart-pole designs are built once per test process."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parent / "data"


def pytest_collection_modifyitems(config, items):
    """Tests marked ``needs_cc`` are skipped, with the reason, on a machine without a C compiler."""
    from lmict.codegen.build import have_compiler

    if have_compiler():
        return
    skip = pytest.mark.skip(reason="no C compiler (cc / $CC) on the PATH")
    for item in items:
        if "needs_cc" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def paper_values() -> dict:
    """The paper's printed numbers (a copy of the transcription, kept with the tests)."""
    return json.loads((DATA / "paper-values.json").read_text())


@pytest.fixture(scope="session")
def cartpole_certified():
    from lmict.symbolic import controller_for, plants

    return controller_for(plants.problem("cartpole"))


@pytest.fixture(scope="session")
def cartpole_paper():
    from lmict.symbolic import controller_for, plants

    return controller_for(plants.problem("cartpole", "paper"))


def _claims_hold(ctrl, k: int = 5000, seed: int = 4, boundary: float = 0.5) -> None:
    """Independent check of a design's claims on the TRUE error dynamics (10) at ``k`` sampled states of
    the certified ellipsoid (a fraction ``boundary`` on its surface): V = e'Pe decays at 2 alpha,
    |tau| <= tau_max, and the ellipsoid lies in the box.  Not a proof (the certificate is): a test of it."""
    import numpy as np

    d, inv = ctrl.design, ctrl.inversion
    rng = np.random.default_rng(seed)
    n2 = d.P.shape[0]
    L = np.linalg.cholesky(d.P)
    V = rng.standard_normal((k, n2))
    radius = rng.random((k, 1)) ** (1 / n2)
    radius[: int(boundary * k)] = 1.0
    V *= radius / np.linalg.norm(V, axis=1, keepdims=True)
    E = np.linalg.solve(L.T, V.T).T
    assert ctrl.sector.box.contains(E).all()
    out = ctrl.evaluate(inv.x_of_e(E))
    Ed = np.array(inv.functions["ebar_dot"].map(k)(E.T, out["u"].T), dtype=float).T
    Vv = np.einsum("ki,ij,kj->k", E, d.P, E)
    Vdot = 2 * np.einsum("ki,ij,kj->k", E, d.P, Ed)
    worst = float(np.max(Vdot + 2 * d.spec.alpha * Vv))
    assert worst <= 1e-12, f"dV/dt + 2 alpha V reaches {worst:.3g}"
    if d.spec.tau_max is not None:
        assert np.abs(out["tau"]).max() <= min(d.spec.tau_limits(inv.m))


@pytest.fixture(scope="session")
def claims_hold():
    """The function :func:`_claims_hold` (a fixture, so every test directory can use it)."""
    return _claims_hold
