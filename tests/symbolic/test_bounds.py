"""Stage 3b: a box whose plain enclosure fails its domain is split before anything is refused (issue 22.1).

The poles plant (``tests/data/plants/poles.py``) is the cart-pole written as a user plant (``mypole``) with
V += 1e-5 (1/(0.3 - phi) + 1/(0.3 + phi)): bounded on |phi| <= 0.15, but the normalized denominator
3.48e41 (0.3 - e)^2 written as a + b e + c e^2 has a whole-box enclosure that contains 0.
"""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from lmict import DesignProblem, DesignSpec, Plant, Split
from lmict.symbolic.errors import CodegenError, IntervalDomainError, UnboundedNonlinearityError
from lmict.symbolic.intervals.enclosure import interval_eval
from lmict.symbolic.library import plants
from lmict.symbolic.pipeline import resolve, sector_model, solve
from lmict.symbolic.sector.bounds import bound_sector

DATA = Path(__file__).resolve().parents[1] / "data"
POLES = f"{DATA / 'plants' / 'poles.py'}:problem"
m, l, M, g, c = 0.1, 0.5, 1.0, 9.81, 0.01             # the plant's parameters, as written in poles.py


@pytest.fixture(scope="module")
def poles():
    sm = sector_model(resolve(POLES))
    return sm, bound_sector(sm)


def _hand(E: np.ndarray) -> dict[str, np.ndarray]:
    """z1, z2, the gain and offset of (9) and det M22 from the Lagrangian of poles.py, by hand in numpy.

    The reference is 0, so q = -e.  Lagrange's equations: m l^2 phi'' + m l cos(phi) s'' + N1 = 0 with
    N1 = dV/dphi = -m g l sin(phi) + 1e-5 (1/(0.3 - phi)^2 - 1/(0.3 + phi)^2), and
    (M + m) s'' + m l cos(phi) phi'' + N2 = tau with N2 = -m l sin(phi) phi'^2 + c s'.  With u = -phi'' the
    commanded acceleration of e, s'' = -(N1 - m l^2 u) / (m l cos phi), so tau = G u + o with
    G = (M + m) m l^2 / (m l cos) - m l cos and o = -(M + m) N1 / (m l cos) + N2.  The row of e_s'' = -s''
    is k1 z1 e_phi - l z2 u: z1 = -N1 / (m l cos(phi) k1 phi), normalized to 1 at 0 by
    k1 = lim -N1 / (m l cos(phi) phi) = (m g l - 4e-5 / 0.3^3) / (m l), and z2 = 1/cos(phi).
    """
    phi, dphi, ds = -E[:, 0], -E[:, 2], -E[:, 3]
    N1 = -m * g * l * np.sin(phi) + 1e-5 * (1 / (0.3 - phi) ** 2 - 1 / (0.3 + phi) ** 2)
    N2 = -m * l * np.sin(phi) * dphi**2 + c * ds
    M12 = m * l * np.cos(phi)
    k1 = (m * g * l - 4e-5 / 0.3**3) / (m * l)
    with np.errstate(invalid="ignore", divide="ignore"):
        z1 = np.where(phi == 0, 1.0, -N1 / (M12 * k1 * phi))
    return {"z1": z1, "z2": 1 / np.cos(phi), "gain": (M + m) * m * l**2 / M12 - M12,
            "offset": -(M + m) * N1 / M12 + N2, "det": M12, "k1": np.array(k1)}


def test_poles_whole_box_enclosure_fails_its_domain(poles) -> None:
    """The premise: the plain enclosure of z1 over the whole box divides by an interval containing 0."""
    sm, _ = poles
    f = ca.Function("z1", [sm.inversion.variables], [sm.z[0].expr])
    with pytest.raises(IntervalDomainError, match="OP_DIV: division by an interval containing 0"):
        interval_eval(f, np.array(sm.box.lower)[None, :], np.array(sm.box.upper)[None, :])


