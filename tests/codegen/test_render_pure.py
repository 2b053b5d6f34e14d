"""Rendering a saved design is a function of the file's text (issue 22): the numbers the C quotes are the
file's, re-proved on load, and no floating-point linear algebra runs while rendering, so the committed
generated/ is reproduced byte for byte on any machine."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from lmict.codegen.tree import EMBEDDED_FILE, load_saved, render_saved
from lmict.symbolic.design.exactcheck import is_pd_fractions
from lmict.symbolic.errors import DesignFileError
from lmict.symbolic.files.designfile import load_design
from lmict.symbolic.library import plants

GENERATED = Path(__file__).resolve().parents[2] / "generated" / "cartpole"
LINALG = ("inv", "solve", "eigvalsh", "eigh", "eig", "eigvals", "cholesky", "norm", "det", "slogdet", "svd",
          "lstsq", "pinv", "qr", "matrix_power", "cond", "matrix_rank")


def _committed() -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in GENERATED.iterdir() if p.is_file() and not p.name.startswith(".")}


def test_render_needs_no_linear_algebra_and_gives_the_committed_bytes(monkeypatch):
    committed = _committed()
    emb = committed.get(EMBEDDED_FILE)
    saved = load_saved(committed["design.json"].decode(), plants.cartpole())   # the re-checks: any arithmetic

    def refuse(*_a, **_k):
        raise RuntimeError("numpy.linalg called while rendering")

    import scipy.linalg

    for name in LINALG:
        monkeypatch.setattr(np.linalg, name, refuse)
        if hasattr(scipy.linalg, name):
            monkeypatch.setattr(scipy.linalg, name, refuse)
    with pytest.raises(RuntimeError):
        np.linalg.inv(np.eye(2))                                                    # the patch is in force
    files = render_saved(saved, "double", None if emb is None else emb.decode())
    assert set(files) == set(committed)
    for name, text in files.items():
        assert text.encode() == committed[name], f"generated/cartpole/{name} differs when rendered without linalg"


def test_the_c_quotes_the_files_numbers():
    """P, the bounds of z and h* in the header are the saved numbers, digit for digit."""
    d = json.loads((GENERATED / "design.json").read_text())
    h = (GENERATED / "cartpole.h").read_text()
    c = (GENERATED / "cartpole.c").read_text()
    for row in d["P"]:
        assert "{" + ", ".join(repr(v) for v in row) + "}" in h
    for z in d["nonlinearities"]:
        for k in ("lower", "upper"):
            assert repr(z[k]) in h + c, (z["name"], k)
    assert f"#define CARTPOLE_MAX_SAMPLE_PERIOD {d['sampled']['h_star']!r}" in h
    claim = d["certificate"]["rounding"]
    assert claim["ok"] is True
    assert f"|tau[0] - tau_exact[0]| <= {claim['tau'][0]:.3g}" in h
    assert f"down to {claim['ultimate']:.3g}" in h


def test_saved_p_contains_its_ellipsoid_in_the_certified_one():
    """{e'Pe <= 1} lies inside {e'X^-1 e <= 1}: [P, I; I, X] > 0 in exact arithmetic."""
    d = json.loads((GENERATED / "design.json").read_text())
    P, X = np.array(d["P"]), np.array(d["X"])
    n = len(P)
    S = [[Fraction(float(P[i][j])) for j in range(n)] + [Fraction(int(i == j)) for j in range(n)] for i in range(n)]
    S += [[Fraction(int(i == j)) for j in range(n)] + [Fraction(float(X[i][j])) for j in range(n)] for i in range(n)]
    assert is_pd_fractions(S)
    assert np.array_equal(P, P.T)


def _edited(tmp_path: Path, edit) -> Path:
    d = json.loads((GENERATED / "design.json").read_text())
    edit(d)
    p = tmp_path / "d.json"
    p.write_text(json.dumps(d))
    return p


@pytest.mark.parametrize("what, edit, message", [
    ("P shrunk", lambda d: d.update(P=(np.array(d["P"]) * (1 - 1e-9)).tolist()), "not inside the certified"),
    ("P asymmetric", lambda d: d["P"][0].__setitem__(1, d["P"][0][1] * (1 + 1e-12)), "not exactly symmetric"),
    ("P not X^-1", lambda d: d.update(P=(np.array(d["P"]) * 2).tolist()), "not the inverse of X"),
    ("z bound narrowed", lambda d: d["nonlinearities"][0].update(upper=d["nonlinearities"][0]["upper"] * (1 - 1e-6)),
     "not the plant's enclosure"),
    ("h* enlarged", lambda d: d["sampled"].update(h_star=d["sampled"]["h_star"] * 1.5), "sampled-data claim"),
])
def test_a_saved_claim_that_is_not_proved_is_refused(tmp_path, what, edit, message):
    with pytest.raises(DesignFileError, match=message):
        load_design(_edited(tmp_path, edit), plants.cartpole())


def test_an_edited_rounding_claim_is_not_trusted(tmp_path):
    """A saved bound below the proved one is replaced by the proved one, and the certificate says so."""
    def smaller(d):
        d["certificate"]["rounding"]["tau"] = [d["certificate"]["rounding"]["tau"][0] / 10]

    d = load_design(_edited(tmp_path, smaller), plants.cartpole())
    saved = json.loads((GENERATED / "design.json").read_text())["certificate"]["rounding"]["tau"][0]
    assert d.certificate.rounding.tau[0] >= saved / 10 * 5
    assert any("not proved by the re-check" in n for n in d.certificate.notes)


def test_a_larger_rounding_claim_is_kept_and_quoted(tmp_path):
    """A saved bound above the fresh one is proved by it: the file's number is what the C quotes."""
    d = json.loads((GENERATED / "design.json").read_text())
    d["certificate"]["rounding"]["tau"] = [1e-9]
    saved = load_saved(json.dumps(d), plants.cartpole())
    assert saved.ctrl.design.certificate.rounding.tau == (1e-9,)
    assert "|tau[0] - tau_exact[0]| <= 1e-09" in render_saved(saved)["cartpole.h"]


