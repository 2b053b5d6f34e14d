"""Rendering: golden header piece, determinism, identifiers, no forbidden constructs (no compiler needed)."""

from __future__ import annotations

import math
import re

import jinja2
import pytest

from lmict import codegen
from lmict.codegen.sources import ENV, c_float, c_identifier
from lmict.symbolic import controller_for, plants
from lmict.symbolic.errors import CodegenError

GOLDEN_INDEX_BLOCK = """\
 * State x = [q; dq], CARTPOLE_NX = 4, in the plant's coordinate order:
 *   x[0] : theta
 *   x[1] : x
 *   x[2] : dtheta
 *   x[3] : dx
 *
 * Output tau, CARTPOLE_NU = 1 generalized forces on the actuated coordinates:
 *   tau[0] : x
 *
 * Error state ebar = -Pi x (ebar[k] = -x[perm[k]]) and the box it must stay in:
 *   ebar[0] = e_theta = -x[0] in [-0.2, 0.2]  (status bits 0 below, 1 above)
 *   ebar[1] = e_x = -x[1] in [-0.4, 0.4]  (status bits 2 below, 3 above)
 *   ebar[2] = de_theta = -x[2] in [-10.0, 10.0]  (status bits 4 below, 5 above)
 *   ebar[3] = de_x = -x[3] in [-10.0, 10.0]  (status bits 6 below, 7 above)
"""

GOLDEN_PROTOTYPES = """\
int cartpole_control(const double x[CARTPOLE_NX], double tau[CARTPOLE_NU]);
void cartpole_control_batch(long n, const double *x, double *tau, int *status);
"""


@pytest.fixture(scope="module")
def files(spec):
    return codegen.render(spec)


def test_render_outputs_and_golden_index_block(files):
    assert sorted(files) == ["README.md", "cartpole.c", "cartpole.h"]
    h = files["cartpole.h"]
    start = h.index(" * State x = [q; dq]")
    end = h.index(" *\n * Certified ellipsoid")
    assert h[start:end] == GOLDEN_INDEX_BLOCK
    starts = ("int cartpole_control(", "void cartpole_control_batch(")
    protos = "\n".join(line for line in h.splitlines() if line.startswith(starts)) + "\n"
    assert protos == GOLDEN_PROTOTYPES
    for macro in ("#define CARTPOLE_NQ 2", "#define CARTPOLE_NX 4", "#define CARTPOLE_NU 1"):
        assert macro in h


def test_header_documents_design(ctrl, files, spec):
    h = files["cartpole.h"]
    assert f"Design sha256: {spec.sha256}" in h
    assert re.fullmatch(r"[0-9a-f]{64}", spec.sha256)
    assert codegen.GENERATOR_VERSION in h
    assert "tau_max = [ 20.0 ]" in h
    assert repr(float(ctrl.design.P[0][0])) in h  # P printed exactly
    for text in files.values():  # never a date or time
        assert not re.search(r"\b20\d\d-\d\d-\d\d\b|\d\d:\d\d:\d\d", text)


def test_kernel_renamed_and_law_branch_free(files):
    c = files["cartpole.c"]
    assert "casadi" not in c.replace("CasADi", "").lower()
    assert "static int cartpole_kernel(" in c
    assert "malloc" not in c and "free(" not in c
    law = c[c.index("static int cartpole_kernel("):c.index("void cartpole_control_batch(")]
    ifs = re.findall(r"\bif\s*\((.*?)\)", law)
    assert ifs, "CasADi's output-pointer checks are expected"
    assert all(re.fullmatch(r"res\[\d+\]!=0", cond) for cond in ifs), ifs  # only pointer checks, no data
    # file-scope variables are all const (no mutable globals)
    for line in c.splitlines():
        if re.match(r"^(static\s+)?[A-Za-z_][\w\s\*]*\s\w+(\[[^\]]*\])*\s*(=|;)", line) and "(" not in line:
            assert "const" in line or line.startswith("typedef"), line


def test_regeneration_is_byte_identical(ctrl, spec, tmp_path):
    a = codegen.generate(ctrl, tmp_path / "a")
    b = codegen.generate(ctrl, tmp_path / "b")
    assert [p.name for p in a] == ["cartpole.c", "cartpole.h", "README.md"]
    for pa, pb in zip(a, b, strict=True):
        assert pa.read_bytes() == pb.read_bytes()
    fresh = codegen.render(codegen.make_spec(controller_for(plants.problem("cartpole"))))  # a new run, same design
    assert fresh == codegen.render(spec)
    assert {p.name: p.read_text() for p in a} == fresh


def test_invalid_plant_names(ctrl):
    assert c_identifier("cart-pole") == "cart_pole"
    assert c_identifier("double_cartpole") == "double_cartpole"
    for bad, words in [("2link", "digit"), ("int", "keyword"), ("pôle", "letters"), ("_x", "reserved"),
                       ("", "empty"), ("a;b", "letters")]:
        with pytest.raises(CodegenError, match=words):
            c_identifier(bad)
    with pytest.raises(CodegenError, match="C identifier"):
        codegen.make_spec(ctrl, name="my plant!")
    with pytest.raises(CodegenError, match="precision"):
        codegen.make_spec(ctrl, precision="half")


def test_float_literals_round_trip():
    for v in (0.1, -133.15667087577984, 1e-300, 5e-324, 2.0**60, 1.0, -0.0):
        s = c_float(v)
        assert float(s) == v and math.copysign(1, float(s)) == math.copysign(1, v)
        assert len(re.sub(r"[^0-9]", "", s.split("e")[0]).lstrip("0")) <= 17
    assert c_float(math.inf) == "HUGE_VAL" and c_float(-math.inf) == "(-HUGE_VAL)"
    with pytest.raises(CodegenError):
        c_float(math.nan)


def test_one_strict_environment(spec):
    assert ENV.undefined is jinja2.StrictUndefined and ENV.keep_trailing_newline
    with pytest.raises(jinja2.UndefinedError):
        ENV.get_template("controller.h.j2").render({"name": "x"})
    assert codegen.render(spec) == codegen.render(spec)  # pure: same spec, same text


def test_single_precision_render(ctrl):
    f = codegen.render(codegen.make_spec(ctrl, "single"))
    assert "int cartpole_control(const float x[CARTPOLE_NX], float tau[CARTPOLE_NU]);" in f["cartpole.h"]
    assert "typedef float cartpole_real;" in f["cartpole.c"]
    assert str(codegen.SINGLE_RTOL) in f["README.md"] or f"{codegen.SINGLE_RTOL:g}" in f["README.md"]
