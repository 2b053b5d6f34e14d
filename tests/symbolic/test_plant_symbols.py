"""Symbols in a Lagrangian are matched by identity, not by name."""

from __future__ import annotations

import casadi as ca
import pytest

from lmict.symbolic import Plant
from lmict.symbolic.errors import PlantDefinitionError


def _coords():
    return ca.SX.sym("q", 2), ca.SX.sym("dq", 2)


def test_two_parameter_symbols_with_one_name_are_refused():
    q, dq = _coords()
    m1, m2 = ca.SX.sym("m"), ca.SX.sym("m")
    T = 0.5 * m1 * dq[0] ** 2 + 0.5 * m2 * dq[1] ** 2 + 0.1 * ca.cos(q[0]) * dq[0] * dq[1]
    with pytest.raises(PlantDefinitionError, match="both named 'm'"):
        Plant.from_lagrangian(q, dq, T, ca.cos(q[0]), actuated=[1], params={"m": 1.0})


def test_a_lookalike_of_a_coordinate_is_not_the_coordinate():
    q, dq = _coords()
    fake = ca.SX.sym("q_0")                 # same name as q[0], another symbol
    T = 0.5 * dq[0] ** 2 + 0.5 * dq[1] ** 2 + 0.1 * ca.cos(fake) * dq[0] * dq[1]
    with pytest.raises(PlantDefinitionError, match="'q_0' appears in the model"):
        Plant.from_lagrangian(q, dq, T, ca.cos(q[0]), actuated=[1])


def test_parameters_stay_symbolic_and_can_change():
    q, dq = _coords()
    m = ca.SX.sym("m")
    T = 0.5 * (m + 1) * dq[1] ** 2 + 0.2 * ca.cos(q[0]) * dq[0] * dq[1] + 0.5 * 0.1 * dq[0] ** 2
    p = Plant.from_lagrangian(q, dq, T, 0.3 * ca.cos(q[0]), actuated=[1], params={"m": 1.0})
    assert p.M([0.0, 0.0])[1, 1] == pytest.approx(2.0)
    assert p.with_params(m=3.0).M([0.0, 0.0])[1, 1] == pytest.approx(4.0)
