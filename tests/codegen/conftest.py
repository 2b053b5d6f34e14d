"""Fixtures of the codegen tests: one cart-pole controller per session, compiled libraries in tmp dirs."""

from __future__ import annotations

import pytest

from lmict import codegen
from lmict.symbolic import controller_for, plants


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
