"""Textbook display of a model: angle sums recombined, grouped by velocity, each rewriting proved equal."""

from __future__ import annotations

import casadi as ca
import sympy as sp

from lmict.symbolic import display, plants


def test_three_link_arm_prints_like_a_textbook():
    text = str(plants.get("arm3_aap"))
    assert "@1" not in text and "cos(q2 + q3)" in text and "sin(q1 + q2 + q3)" in text
    assert "dq1*dq2" in text


def test_display_is_the_entry():
    q = ca.SX.sym("q", 2)
    dq = ca.SX.sym("dq", 2)
    e = ca.cos(q[0]) * ca.cos(q[1]) - ca.sin(q[0]) * ca.sin(q[1]) + dq[0] * dq[1] * (ca.sin(q[0]) ** 2
                                                                                    + ca.cos(q[0]) ** 2)
    (txt,) = display.readable([e], [dq[0], dq[1]])
    assert txt.replace(" ", "") in ("dq_0*dq_1+cos(q_0+q_1)", "cos(q_0+q_1)+dq_0*dq_1")


def test_an_unproved_rewriting_is_not_displayed(monkeypatch):
    """If the simplifier returned something else, the proof of equality fails and the entry prints as built."""
    q = ca.SX.sym("q")
    monkeypatch.setattr(display.sp, "trigsimp", lambda c: c + sp.Rational(1, 10**9))
    assert display.readable([ca.cos(q) ** 2 + ca.sin(q) ** 2], [ca.SX.sym("dq")]) is None
