"""Fixtures of the codegen tests: controllers (one per module or session), compiled libraries in tmp dirs."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from lmict import codegen
from lmict.symbolic import controller_for, plants
from lmict.symbolic.design.controller import Controller

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from plant8 import problem8  # noqa: E402

#: every library plant, and the 8-DOF test chain
PLANTS = (*sorted(plants.LIBRARY), "chain8")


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


class _Controllers(dict):
    """Controllers made on first use (the tests of one plant share an xdist group, so each plant is designed
    once per run)."""

    def __missing__(self, name: str) -> Controller:
        c = controller_for(problem8() if name == "chain8" else plants.problem(name))
        self[name] = c
        return c


@pytest.fixture(scope="session")
def library_controllers():
    """The suggested (certified) design of every library plant and of the 8-DOF chain of tests/plant8.py,
    each made on first use."""
    return _Controllers()