def test_constraints_pin_every_dependency():
    """The Makefile installs with constraints.txt; it pins each dependency of pyproject.toml exactly."""
    import tomllib

    root = GENERATED.parents[1]
    pins = {}
    for line in (root / "constraints.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f"constraints.txt: {line!r} is not an exact pin"
            pins[name.lower().replace("_", "-")] = version
    meta = tomllib.loads((root / "pyproject.toml").read_text())["project"]
    deps = list(meta["dependencies"]) + [d for ds in meta["optional-dependencies"].values() for d in ds]
    import re

    for dep in deps:
        name = re.split(r"[<>=!~\[ ;]", dep, maxsplit=1)[0].lower().replace("_", "-")
        assert name in pins, f"{name} is not pinned in constraints.txt"
    assert "-c constraints.txt" in (root / "Makefile").read_text()


@pytest.mark.parametrize("bad", ["0.5", True, None])
def test_a_number_written_as_a_string_or_boolean_is_refused(tmp_path, bad):
    def edit(d):
        d["P"][0][0] = bad

    with pytest.raises(DesignFileError, match="not a JSON number"):
        load_design(_edited(tmp_path, edit), plants.cartpole())


@pytest.mark.parametrize("key, value", [("alpha", "1.0"), ("alpha", True), ("x0", ["-0.1", 0.1, 0, 0]),
                                        ("tau_max", [True])])
def test_a_spec_number_written_as_a_string_or_boolean_is_refused_with_the_file(tmp_path, key, value):
    path = _edited(tmp_path, lambda d: d.update({key: value}))
    with pytest.raises(DesignFileError, match=rf"^{path}: .*(not a JSON number|must be positive)"):
        load_design(path, plants.cartpole())


def test_bounds_a_few_ulps_wider_than_this_machines_are_kept_and_used(tmp_path):
    """Another machine's libm may give an outward-rounded enclosure a few ulps wider: the saved (wider) bounds are
    rigorous too, so they are kept, the polytope is rebuilt on them, the design still certifies, and the law (hence
    the C) uses the file's numbers."""
    import math

    def widen(d):
        for z in d["nonlinearities"]:
            z["lower"] = math.nextafter(math.nextafter(z["lower"], -math.inf), -math.inf)
            z["upper"] = math.nextafter(math.nextafter(z["upper"], math.inf), math.inf)

    path = _edited(tmp_path, widen)
    saved = json.loads(path.read_text())["nonlinearities"]
    d = load_design(path, plants.cartpole())
    assert d.certificate.certified
    assert [(b.lower, b.upper) for b in d.polytope.bounds.z] == [(z["lower"], z["upper"]) for z in saved]
    fresh = load_design(GENERATED / "design.json", plants.cartpole()).polytope.bounds.z
    assert all(b.lower < f.lower and b.upper > f.upper for b, f in zip(d.polytope.bounds.z, fresh, strict=True))


def test_an_h_star_a_bracket_lower_is_reproved_and_quoted(tmp_path):
    """Another machine's bisection may end a bracket lower: that h* is re-proved (it certifies) and is what the
    C quotes."""
    d0 = json.loads((GENERATED / "design.json").read_text())
    h = d0["sampled"]["h_star"] * (1 - 2e-3)
    d0["sampled"]["h_star"] = h
    saved = load_saved(json.dumps(d0), plants.cartpole())
    assert saved.ctrl.design.sampled.h_star == h
    assert f"#define CARTPOLE_MAX_SAMPLE_PERIOD {h!r}" in render_saved(saved)["cartpole.h"]


@pytest.mark.parametrize("tau", [[1e308], [1e-9, 2.0], [-1.0], ["1e-9"]])
def test_a_saved_rounding_claim_that_is_absurd_is_not_trusted(tmp_path, tau):
    """A huge, negative, mis-shaped or non-numeric saved bound: the proved fresh claim stands, noted, no traceback."""
    d = load_design(_edited(tmp_path, lambda d: d["certificate"]["rounding"].update(tau=tau)), plants.cartpole())
    saved = json.loads((GENERATED / "design.json").read_text())["certificate"]["rounding"]["tau"]
    assert len(d.certificate.rounding.tau) == 1 and 0 < d.certificate.rounding.tau[0] <= saved[0]
    assert d.certificate.certified
    assert any("not proved by the re-check" in n for n in d.certificate.notes)
