"""Rendering: golden pieces, determinism, identifiers, honest text, no forbidden constructs (no compiler needed)."""

from __future__ import annotations

import math
import re

import jinja2
import numpy as np
import pytest

from lmict import codegen
from lmict.codegen.ctext import c_float, c_identifier
from lmict.codegen.handwritten import REFERENCE_FILE
from lmict.codegen.sources import BENCH_FILE, ENV
from lmict.symbolic import controller_for, plants
from lmict.symbolic.errors import CodegenError
from lmict.symbolic.machine.floating import law_program

GOLDEN_INDEX_BLOCK = """\
 * State x = [q; dq], CARTPOLE_NX = 4, in the plant's coordinate order:
 *   x[0] : theta [rad]
 *   x[1] : x [m]
 *   x[2] : dtheta [rad/s]
 *   x[3] : dx [m/s]
 *
 * Output tau, CARTPOLE_NU = 1 generalized forces on the actuated coordinates:
 *   tau[0] : on x [N]
 *
 * Error state ebar = -Pi x (ebar[k] = -x[perm[k]]) and the box it must stay in:
 *   ebar[0] = e_theta = -x[0] in [-0.2, 0.2] [rad]  (status bits 0 below, 1 above)
 *   ebar[1] = e_x = -x[1] in [-0.4, 0.4] [m]  (status bits 2 below, 3 above)
 *   ebar[2] = de_theta = -x[2] in [-10.0, 10.0] [rad/s]  (status bits 4 below, 5 above)
 *   ebar[3] = de_x = -x[3] in [-10.0, 10.0] [m/s]  (status bits 6 below, 7 above)
"""

GOLDEN_PROTOTYPES = """\
cartpole_status cartpole_control(const double x[CARTPOLE_NX], double tau[CARTPOLE_NU]);
void cartpole_control_batch(long n, const double *x, double *tau, cartpole_status *status);
"""


