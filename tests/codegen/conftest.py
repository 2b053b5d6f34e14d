"""Fixtures of the codegen tests: controllers (one per module or session), compiled libraries in tmp dirs."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from lmict import codegen
from lmict.symbolic import controller_for, plants
from lmict.symbolic.certificate import Certificate
from lmict.symbolic.controller import Controller
from lmict.symbolic.design import Design
from lmict.symbolic.pipeline import polytope_of

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from plant8 import problem8  # noqa: E402

#: the library plants with a certified suggested design (double_cartpole has 2^9 vertices: see below)
DESIGNED = ("cartpole", "acrobot", "pendubot", "furuta", "reaction_wheel")


@pytest.fixture(scope="module")
def ctrl():
    return controller_for(plants.problem("cartpole"))


@pytest.fixture(scope="module")
def spec(ctrl):
    return codegen.make_spec(ctrl)


@pytest.fixture(scope="module")
def lib(ctrl, tmp_path_factory):
    if not codegen.build.have_compiler():
        pytest.skip("no C compiler")
    out = tmp_path_factory.mktemp("cartpole_src")
    codegen.generate(ctrl, out)
    so = codegen.build_shared(out, tmp_path_factory.mktemp("cartpole_build"))
    return codegen.load(so)


def uncertified_controller(problem) -> Controller:
    """A Controller whose gains are one LQR gain of the vertex-average model at every vertex, with an
    explicitly failed certificate: for tests of the C contract on plants without a certified design."""
    poly = polytope_of(problem)
    A = np.mean(np.stack(poly.A), axis=0)
    B = np.mean(np.stack(poly.B), axis=0)
    n, m = B.shape
    S = scipy.linalg.solve_continuous_are(A, B, np.eye(n), np.eye(m))
    F = -np.linalg.solve(np.eye(m), B.T @ S)
    P = S / np.max(np.linalg.eigvalsh(S)) * 4.0
    cert = Certificate(verified=False, lmi_max_eig=float("nan"), margin=float("nan"), ellipsoid_in_box=False,
                       input_limit_asked=False, input_limit_guaranteed=False, x0_level=None, checks=(),
                       notes=("test controller: LQR gains of the vertex-average model, no LMI was solved",))
    X = np.linalg.inv(P)
    design = Design(poly, problem.spec, X, tuple(F @ X for _ in range(poly.r)), P, tuple(F for _ in range(poly.r)),
                    None, "none (test controller)", cert)
    return Controller(design)


class _Controllers(dict):
    """Controllers made on first use (the tests of one plant share an xdist group, so each plant is designed
    once per run)."""

    def __missing__(self, name: str) -> Controller:
        if name in DESIGNED:
            c = controller_for(plants.problem(name))
        elif name == "double_cartpole":
            c = uncertified_controller(plants.problem(name))
        elif name == "chain8":
            c = controller_for(problem8())
        else:
            raise KeyError(name)
        self[name] = c
        return c


@pytest.fixture(scope="session")
def library_controllers():
    """Every library plant (designed; the double cart-pole as an uncertified LQR-gain controller) and the
    8-DOF chain of tests/plant8.py, each made on first use."""
    return _Controllers()
