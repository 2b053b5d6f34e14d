"""The verdict ``lmict design`` prints first, checked against the design file it writes (not against fixed numbers)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from lmict.cli import main
from lmict.symbolic.errors import VerdictError
from lmict.symbolic.files.verdict import PRACTICAL_PERIOD, region

NUM = r"([-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?|inf)"


def _design(tmp_path, capsys, *argv: str) -> tuple[str, dict]:
    path = tmp_path / "d.json"
    rc = main(["-q", "design", *argv, "--json", str(path)])
    out = capsys.readouterr()
    return out.out, json.loads(path.read_text()) | {"_rc": rc, "_err": out.err}


def _close(printed: str, value: float, digits: int = 4) -> bool:
    return math.isclose(float(printed), value, rel_tol=10.0 ** (1 - digits))


def _rows(out: str, names: list[str]) -> dict[str, tuple[float, float]]:
    rows = {}
    for nm in names:
        m = re.search(rf"^    {re.escape(nm)}(?: \[[^\]]*\])?\s+{NUM}\s+{NUM}\s+\[", out, re.M)
        assert m, (nm, out)
        rows[nm] = (float(m.group(1)), float(m.group(2)))
    return rows


ARM = Path(__file__).resolve().parents[1] / "data" / "plants" / "arm2_user.py"


def _check_against_file(out: str, d: dict) -> None:
    """Every number of the verdict is the design file's: region (slice, projection, volume, box), alpha, mu,
    the LMIs (count, sizes, vertices, relaxation), the gains, the proved rounding."""
    P = np.asarray(d["P"], float)
    names = d["state_order"]
    rows = _rows(out, names)
    Pinv = np.linalg.inv(P)
    for k, nm in enumerate(names):
        assert _close(rows[nm][0], 1.0 / math.sqrt(P[k, k])), nm
        assert _close(rows[nm][1], math.sqrt(Pinv[k, k])), nm
        assert rows[nm][0] <= rows[nm][1] * (1 + 1e-3)          # a slice never exceeds the projection
        lo, hi = d["box"][nm]
        m = re.search(rf"^    {re.escape(nm)}(?: \[[^\]]*\])?\s+{NUM}\s+{NUM}\s+\[{NUM}, {NUM}\]$", out, re.M)
        assert m and float(m[3]) == lo and float(m[4]) == hi, (nm, d["box"][nm])
    vol = float(re.search(rf"ellipsoid, volume {NUM}\)", out).group(1))
    dim = len(names)
    unit_ball = math.pi ** (dim / 2) / math.gamma(dim / 2 + 1)
    assert _close(str(vol), unit_ball / math.sqrt(np.linalg.det(P)))
    assert f"({dim}-dimensional ellipsoid" in out
    alpha = re.search(rf"alpha = {NUM} 1/s", out).group(1)
    assert float(alpha) == d["alpha"]
    mu = re.search(rf"input bound mu = {NUM}", out).group(1)
    assert _close(mu, d["mu"][0], 6)
    tau_max = re.search(rf"tau_max = {NUM}", out).group(1)
    assert float(tau_max) == d["tau_max"][0]
    count, sizes, r, kind = re.search(r"LMIs: (\d+) of sizes \[([0-9, ]+)\] over r = (\d+) vertices \((\w+) "
                                      r"relaxation\)", out).groups()
    assert int(count) == d["lmis"]["count"] and int(r) == len(d["vertices"])
    assert sorted(int(v) for v in sizes.split(", ")) == sorted(set(d["lmis"]["sizes"]))
    assert kind == d["formulation"]["relaxation"]
    n_gains, rows_f, cols_f = re.search(r"gains: (\d+) of size (\d+)x(\d+)", out).groups()
    F = [np.asarray(f, float) for f in d["F"]]
    assert int(n_gains) == len(F) and (int(rows_f), int(cols_f)) == F[0].shape
    entry, norm = re.search(rf"max \|entry\| = {NUM}, max \|\|F_i\|\|_2 = {NUM}", out).groups()
    assert _close(entry, max(np.max(np.abs(f)) for f in F))
    assert _close(norm, max(np.linalg.norm(f, 2) for f in F))
    tau = re.search(rf"\|tau - tau_exact\| <= {NUM}", out).group(1)
    assert _close(tau, d["certificate"]["rounding"]["tau"][0], 3)
    V = re.search(rf"\|V - V_exact\| <= {NUM}", out).group(1)
    assert _close(V, d["certificate"]["rounding"]["V"], 3)


@pytest.mark.parametrize("plant", ["cartpole", f"{ARM}:problem"], ids=["cartpole", "arm2_user"])
def test_the_verdict_comes_first_and_matches_the_design_file(plant, tmp_path, capsys):
    out, d = _design(tmp_path, capsys, plant)
    assert d["_rc"] == 0
    assert out.startswith(f"Verdict for '{d['plant']['name']}': CERTIFIED")
    # the long printout only with -v
    assert "Polytope of" not in out and "F_1 =" not in out and "-v:" in out
    _check_against_file(out, d)
    # h* by the sampled check, run by default and saved in the file
    hs = re.search(rf"h\* = {NUM} s", out).group(1)
    assert _close(hs, d["sampled"]["h_star"], 5)
    assert (d["sampled"]["h_star"] < PRACTICAL_PERIOD) == ("WARNING: h*" in out)


def test_a_paper_mode_verdict_is_the_files_too(tmp_path, capsys):
    """NOT CERTIFIED (exit 3): the same numbers, the failed checks named, no sampled-data certificate."""
    out, d = _design(tmp_path, capsys, "cartpole", "--mode", "paper")
    assert d["_rc"] == 3 and d["certificate"]["certified"] is False and d["mode"] == "paper"
    assert out.startswith("Verdict for 'cartpole': NOT CERTIFIED (paper mode")
    assert "fails: the ellipsoid inside the box, |tau| <= tau_max" in out
    _check_against_file(out, d)
    assert "h* =" not in out and "sampled data: no certificate" in out and "sampled" not in d


def test_a_small_h_star_warns_with_remedies_and_generate_repeats_it(tmp_path, capsys):
    out, d = _design(tmp_path, capsys, "acrobot")
    assert d["_rc"] == 0 and d["sampled"]["h_star"] < PRACTICAL_PERIOD
    hs = re.search(rf"WARNING: h\* = {NUM} s", out).group(1)
    assert _close(hs, d["sampled"]["h_star"], 5)
    assert "--objective gains" in out and "--box" in out
    capsys.readouterr()
    assert main(["-q", "generate", "acrobot", "--design", str(tmp_path / "d.json"), "--out", str(tmp_path / "c")]) == 0
    err = capsys.readouterr().err
    m = re.search(rf"warning: the sampled loop is certified only for periods h <= h\* = {NUM} s", err)
    assert m and _close(m.group(1), d["sampled"]["h_star"], 5), err


def test_a_sample_period_is_judged_in_the_verdict(tmp_path, capsys):
    out, d = _design(tmp_path, capsys, "cartpole", "--sample-period", "1e-4")
    assert d["_rc"] == 0 and d["sampled"]["sample_period"] == 1e-4 and d["sampled"]["certified"] is True
    import re

    m = re.search(r"at h = 0\.1 ms: CERTIFIED \(V\(t_k\+1\) <= ([0-9.]+) V\(t_k\)", out)
    assert m and abs(float(m.group(1)) - d["sampled"]["gamma"] ** 2) <= 1e-6


@pytest.mark.parametrize("argv", [["-q", "-v", "design", "cartpole"], ["-q", "design", "cartpole", "-v"]])
def test_verbose_adds_the_details_after_the_verdict(argv, capsys):
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("Verdict for 'cartpole'")
    assert out.index("Verdict") < out.index("Polytope of 'cartpole'") < out.index("CERTIFIED: True")
    assert "F_1 =" in out


def test_region_refuses_a_matrix_that_is_not_positive_definite():
    with pytest.raises(VerdictError):
        region(np.diag([1.0, -1.0]), ("a", "b"))
    r = region(np.diag([4.0, 0.25]), ("a", "b"))
    assert r.slice == (0.5, 2.0) and r.projection == (0.5, 2.0) and math.isclose(r.volume, math.pi)