def _code(text: str) -> str:
    """C text without comments and string literals."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    return re.sub(r'"(\\.|[^"\\])*"', '""', text)


@pytest.fixture(scope="module")
def files(spec):
    return codegen.render(spec)


def test_render_outputs_and_golden_index_block(files):
    assert sorted(files) == ["Makefile", "README.md", "cartpole.c", "cartpole.h", "cartpole.py"]
    h = files["cartpole.h"]
    start = h.index(" * State x = [q; dq]")
    end = h.index(" *\n * Certified ellipsoid")
    assert h[start:end] == GOLDEN_INDEX_BLOCK
    starts = ("cartpole_status cartpole_control(", "void cartpole_control_batch(")
    protos = "\n".join(line for line in h.splitlines() if line.startswith(starts)) + "\n"
    assert protos == GOLDEN_PROTOTYPES
    for macro in ("#define CARTPOLE_NQ 2", "#define CARTPOLE_NX 4", "#define CARTPOLE_NU 1",
                  "#define CARTPOLE_CERTIFIED 1",
                  "#define CARTPOLE_STATUS_NONFINITE_INPUT (-1)", "#define CARTPOLE_STATUS_NONFINITE_LAW (-2)",
                  "typedef int cartpole_status;"):
        assert macro in h


def test_header_documents_design(ctrl, files, spec):
    h = files["cartpole.h"]
    assert f"Design sha256: {spec.sha256}" in h
    assert re.fullmatch(r"[0-9a-f]{64}", spec.sha256)
    assert codegen.GENERATOR_VERSION in h
    assert "tau_max = [ 20.0 ] [N]" in h and "Actuator limit (certified)" in h
    assert repr(float(ctrl.design.P[0][0])) in h  # P printed exactly
    for text in files.values():  # never a date or time
        assert not re.search(r"\b20\d\d-\d\d-\d\d\b|\d\d:\d\d:\d\d", text)


def test_readme_tables_in_user_names_and_units(files, spec):
    r = files["README.md"]
    for row in ("| `x[0]` | `theta` | rad |", "| `x[1]` | `x` | m |", "| `x[2]` | `dtheta` | rad/s |",
                "| `x[3]` | `dx` | m/s |", "| `tau[0]` | `x` | N | \\|tau\\| <= 20.0 (certified) |",
                "| 0 | `e_theta` = `-x[0]` < -0.2 | rad |", "| 8 | `ebar' P ebar > 1` (outside the ellipsoid) | |"):
        assert row in r, row
    assert spec.sha256 in r and "**certified**" in r


def test_user_names_and_units_reach_every_file():
    """A plant built with names r, theta (symbols q_0, q_1) shows r, theta and their units, never q_0."""
    import casadi as ca

    from lmict import DesignProblem, DesignSpec, Plant, Split

    q, dq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    m, l, M, g = 0.1, 0.5, 1.0, 9.81
    T = 0.5 * (M + m) * dq[1] ** 2 + m * l * ca.cos(q[0]) * dq[1] * dq[0] + 0.5 * m * l ** 2 * dq[0] ** 2
    V = m * g * l * ca.cos(q[0])
    plant = Plant.from_lagrangian(q, dq, T, V, actuated=["r"], names=["theta", "r"],
                                  units={"theta": "rad", "r": "m"}, name="named")
    problem = DesignProblem(plant, Split(commanded=["theta"]),
                            box={"e_theta": 0.15, "e_r": 0.5, "de_theta": 3, "de_r": 3},
                            spec=DesignSpec(alpha=0.5, tau_max=(15.0,)))
    files = codegen.render(codegen.make_spec(controller_for(problem)))
    assert "x[1] : r [m]" in files["named.h"] and "tau[0] : on r [N]" in files["named.h"]
    assert "| `x[3]` | `dr` | m/s |" in files["README.md"]
    assert "STATE_UNITS = ('rad', 'm', 'rad/s', 'm/s')" in files["named.py"]
    for text in files.values():
        assert "q_0" not in text and "q_1" not in text


def test_law_is_straight_line_and_prefixed(files):
    c = files["cartpole.c"]
    assert "casadi" not in c.replace("CasADi", "").lower()
    code = _code(c)
    law = code[code.index("cartpole_status cartpole_control("):code.index("void cartpole_control_batch(")]
    # no control flow and no comparison operator in the law: conditions are sign-bit masks
    shifts_removed = law.replace("<<", "").replace(">>", "")
    assert not re.search(r"\b(if|for|while|switch|goto)\b|\?|[<>]=?(?![<>])|==|!=", shifts_removed)
    assert "malloc" not in c and "free(" not in c
    # no library call: besides the helpers of this file only memcpy and fabs, which compilers expand
    # inline (tests/codegen/test_tools.py checks the object has no undefined symbol)
    called = set(re.findall(r"\b([A-Za-z_]\w*)\s*\(", code)) - {"sizeof", "return", "defined", "for", "if"}
    assert all(n.startswith("cartpole_") or n in ("memcpy", "fabs") for n in called), called
    # file-scope variables are all const (no mutable globals)
    for line in code.splitlines():
        if re.match(r"^(static\s+)?[A-Za-z_][\w\s\*]*\s\w+(\[[^\]]*\])*\s*(=|;)", line) and "(" not in line:
            assert "const" in line or line.startswith("typedef"), line


def test_generated_code_claims_what_the_design_has(ctrl, tmp_path):
    """An uncertified design: no file says certified, guaranteed or promises |tau| <= tau_max."""
    from lmict.symbolic.files.designfile import load_controller
    from lmict.symbolic.files.savefile import design_to_dict

    d = design_to_dict(ctrl.design)
    d["X"] = (2 * np.asarray(d["X"])).tolist()  # tampered: the ellipsoid of 2X leaves the box
    d["P"] = (0.5 * np.asarray(d["P"])).tolist()  # (its P, exactly: the saved P must contain X^-1)
    bad = load_controller(d, plants.cartpole())
    assert not bad.design.certificate.certified
    files = codegen.render(codegen.make_spec(bad))
    h, r, py = files["cartpole.h"], files["README.md"], files["cartpole.py"]
    assert "NOT CERTIFIED" in h and "NOTHING IN THIS FILE IS A GUARANTEE" in h and "#define CARTPOLE_CERTIFIED 0" in h
    assert "**This design is not certified.**" in r and "CERTIFIED = False" in py and "TAU_MAX = None" in py
    for text in (h, r, py):
        assert not re.search(r"(?<!NOT )(?<!not )\bcertified (computed|region|controller)", text), text
        assert "guarantees" not in text and "Actuator limit (certified)" not in text
        assert "(certified)" not in text


def test_regeneration_is_byte_identical(ctrl, spec, tmp_path):
    a = codegen.generate(ctrl, tmp_path / "a")
    b = codegen.generate(ctrl, tmp_path / "b")
    assert [p.name for p in a] == ["cartpole.c", "cartpole.h", "cartpole.py", "Makefile", "README.md"]
    for pa, pb in zip(a, b, strict=True):
        assert pa.read_bytes() == pb.read_bytes()
    fresh = codegen.render(codegen.make_spec(controller_for(plants.problem("cartpole"))))  # a new run, same design
    assert fresh == codegen.render(spec)
    assert {p.name: p.read_text() for p in a} == fresh


def test_invalid_plant_names(ctrl):
    assert c_identifier("cart-pole") == "cart_pole"
    assert c_identifier("double_cartpole") == "double_cartpole"
    for bad, words in [("2link", "digit"), ("int", "keyword"), ("pôle", "letters"), ("_x", "reserved"),
                       ("", "empty"), ("a;b", "letters"), ("lambda", "shadow"), ("numpy", "shadow"),
                       ("ctypes", "shadow"), ("math", "shadow"), ("lmict_x", "reserved")]:
        with pytest.raises(CodegenError, match=words):
            c_identifier(bad)
    with pytest.raises(CodegenError, match="C identifier"):
        codegen.make_spec(ctrl, name="my plant!")
    with pytest.raises(CodegenError, match="precision"):
        codegen.make_spec(ctrl, precision="half")


def test_harness_file_names_cannot_collide_with_a_plant(ctrl):
    """Plants named bench or *_reference keep their own files (the harness files carry a '-')."""
    for name in ("bench", "cartpole_reference", "lmict_bench"[6:]):
        files = codegen.render(codegen.make_spec(ctrl, name=name), bench=True, reference=True)
        assert {f"{name}.c", f"{name}.h", f"{name}.py", BENCH_FILE, REFERENCE_FILE} <= set(files)
        assert len(files) == 7
        assert c_identifier(name) == name and "-" in BENCH_FILE and "-" in REFERENCE_FILE


def test_reference_uses_only_the_cartpole_parameters(ctrl):
    """Parameter names never reach the C text unsanitized: the reference reads the seven it needs by key."""
    spec = codegen.make_spec(ctrl)
    from dataclasses import replace

    odd = replace(spec, params=(*spec.params, ("a*/ b; evil()", 1.0)))
    ref = codegen.render(odd, reference=True)[REFERENCE_FILE]
    assert "evil" not in ref and "a*/" not in ref
    with pytest.raises(CodegenError, match="cart-pole"):
        codegen.render(replace(spec, params=spec.params[1:]), reference=True)


def test_float_literals_round_trip():
    for v in (0.1, -133.15667087577984, 1e-300, 5e-324, 2.0**60, 1.0, -0.0):
        s = c_float(v)
        assert float(s) == v and math.copysign(1, float(s)) == math.copysign(1, v)
        assert len(re.sub(r"[^0-9]", "", s.split("e")[0]).lstrip("0")) <= 17
    assert c_float(math.inf) == "HUGE_VAL" and c_float(-math.inf) == "(-HUGE_VAL)"
    with pytest.raises(CodegenError):
        c_float(math.nan)
    from lmict.codegen.ctext import c_real

    for v in (0.072, 1e-4, 73.79927, 3.4e38, 1e-45, 0.5):
        f = float(np.float32(v))
        lit = c_real(f, "single")
        assert lit.endswith("f") or lit.endswith("f)")
        assert float(np.float32(lit.strip("()").rstrip("f"))) == f
    with pytest.raises(CodegenError, match="not a float"):
        c_real(0.1, "single")


def test_one_strict_environment(spec):
    assert ENV.undefined is jinja2.StrictUndefined and ENV.keep_trailing_newline
    with pytest.raises(jinja2.UndefinedError):
        ENV.get_template("controller.h.j2").render({"name": "x"})
    assert codegen.render(spec) == codegen.render(spec)  # pure: same spec, same text


def test_single_precision_has_no_double(ctrl):
    f = codegen.render(codegen.make_spec(ctrl, "single"))
    assert "cartpole_status cartpole_control(const float x[CARTPOLE_NX], float tau[CARTPOLE_NU]);" in f["cartpole.h"]
    for name in ("cartpole.c", "cartpole.h"):
        code = _code(f[name])
        assert not re.search(r"\bdouble\b", code), name
        # every floating literal carries the f suffix
        lits = re.findall(r"(?<![\w.])(\d+\.\d*(?:e[+-]?\d+)?|\d+e[+-]?\d+)(f?)\b", code)
        assert lits and all(suffix == "f" for _, suffix in lits), [x for x in lits if x[1] != "f"][:5]
    assert "a proof: rigorous running error analysis" in f["cartpole.h"]


def test_the_nonfinite_contract_is_checked_on_the_program(ctrl):
    """Every value of the law reaches tau, V or a membership through NaN-keeping operations, or is bounded;
    a law where a clamp could swallow a NaN is refused."""
    import casadi as ca

    from lmict.symbolic.machine.program import build_program

    prog = law_program(ctrl)  # checked by law_program
    assert set(prog.watched()) == set(prog.outputs["tau"]) | set(prog.outputs["V"]) | set(prog.outputs["w"])
    x = ca.SX.sym("x", 2)
    sneaky = ca.fmin(ca.fmax(x[0] * x[1], 0), 1)  # a product (can overflow) seen only through a clamp
    f = ca.Function("f", [x], [x[0] + sneaky, x[1], ca.SX(0, 1)], {"cse": True})
    with pytest.raises(CodegenError, match="non-finite contract"):
        build_program(f, ("tau", "V", "w")).check_nonfinite_contract()


def test_a_division_by_a_power_of_two_is_a_product_bit_for_bit():
    """x / 2^k becomes x * 2^-k (one rounding of the same real) when 2^-k is normal in both precisions;
    other divisors stay divisions; the program equals CasADi's double evaluation bit for bit, specials too."""
    import casadi as ca

    from lmict.symbolic.machine.program import build_program

    x = ca.SX.sym("x", 1)
    outs = [x / 2.0, x / 0.25, x / -8.0, x / 3.0, x / 2.0 ** -130, x / 2.0 ** 200]
    f = ca.Function("f", [x], [ca.vertcat(*outs), x, ca.SX(0, 1)])
    prog = build_program(f, ("tau", "V", "w"))
    ops = [prog.values[prog.values[i].args[0]].op if prog.values[i].op == "copy" else prog.values[i].op
           for i in prog.outputs["tau"]]
    assert ops[:3] == ["mul"] * 3 and ops[3:] == ["div"] * 3, ops
    rng = np.random.default_rng(4)
    X = np.concatenate([rng.standard_normal(200) * 10.0 ** rng.integers(-320, 308, 200),
                        [0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, -2.2e-308, 1.7976931348623157e308]])
    got = prog.evaluate(X[:, None])["tau"]
    want = np.array(f.map(X.size)(X[None, :])[0], dtype=float).T
    assert got.shape == want.shape == (X.size, 6)
    for k in range(6):
        assert np.array_equal(got[:, k], want[:, k], equal_nan=True)
        assert np.array_equal(np.signbit(got[:, k]), np.signbit(want[:, k]))
