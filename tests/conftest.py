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
