"""Textbook display of a model: angle sums recombined, grouped by velocity, each rewriting proved equal."""

from __future__ import annotations

import casadi as ca
import sympy as sp

from lmict.symbolic.library import plants
from lmict.symbolic.text import entries as display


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
    import functools

    q = ca.SX.sym("q")
    # a cache of its own for this test: the texts are cached per process, and neither an earlier test's text
    # nor this test's None may be seen by the other
    monkeypatch.setattr(display, "_entry_text", functools.lru_cache(maxsize=16)(display._entry_text.__wrapped__))
    monkeypatch.setattr(display.sp, "trigsimp", lambda c: c + sp.Rational(1, 10**9))
    assert display.readable([ca.cos(q) ** 2 + ca.sin(q) ** 2], [ca.SX.sym("dq")]) is None


# ---------------------------------------------------------------- issue 28: a user's plant prints readably
import re  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from lmict import bound_sector, build_polytope, factorize, partial_inversion  # noqa: E402
from lmict.symbolic.pipeline import resolve as load_problem  # noqa: E402
from lmict.symbolic.text import matrices as fmt  # noqa: E402

ARM = Path(__file__).resolve().parents[1] / "data" / "plants" / "arm2_user.py"
FUNCS = {"sin", "cos", "tan", "exp", "log", "sqrt", "atan", "asin", "acos", "tanh", "sinh", "cosh", "abs"}


@pytest.fixture(scope="module")
def arm():
    problem = load_problem(f"{ARM}:problem")
    inv = partial_inversion(problem.plant, problem.split)
    sector = factorize(inv, problem.box_for(inv))
    poly = build_polytope(sector, bound_sector(sector))
    return problem.plant, inv, sector, poly


def _parse(text: str, names: set[str], evaluate: bool = True) -> tuple[sp.Expr, dict[str, sp.Symbol]]:
    """A printed expression back in sympy (identifiers renamed first: ``del`` is a Python keyword)."""
    syms: dict[str, sp.Symbol] = {}

    def sub(m: re.Match) -> str:
        w = m.group()
        if w in FUNCS or w not in names:
            return w
        syms.setdefault(w, sp.Symbol(f"s{len(syms)}"))
        return str(syms[w])

    src = re.sub(r"[A-Za-z_]\w*", sub, text.replace("^", "**").replace("[", "(").replace("]", ")"))
    return sp.parse_expr(src, evaluate=evaluate), syms


def _repeated_like_terms(text: str, names: set[str]) -> list[str]:
    e, _ = _parse(text, names, evaluate=False)
    out = []
    for node in sp.preorder_traversal(e):
        if isinstance(node, sp.Add):
            keys = [sp.sympify(t).doit().as_coeff_Mul()[1] for t in node.args]
            out += [str(k) for k in set(keys) if keys.count(k) > 1 and not k.is_Number]
    return out


def _agrees(text: str, exact: ca.SX, variables: list[ca.SX], points: np.ndarray) -> bool:
    """The printed text and the internal expression agree to ~6 digits at the points."""
    names = {v.name() for v in variables}
    e, syms = _parse(text, names)
    assert e.free_symbols <= set(syms.values()), (text, e.free_symbols)
    order = [syms.get(v.name(), sp.Symbol(f"unused{k}")) for k, v in enumerate(variables)]
    shown = sp.lambdify(order, e, "numpy")
    f = ca.Function("f", variables, [exact])
    got = np.array([float(shown(*p)) for p in points])
    want = np.array([float(f(*p)) for p in points])
    return bool(np.allclose(got, want, rtol=2e-5, atol=2e-5 * np.max(np.abs(want)) + 1e-12))


def _printouts(arm) -> str:
    return "\n".join(str(x) for x in arm)


def test_the_arm_prints_no_long_integers_and_headings_about_the_arm(arm):
    text = _printouts(arm)
    assert not re.findall(r"(?<![\d.])\d{9,}", text), re.findall(r"(?<![\d.])\d{9,}", text)
    assert "Table 2" not in text and "Nonlinearities of 'arm2_user'" in text