def test_poles_bounds_contain_the_values_of_the_lagrangian(poles) -> None:
    sm, b = poles
    assert [z.name for z in sm.z] == ["z1", "z2"] and sm.box.names == ("e_phi", "e_s", "de_phi", "de_s")
    A, _ = sm.functions["AB_z"](ca.DM([1.0, 0.0]))
    assert float(A[3, 0]) == pytest.approx(float(_hand(np.zeros((1, 4)))["k1"]), rel=1e-12)
    rng = np.random.default_rng(22)
    lo, hi = np.asarray(sm.box.lower), np.asarray(sm.box.upper)
    E = lo + rng.random((50_000, 4)) * (hi - lo)
    E[:2000, 0] = np.where(rng.random(2000) < 0.5, lo[0], hi[0])      # the faces, where the enclosure failed
    h = _hand(E)
    for j, key in enumerate(("z1", "z2")):
        zb = b.z[j]
        assert np.all(np.isfinite(h[key]))
        assert h[key].min() >= zb.lower and h[key].max() <= zb.upper, key
        # tight: within the tolerance of the attained range (1e-5) or magnitude (1e-6)
        assert zb.upper - zb.lower <= 1.01 * (h[key].max() - h[key].min()) + 3e-6 * abs(zb.upper), key
    assert h["gain"].min() >= b.gain_lower[0, 0] and h["gain"].max() <= b.gain_upper[0, 0]
    assert h["offset"].min() >= b.offset_lower[0] and h["offset"].max() <= b.offset_upper[0]
    assert h["det"].min() >= b.det_M22.lower and h["det"].max() <= b.det_M22.upper


def test_poles_lmis_certify(monkeypatch) -> None:
    """The LMIs and their exact check certify the poles plant (the rounding claim is the next test's)."""
    from lmict.symbolic.design import assembly

    monkeypatch.setattr(assembly, "with_rounding", lambda d, rounding=None: d)
    d = solve(resolve(POLES))
    assert d.certificate.certified


def test_poles_designs_and_its_c_is_refused_by_name() -> None:
    """The plant certifies (its rounding proved over the box); its C is refused by name: a finite but huge state
    can overflow 1/(0.3 -+ phi)^2 to a silent 0 (in the user's form as in the normalized one), which breaks the
    generated code's contract on non-finite values."""
    d = solve(resolve(POLES))
    assert d.certificate.certified and d.certificate.rounding.ok
    from lmict.symbolic.design.controller import Controller
    from lmict.symbolic.machine.floating import law_program

    with pytest.raises(CodegenError, match="non-finite contract"):
        law_program(Controller(d))


def _pole_plant(a: float) -> DesignProblem:
    q, dq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    T = 0.5 * (M + m) * dq[1] ** 2 + m * l * ca.cos(q[0]) * dq[1] * dq[0] + 0.5 * m * l**2 * dq[0] ** 2
    V = m * g * l * ca.cos(q[0]) + 1e-5 * (1 / (a - q[0]) + 1 / (a + q[0]))
    plant = Plant.from_lagrangian(q, dq, T, V, dissipation=0.5 * c * dq[1] ** 2, actuated=["s"],
                                  names=["phi", "s"], name="pole")
    return DesignProblem(plant, Split(commanded=["phi"]), box={"e_phi": 0.15, "e_s": 0.5, "de_phi": 3, "de_s": 3},
                         spec=DesignSpec(alpha=0.5, tau_max=(15.0,)))


def test_genuine_pole_in_the_box_is_refused_at_the_pole() -> None:
    """1/(0.1 -+ phi) on |phi| <= 0.15 is unbounded: still refused, by name, at the pole."""
    with pytest.raises(UnboundedNonlinearityError, match=r"nonlinearity z1 .* unbounded") as info:
        bound_sector(sector_model(_pole_plant(0.1)))
    assert "fails at e_phi in [-0.10000001" in str(info.value) and "OP_DIV" in str(info.value)


@pytest.mark.parametrize("name", ["cartpole", "acrobot"])
def test_library_bounds_unchanged(name: str) -> None:
    """The splitting only acts where an enclosure fails: the library's bounds are those before it."""
    ref = json.loads((DATA / "library-bounds.json").read_text())[name]
    b = bound_sector(sector_model(plants.problem(name)))
    z = [[x.lower, x.upper, x.inner_lower, x.inner_upper] for x in b.z]
    np.testing.assert_allclose(z, ref["z"], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose([b.gain_lower, b.gain_upper], ref["gain"], rtol=1e-9)
    np.testing.assert_allclose([b.offset_lower, b.offset_upper], ref["offset"], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose([b.det_M22.lower, b.det_M22.upper], ref["det"], rtol=1e-9)
