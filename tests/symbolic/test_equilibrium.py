"""An equilibrium other than q = 0 (issue 24): the plant in deviations from q*, exactly.

The acrobot written as a robot description puts it (angles zero where the links hang) is shifted to the
shoulder at pi; its M and N must then equal Spong's upright acrobot, written out by hand here (not derived
by lmict), and the design of the issue must certify.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lmict import DesignProblem, DesignSpec, Split
from lmict.symbolic.errors import EquilibriumError, PlantDefinitionError, SplitError
from lmict.symbolic.files.designfile import load_design
from lmict.symbolic.files.savefile import design_to_dict
from lmict.symbolic.library import plants
from lmict.symbolic.model.equilibrium import about, holding_torque, parse_value
from lmict.symbolic.pipeline import controller_for, load_user_object, solve

ROOT = Path(__file__).resolve().parents[2]
HANGING = ROOT / "tests" / "data" / "plants" / "acrobot_hanging.py"
BOX = {"e_shoulder": 0.2, "e_elbow": 0.3, "de_shoulder": 5, "de_elbow": 10}


def _hanging():
    return load_user_object(f"{HANGING}:plant", "plant")()


def _spong_upright(q, dq, b=0.1, g=9.81):
    """M, N of the upright acrobot (angles from upright), Spong (1995) with viscous damping b."""
    m1 = m2 = l1 = lc2 = 1.0
    lc1, I1, I2 = 0.5, 0.083, 0.33
    t1, t2 = q
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * math.cos(t2)) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * math.cos(t2)) + I2
    d22 = m2 * lc2**2 + I2
    h = m2 * l1 * lc2 * math.sin(t2)
    n1 = (-h * dq[1] ** 2 - 2 * h * dq[0] * dq[1]
          - (m1 * lc1 + m2 * l1) * g * math.sin(t1) - m2 * lc2 * g * math.sin(t1 + t2) + b * dq[0])
    n2 = h * dq[0] ** 2 - m2 * lc2 * g * math.sin(t1 + t2) + b * dq[1]
    return np.array([[d11, d12], [d12, d22]]), np.array([n1, n2])


@pytest.mark.parametrize("text, value", [("pi", math.pi), ("-pi/2", -math.pi / 2), ("3*pi/4", 3 * math.pi / 4),
                                         ("2pi", 2 * math.pi), ("0.25", 0.25), (1.5, 1.5), (" - pi ", -math.pi)])
def test_values_are_read_by_a_grammar(text, value):
    assert parse_value(text)[1] == value


@pytest.mark.parametrize("text", ["__import__('os')", "pi/0", "1e400", "nan", "inf", "pi*pi", "", "*pi", "2**10",
                                  True, float("nan"), 1e308, "x" * 100])
def test_bad_values_are_refused_by_name(text):
    with pytest.raises(PlantDefinitionError):
        parse_value(text)


def test_hanging_acrobot_about_pi_is_spongs_upright_acrobot():
    up = about(_hanging(), {"shoulder": "pi"})
    assert up.equilibrium == (math.pi, 0.0) and up.equilibrium_text == ("pi", "0")
    rng = np.random.default_rng(3)
    for _ in range(200):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-10, 10, 2)
        M, N = _spong_upright(q, dq)
        np.testing.assert_allclose(up.M(q), M, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(up.N(q, dq), N, rtol=1e-13, atol=1e-12)
        # the true-plant form (the user's expressions, shifted in double) agrees too
        Mu, Nu = up.numeric(up.M_user), up.numeric(up.N_user)
        import casadi as ca
        f = ca.Function("mn", [up.x], [Mu, Nu])
        Mv, Nv = (np.array(v) for v in f(np.concatenate([q, dq])))
        np.testing.assert_allclose(Mv, M, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(Nv.ravel(), N, rtol=1e-12, atol=1e-11)
    assert holding_torque(up) == (0.0,)


def test_the_issues_design_certifies_and_saves_its_equilibrium():
    pr = DesignProblem(_hanging(), Split(("elbow",)), BOX, DesignSpec(alpha=0.5, tau_max=(50.0,)),
                       equilibrium={"shoulder": "pi"})
    d = solve(pr)
    assert d.certificate.certified
    saved = design_to_dict(d)
    assert saved["plant"]["equilibrium"] == {"shoulder": "pi"}
    # the file reloads on the original plant: the equilibrium comes from the file
    ctrl = load_design(saved, _hanging())
    assert ctrl.plant.equilibrium == (math.pi, 0.0)
    with pytest.raises(SplitError, match="one equilibrium"):
        pr.replace(equilibrium={"shoulder": "-pi"})


def test_a_posture_that_is_no_equilibrium_is_refused_with_the_exact_one():
    with pytest.raises(EquilibriumError, match=r"shoulder=pi \(exact\)"):
        about(_hanging(), {"shoulder": 3.14159})
    with pytest.raises(EquilibriumError, match="not an equilibrium"):
        about(_hanging(), {"shoulder": "pi/2"})
    with pytest.raises(SplitError):
        about(_hanging(), {"wrist": "pi"})


def test_holding_torque_is_n_at_the_equilibrium():
    # the pendubot with the first link horizontal and the second up: the elbow row (unactuated) holds,
    # the shoulder must carry gravity: tau* = N_1(q*, 0) of the original plant
    pl = plants.get("pendubot")
    shifted = about(pl, {"theta1": "pi/2", "theta2": "-pi/2"})
    want = pl.N([math.pi / 2, -math.pi / 2], [0.0, 0.0])[0]
    assert abs(want) > 1.0
    assert holding_torque(shifted)[0] == pytest.approx(want, rel=1e-15)


def test_the_c_spec_of_an_equilibrium_design_takes_the_robot_state():
    from lmict.codegen.sources import make_spec, render

    pr = DesignProblem(_hanging(), Split(("elbow",)), BOX, DesignSpec(alpha=0.5, tau_max=(50.0,)),
                       equilibrium={"shoulder": "pi"})
    spec = make_spec(controller_for(pr))
    assert spec.x_star == ("pi", "0", "0", "0")
    header = render(spec)[f"{spec.name}.h"]
    assert "AS THE ROBOT" in header and "equilibrium x*[0] = pi" in header
    # the shoulder's box faces in robot coordinates, pi + 0.2 and pi - 0.2 (no doubles), rounded to the side that
    # keeps each comparison exact: x > pi + 0.2 <=> x > largest double below it; x < pi - 0.2 <=> x < the next
    import mpmath as mp

    from lmict.codegen.sources import c_real
    from lmict.symbolic.model.equilibrium import shifted_threshold

    mp.mp.dps = 60
    plant = controller_for(pr).plant
    a, b = shifted_threshold(plant, 0, 0.2, up=False), shifted_threshold(plant, 0, -0.2, up=True)
    hi, lo = mp.pi + mp.mpf(0.2), mp.pi - mp.mpf(0.2)
    assert mp.mpf(a) < hi < mp.mpf(math.nextafter(a, 4)) and mp.mpf(math.nextafter(b, 0)) < lo < mp.mpf(b)
    texts = " ".join(bit.c for bit in spec.status_bits)
    assert c_real(a, "double") in texts and c_real(b, "double") in texts


def test_single_precision_c_claims_only_what_its_bound_covers():
    """The single-precision law is covered by the certificate only through its proved distance from the double
    law. Where that distance is not bounded (here: about the shoulder at pi the two laws' safe-form switches lie
    at fl32(pi) + t and fl64(pi) + t, and the analysis cannot enclose the law between them), the C must not say
    CERTIFIED nor quote a proved rounding; it used to (found by review)."""
    from lmict.codegen.sources import make_spec, render

    ctrl = controller_for(DesignProblem(_hanging(), Split(("elbow",)), BOX, DesignSpec(alpha=0.5, tau_max=(50.0,)),
                                        equilibrium={"shoulder": "pi"}))
    assert ctrl.design.certificate.certified
    spec = make_spec(ctrl, "single")
    files = render(spec)
    header, wrapper = files[f"{spec.name}.h"], files[f"{spec.name}.py"]
    if spec.precision_bound.get("tau"):
        assert spec.certified and "CERTIFIED = True" in wrapper
    else:
        assert not spec.certified and not spec.tau_limit_guaranteed
        assert "NOT CERTIFIED" in header and "inside its proved rounding" not in header
        assert "generate in double precision" in header and "CERTIFIED = False" in wrapper
        assert f"#define {spec.macro}_CERTIFIED 0" in header
    double = make_spec(ctrl)                     # the double law keeps its certificate and its proved rounding
    assert double.certified and "inside its proved rounding" in render(double)[f"{double.name}.h"]


def test_cli_equilibrium_option():
    run = [sys.executable, "-m", "lmict", "design", "acrobot"]
    ok = subprocess.run([*run, "--equilibrium", "theta1=2pi"], capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    assert "about the equilibrium theta1 = 2pi" in ok.stdout and "holding torque tau* = 0" in ok.stdout
    for bad, says in (("wrist=pi", "unknown joint"), ("theta1", "JOINT=VALUE"), ("theta1=3.14159", "theta1=pi")):
        r = subprocess.run([*run, "--equilibrium", bad], capture_output=True, text=True, timeout=300)
        assert r.returncode != 0 and says in r.stderr and "Traceback" not in r.stderr


def test_a_decimal_equilibrium_is_the_double_the_model_uses_and_the_box_bits_compare_with_it():
    """``CartSlider=0.1`` is the double nearest 0.1 (as the robot reports it), kept exactly by the model; the exact
    parts the status bits compare with must be that double, not 1/10 (the box face e = 0.2 on the cart is
    x = fl(0.1) - 0.2 in exact arithmetic, and the threshold is the double next to it on the right side)."""
    from fractions import Fraction

    from lmict.symbolic.model.equilibrium import exact_parts, shifted_threshold
    from lmict.symbolic.model.plant import Plant

    plant = about(Plant.from_urdf(ROOT / "tests" / "data" / "urdf" / "cartpole.urdf", actuated=["CartSlider"]),
                  {"CartSlider": "0.1", "PolePin": "pi"})
    (a0, b0), (a1, b1) = exact_parts(plant)
    assert (a0, b0) == (Fraction(0.1), 0) and a0 != Fraction(1, 10)
    assert (a1, b1) == (0, 1)
    for c in (0.2, -0.2, 0.3, 0.05):
        real = Fraction(0.1) + Fraction(c)
        lo, hi = shifted_threshold(plant, 0, c, False), shifted_threshold(plant, 0, c, True)
        assert Fraction(lo) <= real <= Fraction(hi)
        assert Fraction(math.nextafter(lo, math.inf)) > real or Fraction(lo) == real
        assert Fraction(math.nextafter(hi, -math.inf)) < real or Fraction(hi) == real