def _printed_expressions(text: str) -> list[str]:
    """The expressions of the z lines and of the (9), (10) and model entries of a printout."""
    out = [m.group(1) for m in re.finditer(r"^  z\d+ = (.+)$", text, re.M)]
    out += [m.group(1) for m in re.finditer(r"^    \[\d+,\d+\] (.+)$", text, re.M)]
    return out


def _split_where(text: str) -> tuple[str, list[tuple[str, str]]]:
    """A self-contained text ``BODY where w1 = D1; w2 = D2`` as (BODY, [(w1, D1), (w2, D2)])."""
    body, sep, tail = text.partition(" where ")
    defs = [tuple(d.split(" = ", 1)) for d in tail.split("; ")] if sep else []
    assert all(len(d) == 2 and re.fullmatch(r"[a-z]+\d+", d[0]) for d in defs), text
    return body, defs


def _undefined(text: str, allowed: set[str]) -> set[str]:
    """Identifiers of a self-contained text that are neither allowed nor defined before their use in it."""
    body, defs = _split_where(text)
    seen, bad = set(), set()
    for nm, d in defs:                     # a definition uses only earlier names
        bad |= set(re.findall(r"[A-Za-z_]\w*", d)) - FUNCS - allowed - seen
        seen.add(nm)
    return bad | (set(re.findall(r"[A-Za-z_]\w*", body)) - FUNCS - allowed - seen)


def _inlined(text: str) -> str:
    """The text with its definitions substituted (last first: a definition may use the earlier ones)."""
    body, defs = _split_where(text)
    for nm, d in reversed(defs):
        body = re.sub(rf"\b{nm}\b", f"({d})", body)
    return body


def test_every_printed_symbol_is_defined_and_no_like_term_repeats(arm):
    plant, inv, sector, poly = arm
    text = _printouts(arm)
    defined = set(re.findall(r"^    (w\d+) = ", text, re.M))
    allowed = (set(plant.names) | {f"d{q}" for q in plant.names} | set(inv.state_names) | set(plant.params)
               | {z.name for z in sector.z} | defined)
    exprs = _printed_expressions(text)
    assert len(exprs) >= 8
    for t in exprs:
        assert not _undefined(t, allowed), (t, _undefined(t, allowed))
        used = set(re.findall(r"[A-Za-z_]\w*", t)) - FUNCS
        assert not _repeated_like_terms(_inlined(t), used), t


def test_printed_nonlinearities_are_the_internal_ones(arm):
    _, inv, sector, poly = arm
    e = [inv.ebar[i] for i in range(inv.ebar.numel())]
    texts = fmt.nonlinearity_texts(sector.z, inv.ebar)
    assert tuple(texts) == sector.z_texts
    pts = np.random.default_rng(0).uniform(-1, 1, (40, len(e))) * np.array(sector.box.upper)
    for zj, t in zip(sector.z, texts, strict=True):
        assert f"{zj.name} = {t}" in str(sector) and f"{zj.name} = {t}" in str(poly)
        exact = zj.numerator / inv.ebar[zj.var] if zj.numerator is not None else zj.expr
        assert _agrees(_inlined(t), exact, e, pts), (zj.name, t)


def _allowed(plant, inv) -> set[str]:
    return set(plant.names) | set(inv.state_names) | set(plant.params)


def test_the_files_quote_self_contained_nonlinearities(arm, tmp_path, capsys):
    """The z_j texts of the design file and of the C header: every identifier a state, a parameter, a
    function or a name the same text defines; in decimals, like terms merged; equal to the internal z_j."""
    from lmict.cli import main

    plant, inv, sector, _ = arm
    js, out = tmp_path / "d.json", tmp_path / "c"
    assert main(["-q", "design", f"{ARM}:problem", "--json", str(js)]) == 0
    assert main(["-q", "generate", f"{ARM}:problem", "--design", str(js), "--out", str(out)]) == 0
    capsys.readouterr()
    saved = {z["name"]: z["expression"] for z in __import__("json").loads(js.read_text())["nonlinearities"]}
    header = (out / "arm2_user.h").read_text()
    quoted = dict(re.findall(r"^ \*   (z\d+) = (.+)$", header, re.M))
    assert list(saved) == list(quoted) == [z.name for z in sector.z]
    e = [inv.ebar[i] for i in range(inv.ebar.numel())]
    pts = np.random.default_rng(2).uniform(-1, 1, (40, len(e))) * np.array(sector.box.upper)
    for zj in sector.z:
        t = saved[zj.name]
        assert quoted[zj.name] == t
        assert not _undefined(t, _allowed(plant, inv)), (t, _undefined(t, _allowed(plant, inv)))
        assert not re.findall(r"(?<![\d.])\d{9,}", t), t
        assert not _repeated_like_terms(_inlined(t), {v.name() for v in e}), t
        exact = zj.numerator / inv.ebar[zj.var] if zj.numerator is not None else zj.expr
        assert _agrees(_inlined(t), exact, e, pts), (zj.name, t)
    # the old form named a shared subexpression w1 and never defined it
    assert "w1" in sector.z[3].label and not _undefined(sector.z[3].label, _allowed(plant, inv))


def test_a_text_the_simplifier_cannot_take_whole_defines_its_names(monkeypatch):
    """When the textbook form of the whole fails (here: too long), the repeated part is named and defined in
    the same text, each part simplified; a name the expression already uses is not reused."""
    x, y, w1 = ca.SX.sym("e_a"), ca.SX.sym("e_b"), ca.SX.sym("w1")
    a = 3 * ca.sin(x) + 2 * ca.sin(x) + 0.5 * ca.cos(y) + y * y
    e = a * a * x / (1.5 + ca.cos(a)) + ca.sin(a) * y
    monkeypatch.setattr(display, "MAX_CHARS", 80)
    for expr, allowed, name in ((e, {"e_a", "e_b"}, "w1"), (e + w1 * a, {"e_a", "e_b", "w1"}, "v1")):
        t = fmt.standalone_text(expr)
        body, defs = _split_where(t)
        assert [nm for nm, _ in defs] == [name], t
        assert defs[0][1] == "e_b^2 + 5*sin(e_a) + cos(e_b)/2", t       # merged, decimals
        assert not _undefined(t, allowed), t
        pts = np.random.default_rng(3).uniform(-1, 1, (20, 3))
        assert _agrees(_inlined(t), expr, [x, y, w1], pts), t
    g = fmt.graph_text(e)
    assert g.startswith("w1^2 * e_a") and " where w1 = " in g and not _undefined(g, {"e_a", "e_b"})


def test_printed_inversion_entries_are_the_internal_ones(arm):
    plant, inv, _, _ = arm
    rng = np.random.default_rng(1)
    dq = [plant.dq[i] for i in range(plant.n)]
    xs = [plant.q[i] for i in range(plant.n)] + dq
    de = [inv.ebar[i] for i in range(inv.n, 2 * inv.n)]
    es = [inv.ebar[i] for i in range(2 * inv.n)]
    for mat, vel, var in ((inv.gain, dq, xs), (inv.offset, dq, xs), (inv.drift, de, es), (inv.input_map, de, es)):
        cells = [mat[i, j] for i in range(mat.size1()) for j in range(mat.size2())]
        texts, defs = fmt.display_expressions(cells, vel)
        assert not defs
        pts = rng.uniform(-0.5, 0.5, (30, len(var)))
        for c, t in zip(cells, texts, strict=True):
            assert t in str(inv)
            assert _agrees(t, c, var, pts), t


@pytest.mark.parametrize("name", ["cartpole", "acrobot"])
def test_library_printouts_have_no_long_integers(name):
    problem = load_problem(name)
    inv = partial_inversion(problem.plant, problem.split)
    text = str(problem.plant) + str(inv) + str(factorize(inv, problem.box_for(inv)))
    assert not re.findall(r"(?<![\d.])\d{9,}", text)
